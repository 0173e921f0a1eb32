//! Element geometry of the chain (equal-volume segments along the axis).
//!
//! The default element count comes from the convergence study in
//! `tests/physics_elements.rs`: for an inclined (45 deg), spinning
//! (transverse omega L / |u_r| = 1) 3:1 cylinder at Re ~ 50 the chain's force
//! and torque converge like 1/N^2 (midpoint rule on the segments). Against the
//! N = 1024 limit the torque error is 11 %, 2.9 %, 1.3 %, 0.75 %, 0.33 % for
//! N = 1, 2, 3, 4, 6 (Hoelzer-Sommerfeld; Gidaspow 9.4, 2.4, 1.1, 0.61, 0.27 %),
//! the force error about 2.4 times smaller. N = 4 is the smallest count within
//! 1 % for both. In uniform flow the sum over the chain is exact for any N
//! (the per-element coefficients are the whole-body ones over N), so the count
//! only matters where the relative velocity varies
//! along the cylinder (rotation, gas gradients, cell sampling).

/// Default number of elements per cylinder (see the module comment).
pub const DEFAULT_ELEMENTS: usize = 4;

/// Axial offset of the centre of element `j` of `n` on a cylinder of length
/// `length`: the midpoint of the j-th equal segment, as
/// [`crate::state::ParticleClass::element_offsets`].
#[inline]
pub fn element_offset(length: f64, n: usize, j: usize) -> f64 {
    length * ((j as f64 + 0.5) / n as f64 - 0.5)
}

/// The same midpoints as `s0 + j ds` (to rounding): `(s0, ds)` for a
/// cylinder of length `length` and `inv_n = 1 / n` elements. The per-step
/// stages (locate's element positions, the force stage's lever arms) use
/// this one form, so that the arms are the positions' own offsets, and it
/// spares the division per element of [`element_offset`].
#[inline(always)]
pub fn offset_steps(length: f64, inv_n: f64) -> (f64, f64) {
    let ds = length * inv_n;
    (0.5 * (ds - length), ds)
}
