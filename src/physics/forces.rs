//! The element force stage: per-element drag and pressure force, their sum
//! and torque about the centroid, the rotational resistances, gravity, and
//! the drag linearisation for the integrators. Parallel over particles by
//! recursive splitting of the particle and element arrays (safe disjoint
//! slices, no allocation).

use super::drag::{self, ClassConstants, GasLanes, LANES};
use super::pitching_torque::PitchingTorqueModel;
use super::{ElementBeta, ElementDrag, ForceSettings, ForceWorkspace, GasSample, Linearisation};
use crate::block::{self, Block};
use crate::error::{Error, Result};
use crate::state::{Cloud, Quat, Vec3};
use wide::f64x2;

pub(super) const THIRD: f64 = 1.0 / 3.0;

/// A gas sample the correlations can take: 0 < alpha <= 1, rho > 0, mu > 0.
#[inline(always)]
fn gas_in_range(alpha: f64, rho: f64, mu: f64) -> bool {
    alpha > 0.0 && alpha <= 1.0 && rho > 0.0 && mu > 0.0
}

/// The error of a gas sample outside [`gas_in_range`] at element `elem`
/// of particle `id`.
#[cold]
fn bad_gas(id: u64, elem: usize, alpha: f64, rho: f64, mu: f64) -> Error {
    Error::Runtime(format!(
        "particle {id} element {elem}: gas sample alpha = {alpha}, rho = {rho}, mu = {mu}; \
         expected 0 < alpha <= 1, rho > 0, mu > 0"
    ))
}

/// `Ok` for a finite force and torque of particle `id`, else the error
/// naming the terms that can overflow.
#[inline(always)]
pub(super) fn check_finite(id: u64, f: &Vec3, t: &Vec3) -> Result<()> {
    if f.iter().all(|x| x.is_finite()) && t.iter().all(|x| x.is_finite()) {
        return Ok(());
    }
    Err(Error::Runtime(format!(
        "particle {id}: non-finite hydrodynamic force or torque (force {f:?}, torque {t:?}): \
         the drag, pressure-gradient or gravity term overflowed; check the gas fields at \
         its elements (U, p) and its class's size and density"
    )))
}

/// Particles per sequential leaf of the parallel split (~70 us of work:
/// smaller leaves cost more in waking threads than they share, step_best
/// bench, 1e4 cylinders on 2 threads).
const LEAF: usize = 512;

/// Compute the element forces (`cloud.elem_force`), the total force and torque
/// of every particle (`cloud.force`, `cloud.torque`, world frame, torque about
/// the centroid), the per-element drag coefficients (`ws.elem_beta`) and the
/// linearisation (`ws.lin`). `gas[e]` is the gas at element `e`.
///
/// Errors (`Error::Runtime`) on a gas sample outside its physical range, on
/// element ranges that are not contiguous in particle order, or on a
/// non-finite force.
pub fn compute_forces(
    cloud: &mut Cloud,
    gas: &[GasSample],
    settings: &ForceSettings,
    gravity: Vec3,
    ws: &mut ForceWorkspace,
) -> Result<()> {
    compute_forces_at(cloud, &gas, settings, gravity, ws)
}

/// [`compute_forces`] with the gas read element by element through `gas`
/// (for instance straight from the cell fields, [`crate::gas::CellGas`], so
/// that no per-element copy of the gas is written and read back: that copy
/// was 88 bytes per element and step, the largest memory stream of the step).
pub fn compute_forces_at<G: GasAt>(
    cloud: &mut Cloud,
    gas: &G,
    settings: &ForceSettings,
    gravity: Vec3,
    ws: &mut ForceWorkspace,
) -> Result<()> {
    ws.prepare(cloud);
    let (store, n) = (!ws.skip_elements, cloud.n_elements_total());
    let (mut parts, consts) = ws.split(cloud);
    let ctx = ForceCtx::new(gas, consts, settings, gravity, store, n)?;
    let all = parts.all()?;
    block::for_each(all, LEAF, &|b| ctx.block(b), &|(), ()| ())
}

/// The gas at the elements, as the force stage reads it: element `e`
/// (cloud index) in cell `cell` at position `pos`.
pub trait GasAt: Sync {
    /// Number of elements served.
    fn len(&self) -> usize;
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    fn at(&self, e: usize, cell: u32, pos: &Vec3) -> GasSample;
}

/// One stored sample per element (tests, analytic gas).
impl GasAt for &[GasSample] {
    fn len(&self) -> usize {
        <[GasSample]>::len(self)
    }
    #[inline(always)]
    fn at(&self, e: usize, _: u32, _: &Vec3) -> GasSample {
        self[e]
    }
}

/// What the force stage reads besides the particles: the gas, the class
/// constants and the settings.
pub struct ForceCtx<'a, G> {
    gas: &'a G,
    cc: &'a [ClassConstants],
    settings: &'a ForceSettings,
    gravity: Vec3,
    store_elements: bool,
}

impl<'a, G: GasAt> ForceCtx<'a, G> {
    /// The force stage's inputs for a cloud of `n_elements` elements, with
    /// the class constants of [`ForceWorkspace::prepare`]; `store_elements`
    /// writes each element's force and drag coefficients (for the deposit).
    pub fn new(
        gas: &'a G,
        cc: &'a [ClassConstants],
        settings: &'a ForceSettings,
        gravity: Vec3,
        store_elements: bool,
        n_elements: usize,
    ) -> Result<Self> {
        if gas.len() != n_elements {
            return Err(Error::Runtime(format!(
                "force stage: {} gas samples for {n_elements} elements",
                gas.len(),
            )));
        }
        Ok(ForceCtx {
            gas,
            cc,
            settings,
            gravity,
            store_elements,
        })
    }

    /// The forces of one block's particles, sequentially.
    pub fn block(&self, b: Block) -> Result<()> {
        let Block {
            first,
            elem_first,
            id,
            class,
            elem_start,
            pos: _,
            vel,
            q,
            omega,
            cell: _,
            force,
            torque,
            lin,
            elem_cell,
            elem_pos,
            elem_force,
            elem_beta,
            drift: _,
            anchor: _,
            elem_anchor: _,
        } = b;
        // What the particles read, as one struct of slices indexed by the
        // block's particle k and element e (as OpenFOAM's fields): copies
        // of each particle's state or per-particle sub-slices went through
        // the stack, 18 more stores per particle and 1-4 ns per element
        // (callgrind, perf annotate: a failed store-to-load forwarding).
        let read = BlockIn {
            id,
            vel,
            q,
            omega,
            elem_cell,
            elem_pos,
        };
        // The (block element, gas sample) of each lane for the one-element
        // particles k..k + m, the lanes beyond m repeating the last.
        let lanes_at = |k: usize, m: usize| -> Result<[(usize, usize); LANES]> {
            let mut at = [(0usize, 0usize); LANES];
            for (j, slot) in at.iter_mut().enumerate() {
                let i = k + j.min(m - 1);
                let range = block::element_range(elem_start[i], elem_first, 1, elem_cell.len())
                    .ok_or_else(|| block::layout_error(first + i))?;
                let g0 = elem_first + range.start;
                if g0 + 1 > self.gas.len() {
                    return Err(Error::Runtime(format!(
                        "force stage: elements of particle {} beyond the gas samples",
                        id[i]
                    )));
                }
                *slot = (range.start, g0);
            }
            Ok(at)
        };
        let mut k = 0;
        while k < force.len() {
            let cc = self
                .cc
                .get(class[k] as usize)
                .ok_or_else(|| Error::Runtime(format!("particle {}: unknown class", id[k])))?;
            let n = cc.n_elements;
            // Spheres: up to LANES of one class side by side, by the
            // sphere's own arithmetic (`spheres`), whether they come in a
            // full group or not, so a sphere's bits do not depend on its
            // neighbours.
            if cc.is_sphere() {
                let m = class[k..force.len().min(k + LANES)]
                    .iter()
                    .take_while(|&&c| c == class[k])
                    .count();
                spheres(
                    self,
                    cc,
                    &read,
                    (k, m),
                    lanes_at(k, m)?,
                    elem_force,
                    elem_beta,
                    (
                        &mut force[k..k + m],
                        &mut torque[k..k + m],
                        &mut lin[k..k + m],
                    ),
                )?;
                k += m;
                continue;
            }
            // Four one-element cylinders of one class:
            // side by side, one lane each (the element lanes of `particle`
            // would compute one element four times).
            if n == 1
                && k + LANES <= force.len()
                && class[k..k + LANES].iter().all(|&c| c == class[k])
            {
                singles(
                    self,
                    cc,
                    &read,
                    k,
                    lanes_at(k, LANES)?,
                    elem_force,
                    elem_beta,
                    (
                        &mut force[k..k + LANES],
                        &mut torque[k..k + LANES],
                        &mut lin[k..k + LANES],
                    ),
                )?;
                k += LANES;
                continue;
            }
            let range = block::element_range(elem_start[k], elem_first, n, elem_cell.len())
                .ok_or_else(|| block::layout_error(first + k))?;
            let e0 = range.start;
            let g0 = elem_first + e0;
            if g0 + n > self.gas.len() {
                return Err(Error::Runtime(format!(
                    "force stage: elements of particle {} beyond the gas samples",
                    id[k]
                )));
            }
            particle(
                self,
                cc,
                &read,
                (k, e0, g0),
                &mut elem_force[range.clone()],
                &mut elem_beta[range],
                (&mut force[k], &mut torque[k], &mut lin[k]),
            )?;
            k += 1;
        }
        Ok(())
    }
}

/// The particle state the force stage reads, for one block: velocity,
/// orientation, body-frame angular velocity per particle, cell and
/// position per element.
struct BlockIn<'a> {
    id: &'a [u64],
    vel: &'a [Vec3],
    q: &'a [Quat],
    omega: &'a [Vec3],
    elem_cell: &'a [u32],
    elem_pos: &'a [Vec3],
}

/// One particle: writes its force, torque and linearisation into `out`
/// (in place: returning the 80-byte triple through a `Result` cost a
/// store-forwarding stall per particle, 12 % of the stage in perf).
// Lane loops index several arrays side by side.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn particle<G: GasAt>(
    ctx: &ForceCtx<G>,
    cc: &ClassConstants,
    p: &BlockIn,
    (i, e0, g0): (usize, usize, usize),
    elem_force: &mut [Vec3],
    elem_beta: &mut [ElementBeta],
    out: (&mut Vec3, &mut Vec3, &mut Linearisation),
) -> Result<()> {
    let s = ctx.settings;
    let q = p.q[i];
    let a = crate::state::axis(&q);
    let om = q * p.omega[i];
    let v = p.vel[i];
    let inv_n = cc.inv_n;
    // Element centres s_j = L ((j + 1/2)/N - 1/2) as s0 + j ds, the locate
    // stage's element positions.
    let (s0, ds) = super::elements::offset_steps(cc.length, inv_n);
    let iso = s.element_drag == ElementDrag::Isotropic;
    let mut f = Vec3::zeros();
    let mut sf = Vec3::zeros();
    let (mut b_par, mut b_perp, mut c_t) = (0.0, 0.0, 0.0);
    let mut sum_su = Vec3::zeros();
    let mut ratio = 0.0;
    // The elements in chunks of LANES, each in passes over the lanes
    // (structure of arrays, one lane per element): every element's gas and
    // relative velocity, then every element's drag coefficients, then their
    // forces; the sums last, element by element in order. The passes are
    // branch-free over the lanes, so that the compiler runs the four
    // elements of a cylinder side by side, and
    // their long sqrt -> power -> division chains overlap. One element at a
    // time was latency-bound: measured 49 -> 44 ns per element (chunks,
    // particle_step scene, 1 thread). A short chunk repeats its last element
    // in the unused lanes, which the sums skip.
    let oa = om.cross(&a);
    let mut base = 0;
    for (fes, bes) in elem_force
        .chunks_mut(LANES)
        .zip(elem_beta.chunks_mut(LANES))
    {
        let m = fes.len();
        let mut gas = GasLanes::default();
        let mut u = [Vec3::zeros(); LANES];
        let mut gp = [Vec3::zeros(); LANES];
        let mut sj = [0.0; LANES];
        let (mut wx, mut wy, mut wz, mut wn) =
            ([0.0; LANES], [0.0; LANES], [0.0; LANES], [0.0; LANES]);
        let mut bad = false;
        // Two lanes at a time, combined in registers (`wide::f64x2`) before
        // they are stored: the passes below read the lanes in pairs, and a
        // pair read from two separate 8-byte stores cannot be forwarded from
        // the store buffer (perf annotate: the relative velocity's loads
        // were the stage's hottest instructions).
        const {
            assert!(
                LANES.is_multiple_of(2),
                "the gas is gathered in pairs of lanes"
            )
        };
        for k in (0..LANES).step_by(2) {
            let (ja, jb) = (base + k.min(m - 1), base + (k + 1).min(m - 1));
            let ga = ctx
                .gas
                .at(g0 + ja, p.elem_cell[e0 + ja], &p.elem_pos[e0 + ja]);
            let gb = ctx
                .gas
                .at(g0 + jb, p.elem_cell[e0 + jb], &p.elem_pos[e0 + jb]);
            let ok = |g: &GasSample| gas_in_range(g.alpha, g.rho, g.mu);
            bad |= !(ok(&ga) & ok(&gb));
            gas.set_pair(k, &ga, &gb);
            (u[k], u[k + 1]) = (ga.u, gb.u);
            (gp[k], gp[k + 1]) = (ga.grad_p, gb.grad_p);
            // Through u32: usize -> f64 is a dozen instructions on x86-64
            // (no unsigned conversion), u32 -> f64 one; same value.
            let s2 =
                f64x2::splat(s0) + f64x2::new([f64::from(ja as u32), f64::from(jb as u32)]) * ds;
            // Relative velocity w = u - (v + omega x (s a)) and its norm.
            let x = f64x2::new([ga.u.x, gb.u.x]) - (f64x2::splat(v.x) + s2 * oa.x);
            let y = f64x2::new([ga.u.y, gb.u.y]) - (f64x2::splat(v.y) + s2 * oa.y);
            let z = f64x2::new([ga.u.z, gb.u.z]) - (f64x2::splat(v.z) + s2 * oa.z);
            let n = (x * x + y * y + z * z).sqrt();
            sj[k..k + 2].copy_from_slice(&s2.to_array());
            wx[k..k + 2].copy_from_slice(&x.to_array());
            wy[k..k + 2].copy_from_slice(&y.to_array());
            wz[k..k + 2].copy_from_slice(&z.to_array());
            wn[k..k + 2].copy_from_slice(&n.to_array());
        }
        if bad {
            let k = (0..m)
                .find(|&k| !gas_in_range(gas.alpha[k], gas.rho[k], gas.mu[k]))
                .unwrap_or(0);
            return Err(bad_gas(
                p.id[i],
                base + k,
                gas.alpha[k],
                gas.rho[k],
                gas.mu[k],
            ));
        }
        let res = drag::resistance_lanes(s.drag_model, cc, &gas, wn);
        // Element drag kt w + (kp - kt)(w . a) a, the pressure part, and the
        // scalar coefficient along w.
        let (kp, kt) = element_coefficients(&res, inv_n, iso);
        let (mut fx, mut fy, mut fz, mut wa) =
            ([0.0; LANES], [0.0; LANES], [0.0; LANES], [0.0; LANES]);
        for k in 0..LANES {
            wa[k] = wx[k] * a.x + wy[k] * a.y + wz[k] * a.z;
            let along = (kp[k] - kt[k]) * wa[k];
            fx[k] = kt[k] * wx[k] + along * a.x;
            fy[k] = kt[k] * wy[k] + along * a.y;
            fz[k] = kt[k] * wz[k] + along * a.z;
        }
        let drag = (fx, fy, fz);
        if s.pressure_gradient {
            for k in 0..LANES {
                fx[k] -= cc.element_volume * gp[k].x;
                fy[k] -= cc.element_volume * gp[k].y;
                fz[k] -= cc.element_volume * gp[k].z;
            }
        } else if s.buoyancy {
            for k in 0..LANES {
                let b = gas.rho[k] * cc.element_volume;
                fx[k] -= b * ctx.gravity.x;
                fy[k] -= b * ctx.gravity.y;
                fz[k] -= b * ctx.gravity.z;
            }
        }
        if ctx.store_elements {
            for (k, (fe, be)) in fes.iter_mut().zip(bes.iter_mut()).enumerate() {
                *fe = Vec3::new(fx[k], fy[k], fz[k]);
                // f_drag . w / |w|^2, expanded (kt w + (kp - kt) wa a) . w;
                // the orientation average at w = 0.
                let eff = if wn[k] > 0.0 {
                    kt[k] + (kp[k] - kt[k]) * (wa[k] * wa[k]) / (wn[k] * wn[k])
                } else {
                    (kp[k] + 2.0 * kt[k]) / 3.0
                };
                *be = ElementBeta {
                    par: kp[k],
                    perp: kt[k],
                    eff,
                    drag: Vec3::new(drag.0[k], drag.1[k], drag.2[k]),
                };
            }
        }
        for k in 0..m {
            let f_gas = Vec3::new(fx[k], fy[k], fz[k]);
            f += f_gas;
            // Torque about the centroid, sum of (s_j a) x f_j = a x sum s_j f_j:
            // one cross product per particle instead of one per element.
            sf += sj[k] * f_gas;
            let lin = 1.0 + res.dlog[k];
            b_par += kp[k] * lin;
            b_perp += kt[k] * lin;
            c_t += kt[k] * lin * sj[k] * sj[k];
            sum_su += sj[k] * u[k];
            ratio += res.perp[k] * cc.inv_stokes_perp;
        }
        base += m;
    }
    let sums = Sums {
        f,
        sf,
        b_par,
        b_perp,
        c_t,
        sum_su,
        ratio,
    };
    let (f, mut t, lin) = finish(ctx, cc, &a, &om, sums, p.id[i])?;
    if pitches(s, cc) {
        t += pitching(ctx, cc, p, (i, e0, g0), &a);
    }
    *out.0 = f;
    *out.1 = t;
    *out.2 = lin;
    Ok(())
}

/// The shape-induced pitching torque of particle `i` ([`super::pitching_torque`]),
/// from the element averages of the gas: a second gather of the particle's
/// gas, paid only when the model is on, so that the element passes above
/// stay as they are without it (out of line, so that it does not weigh on
/// their register allocation either).
#[inline(never)]
fn pitching<G: GasAt>(
    ctx: &ForceCtx<G>,
    cc: &ClassConstants,
    p: &BlockIn,
    (i, e0, g0): (usize, usize, usize),
    a: &Vec3,
) -> Vec3 {
    let elems = e0..e0 + cc.n_elements;
    let cells = &p.elem_cell[elems.clone()];
    pitching_torque_of(
        ctx.gas,
        ctx.settings,
        cc,
        &p.vel[i],
        cells,
        &p.elem_pos[elems],
        g0,
        a,
    )
}

/// The pitching torque of a particle of class `cc` moving at `vel` with axis
/// `a`, whose elements are in `cells` at `pos` and see the gas samples `g0..`:
/// the torque of [`super::pitching_torque`] on the element-mean gas and
/// relative velocity (the rotation terms omega x (s_j a) cancel over the
/// chain's symmetric offsets).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(super) fn pitching_torque_of<G: GasAt>(
    gas: &G,
    settings: &ForceSettings,
    cc: &ClassConstants,
    vel: &Vec3,
    cells: &[u32],
    pos: &[Vec3],
    g0: usize,
    a: &Vec3,
) -> Vec3 {
    let (mut u, mut rho, mut mu) = (Vec3::zeros(), 0.0, 0.0);
    for (j, (&cell, x)) in cells.iter().zip(pos).enumerate() {
        let g = gas.at(g0 + j, cell, x);
        u += g.u;
        rho += g.rho;
        mu += g.mu;
    }
    let w = u * cc.inv_n - vel;
    super::pitching_torque::torque(
        settings.pitching_torque,
        rho * cc.inv_n,
        mu * cc.inv_n,
        cc.d_v,
        &w,
        a,
    )
}

/// Each lane's element drag coefficients along and across the axis: the
/// whole-body resistances over the element count, or their orientation
/// mean for isotropic element drag.
#[inline(always)]
fn element_coefficients(
    res: &drag::ResistanceLanes,
    inv_n: f64,
    iso: bool,
) -> ([f64; LANES], [f64; LANES]) {
    let (mut kp, mut kt) = ([0.0; LANES], [0.0; LANES]);
    for k in 0..LANES {
        kp[k] = res.par[k] * inv_n;
        kt[k] = res.perp[k] * inv_n;
    }
    if iso {
        for k in 0..LANES {
            let mean = (kp[k] + 2.0 * kt[k]) * THIRD;
            kp[k] = mean;
            kt[k] = mean;
        }
    }
    (kp, kt)
}

/// A particle's sums over its elements (the force stage's element passes).
pub(super) struct Sums {
    /// Hydrodynamic force, sum of s_j f_j, the linearised drag coefficients
    /// along and across the axis, the transverse rotational coefficient of
    /// the chain, sum of s_j u_j, and the element sum of K_perp / Stokes
    /// K_perp.
    pub(super) f: Vec3,
    pub(super) sf: Vec3,
    pub(super) b_par: f64,
    pub(super) b_perp: f64,
    pub(super) c_t: f64,
    pub(super) sum_su: Vec3,
    pub(super) ratio: f64,
}

/// The rest of a particle's forces from its element sums: gravity, the
/// torque about the centroid, the rotational resistances and the
/// linearisation; errors on a non-finite force or torque.
#[inline(always)]
pub(super) fn finish<G: GasAt>(
    ctx: &ForceCtx<G>,
    cc: &ClassConstants,
    a: &Vec3,
    om: &Vec3,
    sums: Sums,
    id: u64,
) -> Result<(Vec3, Vec3, Linearisation)> {
    let s = ctx.settings;
    let n = cc.n_elements;
    let inv_n = cc.inv_n;
    let Sums {
        mut f,
        sf,
        b_par,
        b_perp,
        mut c_t,
        sum_su,
        ratio,
    } = sums;
    f += cc.mass * ctx.gravity;
    let mut t = a.cross(&sf);
    let mut c_a = 0.0;
    if s.rotational_resistance && n > 0 {
        // Element-average of (model K_perp)/(Stokes K_perp / mu): the factor f
        // that scales the Stokes rotational resistances (module docs).
        let fac = ratio * inv_n;
        let deficit =
            (cc.stokes.rot_transverse - cc.stokes.perp * cc.chain_second_moment).max(0.0) * fac;
        let c_ax = cc.stokes.rot_axial * fac;
        // Rotation of the gas along the chain: a x (du/ds), least squares.
        let second = cc.chain_second_moment * n as f64;
        let gas_rot = if second > 0.0 {
            a.cross(&(sum_su / second))
        } else {
            Vec3::zeros()
        };
        let om_ax = om.dot(a);
        let om_perp = om - om_ax * a;
        t -= deficit * (om_perp - gas_rot) + c_ax * om_ax * a;
        c_t += deficit;
        c_a = c_ax;
    }
    check_finite(id, &f, &t)?;
    Ok((
        f,
        t,
        Linearisation {
            trans_par: b_par,
            trans_perp: b_perp,
            rot_transverse: c_t,
            rot_axial: c_a,
        },
    ))
}

/// [`particle`] for `LANES` one-element particles of class `cc`, block
/// particles `k0..k0 + LANES` with their (block element, gas sample)
/// indices `at`: one lane per particle, each lane the arithmetic of
/// [`particle`] for a one-element chain (element offset 0), so the same
/// bits as one by one (tested).
#[allow(clippy::needless_range_loop, clippy::too_many_arguments)]
#[inline(always)]
fn singles<G: GasAt>(
    ctx: &ForceCtx<G>,
    cc: &ClassConstants,
    p: &BlockIn,
    k0: usize,
    at: [(usize, usize); LANES],
    elem_force: &mut [Vec3],
    elem_beta: &mut [ElementBeta],
    out: (&mut [Vec3], &mut [Vec3], &mut [Linearisation]),
) -> Result<()> {
    let s = ctx.settings;
    let iso = s.element_drag == ElementDrag::Isotropic;
    let inv_n = cc.inv_n;
    let (s0, _) = super::elements::offset_steps(cc.length, inv_n);
    debug_assert_eq!(cc.n_elements, 1);
    let mut gas = GasLanes::default();
    let (mut a, mut om, mut u, mut gp) = (
        [Vec3::zeros(); LANES],
        [Vec3::zeros(); LANES],
        [Vec3::zeros(); LANES],
        [Vec3::zeros(); LANES],
    );
    let (mut wx, mut wy, mut wz, mut wn) = ([0.0; LANES], [0.0; LANES], [0.0; LANES], [0.0; LANES]);
    let mut bad = None;
    for k in (0..LANES).step_by(2) {
        let mut g = [GasSample::at_rest(0.0, 0.0, Vec3::zeros()); 2];
        for h in 0..2 {
            let j = k + h;
            let (e0, g0) = at[j];
            let q = p.q[k0 + j];
            a[j] = crate::state::axis(&q);
            om[j] = q * p.omega[k0 + j];
            g[h] = ctx.gas.at(g0, p.elem_cell[e0], &p.elem_pos[e0]);
            if !gas_in_range(g[h].alpha, g[h].rho, g[h].mu) && bad.is_none() {
                bad = Some((j, g[h]));
            }
        }
        gas.set_pair(k, &g[0], &g[1]);
        (u[k], u[k + 1]) = (g[0].u, g[1].u);
        (gp[k], gp[k + 1]) = (g[0].grad_p, g[1].grad_p);
        let (va, vb) = (p.vel[k0 + k], p.vel[k0 + k + 1]);
        let (oa, ob) = (om[k].cross(&a[k]), om[k + 1].cross(&a[k + 1]));
        // As in `particle`: w = u - (v + s omega x a), s the element offset.
        let s2 = f64x2::splat(s0) + f64x2::new([0.0, 0.0]) * 0.0;
        let x = f64x2::new([g[0].u.x, g[1].u.x])
            - (f64x2::new([va.x, vb.x]) + s2 * f64x2::new([oa.x, ob.x]));
        let y = f64x2::new([g[0].u.y, g[1].u.y])
            - (f64x2::new([va.y, vb.y]) + s2 * f64x2::new([oa.y, ob.y]));
        let z = f64x2::new([g[0].u.z, g[1].u.z])
            - (f64x2::new([va.z, vb.z]) + s2 * f64x2::new([oa.z, ob.z]));
        let n = (x * x + y * y + z * z).sqrt();
        wx[k..k + 2].copy_from_slice(&x.to_array());
        wy[k..k + 2].copy_from_slice(&y.to_array());
        wz[k..k + 2].copy_from_slice(&z.to_array());
        wn[k..k + 2].copy_from_slice(&n.to_array());
    }
    if let Some((j, g)) = bad {
        return Err(bad_gas(p.id[k0 + j], 0, g.alpha, g.rho, g.mu));
    }
    let res = drag::resistance_lanes(s.drag_model, cc, &gas, wn);
    let (kp, kt) = element_coefficients(&res, inv_n, iso);
    let (force, torque, lin) = out;
    for k in 0..LANES {
        let ak = a[k];
        let wa = wx[k] * ak.x + wy[k] * ak.y + wz[k] * ak.z;
        let along = (kp[k] - kt[k]) * wa;
        let (mut fx, mut fy, mut fz) = (
            kt[k] * wx[k] + along * ak.x,
            kt[k] * wy[k] + along * ak.y,
            kt[k] * wz[k] + along * ak.z,
        );
        let drag = Vec3::new(fx, fy, fz);
        if s.pressure_gradient {
            fx -= cc.element_volume * gp[k].x;
            fy -= cc.element_volume * gp[k].y;
            fz -= cc.element_volume * gp[k].z;
        } else if s.buoyancy {
            let b = gas.rho[k] * cc.element_volume;
            fx -= b * ctx.gravity.x;
            fy -= b * ctx.gravity.y;
            fz -= b * ctx.gravity.z;
        }
        let e0 = at[k].0;
        if ctx.store_elements {
            elem_force[e0] = Vec3::new(fx, fy, fz);
            let eff = if wn[k] > 0.0 {
                kt[k] + (kp[k] - kt[k]) * (wa * wa) / (wn[k] * wn[k])
            } else {
                (kp[k] + 2.0 * kt[k]) / 3.0
            };
            elem_beta[e0] = ElementBeta {
                par: kp[k],
                perp: kt[k],
                eff,
                drag,
            };
        }
        let f_gas = Vec3::new(fx, fy, fz);
        let sj = s0;
        let l = 1.0 + res.dlog[k];
        let sums = Sums {
            f: Vec3::zeros() + f_gas,
            sf: Vec3::zeros() + sj * f_gas,
            b_par: 0.0 + kp[k] * l,
            b_perp: 0.0 + kt[k] * l,
            c_t: 0.0 + kt[k] * l * sj * sj,
            sum_su: Vec3::zeros() + sj * u[k],
            ratio: 0.0 + res.perp[k] * cc.inv_stokes_perp,
        };
        let (f, mut t, li) = finish(ctx, cc, &ak, &om[k], sums, p.id[k0 + k])?;
        if pitches(s, cc) {
            t += pitching(ctx, cc, p, (k0 + k, at[k].0, at[k].1), &ak);
        }
        force[k] = f;
        torque[k] = t;
        lin[k] = li;
    }
    Ok(())
}

/// The forces of `m` (1 to `LANES`) spheres of class `cc` (one element
/// each), block particles `k0..k0 + m` with their (block element, gas
/// sample) indices `at` (the unused lanes repeat the last sphere and are
/// not written): one lane per sphere.
///
/// A sphere's arithmetic, not [`singles`]' with an axis: its drag is
/// isotropic (the orientation mean `(par + 2 perp)/3` of the model's
/// resistances, which every model gives equal for a sphere, up to the
/// rounding of its split), it has no element offset, so no torque of the
/// drag about its centre and no relative velocity from its rotation, and
/// its rotational resistance is the Stokes one scaled as the drag (the
/// general path's `finish` with `a` dropping out: `deficit = C_rot f`,
/// `C_ax = C_rot f`, so the torque is `-C_rot f omega`). That skips the
/// axis, three cross products and the splits along it: the Goldschmidt
/// bed's force stage went from 66-67 to 40 ns per bead (`cargo bench
/// --bench dense_bed`, one thread).
#[allow(clippy::needless_range_loop, clippy::too_many_arguments)]
#[inline(always)]
fn spheres<G: GasAt>(
    ctx: &ForceCtx<G>,
    cc: &ClassConstants,
    p: &BlockIn,
    (k0, m): (usize, usize),
    at: [(usize, usize); LANES],
    elem_force: &mut [Vec3],
    elem_beta: &mut [ElementBeta],
    out: (&mut [Vec3], &mut [Vec3], &mut [Linearisation]),
) -> Result<()> {
    let s = ctx.settings;
    debug_assert!(cc.is_sphere() && (1..=LANES).contains(&m));
    let mut gas = GasLanes::default();
    let (mut om, mut gp) = ([Vec3::zeros(); LANES], [Vec3::zeros(); LANES]);
    let (mut wx, mut wy, mut wz, mut wn) = ([0.0; LANES], [0.0; LANES], [0.0; LANES], [0.0; LANES]);
    let mut bad = None;
    for k in (0..LANES).step_by(2) {
        let mut g = [GasSample::at_rest(0.0, 0.0, Vec3::zeros()); 2];
        let mut v = [Vec3::zeros(); 2];
        for h in 0..2 {
            let j = k + h;
            let (e0, g0) = at[j];
            let i = k0 + j.min(m - 1);
            om[j] = p.q[i] * p.omega[i];
            v[h] = p.vel[i];
            g[h] = ctx.gas.at(g0, p.elem_cell[e0], &p.elem_pos[e0]);
            if !gas_in_range(g[h].alpha, g[h].rho, g[h].mu) && bad.is_none() {
                bad = Some((i, g[h]));
            }
        }
        gas.set_pair(k, &g[0], &g[1]);
        (gp[k], gp[k + 1]) = (g[0].grad_p, g[1].grad_p);
        // w = u - v: a sphere's centre is its one element.
        let x = f64x2::new([g[0].u.x, g[1].u.x]) - f64x2::new([v[0].x, v[1].x]);
        let y = f64x2::new([g[0].u.y, g[1].u.y]) - f64x2::new([v[0].y, v[1].y]);
        let z = f64x2::new([g[0].u.z, g[1].u.z]) - f64x2::new([v[0].z, v[1].z]);
        let n = (x * x + y * y + z * z).sqrt();
        wx[k..k + 2].copy_from_slice(&x.to_array());
        wy[k..k + 2].copy_from_slice(&y.to_array());
        wz[k..k + 2].copy_from_slice(&z.to_array());
        wn[k..k + 2].copy_from_slice(&n.to_array());
    }
    if let Some((i, g)) = bad {
        return Err(bad_gas(p.id[i], 0, g.alpha, g.rho, g.mu));
    }
    let res = drag::resistance_lanes(s.drag_model, cc, &gas, wn);
    let (force, torque, lin) = out;
    for k in 0..m {
        let beta = (res.par[k] + 2.0 * res.perp[k]) * THIRD;
        let drag = Vec3::new(beta * wx[k], beta * wy[k], beta * wz[k]);
        let mut f_gas = drag;
        if s.pressure_gradient {
            f_gas -= cc.element_volume * gp[k];
        } else if s.buoyancy {
            f_gas -= gas.rho[k] * cc.element_volume * ctx.gravity;
        }
        let e0 = at[k].0;
        if ctx.store_elements {
            elem_force[e0] = f_gas;
            elem_beta[e0] = ElementBeta::isotropic(beta, drag);
        }
        let f = f_gas + cc.mass * ctx.gravity;
        // The Stokes rotational resistance scaled by the model's drag over
        // Stokes' (the factor `finish` applies to a chain).
        let c = if s.rotational_resistance {
            cc.stokes.rot_transverse * (res.perp[k] * cc.inv_stokes_perp)
        } else {
            0.0
        };
        let t = -c * om[k];
        check_finite(p.id[k0 + k], &f, &t)?;
        let l = 1.0 + res.dlog[k];
        force[k] = f;
        torque[k] = t;
        lin[k] = Linearisation {
            trans_par: beta * l,
            trans_perp: beta * l,
            rot_transverse: c,
            rot_axial: c,
        };
    }
    Ok(())
}

/// Does the class feel the pitching torque? Cylinders, when the model is on;
/// a sphere has no axis for the flow to turn.
#[inline(always)]
pub(super) fn pitches(s: &ForceSettings, cc: &ClassConstants) -> bool {
    s.pitching_torque != PitchingTorqueModel::None && cc.length > 0.0
}
