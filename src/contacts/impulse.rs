//! Rigid impact with restitution and Coulomb friction at one contact point.
//!
//! Model (one law for particle-particle and particle-wall impacts; a wall
//! is a body of infinite mass, i.e. zero inverse mass and inertia; two
//! spheres take its closed form, [`resolve_spheres`]):
//!
//! - Impulse `J` on body 1 (`-J` on body 2) at contact point `p`, arms
//!   `r_a = p - x_a`, unit normal `n` from body 2 to body 1, contact velocity
//!   `u = v_1 + w_1 x r_1 - v_2 - w_2 x r_2`. The velocity jumps are
//!   `dv_1 = J/m_1`, `dw_1 = I_1^-1 (r_1 x J)` with the world-frame inertia
//!   `I = R I_body R^T`, so that `du = K J` with the collision matrix
//!   `K = (1/m_1 + 1/m_2) Id - [r_1]x I_1^-1 [r_1]x - [r_2]x I_2^-1 [r_2]x`
//!   (symmetric positive definite).
//! - The impact is integrated in the normal impulse `p` (Routh's method in
//!   its analytic form, Stronge, "Impact Mechanics", CUP 2000, ch. 5):
//!   `dJ/dp = n + dJ_t/dp`, with `dJ_t/dp = -mu s` while the contact slips
//!   in direction `s = u_t/|u_t|`. The slip direction evolves during the
//!   impact (non-collinear impacts of cylinders couple normal and tangential
//!   motion through K). When the slip stops, the contact sticks if the
//!   tangential impulse rate needed to keep `u_t = 0`,
//!   `lambda = -K_tt^-1 K_tn`, lies inside the friction cone (`|lambda| <= mu`);
//!   otherwise slip resumes along the invariant direction `s*` with
//!   `K_tn - mu K_tt s* = kappa s*`, `kappa > 0` (slip reversal).
//! - Restitution is Stronge's energetic coefficient: compression ends where
//!   `u_n = 0` after normal work `W_c = int u_n dp < 0`; the impact ends when
//!   the normal work of restitution reaches `e^2 |W_c|`. Unlike Newton's
//!   (kinematic) or Poisson's (kinetic) coefficient, this can never create
//!   energy when slip changes direction during the impact (Stronge 1990,
//!   Proc. R. Soc. A 431, 169): the total change of kinetic energy is
//!   `-(1 - e^2)|W_c| - mu int |u_t| dp <= 0`. For spheres (no coupling
//!   between normal and tangential directions) all three coefficients agree and
//!   the classic results hold: `u_n' = -e u_n`, stick iff
//!   `|u_t| <= 7/2 mu (1 + e) |u_n|` for two equal spheres.
//!
//! Discretisation: the path `J(p)` is piecewise linear (constant direction
//! `dJ/dp` over each piece). Along such a path `u = u_0 + K J` is exactly
//! linear within a piece, so the normal work, the end of compression and the
//! end of restitution are solved exactly per piece, and the kinetic energy
//! change `u_0.J + J.K J/2` equals the sum of the piece works to round-off.
//! Each slipping piece uses the friction direction at its own midpoint
//! (implicit midpoint rule, second order), which makes its tangential work
//! `-mu |u_t(mid)| dp` non-positive by construction: energy never increases,
//! whatever the step. The step limits the rotation of the slip direction to
//! [`MAX_SLIP_TURN`] radians per piece.

use crate::state::Vec3;
use nalgebra::{Matrix2, Matrix3, Vector2};

/// Largest rotation of the slip direction over one piece of the path (rad).
/// The midpoint rule's error per piece is O(turn^3).
pub const MAX_SLIP_TURN: f64 = 0.15;
/// Largest angle between the friction impulse of the final slip-to-stop piece
/// and the slip direction at its start (rad).
const STOP_TURN: f64 = 0.5;
/// Below this slip speed (relative to |u_0|) a decelerating slip is brought
/// to rest by one saturated piece whatever the turn of its direction: slip
/// that spirals into rest (possible when K couples the tangential axes)
/// would otherwise take ~log(1/eps)/turn pieces. The piece's tangential work
/// stays non-positive (its friction impulse opposes the initial slip), and
/// the impulse it misplaces is below SPIRAL times the impact's.
const SPIRAL: f64 = 1e-3;
/// Upper bound on the pieces of one impact before falling back to the
/// frictionless impact (energy-safe); never reached in the random tests.
const MAX_PIECES: u32 = 20_000;

/// Restitution and friction of a contact.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImpactLaw {
    /// Stronge's energetic coefficient of restitution e in [0, 1].
    pub restitution: f64,
    /// Coulomb friction coefficient mu >= 0.
    pub friction: f64,
}

/// One body at the contact: inverse mass, world-frame inverse inertia tensor
/// and contact arm r = p - x (world frame). A wall has zero inverse mass and
/// inertia.
#[derive(Clone, Copy, Debug)]
pub struct ContactBody {
    pub inv_mass: f64,
    pub inv_inertia: Matrix3<f64>,
    pub arm: Vec3,
}

impl ContactBody {
    /// Body of infinite mass (a wall) touched at `arm` (the arm is irrelevant).
    pub fn fixed() -> Self {
        ContactBody {
            inv_mass: 0.0,
            inv_inertia: Matrix3::zeros(),
            arm: Vec3::zeros(),
        }
    }

    /// World inverse inertia `R diag(1/I) R^T` from the body-frame principal
    /// inverse inertia and the body->world rotation matrix.
    pub fn world_inv_inertia(rot: &Matrix3<f64>, inv_inertia_body: &Vec3) -> Matrix3<f64> {
        rot * Matrix3::from_diagonal(inv_inertia_body) * rot.transpose()
    }
}

/// Skew matrix [r]x with [r]x y = r x y.
fn skew(r: &Vec3) -> Matrix3<f64> {
    Matrix3::new(0.0, -r.z, r.y, r.z, 0.0, -r.x, -r.y, r.x, 0.0)
}

/// Collision matrix K (du = K J), module docs.
pub fn collision_matrix(b1: &ContactBody, b2: &ContactBody) -> Matrix3<f64> {
    let s1 = skew(&b1.arm);
    let s2 = skew(&b2.arm);
    Matrix3::identity() * (b1.inv_mass + b2.inv_mass)
        - s1 * b1.inv_inertia * s1
        - s2 * b2.inv_inertia * s2
}

/// Result of one impact.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Impact {
    /// Impulse on body 1 (world frame); body 2 receives `-impulse`.
    pub impulse: Vec3,
    /// Normal impulse `n . J` (>= 0).
    pub normal_impulse: f64,
    /// The slip stopped during the impact and the contact stuck.
    pub stuck: bool,
    /// The slip stopped and resumed along another direction (slip reversal).
    pub reversed: bool,
    /// Kinetic energy change `u_0.J + J.K J/2` (<= 0 up to round-off).
    pub energy_change: f64,
    /// Pieces of the impulse path.
    pub pieces: u32,
    /// The path did not converge within the piece budget and the frictionless
    /// impact was used instead.
    pub fallback: bool,
}

impl Impact {
    fn none() -> Self {
        Impact {
            impulse: Vec3::zeros(),
            normal_impulse: 0.0,
            stuck: false,
            reversed: false,
            energy_change: 0.0,
            pieces: 0,
            fallback: false,
        }
    }
}

/// [`resolve`] for two spheres in contact at `r_1 = -R_1 n`, `r_2 = R_2 n`,
/// in closed form. With both arms along the normal and isotropic inertia
/// the collision matrix is `K = A I + B (I - n n)`, `A = 1/m_1 + 1/m_2`
/// (`a`), `B = R_1^2/I_1 + R_2^2/I_2` (`b`): it couples neither the normal
/// to the tangent plane nor the two tangent axes. So the slip keeps its
/// direction, the normal velocity is `u_n + A p` whatever the friction, and
/// Stronge's energetic restitution is Newton's: `P = (1 + e) |u_n| / A`.
/// The contact slides through, `J_t = -mu P u_t / |u_t|`, unless its slip
/// stops first, `|u_t| <= mu (A + B) P`, and then sticks,
/// `J_t = -u_t / (A + B)` (for equal spheres the classical criterion
/// `|u_t| <= 7/2 mu (1 + e) |u_n|`). That is what Routh's path of
/// [`resolve`] integrates to for this K (tested against it), without the
/// path, the contact frame and the 3 x 3 products: `resolve` was 5 % of
/// the Goldschmidt bed's bench (perf), and its collision stage went from
/// 41-50 to 33-41 ns per bead at 2e-4 s, 70-71 to 57-59 at 4e-4 s (`cargo
/// bench --bench dense_bed`, one thread).
pub fn resolve_spheres(a: f64, b: f64, u0: &Vec3, n: &Vec3, law: &ImpactLaw) -> Impact {
    let un0 = u0.dot(n);
    // Not approaching (or NaN): no impulse.
    if un0.is_nan() || un0 >= 0.0 {
        return Impact::none();
    }
    let p = -(1.0 + law.restitution) * un0 / a;
    let ut = u0 - un0 * n;
    let kt = a + b;
    let slip = ut.norm();
    // Sticks if friction stops the slip within the impulse (as the path,
    // never without friction); slides through otherwise.
    let stuck = law.friction > 0.0 && slip <= law.friction * kt * p;
    let jt = if stuck {
        ut * (-1.0 / kt)
    } else if slip > 0.0 {
        ut * (-law.friction * p / slip)
    } else {
        Vec3::zeros()
    };
    let j = n * p + jt;
    // K J = A J + B J_t (J_t is normal to n).
    let kj = j * a + jt * b;
    Impact {
        impulse: j,
        normal_impulse: p,
        stuck,
        reversed: false,
        energy_change: u0.dot(&j) + 0.5 * j.dot(&kj),
        // The path's straight pieces: slip, then stick if it stops.
        pieces: 1 + u32::from(stuck),
        fallback: false,
    }
}

/// Orthonormal tangent basis (t1, t2) of the plane normal to unit `n`.
pub fn tangent_basis(n: &Vec3) -> (Vec3, Vec3) {
    // Branch-free construction (Duff et al., JCGT 6(1) 2017).
    let sign = 1.0_f64.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    let t1 = Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
    let t2 = Vec3::new(b, sign + n.y * n.y * a, -n.y);
    (t1, t2)
}

/// Resolve an impact: collision matrix `k`, contact velocity `u0` of body 1
/// relative to body 2, unit normal `n` from body 2 to body 1. Returns no
/// impulse if the contact is not approaching (`u0 . n >= 0`).
pub fn resolve(k: &Matrix3<f64>, u0: &Vec3, n: &Vec3, law: &ImpactLaw) -> Impact {
    let un0 = u0.dot(n);
    // Not approaching (or NaN): no impulse.
    if un0.is_nan() || un0 >= 0.0 {
        return Impact::none();
    }
    let e = law.restitution;
    let mu = law.friction;
    let (t1, t2) = tangent_basis(n);
    // Contact frame: components (t1, t2, n).
    let q = Matrix3::from_columns(&[t1, t2, *n]);
    let kc = q.transpose() * k * q;
    let b = Matrix2::new(kc[(0, 0)], kc[(0, 1)], kc[(1, 0)], kc[(1, 1)]);
    let a = Vector2::new(kc[(0, 2)], kc[(1, 2)]);
    let knn = kc[(2, 2)];
    let uc0 = q.transpose() * u0;
    let vref = u0.norm();
    let stop_eps = 1e-12 * vref;
    // Natural impulse scale: the frictionless compression impulse.
    let p_scale = -un0 / knn;

    let mut jt = Vector2::zeros();
    let mut p = 0.0_f64;
    let mut restituting = false;
    let mut w_target = 0.0_f64;
    let mut w_rest = 0.0_f64;
    let mut w_comp = 0.0_f64;
    let mut stuck = false;
    let mut reversed = false;
    // Fixed tangential rate once the slip has stopped (stick or re-slip).
    let mut fixed_rate: Option<Vector2<f64>> = if mu == 0.0 {
        Some(Vector2::zeros())
    } else {
        None
    };
    let b_inv = b.try_inverse();
    let mut pieces = 0u32;

    loop {
        pieces += 1;
        if pieces > MAX_PIECES {
            return frictionless(k, u0, n, law, pieces);
        }
        let u = uc0 + kc * nalgebra::Vector3::new(jt.x, jt.y, p);
        let ut = Vector2::new(u.x, u.y);
        let un = u.z;
        let rho = ut.norm();

        // Choose the tangential rate tau over the next piece and its length.
        let (tau, mut dp) = if let Some(rate) = fixed_rate {
            (rate, f64::INFINITY)
        } else if rho <= stop_eps {
            // Slip has stopped: stick if the cone allows it, else re-slip.
            let rate = match b_inv {
                Some(bi) => {
                    let lambda = -(bi * a);
                    if lambda.norm() <= mu {
                        stuck = true;
                        lambda
                    } else {
                        reversed = true;
                        -mu * invariant_slip_direction(&a, &b, mu)
                    }
                }
                None => Vector2::zeros(),
            };
            fixed_rate = Some(rate);
            (rate, f64::INFINITY)
        } else {
            slip_piece(&ut, rho, &a, &b, b_inv.as_ref(), mu, rho <= SPIRAL * vref)
        };
        if !dp.is_finite() {
            dp = 4.0 * p_scale.max(0.0) + f64::MIN_POSITIVE;
        }
        // Velocity rate along the piece.
        let w = kc * nalgebra::Vector3::new(tau.x, tau.y, 1.0);
        let wn = w.z;
        let mut done = false;
        if !restituting {
            if wn > 0.0 && un + wn * dp >= 0.0 {
                // Compression ends inside this piece.
                dp = (-un / wn).max(0.0);
                w_comp += 0.5 * un * dp;
                restituting = true;
                w_target = e * e * (-w_comp);
                if w_target <= 0.0 {
                    done = true;
                }
            } else {
                w_comp += (un + 0.5 * wn * dp) * dp;
            }
        } else {
            // Normal work over the piece: un dp + wn dp^2 / 2.
            let need = w_target - w_rest;
            let gain = (un + 0.5 * wn * dp) * dp;
            if gain >= need {
                dp = solve_work(un, wn, need, dp);
                done = true;
            } else {
                w_rest += gain;
            }
        }
        jt += tau * dp;
        p += dp;
        if done {
            break;
        }
    }
    let jc = nalgebra::Vector3::new(jt.x, jt.y, p);
    let impulse = q * jc;
    let energy_change = uc0.dot(&jc) + 0.5 * jc.dot(&(kc * jc));
    Impact {
        impulse,
        normal_impulse: p,
        stuck,
        reversed,
        energy_change,
        pieces,
        fallback: false,
    }
}

/// Smallest dp in (0, dp_max] with `un dp + wn dp^2/2 = need` (need > 0).
fn solve_work(un: f64, wn: f64, need: f64, dp_max: f64) -> f64 {
    if need <= 0.0 {
        return 0.0;
    }
    if wn.abs() <= 1e-300 {
        return (need / un).min(dp_max);
    }
    // 0.5 wn x^2 + un x - need = 0; numerically stable root.
    let disc = (un * un + 2.0 * wn * need).max(0.0);
    let root = if un >= 0.0 {
        2.0 * need / (un + disc.sqrt())
    } else {
        (-un + disc.sqrt()) / wn
    };
    if root.is_finite() && root > 0.0 {
        root.min(dp_max)
    } else {
        dp_max
    }
}

/// One slipping piece: returns the tangential rate tau (|tau| <= mu) and the
/// piece length. Tries the exact slip-to-stop piece near the stop, else a
/// midpoint-direction piece limited by the turn of the slip direction.
fn slip_piece(
    ut: &Vector2<f64>,
    rho: f64,
    a: &Vector2<f64>,
    b: &Matrix2<f64>,
    b_inv: Option<&Matrix2<f64>>,
    mu: f64,
    small: bool,
) -> (Vector2<f64>, f64) {
    let s = ut / rho;
    let wt = a - mu * (b * s);
    let turn_rate = (s.x * wt.y - s.y * wt.x).abs() / rho;
    let d_turn = if turn_rate > 0.0 {
        MAX_SLIP_TURN / turn_rate
    } else {
        f64::INFINITY
    };
    let decel = -s.dot(&wt);
    let d_stop = if decel > 0.0 {
        rho / decel
    } else {
        f64::INFINITY
    };
    if d_stop.is_finite()
        && (d_stop <= 4.0 * d_turn || small)
        && let Some(bi) = b_inv
    {
        // Piece ending exactly at u_t = 0 with a saturated constant rate:
        // u_t + dp (a + B tau) = 0, |tau| = mu  =>  tau = -(c x + beta),
        // x = 1/dp, c = B^-1 u_t, beta = B^-1 a: |c x + beta|^2 = mu^2.
        let c = bi * ut;
        let beta = bi * a;
        let qa = c.dot(&c);
        let qb = 2.0 * c.dot(&beta);
        let qc = beta.dot(&beta) - mu * mu;
        let disc = qb * qb - 4.0 * qa * qc;
        if qa > 0.0 && disc >= 0.0 {
            let x = (-qb + disc.sqrt()) / (2.0 * qa);
            if x > 0.0 {
                let tau = -(c * x + beta);
                // Accept if the friction direction stays within STOP_TURN
                // of -s: its tangential work tau.u_t dp/2 is then negative
                // and the piece is short (it ends within ~4 turn limits).
                let min_cos = if small { 0.0 } else { mu * STOP_TURN.cos() };
                if -tau.dot(&s) >= min_cos {
                    return (tau, 1.0 / x);
                }
            }
        }
    }
    let mut dp = d_turn.min(0.5 * d_stop);
    if !dp.is_finite() {
        return (-mu * s, f64::INFINITY);
    }
    // Implicit midpoint direction: s_m = dir(u_t + dp/2 (a - mu B s_m)).
    for _ in 0..8 {
        let mut sm = s;
        for _ in 0..3 {
            let mid = ut + 0.5 * dp * (a - mu * (b * sm));
            let nm = mid.norm();
            if nm <= 0.0 {
                break;
            }
            sm = mid / nm;
        }
        let mid = ut + 0.5 * dp * (a - mu * (b * sm));
        if sm.dot(&mid) > 0.0 {
            return (-mu * sm, dp);
        }
        dp *= 0.5;
    }
    (-mu * s, dp)
}

/// Direction s* of resumed slip: `a - mu B s* = kappa s*`, kappa > 0 (the
/// tangential velocity then grows along a fixed ray). Fixed-point iteration
/// from `a`, with a scan of the unit circle as the fallback.
fn invariant_slip_direction(a: &Vector2<f64>, b: &Matrix2<f64>, mu: f64) -> Vector2<f64> {
    let residual = |s: &Vector2<f64>| {
        let w = a - mu * (b * s);
        (s.x * w.y - s.y * w.x, s.dot(&w))
    };
    let an = a.norm();
    if an > 0.0 {
        let mut s = a / an;
        for _ in 0..60 {
            let w = a - mu * (b * s);
            let wn = w.norm();
            if wn <= 0.0 {
                break;
            }
            let next = w / wn;
            if (next - s).norm() < 1e-14 {
                s = next;
                break;
            }
            s = next;
        }
        let (cross, dot) = residual(&s);
        if dot > 0.0 && cross.abs() <= 1e-10 * (an + mu * b.norm()) {
            return s;
        }
    }
    // Scan of the unit circle for sign changes of the cross residual, each
    // refined by bisection on the arc (no trigonometry: the scan directions
    // come from a rotation recurrence, the bisection from normalised chord
    // midpoints); the root with the largest kappa = s.w wins.
    const N_SCAN: usize = 64;
    let (sn, cs) = (std::f64::consts::TAU / N_SCAN as f64).sin_cos();
    let rotate = |v: &Vector2<f64>| Vector2::new(cs * v.x - sn * v.y, sn * v.x + cs * v.y);
    let mut best = Vector2::new(1.0, 0.0);
    let mut best_dot = f64::NEG_INFINITY;
    let mut s0 = Vector2::new(1.0, 0.0);
    let mut c0 = residual(&s0).0;
    for _ in 0..N_SCAN {
        let s1 = rotate(&s0).normalize();
        let c1 = residual(&s1).0;
        if c0 == 0.0 || c0.signum() != c1.signum() {
            let (mut lo, mut hi, mut clo) = (s0, s1, c0);
            for _ in 0..50 {
                let mid = (lo + hi).normalize();
                let cm = residual(&mid).0;
                if cm.signum() == clo.signum() {
                    lo = mid;
                    clo = cm;
                } else {
                    hi = mid;
                }
            }
            let root = (lo + hi).normalize();
            let dot = residual(&root).1;
            if dot > best_dot {
                best_dot = dot;
                best = root;
            }
        }
        s0 = s1;
        c0 = c1;
    }
    best
}

/// Frictionless impact with the energetic restitution (u_n linear in p, so
/// J = (1 + e) p_c n): the energy-safe fallback.
fn frictionless(k: &Matrix3<f64>, u0: &Vec3, n: &Vec3, law: &ImpactLaw, pieces: u32) -> Impact {
    let knn = n.dot(&(k * n));
    let pc = -u0.dot(n) / knn;
    let p = (1.0 + law.restitution) * pc;
    let impulse = n * p;
    Impact {
        impulse,
        normal_impulse: p,
        stuck: false,
        reversed: false,
        energy_change: u0.dot(&impulse) + 0.5 * impulse.dot(&(k * impulse)),
        pieces,
        fallback: true,
    }
}
