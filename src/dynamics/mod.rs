//! Rigid-body integrators of the cylinders: translation exponential in the
//! drag ([`translation`]), rotation by a Strang splitting with the exact
//! free symmetric-top flow and implicit damping ([`rotation`]), and the
//! Euler angles for output ([`euler`]).

pub mod euler;
pub mod rotation;
pub mod translation;

pub use euler::{EulerAngles, euler_angles, quat_from_euler};

use crate::error::{Error, Result};
use crate::lanes::{F, Q, V3};
use crate::physics::drag::ClassConstants;
use crate::physics::{ForceWorkspace, Linearisation};
use crate::state::{Cloud, Quat, Vec3};
use rayon::prelude::*;

/// Advance every particle by `dt` with the forces and torques in
/// `cloud.force`/`cloud.torque` and the linearisation in `ws.lin` (both from
/// [`crate::physics::compute_forces`] of this step).
pub fn advance(cloud: &mut Cloud, ws: &ForceWorkspace, dt: f64) -> Result<()> {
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
    crate::physics::check_cloud(cloud)?;
    if ws.class_constants.len() != cloud.classes.len() {
        return Err(Error::Runtime(
            "dynamics: class constants out of date (call compute_forces first)".into(),
        ));
    }
    let Cloud {
        class,
        pos,
        vel,
        q,
        omega,
        force,
        torque,
        ..
    } = cloud;
    let consts = &ws.class_constants;
    (
        pos.par_chunks_mut(TASK),
        vel.par_chunks_mut(TASK),
        q.par_chunks_mut(TASK),
        omega.par_chunks_mut(TASK),
        force.par_chunks(TASK),
        torque.par_chunks(TASK),
        class.par_chunks(TASK),
        ws.lin.par_chunks(TASK),
    )
        .into_par_iter()
        .try_for_each(|(x, v, q, om, f, t, c, lin)| {
            let task = Task {
                x,
                v,
                q,
                om,
                f,
                t,
                class: c,
                lin,
            };
            run_task(consts, task, dt)
        })
}

/// Particles per parallel task (~120 us): smaller ones cost more in waking
/// the other thread than they share (step_best bench).
const TASK: usize = 2048;

/// One task's slices of the particle arrays (equal lengths, from the
/// zipped chunks).
struct Task<'a> {
    x: &'a mut [Vec3],
    v: &'a mut [Vec3],
    q: &'a mut [Quat],
    om: &'a mut [Vec3],
    f: &'a [Vec3],
    t: &'a [Vec3],
    class: &'a [u32],
    lin: &'a [Linearisation],
}

/// One task's particles, sequentially: in groups of LANES side by side
/// (crate::lanes: the rotation step is one long dependency chain per
/// particle), the rest one by one. Both are [`advance_group`], so a particle
/// gets the same bits either way.
fn run_task(consts: &[ClassConstants], mut task: Task, dt: f64) -> Result<()> {
    let n = task.x.len();
    let mut k0 = 0;
    while k0 + LANES <= n {
        advance_group::<LANES>(consts, &mut task, k0, dt)?;
        k0 += LANES;
    }
    for k in k0..n {
        advance_group::<1>(consts, &mut task, k, dt)?;
    }
    Ok(())
}

/// Particles `k0..k0 + N` of `task`, side by side.
#[inline(always)]
fn advance_group<const N: usize>(
    consts: &[ClassConstants],
    task: &mut Task,
    k0: usize,
    dt: f64,
) -> Result<()> {
    let Task {
        x,
        v,
        q,
        om,
        f,
        t,
        class,
        lin,
    } = task;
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
    let (x1, v1) = translation::exponential_step_lanes(
        &V3::gather(|j| x[k0 + j]),
        &V3::gather(|j| v[k0 + j]),
        &V3::gather(|j| f[k0 + j]),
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
    let (q1, w1) = rotation::step_lanes(
        &q0,
        &V3::gather(|j| om[k0 + j]),
        &V3::gather(|j| t[k0 + j]),
        l!(rot_transverse),
        l!(rot_axial),
        &inertia,
        dt,
    );
    for j in 0..N {
        x[k0 + j] = x1.lane(j);
        v[k0 + j] = v1.lane(j);
        q[k0 + j] = q1.lane(j);
        om[k0 + j] = w1.lane(j);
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
