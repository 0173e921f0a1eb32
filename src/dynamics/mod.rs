//! Rigid-body integrators of the particles: translation exponential in the
//! drag ([`translation`]), rotation by a Strang splitting with the exact
//! free symmetric-top flow and implicit damping ([`rotation`]; a sphere's
//! spin in a fixed frame, its orientation left as injected), and the Euler
//! angles for output ([`euler`]).

pub mod euler;
pub mod rotation;
pub mod translation;

pub use euler::{EulerAngles, euler_angles, quat_from_euler};

use crate::block::{self, Block};
use crate::error::{Error, Result};
use crate::lanes::{F, Q, V3};
use crate::physics::ForceWorkspace;
use crate::physics::drag::ClassConstants;
use crate::state::Cloud;
use rayon::prelude::*;

/// Advance every particle's velocity, orientation (not a sphere's: see
/// [`rotation::sphere_step_lanes`]) and angular velocity by
/// `dt` with the forces and torques in `cloud.force`/`cloud.torque` and the
/// linearisation in `ws.lin` (both from [`crate::physics::compute_forces`]
/// of this step), and write the displacement of the step into `ws.drift`:
/// kick now, drift last ([`drift`]), so that the impulses of the step
/// (collisions, packing, walls) act before the particles move and the wall
/// stage sweeps the displacement they will make.
pub fn advance(cloud: &mut Cloud, ws: &mut ForceWorkspace, dt: f64) -> Result<()> {
    check(cloud, ws, dt)?;
    let (mut parts, consts) = ws.split(cloud);
    block::for_each(
        parts.all()?,
        TASK,
        &|b| advance_block(consts, b, dt),
        &|(), ()| (),
    )
}

/// Moves every particle by its drift (`ws.drift`, from [`advance`] plus the
/// impulses of the step): the last stage of a step.
pub fn drift(cloud: &mut Cloud, ws: &ForceWorkspace) -> Result<()> {
    if ws.drift.len() != cloud.len() {
        return Err(Error::Runtime(format!(
            "dynamics: {} drifts for {} particles (call advance first)",
            ws.drift.len(),
            cloud.len()
        )));
    }
    cloud
        .pos
        .par_iter_mut()
        .zip(ws.drift.par_iter())
        .for_each(|(x, d)| *x += d);
    Ok(())
}

/// [`drift`] for one block.
#[inline]
pub fn drift_block(b: &mut Block) {
    b.pos
        .iter_mut()
        .zip(b.drift.iter())
        .for_each(|(x, d)| *x += d);
}

/// The checks of [`advance`], for callers that run [`advance_block`]
/// themselves: a positive finite step, the linearisation and class
/// constants of this cloud.
pub fn check(cloud: &Cloud, ws: &ForceWorkspace, dt: f64) -> Result<()> {
    if !(dt > 0.0 && dt.is_finite()) {
        return Err(Error::Runtime(format!(
            "dynamics: time step {dt}, expected > 0"
        )));
    }
    if ws.lin.len() != cloud.len() {
        return Err(Error::Runtime(format!(
            "dynamics: linearisation for {} particles, cloud has {} (call compute_forces first)",
            ws.lin.len(),
            cloud.len()
        )));
    }
    cloud.check_lengths()?;
    if ws.class_constants.len() != cloud.classes.len() {
        return Err(Error::Runtime(
            "dynamics: class constants out of date (call compute_forces first)".into(),
        ));
    }
    Ok(())
}

/// Particles per parallel task (~120 us): smaller ones cost more in waking
/// the other thread than they share (step_best bench).
const TASK: usize = 2048;

/// One block's particles, sequentially: in groups of LANES side by side
/// (crate::lanes: the rotation step is one long dependency chain per
/// particle), the rest one by one. Both are `advance_group`, so a particle
/// gets the same bits either way.
pub fn advance_block(consts: &[ClassConstants], mut b: Block, dt: f64) -> Result<()> {
    let n = b.len();
    let mut k0 = 0;
    while k0 + LANES <= n {
        advance_group::<LANES>(consts, &mut b, k0, dt)?;
        k0 += LANES;
    }
    for k in k0..n {
        advance_group::<1>(consts, &mut b, k, dt)?;
    }
    Ok(())
}

/// Particles `k0..k0 + N` of block `b`, side by side.
#[inline(always)]
fn advance_group<const N: usize>(
    consts: &[ClassConstants],
    b: &mut Block,
    k0: usize,
    dt: f64,
) -> Result<()> {
    let Block {
        drift,
        vel: v,
        q,
        omega: om,
        force: f,
        torque: t,
        class,
        lin,
        ..
    } = b;
    let mut cl = [class_of(consts, class[k0])?; N];
    for (j, c) in cl.iter_mut().enumerate() {
        *c = class_of(consts, class[k0 + j])?;
    }
    let lin = &lin[k0..k0 + N];
    macro_rules! g {
        ($f:ident) => {
            F::<N>::from_fn(|j| cl[j].$f)
        };
    }
    macro_rules! l {
        ($f:ident) => {
            F::<N>::from_fn(|j| lin[j].$f)
        };
    }
    let q0 = Q::<N>::gather(|j| q[k0 + j]);
    let (v0, f0) = (V3::gather(|j| v[k0 + j]), V3::gather(|j| f[k0 + j]));
    let (w0, t0) = (V3::gather(|j| om[k0 + j]), V3::gather(|j| t[k0 + j]));
    // Spheres take their own step: isotropic drag (the force stage gives
    // them trans_par = trans_perp), so no axis to split the force along, and
    // a frame that does not turn (rotation::sphere_step_lanes). A group
    // with both kinds computes both steps and each lane takes its own
    // kind's, so a particle's bits do not depend on its neighbours.
    let sphere: [bool; N] = std::array::from_fn(|j| cl[j].is_sphere());
    let round = sphere.iter().any(|&s| s).then(|| {
        let (dx, v1) =
            translation::isotropic_step_lanes(&v0, &f0, l!(trans_perp), g!(inv_mass), dt);
        let w1 = rotation::sphere_step_lanes(
            &q0,
            &w0,
            &t0,
            l!(rot_transverse),
            g!(inv_inertia_transverse),
            dt,
        );
        (dx, v1, w1)
    });
    let turned = (!sphere.iter().all(|&s| s)).then(|| {
        let (dx, v1) = translation::exponential_step_lanes(
            &v0,
            &f0,
            &q0.axis(),
            l!(trans_par),
            l!(trans_perp),
            g!(inv_mass),
            dt,
        );
        let inertia = rotation::InertiaLanes {
            transverse: g!(inertia_transverse),
            axial: g!(inertia_axial),
            inv_transverse: g!(inv_inertia_transverse),
            inv_axial: g!(inv_inertia_axial),
        };
        let (c_t, c_a) = (l!(rot_transverse), l!(rot_axial));
        let (q1, w1) = rotation::step_lanes(&q0, &w0, &t0, c_t, c_a, &inertia, dt);
        (dx, v1, q1, w1)
    });
    for (j, &is_sphere) in sphere.iter().enumerate() {
        let i = k0 + j;
        if let (true, Some((dx, v1, w1))) = (is_sphere, &round) {
            (drift[i], v[i], om[i]) = (dx.lane(j), v1.lane(j), w1.lane(j));
        } else if let Some((dx, v1, q1, w1)) = &turned {
            (drift[i], v[i], q[i], om[i]) = (dx.lane(j), v1.lane(j), q1.lane(j), w1.lane(j));
        }
    }
    Ok(())
}

/// Particles advanced side by side.
const LANES: usize = 4;

#[inline(always)]
fn class_of(consts: &[ClassConstants], c: u32) -> Result<&ClassConstants> {
    consts
        .get(c as usize)
        .ok_or_else(|| Error::Runtime(format!("dynamics: unknown class {c}")))
}
