//! Rigid-body integrators of the cylinders: translation exponential in the
//! drag ([`translation`]), rotation by a Strang splitting with the exact
//! free symmetric-top flow and implicit damping ([`rotation`]), and the
//! Euler angles for output ([`euler`]).

pub mod euler;
pub mod rotation;
pub mod translation;

pub use euler::{EulerAngles, euler_angles, quat_from_euler};

use crate::error::{Error, Result};
use crate::physics::ForceWorkspace;
use crate::state::Cloud;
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
        pos.par_iter_mut(),
        vel.par_iter_mut(),
        q.par_iter_mut(),
        omega.par_iter_mut(),
        force.par_iter(),
        torque.par_iter(),
        class.par_iter(),
        ws.lin.par_iter(),
    )
        .into_par_iter()
        // Tasks of >= 2048 particles (~120 us): smaller ones cost more in
        // waking the other thread than they share (step_best bench).
        .with_min_len(2048)
        .try_for_each(|(x, v, qi, om, f, t, c, lin)| {
            let cl = consts
                .get(*c as usize)
                .ok_or_else(|| Error::Runtime(format!("dynamics: unknown class {c}")))?;
            let inertia = rotation::Inertia {
                transverse: cl.inertia_transverse,
                axial: cl.inertia_axial,
                inv_transverse: cl.inv_inertia_transverse,
                inv_axial: cl.inv_inertia_axial,
            };
            let q0 = *qi;
            let (x1, v1) = translation::exponential_step(
                *x,
                *v,
                *f,
                rotation::axis(&q0),
                lin.trans_par,
                lin.trans_perp,
                cl.inv_mass,
                dt,
            );
            let (q1, w3) =
                rotation::step(q0, *om, *t, lin.rot_transverse, lin.rot_axial, &inertia, dt);
            *x = x1;
            *v = v1;
            *qi = q1;
            *om = w3;
            Ok(())
        })
}
