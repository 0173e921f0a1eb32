//! The force stage of one particle written plainly, element by element: the
//! statement of the physics that the fast kernel of `physics/forces.rs`
//! (elements in lanes, gathered in pairs, one-element particles side by side)
//! must reproduce bit for bit (`tests/physics_reference.rs` checks it on
//! random particles of every drag law and option).
//!
//! For particle `i` with axis `a`, centroid velocity `v` and angular velocity
//! `omega` (world frame), element `j` of `N` sits at `s_j a` from the
//! centroid (`s_j = L ((j + 1/2)/N - 1/2)`, the paper's discretisation) and
//! sees the gas sample of its own position. Its relative velocity is
//! `w_j = u_j - (v + omega x s_j a)`; the class's drag law gives the
//! whole-body resistances along and across the axis at `|w_j|`
//! ([`super::drag`]), each element takes `1/N` of them (`kp`, `kt`; their
//! orientation mean for isotropic element drag), and its force is
//!
//! `f_j = kt w_j + (kp - kt) (w_j . a) a - V_e grad p_j`
//!
//! (or `- rho_j V_e g` with buoyancy instead of the pressure gradient). The
//! particle's force is `sum f_j + m g`, its torque `a x sum s_j f_j` plus the
//! rotational resistances, and its linearisation the element coefficients
//! times `1 + d ln beta / d ln |w|` (`physics/forces.rs`'s `finish`, shared),
//! plus the pitching torque when that model is on, for cylinders
//! ([`super::pitching_torque`]).
//!
//! A sphere (length 0, one element) has no axis: its relative velocity is
//! `w = u - v`, its drag `beta w` with `beta` the orientation mean
//! `(par + 2 perp)/3` of the law's resistances (equal for a sphere, up to
//! the rounding of the split), its torque `-C_rot (perp / perp_Stokes)
//! omega` (the Stokes rotational resistance scaled as the drag, which is
//! what the chain's rotational terms reduce to without an axis), and its
//! linearisation `beta (1 + d ln beta / d ln |w|)` and `C_rot perp /
//! perp_Stokes` about every axis ([`sphere_forces`]).

use super::drag::{self, ClassConstants, GasState};
use super::forces::{ForceCtx, GasAt, Sums, THIRD, check_finite, finish, pitching_torque_of};
use super::pitching_torque::PitchingTorqueModel;
use super::{ElementBeta, ElementDrag, ForceSettings, Linearisation};
use crate::error::Result;
use crate::state::{Cloud, Vec3};

/// What the force stage computes for one particle.
#[derive(Clone, Debug, PartialEq)]
pub struct ParticleForces {
    pub force: Vec3,
    pub torque: Vec3,
    pub lin: Linearisation,
    /// Per element: its force (drag and pressure part) and drag coefficients.
    pub elem_force: Vec<Vec3>,
    pub elem_beta: Vec<ElementBeta>,
}

/// The forces on particle `i` of `cloud` in the gas `gas` (indexed by the
/// cloud's element index), `cc` its class's constants.
pub fn particle_forces<G: GasAt>(
    cloud: &Cloud,
    i: usize,
    gas: &G,
    cc: &ClassConstants,
    settings: &ForceSettings,
    gravity: Vec3,
) -> Result<ParticleForces> {
    if cc.is_sphere() {
        return sphere_forces(cloud, i, gas, cc, settings, gravity);
    }
    let a = crate::state::axis(&cloud.q[i]);
    let omega = cloud.q[i] * cloud.omega[i];
    let v = cloud.vel[i];
    let (s0, ds) = super::elements::offset_steps(cc.length, cc.inv_n);
    let oa = omega.cross(&a);
    let mut out = ParticleForces {
        force: Vec3::zeros(),
        torque: Vec3::zeros(),
        lin: Linearisation::default(),
        elem_force: Vec::new(),
        elem_beta: Vec::new(),
    };
    let mut sums = Sums {
        f: Vec3::zeros(),
        sf: Vec3::zeros(),
        b_par: 0.0,
        b_perp: 0.0,
        c_t: 0.0,
        sum_su: Vec3::zeros(),
        ratio: 0.0,
    };
    let first = cloud.elem_start[i] as usize;
    for j in 0..cc.n_elements {
        let e = first + j;
        let g = gas.at(e, cloud.elem_cell[e], &cloud.elem_pos[e]);
        let s = s0 + f64::from(j as u32) * ds;
        // w = u - (v + s (omega x a)), component by component.
        let w = Vec3::new(
            g.u.x - (v.x + s * oa.x),
            g.u.y - (v.y + s * oa.y),
            g.u.z - (v.z + s * oa.z),
        );
        let wn = (w.x * w.x + w.y * w.y + w.z * w.z).sqrt();
        let res = drag::resistance(
            settings.drag_model,
            cc,
            &GasState::new(g.alpha, g.rho, g.mu),
            wn,
        );
        let (mut kp, mut kt) = (res.par * cc.inv_n, res.perp * cc.inv_n);
        if settings.element_drag == ElementDrag::Isotropic {
            let mean = (kp + 2.0 * kt) * THIRD;
            (kp, kt) = (mean, mean);
        }
        let wa = w.x * a.x + w.y * a.y + w.z * a.z;
        let along = (kp - kt) * wa;
        let mut f = Vec3::new(
            kt * w.x + along * a.x,
            kt * w.y + along * a.y,
            kt * w.z + along * a.z,
        );
        let drag = f;
        if settings.pressure_gradient {
            f.x -= cc.element_volume * g.grad_p.x;
            f.y -= cc.element_volume * g.grad_p.y;
            f.z -= cc.element_volume * g.grad_p.z;
        } else if settings.buoyancy {
            let b = g.rho * cc.element_volume;
            f.x -= b * gravity.x;
            f.y -= b * gravity.y;
            f.z -= b * gravity.z;
        }
        // The coefficient along w, (f_drag . w)/|w|^2; the orientation
        // average at rest.
        let eff = if wn > 0.0 {
            kt + (kp - kt) * (wa * wa) / (wn * wn)
        } else {
            (kp + 2.0 * kt) / 3.0
        };
        out.elem_force.push(f);
        out.elem_beta.push(ElementBeta {
            par: kp,
            perp: kt,
            eff,
            drag,
        });
        let lin = 1.0 + res.dlog;
        sums.f += f;
        sums.sf += s * f;
        sums.b_par += kp * lin;
        sums.b_perp += kt * lin;
        sums.c_t += kt * lin * s * s;
        sums.sum_su += s * g.u;
        sums.ratio += res.perp * cc.inv_stokes_perp;
    }
    let classes = [*cc];
    let ctx = ForceCtx::new(gas, &classes, settings, gravity, true, gas.len())?;
    let (force, mut torque, lin) = finish(&ctx, cc, &a, &omega, sums, cloud.id[i])?;
    // Cylinders only: a sphere has no axis for the flow to turn.
    if settings.pitching_torque != PitchingTorqueModel::None && cc.length > 0.0 {
        let elems = first..first + cc.n_elements;
        let (cells, pos) = (&cloud.elem_cell[elems.clone()], &cloud.elem_pos[elems]);
        torque += pitching_torque_of(gas, settings, cc, &v, cells, pos, first, &a);
    }
    (out.force, out.torque, out.lin) = (force, torque, lin);
    Ok(out)
}

/// [`particle_forces`] of a sphere (module docs).
fn sphere_forces<G: GasAt>(
    cloud: &Cloud,
    i: usize,
    gas: &G,
    cc: &ClassConstants,
    settings: &ForceSettings,
    gravity: Vec3,
) -> Result<ParticleForces> {
    let e = cloud.elem_start[i] as usize;
    let g = gas.at(e, cloud.elem_cell[e], &cloud.elem_pos[e]);
    let v = cloud.vel[i];
    let w = Vec3::new(g.u.x - v.x, g.u.y - v.y, g.u.z - v.z);
    let wn = (w.x * w.x + w.y * w.y + w.z * w.z).sqrt();
    let res = drag::resistance(
        settings.drag_model,
        cc,
        &GasState::new(g.alpha, g.rho, g.mu),
        wn,
    );
    let beta = (res.par + 2.0 * res.perp) * THIRD;
    let drag = beta * w;
    let mut f = drag;
    if settings.pressure_gradient {
        f -= cc.element_volume * g.grad_p;
    } else if settings.buoyancy {
        f -= g.rho * cc.element_volume * gravity;
    }
    let c = if settings.rotational_resistance {
        cc.stokes.rot_transverse * (res.perp * cc.inv_stokes_perp)
    } else {
        0.0
    };
    let omega = cloud.q[i] * cloud.omega[i];
    let (force, torque) = (f + cc.mass * gravity, -c * omega);
    check_finite(cloud.id[i], &force, &torque)?;
    let l = 1.0 + res.dlog;
    Ok(ParticleForces {
        force,
        torque,
        lin: Linearisation {
            trans_par: beta * l,
            trans_perp: beta * l,
            rot_transverse: c,
            rot_axial: c,
        },
        elem_force: vec![f],
        elem_beta: vec![ElementBeta::isotropic(beta, drag)],
    })
}
