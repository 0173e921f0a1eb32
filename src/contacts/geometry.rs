//! Contact geometry of two particles: collision cross-section depending on
//! both orientations and the relative velocity, and the sampling of the
//! contact point and normal consistent with it.
//!
//! Shape used for particle-particle contact: the spherocylinder (capsule)
//! of the particle's radius R around an axis segment of half-length
//! `h = max(L/2 - R, 0)`, i.e. the cylinder with its rims rounded, same
//! length and diameter. Spherocylinders are the standard rod model of DEM
//! (e.g. Mahajan et al., AIChE J 64 (2018) 1573); with them the contact is
//! found from the closest points of the two axis segments (Ericson,
//! Real-Time Collision Detection, 5.1.9) and the excluded body of a pair
//! is the parallelogram `P = {u l_1 a_1 + v l_2 a_2, |u|,|v| <= 1/2}` (l = 2h)
//! grown by the ball of radius `rho = R_1 + R_2`. A sphere is the case h = 0.
//!
//! Orientation-resolved cross-section. Pairs meet when the relative position
//! `x_1 - x_2`, moving along `g = v_1 - v_2`, enters the excluded body; the
//! cross-section is its area projected on the plane normal to g. The
//! projection of `P (+) ball` is the projected parallelogram (sides p_1, p_2)
//! grown by a disc, whose area is (Steiner's formula in the plane)
//! `sigma = |p_1 x p_2| + 2 rho (|p_1| + |p_2|) + pi rho^2`,
//! `p_k = l_k (a_k - (a_k.g^) g^)`. Averaged over random orientations it equals
//! the mean cross-section of convex bodies `(S_1 + S_2)/4 + M_1 M_2/(8 pi)`
//! (Cauchy's mean projection of the pair's Minkowski sum; S = 2 pi R l +
//! 4 pi R^2, M = pi l + 4 pi R for a capsule),
//! which the unit tests check; for spheres it is `pi (R_1 + R_2)^2`.
//!
//! Sampling: contacts occur on the surface of the excluded body at the rate
//! `max(0, -u.n) dA`, with u the contact-point velocity of body 1 relative
//! to body 2 including rotation (kinetic theory of rough non-spherical
//! bodies: the flux of relative positions through the excluded surface).
//! Without rotation this integrates to `|g| sigma(g^)`, the projected
//! cross-section above. We sample a point uniformly on the surface (two
//! faces of P, half-cylinders along its edges, sphere sectors at its corners;
//! each point of the boundary of `P (+) ball` is a point of P plus rho times
//! a direction of its normal cone) and the caller thins it with
//! `max(0, -u.n)/g_bound`. The normal is the unit vector between the
//! closest points of the two axis segments, the contact point lies on body
//! 2's surface along it. Two spheres need no thinning: their contacts are
//! drawn from the kernel itself ([`sample_sphere_contact`]).

use crate::state::Vec3;
use std::f64::consts::PI;

/// Contact geometry of one particle: a spherocylinder around its axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Capsule {
    pub centre: Vec3,
    /// Unit axis (world frame).
    pub axis: Vec3,
    /// Half-length of the axis segment (0 for a sphere).
    pub half_len: f64,
    pub radius: f64,
}

/// Orientation-resolved cross-section of a capsule pair for unit relative
/// velocity direction `g_hat` (see the module doc).
pub fn cross_section(c1: &Capsule, c2: &Capsule, g_hat: &Vec3) -> f64 {
    let p1 = (c1.axis - g_hat * c1.axis.dot(g_hat)) * (2.0 * c1.half_len);
    let p2 = (c2.axis - g_hat * c2.axis.dot(g_hat)) * (2.0 * c2.half_len);
    let rho = c1.radius + c2.radius;
    p1.cross(&p2).norm() + 2.0 * rho * (p1.norm() + p2.norm()) + PI * rho * rho
}

/// Mean cross-section of two randomly oriented convex bodies,
/// `(S_1 + S_2)/4 + M_1 M_2 / (8 pi)` (Cauchy's mean projection of the
/// pair's Minkowski sum), for capsules.
pub fn mean_cross_section(half_len1: f64, r1: f64, half_len2: f64, r2: f64) -> f64 {
    let s = |h: f64, r: f64| 2.0 * PI * r * (2.0 * h) + 4.0 * PI * r * r;
    let m = |h: f64, r: f64| PI * (2.0 * h) + 4.0 * PI * r;
    (s(half_len1, r1) + s(half_len2, r2)) / 4.0 + m(half_len1, r1) * m(half_len2, r2) / (8.0 * PI)
}

/// Closest points of segments `p1 + s d1` and `p2 + t d2`, `s, t in [0, 1]`
/// (Ericson 5.1.9, including the parallel and degenerate cases). Returns
/// `(s, t)`.
pub fn closest_params_segments(p1: &Vec3, d1: &Vec3, p2: &Vec3, d2: &Vec3) -> (f64, f64) {
    const EPS: f64 = 1e-300;
    let r = p1 - p2;
    let a = d1.dot(d1);
    let e = d2.dot(d2);
    let f = d2.dot(&r);
    if a <= EPS && e <= EPS {
        return (0.0, 0.0);
    }
    if a <= EPS {
        return (0.0, (f / e).clamp(0.0, 1.0));
    }
    let c = d1.dot(&r);
    if e <= EPS {
        return ((-c / a).clamp(0.0, 1.0), 0.0);
    }
    let b = d1.dot(d2);
    let denom = a * e - b * b;
    // Parallel segments (denom ~ 0): any s works, take s = 0.
    let mut s = if denom > 1e-14 * a * e {
        ((b * f - c * e) / denom).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let mut t = (b * s + f) / e;
    if t < 0.0 {
        t = 0.0;
        s = (-c / a).clamp(0.0, 1.0);
    } else if t > 1.0 {
        t = 1.0;
        s = ((b - c) / a).clamp(0.0, 1.0);
    }
    (s, t)
}

/// Vector from the closest point of segment 2 to that of segment 1, the
/// segments being `x + s d1` and `t d2`, `s, t in [-1, 1]` (capsule axes
/// with the centre of body 2 at the origin): its length minus `R_1 + R_2`
/// is the capsules' gap.
pub fn axis_gap(x: &Vec3, d1: &Vec3, d2: &Vec3) -> Vec3 {
    let p1 = x - d1;
    let p2 = -d2;
    let (s, t) = closest_params_segments(&p1, &(2.0 * d1), &p2, &(2.0 * d2));
    (p1 + d1 * (2.0 * s)) - (p2 + d2 * (2.0 * t))
}

/// A sampled contact, in the frame where body 2's centre is the origin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contact {
    /// Unit normal from body 2 to body 1.
    pub normal: Vec3,
    /// Arm of body 1: contact point minus centre of body 1.
    pub arm1: Vec3,
    /// Arm of body 2: contact point minus centre of body 2.
    pub arm2: Vec3,
}

/// Surface area of the excluded body `P (+) ball(rho)` of a capsule pair:
/// two faces of the parallelogram, half-cylinders along its four edges and
/// a full sphere at its corners,
/// `S = 8 |d_1 x d_2| + 4 pi rho (|d_1| + |d_2|) + 4 pi rho^2`, d = h a.
/// By Cauchy's formula S/4 is the mean of [`cross_section`] over directions.
pub fn excluded_surface_area(c1: &Capsule, c2: &Capsule) -> f64 {
    let d1 = c1.axis * c1.half_len;
    let d2 = c2.axis * c2.half_len;
    let rho = c1.radius + c2.radius;
    8.0 * d1.cross(&d2).norm() + 4.0 * PI * rho * (c1.half_len + c2.half_len) + 4.0 * PI * rho * rho
}

/// A contact of two spheres of radii `r1` and `r2` approaching with
/// relative velocity `g = v_1 - v_2` (non-zero), drawn from the collision
/// kernel itself rather than by thinning: hard spheres collide at the rate
/// `pi (r1 + r2)^2 |g|` with the impact parameter uniform over the disc of
/// that area (Chapman & Cowling, ch. 3; Bird, Molecular Gas Dynamics, 1994,
/// sec. 11.2), so `mu = cos(n, -g^) = sqrt(1 - b^2/rho^2)` has `mu^2`
/// uniform in [0, 1] and the azimuth is uniform. That is the density
/// `max(0, -g.n)` over the sphere of directions which
/// [`sample_surface_contact`] and its thinning give: the same contacts with
/// no rejected draws (a sphere's spin adds no normal velocity, so `g` alone
/// decides). Its approach speed `-g.n` is `|g| mu`.
pub fn sample_sphere_contact(
    r1: f64,
    r2: f64,
    g: &Vec3,
    mut uniform: impl FnMut() -> f64,
) -> Contact {
    let g_hat = g.normalize();
    let mu = uniform().sqrt();
    let (b1, b2) = super::impulse::tangent_basis(&g_hat);
    let (sin_phi, cos_phi) = (2.0 * PI * uniform()).sin_cos();
    let transverse = (1.0 - mu * mu).max(0.0).sqrt();
    let normal = (b1 * cos_phi + b2 * sin_phi) * transverse - g_hat * mu;
    Contact {
        normal,
        arm1: normal * -r1,
        arm2: normal * r2,
    }
}

/// Uniform point on the surface of the excluded body of a capsule pair, as
/// a contact (relative position of body 1 = `arm2 - arm1`, outward normal).
/// Collisions are the surface points weighted by the approach rate
/// `max(0, -u.n)` of the contact point (u including rotation); the caller
/// thins these uniform samples with that weight. `uniform` yields
/// independent numbers in [0, 1).
pub fn sample_surface_contact(
    c1: &Capsule,
    c2: &Capsule,
    mut uniform: impl FnMut() -> f64,
) -> Contact {
    let rho = c1.radius + c2.radius;
    let d1 = c1.axis * c1.half_len;
    let d2 = c2.axis * c2.half_len;
    let cross = d1.cross(&d2);
    let cn = cross.norm();
    let (l1, l2) = (c1.half_len, c2.half_len);
    let area_f = 8.0 * cn;
    let area_e = 4.0 * PI * rho * (l1 + l2);
    let area_v = 4.0 * PI * rho * rho;
    let sphere_dir = |a: f64, b: f64| {
        let z = 2.0 * a - 1.0;
        let r = (1.0 - z * z).max(0.0).sqrt();
        let phi = 2.0 * PI * b;
        Vec3::new(r * phi.cos(), r * phi.sin(), z)
    };
    let x = uniform() * (area_f + area_e + area_v);
    let degenerate = cn <= 1e-12 * l1 * l2 || l1 == 0.0 || l2 == 0.0;
    // Parameters u, v in [-1/2, 1/2]: base point 2u d1 + 2v d2 of P, and the
    // outward unit direction dir.
    let (u, v, dir) = if x < area_f {
        let np = cross / cn;
        let sgn = if uniform() < 0.5 { 1.0 } else { -1.0 };
        (uniform() - 0.5, uniform() - 0.5, np * sgn)
    } else if x < area_f + area_e {
        if degenerate {
            // P is a segment along the longer axis: the lateral surface of
            // a cylinder around it.
            let (e, long_is_1) = if l1 >= l2 {
                (c1.axis, true)
            } else {
                (c2.axis, false)
            };
            let sgn = if d1.dot(&d2) >= 0.0 { 1.0 } else { -1.0 };
            let t = uniform() - 0.5;
            let (b1, b2) = super::impulse::tangent_basis(&e);
            let phi = 2.0 * PI * uniform();
            let dir = b1 * phi.cos() + b2 * phi.sin();
            if long_is_1 {
                (t, sgn * t, dir)
            } else {
                (sgn * t, t, dir)
            }
        } else {
            let np = cross / cn;
            let y = uniform() * (l1 + l2);
            let side = if uniform() < 0.5 { 0.5 } else { -0.5 };
            let t = uniform() - 0.5;
            let theta = PI * (uniform() - 0.5);
            if y < l1 {
                // Edge along d1 at v = side; in-plane outward normal m.
                let mut m = np.cross(&d1).normalize();
                if m.dot(&d2) * side < 0.0 {
                    m = -m;
                }
                (t, side, m * theta.cos() + np * theta.sin())
            } else {
                let mut m = np.cross(&d2).normalize();
                if m.dot(&d1) * side < 0.0 {
                    m = -m;
                }
                (side, t, m * theta.cos() + np * theta.sin())
            }
        }
    } else {
        let dir = sphere_dir(uniform(), uniform());
        let su = if dir.dot(&d1) >= 0.0 { 0.5 } else { -0.5 };
        let sv = if dir.dot(&d2) >= 0.0 { 0.5 } else { -0.5 };
        (su, sv, dir)
    };
    // Relative position X = x1 - x2 = 2u d1 + 2v d2 + rho dir: the segment
    // point X - 2u d1 of body 1 and 2v d2 of body 2 are rho apart along dir.
    let x1 = d1 * (2.0 * u) + d2 * (2.0 * v) + dir * rho;
    let point = d2 * (2.0 * v) + dir * c2.radius;
    Contact {
        normal: dir,
        arm1: point - x1,
        arm2: point,
    }
}
