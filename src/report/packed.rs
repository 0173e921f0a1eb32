//! The packed (fixed) bed of the Ergun checks: a lattice of parallel
//! particles in the 5 x 5 cells of each layer of the 20 x 20 mm column of
//! `tests/cases/bed_box` (4 mm cells), and Ergun's pressure gradient at its
//! voidage. One source for the test that checks the coupled solution
//! against Ergun (`tests/coupled_bed.rs`) and for the packed scene of the
//! run-time-against-error sweep (`scripts/pareto`, through `cylflow
//! packed-bed`).
//!
//! Ergun (1952) in the form of Kunii & Levenspiel (*Fluidization
//! Engineering*, 2nd ed. 1991, eq. 3.5), on the surface-volume diameter
//! `Phi d_v` of a non-spherical particle:
//!
//! `dp/L = 150 mu u (1 - eps)^2 / (eps^3 (Phi d_v)^2) + 1.75 rho u^2 (1 - eps) / (eps^3 Phi d_v)`.
//!
//! The module does not share the engine's drag code (its Gidaspow branch is
//! Ergun too): the checks compare the engine against this independent copy
//! of the correlation.

use crate::error::{Error, Result};
use std::f64::consts::PI;
use std::fmt::Write;
use std::path::Path;

/// A lattice bed: in each cell of `layers` cell layers from `first_layer`
/// layers above the inlet, `across^2 x along` parallel particles of the
/// class named `class`, on a grid of pitch `cell / across` across their
/// axis and `cell / along` along it, centred in the cell. The axis is the
/// same in a whole cell layer and cycles over z, x, y from layer to layer,
/// so that the voidage is uniform and known and the bed as a whole has no
/// preferred direction.
#[derive(Clone, Debug, PartialEq)]
pub struct Lattice {
    pub class: String,
    /// Cell size (m) and cells per row of the square cross-section.
    pub cell: f64,
    pub columns: usize,
    /// The corner of the cross-section (x = y, m) and the inlet's z (0).
    pub corner: f64,
    pub first_layer: usize,
    pub layers: usize,
    pub across: usize,
    pub along: usize,
}

impl Lattice {
    /// The lattice in the cells of `tests/cases/bed_box`: 5 x 5 cells of 4 mm
    /// from (-0.01, -0.01, 0).
    pub fn bed_box(
        class: &str,
        first_layer: usize,
        layers: usize,
        across: usize,
        along: usize,
    ) -> Self {
        Lattice {
            class: class.into(),
            cell: 0.004,
            columns: 5,
            corner: -0.01,
            first_layer,
            layers,
            across,
            along,
        }
    }

    /// Particles per cell.
    pub fn per_cell(&self) -> usize {
        self.across * self.across * self.along
    }

    /// The injection table (`type file;`: `class x y z ax ay az`) and the
    /// particle count.
    pub fn table(&self) -> (String, usize) {
        let mut text = String::from("# class x y z ax ay az\n");
        let mut n = 0;
        let axes = [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let cell = self.cell;
        let pitch_a = cell / self.across as f64;
        let pitch_l = cell / self.along as f64;
        for kz in self.first_layer..self.first_layer + self.layers {
            for ky in 0..self.columns {
                for kx in 0..self.columns {
                    let centre = [
                        self.corner + cell * (kx as f64 + 0.5),
                        self.corner + cell * (ky as f64 + 0.5),
                        cell * (kz as f64 + 0.5),
                    ];
                    let k = kz % 3;
                    let ax = axes[k];
                    // Local frame: `along` on the particle axis, two across.
                    let (i_along, i1, i2) = match k {
                        0 => (2, 0, 1),
                        1 => (0, 1, 2),
                        _ => (1, 2, 0),
                    };
                    for a in 0..self.across {
                        for b in 0..self.across {
                            for c in 0..self.along {
                                let mut x = centre;
                                x[i1] += pitch_a * (a as f64 + 0.5) - 0.5 * cell;
                                x[i2] += pitch_a * (b as f64 + 0.5) - 0.5 * cell;
                                x[i_along] += pitch_l * (c as f64 + 0.5) - 0.5 * cell;
                                // (Writing to a String cannot fail.)
                                let _ = writeln!(
                                    text,
                                    "{} {:.9} {:.9} {:.9} {} {} {}",
                                    self.class, x[0], x[1], x[2], ax[0], ax[1], ax[2]
                                );
                                n += 1;
                            }
                        }
                    }
                }
            }
        }
        (text, n)
    }

    /// The voidage of a bed cell for particles of `volume` each (m3).
    pub fn voidage(&self, volume: f64) -> f64 {
        1.0 - self.per_cell() as f64 * volume / self.cell.powi(3)
    }

    /// The bed's height (m).
    pub fn height(&self) -> f64 {
        self.layers as f64 * self.cell
    }
}

/// The volume of a cylinder of `length` and `diameter`, or of a sphere of
/// `diameter` for `length` 0 (m3).
pub fn particle_volume(length: f64, diameter: f64) -> f64 {
    if length == 0.0 {
        PI / 6.0 * diameter.powi(3)
    } else {
        PI / 4.0 * diameter * diameter * length
    }
}

/// Volume-equivalent diameter `d_v` (m).
pub fn volume_diameter(length: f64, diameter: f64) -> f64 {
    (6.0 * particle_volume(length, diameter) / PI).cbrt()
}

/// Wadell's sphericity: the surface of the volume-equivalent sphere over the
/// particle's own (1 for a sphere).
pub fn sphericity(length: f64, diameter: f64) -> f64 {
    if length == 0.0 {
        return 1.0;
    }
    let dv = volume_diameter(length, diameter);
    dv * dv / (diameter * length + 0.5 * diameter * diameter)
}

/// Ergun's surface-volume diameter `Phi d_v` (m).
pub fn ergun_diameter(length: f64, diameter: f64) -> f64 {
    sphericity(length, diameter) * volume_diameter(length, diameter)
}

/// Ergun's pressure gradient (Pa/m) at superficial velocity `u`, voidage
/// `eps`, diameter `d_eff = Phi d_v`, gas density `rho` and viscosity `mu`.
pub fn ergun_gradient(u: f64, eps: f64, d_eff: f64, rho: f64, mu: f64) -> f64 {
    150.0 * mu * u * (1.0 - eps).powi(2) / (eps.powi(3) * d_eff * d_eff)
        + 1.75 * rho * u * u * (1.0 - eps) / (eps.powi(3) * d_eff)
}

/// `cylflow packed-bed`: writes the lattice's injection table to `file`
/// (through a temporary file) and returns the particle count and Ergun's
/// pressure drop over the bed (Pa) for particles of `length` x `diameter`
/// (0 x d: spheres) at superficial velocity `u` in a gas of density `rho`
/// and kinematic viscosity `nu`.
pub fn write_bed(
    lattice: &Lattice,
    file: &Path,
    (length, diameter): (f64, f64),
    u: f64,
    (rho, nu): (f64, f64),
) -> Result<(usize, f64)> {
    let bad = |what: &str, expected: &str| {
        Err(Error::Runtime(format!(
            "packed-bed: --{what} {expected}; nothing written to {}",
            file.display()
        )))
    };
    if lattice.layers == 0 || lattice.across == 0 || lattice.along == 0 {
        return bad("layers, --across and --along", "must be at least 1");
    }
    for (what, v) in [("diameter", diameter), ("u", u), ("rho", rho), ("nu", nu)] {
        if !(v.is_finite() && v > 0.0) {
            return bad(what, &format!("must be a positive number, not {v}"));
        }
    }
    if !(length.is_finite() && length >= 0.0) {
        return bad(
            "length",
            &format!("must be 0 (spheres) or positive, not {length}"),
        );
    }
    let eps = lattice.voidage(particle_volume(length, diameter));
    if !(eps > 0.0) {
        return bad(
            "across, --along, --length and --diameter",
            &format!("leave no gas in a cell (voidage {eps:.3}): the particles overlap"),
        );
    }
    let (table, n) = lattice.table();
    crate::output::write_atomic(file, table.as_bytes())?;
    let d_eff = ergun_diameter(length, diameter);
    let dp = ergun_gradient(u, eps, d_eff, rho, rho * nu) * lattice.height();
    Ok((n, dp))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The rods of the packed scene: 3 x 3 rods of 3.6 x 1.2 mm per 4 mm
    /// cell, eps = 1 - 9 pi d^2 L / (4 (4 mm)^3) = 0.42745; Phi of a
    /// cylinder L = 3 d is (4.5)^(2/3) / 3.5 = 0.7776 (Wadell).
    #[test]
    fn the_rod_lattice_has_its_stated_voidage_and_count() {
        let lattice = Lattice::bed_box("rod", 2, 10, 3, 1);
        let (table, n) = lattice.table();
        assert_eq!(n, 2250);
        assert_eq!(table.lines().count(), n + 1);
        let eps = lattice.voidage(particle_volume(0.0036, 0.0012));
        let expected = 1.0 - 9.0 * PI * 0.0012 * 0.0012 * 0.0036 / (4.0 * 0.004f64.powi(3));
        assert!((eps - expected).abs() < 1e-15, "{eps}");
        assert!((eps - 0.42745).abs() < 1e-5, "{eps}");
        let phi = sphericity(0.0036, 0.0012);
        assert!((phi - 4.5f64.powf(2.0 / 3.0) / 3.5).abs() < 1e-14, "{phi}");
        assert_eq!(sphericity(0.0, 0.001), 1.0);
        assert!((volume_diameter(0.0, 0.001) - 0.001).abs() < 1e-18);
    }

    /// Bad arguments are refused, naming the option, and write nothing.
    #[test]
    fn bad_arguments_write_nothing() {
        let dir = tempfile::tempdir().expect("temp dir");
        let file = dir.path().join("bed.txt");
        let rods = Lattice::bed_box("rod", 2, 10, 3, 1);
        let cases = [
            (
                Lattice::bed_box("rod", 2, 0, 3, 1),
                (0.0036, 0.0012),
                "--layers",
            ),
            (rods.clone(), (0.0036, 0.0), "--diameter"),
            (rods.clone(), (-1.0, 0.0012), "--length"),
            (
                Lattice::bed_box("rod", 2, 10, 9, 1),
                (0.0036, 0.0012),
                "voidage",
            ),
        ];
        for (lattice, shape, what) in cases {
            let e = write_bed(&lattice, &file, shape, 0.2, (1.2, 1.5e-5))
                .expect_err(what)
                .to_string();
            assert!(e.contains(what), "{e}");
            assert!(!file.exists(), "{what}: a table was written");
        }
        let e = write_bed(&rods, &file, (0.0036, 0.0012), f64::NAN, (1.2, 1.5e-5))
            .expect_err("u")
            .to_string();
        assert!(e.contains("--u"), "{e}");
    }
}
