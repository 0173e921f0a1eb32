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

/// One task's particles, sequentially.
fn run_task(consts: &[ClassConstants], task: Task, dt: f64) -> Result<()> {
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
    // Groups of LANES particles side by side (crate::lanes: the rotation
    // step is one long dependency chain per particle), the rest one by one;
    // a particle gets the same bits either way.
    let n = x.len();
    let mut k0 = 0;
    while k0 + LANES <= n {
        let cl: [&ClassConstants; LANES] = {
            let mut cl = [class_of(consts, class[k0])?; LANES];
            for (j, c) in cl.iter_mut().enumerate() {
                *c = class_of(consts, class[k0 + j])?;
            }
            cl
        };
        let lin = &lin[k0..k0 + LANES];
        macro_rules! g {
            ($f:ident) => {
                F::<LANES>::from_fn(|j| cl[j].$f)
            };
        }
        macro_rules! l {
            ($f:ident) => {
                F::<LANES>::from_fn(|j| lin[j].$f)
            };
        }
        let q0 = Q::<LANES>::gather(|j| q[k0 + j]);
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
        for j in 0..LANES {
            x[k0 + j] = x1.lane(j);
            v[k0 + j] = v1.lane(j);
            q[k0 + j] = q1.lane(j);
            om[k0 + j] = w1.lane(j);
        }
        k0 += LANES;
    }
    for k in k0..n {
        let cl = class_of(consts, class[k])?;
        let inertia = rotation::Inertia {
            transverse: cl.inertia_transverse,
            axial: cl.inertia_axial,
            inv_transverse: cl.inv_inertia_transverse,
            inv_axial: cl.inv_inertia_axial,
        };
        let (l, q0) = (&lin[k], q[k]);
        let (x1, v1) = translation::exponential_step(
            x[k],
            v[k],
            f[k],
            rotation::axis(&q0),
            l.trans_par,
            l.trans_perp,
            cl.inv_mass,
            dt,
        );
        let (q1, w1) = rotation::step(q0, om[k], t[k], l.rot_transverse, l.rot_axial, &inertia, dt);
        x[k] = x1;
        v[k] = v1;
        q[k] = q1;
        om[k] = w1;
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
