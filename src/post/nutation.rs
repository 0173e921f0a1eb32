//! The nutation angle PDF: the angle between a cylinder's axis and z,
//! folded to 0..90 degrees (a cylinder's two ends are alike), in 10-degree
//! bins, per height band, for rising (v_z > 0) and falling (v_z <= 0)
//! cylinders and both together. Randomly oriented axes give
//! `sin(theta)`; its integral over a bin, `cos(lo) - cos(hi)`, is the
//! reference the measured bin probabilities are compared with.

use super::geometry::Band;
use super::input::Particles;
use super::num;
use crate::state::Vec3;

/// Bin width (degrees) and number of bins over 0..90.
pub const BIN_DEG: f64 = 10.0;
pub const N_BINS: usize = 9;
/// The direction classes, in the order of the counts.
pub const DIRECTIONS: [&str; 3] = ["rising", "falling", "all"];
/// "Nearly parallel to z": within this angle (a bin edge) of it.
pub const NEAR_Z_DEG: f64 = 30.0;

/// Folded nutation angle (degrees) of an axis.
pub fn nutation_deg(axis: &Vec3) -> f64 {
    let n = axis.norm();
    if !(n > 0.0) {
        return f64::NAN;
    }
    (axis.z.abs() / n).clamp(0.0, 1.0).acos().to_degrees()
}

/// The isotropic probability per degree in bin `k`: the integral of
/// `sin(theta)` over the bin (total 1 over 0..90), over its width.
pub fn isotropic_pdf(k: usize) -> f64 {
    let (lo, hi) = bin_edges(k);
    (lo.to_radians().cos() - hi.to_radians().cos()) / BIN_DEG
}

/// The isotropic share of axes within `deg` of z: `1 - cos(deg)`.
pub fn isotropic_fraction_below(deg: f64) -> f64 {
    1.0 - deg.to_radians().cos()
}

/// The isotropic mean folded angle: the integral of theta sin(theta) over
/// 0..90 degrees, 1 rad.
pub const ISOTROPIC_MEAN_DEG: f64 = 57.295_779_513_082_32;

pub fn bin_edges(k: usize) -> (f64, f64) {
    (k as f64 * BIN_DEG, (k + 1) as f64 * BIN_DEG)
}

/// Counts per band, direction and bin over all written times.
#[derive(Clone, Debug)]
pub struct Nutation {
    counts: Vec<[[u64; N_BINS]; 3]>,
    sum_deg: Vec<[f64; 3]>,
}

impl Nutation {
    pub fn new(n_bands: usize) -> Self {
        Nutation {
            counts: vec![[[0; N_BINS]; 3]; n_bands],
            sum_deg: vec![[0.0; 3]; n_bands],
        }
    }

    /// Adds the cylinders of one written time to every band holding them
    /// (not its spheres: a sphere has no axis, and the one in its file is
    /// the orientation it was injected with).
    pub fn add(&mut self, bands: &[Band], parts: &Particles) {
        for i in 0..parts.len() {
            if parts.length.get(i) == Some(&0.0) {
                continue;
            }
            let theta = nutation_deg(&parts.axis[i]);
            if !theta.is_finite() {
                continue;
            }
            let k = ((theta / BIN_DEG) as usize).min(N_BINS - 1);
            let dir = if parts.vel[i].z > 0.0 { 0 } else { 1 };
            for (b, band) in bands.iter().enumerate() {
                if band.contains(parts.pos[i].z) {
                    for d in [dir, 2] {
                        self.counts[b][d][k] += 1;
                        self.sum_deg[b][d] += theta;
                    }
                }
            }
        }
    }

    /// Cylinders counted in band `b`, direction `d` (index into [`DIRECTIONS`]).
    pub fn count(&self, b: usize, d: usize) -> u64 {
        self.counts[b][d].iter().sum()
    }

    /// The counts per bin.
    pub fn bins(&self, b: usize, d: usize) -> [u64; N_BINS] {
        self.counts[b][d]
    }

    /// The measured PDF per degree (NaN without cylinders).
    pub fn pdf(&self, b: usize, d: usize) -> [f64; N_BINS] {
        let n = self.count(b, d) as f64;
        self.counts[b][d].map(|c| c as f64 / (n * BIN_DEG))
    }

    /// Mean folded angle (degrees).
    pub fn mean_deg(&self, b: usize, d: usize) -> f64 {
        self.sum_deg[b][d] / self.count(b, d) as f64
    }

    /// The share within [`NEAR_Z_DEG`] of z.
    pub fn fraction_near_z(&self, b: usize, d: usize) -> f64 {
        let k = (NEAR_Z_DEG / BIN_DEG).round() as usize;
        self.counts[b][d][..k].iter().sum::<u64>() as f64 / self.count(b, d) as f64
    }
}

/// `nutation.csv`: one row per band, direction and bin.
pub fn csv(bands: &[Band], n: &Nutation) -> String {
    let mut s = String::from(
        "band,z0_m,z1_m,direction,theta_lo_deg,theta_hi_deg,count,pdf_per_deg,\
         isotropic_pdf_per_deg,pdf_over_isotropic\n",
    );
    for (b, band) in bands.iter().enumerate() {
        for (d, dir) in DIRECTIONS.iter().enumerate() {
            let (pdf, counts) = (n.pdf(b, d), n.bins(b, d));
            for k in 0..N_BINS {
                let (lo, hi) = bin_edges(k);
                let iso = isotropic_pdf(k);
                s += &format!(
                    "{},{},{},{dir},{lo},{hi},{},{},{},{}\n",
                    band.label,
                    num(band.z0),
                    num(band.z1),
                    counts[k],
                    num(pdf[k]),
                    num(iso),
                    num(pdf[k] / iso)
                );
            }
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::Aabb;
    use crate::post::geometry::{BandSpec, bands};

    /// Spheres do not enter the nutation counts, cylinders do: three
    /// cylinders at 5, 45 and 85 degrees and two spheres along z (which
    /// would be two more in the first bin).
    #[test]
    fn spheres_have_no_nutation() {
        let bbox = Aabb {
            min: Vec3::zeros(),
            max: Vec3::new(1.0, 1.0, 1.0),
        };
        let bands = bands(&BandSpec::Equal(1), &bbox).unwrap();
        let tilt = |deg: f64| {
            let t = f64::to_radians(deg);
            Vec3::new(t.sin(), 0.0, t.cos())
        };
        let parts = Particles {
            pos: vec![Vec3::repeat(0.5); 5],
            axis: vec![tilt(5.0), Vec3::z(), tilt(45.0), Vec3::z(), tilt(85.0)],
            vel: vec![Vec3::z(); 5],
            length: vec![0.008, 0.0, 0.008, 0.0, 0.008],
        };
        let mut n = Nutation::new(bands.len());
        n.add(&bands, &parts);
        let all = bands.len() - 1;
        assert_eq!(n.count(all, 2), 3);
        let mut want = [0; N_BINS];
        (want[0], want[4], want[8]) = (1, 1, 1);
        assert_eq!(n.bins(all, 2), want);
    }
}
