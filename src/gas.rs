//! The gas the particles see: per-cell fields (from the coupled solver's
//! export, or read once from an OpenFOAM time directory), or an analytic field
//! (uniform, simple shear) for validation scenes without a mesh.
//!
//! The force stage sees one [`crate::physics::GasSample`] per element
//! ([`CellGas`] builds it from the cell fields in place, [`gather`] stores it
//! for an analytic gas): the cell value (the paper's choice: each element
//! feels "the local flow field" of its grid cell) or, with
//! `gasInterpolation linear;`, the cell value corrected by a least-squares
//! cell gradient to the element position, which removes the staircase a
//! particle sees when it crosses a face.

use crate::error::{Error, Result};
use crate::mesh::Mesh;
use crate::physics::GasSample;
use crate::state::{Cloud, Vec3};
use nalgebra::Matrix3;
use rayon::prelude::*;
use serde::Deserialize;
use std::path::Path;

/// How the cell fields are evaluated at an element.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
pub enum Interpolation {
    /// The value of the element's cell (the paper's counting/locating method).
    #[default]
    #[serde(rename = "cell")]
    Cell,
    /// Cell value plus least-squares gradient times the offset from the centre.
    #[serde(rename = "linear")]
    Linear,
}

/// Gas properties that are uniform in the domain.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GasProperties {
    /// Density rho_g (kg/m3).
    pub rho: f64,
    /// Laminar kinematic viscosity nu (m2/s).
    pub nu: f64,
}

/// Per-cell gas fields, structure of arrays. Pressure gradient is physical (Pa/m).
#[derive(Clone, Debug, Default)]
pub struct CellFields {
    pub u: Vec<Vec3>,
    pub grad_p: Vec<Vec3>,
    pub k: Vec<f64>,
    pub epsilon: Vec<f64>,
    pub nu: Vec<f64>,
    /// Gas volume fraction the particles see (from the last deposit; 1 without particles).
    pub alpha: Vec<f64>,
    /// Least-squares gradients of u (row i = d u_i / d x), filled for linear interpolation.
    pub grad_u: Vec<Matrix3<f64>>,
}

impl CellFields {
    pub fn uniform(n: usize, u: Vec3, grad_p: Vec3, k: f64, epsilon: f64, nu: f64) -> Self {
        CellFields {
            u: vec![u; n],
            grad_p: vec![grad_p; n],
            k: vec![k; n],
            epsilon: vec![epsilon; n],
            nu: vec![nu; n],
            alpha: vec![1.0; n],
            grad_u: vec![Matrix3::zeros(); n],
        }
    }

    pub fn len(&self) -> usize {
        self.u.len()
    }

    pub fn is_empty(&self) -> bool {
        self.u.is_empty()
    }

    /// Copies the solver's exported arrays (EXCHANGE.md: interleaved vectors,
    /// kinematic pressure gradient) into these fields. cylflowFoam, like
    /// pisoFoam, absorbs the alpha-weighted gravity term into p (both carry
    /// alpha, so this is exact), so its p has no hydrostatic part: the
    /// physical gradient the particles feel is rho (grad p_kin + g), which
    /// gives them the buoyancy of the displaced gas through -V grad p.
    #[allow(clippy::too_many_arguments)]
    pub fn load_export(
        &mut self,
        rho: f64,
        u: &[f64],
        gradp_kinematic: &[f64],
        k: &[f64],
        epsilon: &[f64],
        nu: &[f64],
        gravity: Vec3,
    ) {
        let n = k.len();
        self.u.resize(n, Vec3::zeros());
        self.grad_p.resize(n, Vec3::zeros());
        self.k.clear();
        self.k.extend_from_slice(k);
        self.epsilon.clear();
        self.epsilon.extend_from_slice(epsilon);
        self.nu.clear();
        self.nu.extend_from_slice(nu);
        self.alpha.resize(n, 1.0);
        self.grad_u.resize(n, Matrix3::zeros());
        for c in 0..n {
            self.u[c] = Vec3::new(u[3 * c], u[3 * c + 1], u[3 * c + 2]);
            self.grad_p[c] = rho
                * (Vec3::new(
                    gradp_kinematic[3 * c],
                    gradp_kinematic[3 * c + 1],
                    gradp_kinematic[3 * c + 2],
                ) + gravity);
        }
    }

    /// The kinematic pressure gradient the solver would export for these
    /// fields, `grad p / rho - g` per cell: the inverse of [`Self::load_export`]'s
    /// conversion (a frozen gas replayed as an export, `benches/riser_best.rs`).
    pub fn kinematic_grad_p(&self, rho: f64, gravity: Vec3) -> Vec<Vec3> {
        self.grad_p.iter().map(|gp| gp / rho - gravity).collect()
    }

    /// Least-squares velocity gradient per cell from the face neighbours:
    /// minimises sum_n |u_n - u_c - G (x_n - x_c)|^2 (the standard unweighted
    /// least-squares reconstruction). Cells with a rank-deficient stencil
    /// (for example a 2-D mesh direction) fall back to a zero gradient.
    pub fn update_gradients(&mut self, mesh: &Mesh) {
        let centres = mesh.cell_centres();
        let u = &self.u;
        self.grad_u.par_iter_mut().enumerate().for_each(|(c, g)| {
            let xc = centres[c];
            let mut a = Matrix3::zeros();
            let mut b = Matrix3::zeros();
            for n in mesh.cell_neighbours(c as u32) {
                let d = centres[n as usize] - xc;
                a += d * d.transpose();
                b += (u[n as usize] - u[c]) * d.transpose();
            }
            *g = b * least_squares_inverse(&a);
        });
    }
}

/// The inverse of a least-squares normal matrix `A = sum d d^T` restricted
/// to the directions its stencil resolves (the pseudo-inverse): singular
/// values below 1e-9 of the largest are treated as zero, so that a
/// direction without neighbours (a mesh one cell thick, a wall side) gets a
/// zero gradient instead of the round-off of the cell centres amplified.
/// (Found on the 1 x 15 x 45 Goldschmidt mesh: cell centres differing by
/// ~1e-19 m across its one-cell depth made `A` invertible in floating point
/// and the pressure gradient of a frozen-gas run 1e41 Pa/m.)
pub fn least_squares_inverse(a: &Matrix3<f64>) -> Matrix3<f64> {
    let svd = a.svd(true, true);
    let smax = svd.singular_values.max();
    if !(smax > 0.0 && smax.is_finite()) {
        return Matrix3::zeros();
    }
    svd.pseudo_inverse(1e-9 * smax)
        .unwrap_or_else(|_| Matrix3::zeros())
}

/// An analytic gas field, for scenes without a mesh and for validation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Analytic {
    /// Uniform velocity and pressure gradient, optional uniform k and epsilon.
    Uniform {
        u: Vec3,
        grad_p: Vec3,
        k: f64,
        epsilon: f64,
    },
    /// Simple shear u = shear_rate * y * e_x (the check of Jeffery's orbits, Proc. R. Soc. A 102, 161, 1922).
    SimpleShear { shear_rate: f64 },
}

impl Analytic {
    fn sample(&self, x: &Vec3) -> (Vec3, Vec3, f64, f64) {
        match *self {
            Analytic::Uniform {
                u,
                grad_p,
                k,
                epsilon,
            } => (u, grad_p, k, epsilon),
            Analytic::SimpleShear { shear_rate } => (
                Vec3::new(shear_rate * x.y, 0.0, 0.0),
                Vec3::zeros(),
                0.0,
                0.0,
            ),
        }
    }
}

/// Where the gas comes from.
#[derive(Clone, Debug)]
pub enum GasSource {
    /// Per-cell fields on the mesh (coupled, or frozen from a time directory).
    Cells(CellFields),
    /// An analytic field evaluated at each element position.
    Analytic(Analytic),
}

/// The gather stage for an analytic gas: one [`GasSample`] per element,
/// written into `samples` (sized once to the element count: no allocation
/// in the step). Cell fields are not gathered: the force stage reads them
/// through [`CellGas`].
pub fn gather(cloud: &Cloud, analytic: &Analytic, props: GasProperties, samples: &mut [GasSample]) {
    let mu = props.rho * props.nu;
    samples
        .par_iter_mut()
        .zip(cloud.elem_pos.par_iter())
        .for_each(|(s, x)| {
            let (u, grad_p, k, epsilon) = analytic.sample(x);
            *s = GasSample {
                u,
                alpha: 1.0,
                rho: props.rho,
                mu,
                grad_p,
                k,
                epsilon,
            };
        });
}

/// The gas at the elements read straight from the cell fields, for the
/// force stage ([`crate::physics::compute_forces_at`]): the same sample the
/// gather stage would store for element `e` (its cell's fields, the velocity
/// interpolated with the cell gradient when `centres` is given, plus the
/// element's turbulent fluctuation when `fluct` is given), built in
/// registers instead of written to and read back from an array.
#[derive(Clone, Copy)]
pub struct CellGas<'a> {
    pub fields: &'a CellFields,
    pub rho: f64,
    /// Cell centres, for [`Interpolation::Linear`]; None for cell values.
    pub centres: Option<&'a [Vec3]>,
    /// Per-element velocity fluctuation (turbulent dispersion), if any.
    pub fluct: Option<&'a [Vec3]>,
    /// Number of elements.
    pub n: usize,
}

impl crate::physics::GasAt for CellGas<'_> {
    fn len(&self) -> usize {
        self.n
    }

    #[inline(always)]
    fn at(&self, e: usize, cell: u32, pos: &Vec3) -> GasSample {
        let f = self.fields;
        let c = cell as usize;
        let mut u = f.u[c];
        if let Some(cc) = self.centres {
            u += f.grad_u[c] * (pos - cc[c]);
        }
        if let Some(fl) = self.fluct {
            u += fl[e];
        }
        GasSample {
            u,
            alpha: f.alpha[c],
            rho: self.rho,
            mu: self.rho * f.nu[c],
            grad_p: f.grad_p[c],
            k: f.k[c],
            epsilon: f.epsilon[c],
        }
    }
}

/// Reads frozen gas fields U, p (for its gradient), k and epsilon from an
/// OpenFOAM time directory of the case. U and p are required; missing
/// k/epsilon mean laminar (0).
pub fn read_time_directory(
    case: &Path,
    time: &str,
    mesh: &Mesh,
    props: GasProperties,
    gravity: Vec3,
) -> Result<CellFields> {
    let dir = case.join(time);
    if !dir.is_dir() {
        return Err(Error::input(
            &dir,
            "time directory",
            "does not exist; expected an OpenFOAM time directory with U",
        ));
    }
    let n = mesh.n_cells();
    let u = crate::foam::read_vol_field_vector(dir.join("U"), n)?;
    let opt_scalar = |name: &str| -> Result<Vec<f64>> {
        let p = dir.join(name);
        if p.exists() || dir.join(format!("{name}.gz")).exists() {
            crate::foam::read_vol_field_scalar(&p, n)
        } else {
            Ok(vec![0.0; n])
        }
    };
    // p is required: without it the particles would feel no pressure
    // gradient at all, not even the hydrostatic one (no buoyancy).
    let p = crate::foam::read_vol_field_scalar(dir.join("p"), n)?;
    let k = opt_scalar("k")?;
    let epsilon = opt_scalar("epsilon")?;
    let mut f = CellFields::uniform(n, Vec3::zeros(), Vec3::zeros(), 0.0, 0.0, props.nu);
    for (fu, uc) in f.u.iter_mut().zip(&u) {
        *fu = Vec3::new(uc[0], uc[1], uc[2]);
    }
    f.k = k;
    f.epsilon = epsilon;
    // Kinematic p -> physical gradient by least squares (as update_gradients),
    // with the hydrostatic part added back exactly as for the solver's
    // exports (`load_export`): cylflowFoam's p, like pisoFoam's, carries no
    // gravity, so grad p = rho (grad p_kinematic + g).
    let centres = mesh.cell_centres();
    for c in 0..n {
        let mut a = Matrix3::zeros();
        let mut b = Vec3::zeros();
        for nb in mesh.cell_neighbours(c as u32) {
            let d = centres[nb as usize] - centres[c];
            a += d * d.transpose();
            b += (p[nb as usize] - p[c]) * d;
        }
        f.grad_p[c] = props.rho * (least_squares_inverse(&a) * b + gravity);
    }
    f.update_gradients(mesh);
    Ok(f)
}
