//! The impulse law: conservation, the sphere stick-slide threshold, energy
//! never increasing over random bodies, and the contact sampling geometry.

use cylflow::contacts::BodyShape;
use cylflow::contacts::geometry::{
    Capsule, axis_gap, cross_section, excluded_surface_area, mean_cross_section,
    sample_sphere_contact, sample_surface_contact,
};
use cylflow::contacts::impulse::{
    ContactBody, ImpactLaw, collision_matrix, resolve, resolve_spheres,
};
use cylflow::state::{ParticleClass, Quat, Vec3};
use nalgebra::Matrix3;
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;
use rand_xoshiro::Xoshiro256PlusPlus;

struct Body {
    m: f64,
    inertia_body: Vec3,
    rot: Matrix3<f64>,
    v: Vec3,
    w: Vec3, // world frame
    arm: Vec3,
}

impl Body {
    fn contact(&self) -> ContactBody {
        ContactBody {
            inv_mass: 1.0 / self.m,
            inv_inertia: ContactBody::world_inv_inertia(
                &self.rot,
                &self.inertia_body.map(|i| 1.0 / i),
            ),
            arm: self.arm,
        }
    }
    fn inertia_world(&self) -> Matrix3<f64> {
        self.rot * Matrix3::from_diagonal(&self.inertia_body) * self.rot.transpose()
    }
    fn energy(&self) -> f64 {
        0.5 * self.m * self.v.norm_squared() + 0.5 * self.w.dot(&(self.inertia_world() * self.w))
    }
    /// Angular momentum about the contact point (centroid at -arm from it).
    fn ang_mom_contact(&self) -> Vec3 {
        self.inertia_world() * self.w + (-self.arm).cross(&(self.m * self.v))
    }
    fn point_vel(&self) -> Vec3 {
        self.v + self.w.cross(&self.arm)
    }
    fn apply(&mut self, j: &Vec3) {
        self.v += j / self.m;
        let dw = self.inertia_world().try_inverse().unwrap() * self.arm.cross(j);
        self.w += dw;
    }
}

fn normal3(rng: &mut Xoshiro256PlusPlus) -> Vec3 {
    Vec3::new(
        rng.sample(StandardNormal),
        rng.sample(StandardNormal),
        rng.sample(StandardNormal),
    )
}

fn random_body(rng: &mut Xoshiro256PlusPlus) -> Body {
    let m = 10f64.powf(rng.random_range(-2.0..2.0));
    // Inertia of a random box a x b x c (physically admissible tensor).
    let (a, b, c): (f64, f64, f64) = (
        rng.random_range(0.05..2.0),
        rng.random_range(0.05..2.0),
        rng.random_range(0.05..2.0),
    );
    let ib = Vec3::new(b * b + c * c, a * a + c * c, a * a + b * b) * (m / 12.0);
    let q = Quat::from_quaternion(nalgebra::Quaternion::new(
        rng.sample(StandardNormal),
        rng.sample(StandardNormal),
        rng.sample(StandardNormal),
        rng.sample(StandardNormal),
    ));
    Body {
        m,
        inertia_body: ib,
        rot: q.to_rotation_matrix().into_inner(),
        v: normal3(rng),
        w: normal3(rng) * 2.0,
        arm: normal3(rng) * rng.random_range(0.0..1.0),
    }
}

fn sphere(m: f64, r: f64, v: Vec3, w: Vec3, arm: Vec3) -> Body {
    Body {
        m,
        inertia_body: Vec3::repeat(0.4 * m * r * r),
        rot: Matrix3::identity(),
        v,
        w,
        arm,
    }
}

/// Collide b1, b2 at normal n (2 -> 1); returns the impact.
fn collide(b1: &mut Body, b2: &mut Body, n: &Vec3, law: &ImpactLaw) -> cylflow::contacts::Impact {
    let k = collision_matrix(&b1.contact(), &b2.contact());
    let u = b1.point_vel() - b2.point_vel();
    let imp = resolve(&k, &u, n, law);
    b1.apply(&imp.impulse);
    b2.apply(&(-imp.impulse));
    imp
}

#[test]
fn random_impacts_conserve_momentum_and_never_gain_energy() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
    let (mut worst_gain, mut worst_p, mut worst_l) = (f64::NEG_INFINITY, 0.0_f64, 0.0_f64);
    let (mut n_stuck, mut n_rev, mut n_fallback, mut max_pieces) = (0, 0, 0, 0);
    let mut sum_pieces = 0u64;
    let mut n_over_100 = 0;
    let n_cases = 100_000;
    for _ in 0..n_cases {
        let mut b1 = random_body(&mut rng);
        let mut b2 = random_body(&mut rng);
        let mut n = normal3(&mut rng).normalize();
        let u = b1.point_vel() - b2.point_vel();
        if u.dot(&n) > 0.0 {
            n = -n;
        }
        let law = ImpactLaw {
            restitution: rng.random_range(0.0..=1.0),
            friction: rng.random_range(0.0..1.5),
        };
        let e0 = b1.energy() + b2.energy();
        let p0 = b1.m * b1.v + b2.m * b2.v;
        let l0 = b1.ang_mom_contact() + b2.ang_mom_contact();
        let pscale = b1.m * b1.v.norm() + b2.m * b2.v.norm();
        let lscale = l0.norm() + b1.ang_mom_contact().norm() + b2.ang_mom_contact().norm();
        let imp = collide(&mut b1, &mut b2, &n, &law);
        let e1 = b1.energy() + b2.energy();
        worst_gain = worst_gain.max((e1 - e0) / e0);
        worst_p = worst_p.max((b1.m * b1.v + b2.m * b2.v - p0).norm() / pscale);
        worst_l = worst_l.max((b1.ang_mom_contact() + b2.ang_mom_contact() - l0).norm() / lscale);
        // The separation condition: the contact does not approach any more.
        let un = (b1.point_vel() - b2.point_vel()).dot(&n);
        assert!(un >= -1e-9 * u.norm(), "still approaching: u_n = {un}");
        n_stuck += imp.stuck as usize;
        n_rev += imp.reversed as usize;
        n_fallback += imp.fallback as usize;
        max_pieces = max_pieces.max(imp.pieces);
        sum_pieces += imp.pieces as u64;
        n_over_100 += (imp.pieces > 100) as usize;
    }
    println!(
        "worst relative energy gain {worst_gain:e}, momentum error {worst_p:e}, \
         angular momentum error {worst_l:e}; stuck {n_stuck}, reversed {n_rev}, \
         fallbacks {n_fallback}, pieces: max {max_pieces}, mean {}, over 100 in {n_over_100} cases",
        sum_pieces as f64 / n_cases as f64
    );
    // Round-off: the energy is a sum of O(1) terms with masses spread over
    // 1e4 and inertias from a 3x3 inverse; 1e-10 relative is ~1e6 ulps of
    // headroom, far below any modelling gain (a Newton-restitution law gains
    // percents in such cases).
    assert!(worst_gain <= 1e-10, "energy gain {worst_gain:e}");
    // J and -J applied: momentum is conserved to round-off of the velocities.
    assert!(worst_p <= 1e-12, "momentum error {worst_p:e}");
    // About the contact point the impulse has no moment (inverse inertias
    // through a 3x3 inverse in the test: 1e-9 relative).
    assert!(worst_l <= 1e-9, "angular momentum error {worst_l:e}");
    // The path must converge without the frictionless fallback.
    assert_eq!(n_fallback, 0);
    assert!(
        n_stuck > 0 && n_rev > 0,
        "both stick and slip reversal must occur"
    );
}

#[test]
fn elastic_frictionless_impacts_conserve_energy() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
    let mut worst = 0.0_f64;
    for _ in 0..10_000 {
        let mut b1 = random_body(&mut rng);
        let mut b2 = random_body(&mut rng);
        let mut n = normal3(&mut rng).normalize();
        if (b1.point_vel() - b2.point_vel()).dot(&n) > 0.0 {
            n = -n;
        }
        let law = ImpactLaw {
            restitution: 1.0,
            friction: 0.0,
        };
        let e0 = b1.energy() + b2.energy();
        collide(&mut b1, &mut b2, &n, &law);
        worst = worst.max(((b1.energy() + b2.energy()) - e0).abs() / e0);
    }
    println!("e = 1, mu = 0: worst relative energy change {worst:e}");
    // Round-off only (same headroom argument as above).
    assert!(worst <= 1e-10, "{worst:e}");
}

/// Two equal spheres: stick iff |u_t| <= 7/2 mu (1 + e) |u_n|; the normal
/// contact velocity reverses with factor e; after sticking the tangential
/// contact velocity is zero, after sliding it keeps its direction with
/// |u_t'| = |u_t| - 7/2 mu (1 + e) |u_n|.
#[test]
fn equal_spheres_stick_slide_threshold() {
    let (m, r) = (2.0, 0.3);
    for &(e, mu) in &[(0.9, 0.3), (0.5, 0.1), (0.0, 0.8), (1.0, 0.25)] {
        let un: f64 = -1.3;
        let thr = 3.5 * mu * (1.0 + e) * un.abs();
        for &f in &[0.5, 1.0 - 1e-6, 1.0 + 1e-6, 2.0] {
            let n = Vec3::new(0.3, -0.4, 0.5).normalize();
            let t = n.cross(&Vec3::x()).normalize();
            let ut = thr * f;
            // Split the tangential velocity between translation and spin.
            let mut b1 = sphere(m, r, n * un + t * (0.5 * ut), Vec3::zeros(), -n * r);
            let spin = n.cross(&t) * (0.5 * ut / r); // w x (-r n) = 0.5 ut t
            let mut b2 = sphere(m, r, Vec3::zeros(), -spin, n * r);
            let u0 = b1.point_vel() - b2.point_vel();
            assert!((u0 - (n * un + t * ut)).norm() < 1e-12);
            let imp = collide(
                &mut b1,
                &mut b2,
                &n,
                &ImpactLaw {
                    restitution: e,
                    friction: mu,
                },
            );
            let u1 = b1.point_vel() - b2.point_vel();
            let un1 = u1.dot(&n);
            let ut1 = u1 - n * un1;
            // Exact relations (linear impact path): round-off tolerance.
            assert!(
                (un1 + e * un).abs() < 1e-12,
                "u_n' = {un1}, expected {}",
                -e * un
            );
            if f <= 1.0 - 1e-6 {
                assert!(imp.stuck, "f = {f}: should stick");
                assert!(ut1.norm() < 1e-12 * thr, "u_t' = {}", ut1.norm());
            } else {
                assert!(!imp.stuck, "f = {f}: should slide");
                let expect = ut - thr;
                assert!(
                    (ut1.dot(&t) - expect).abs() < 1e-12 * thr,
                    "u_t' = {:?}",
                    ut1
                );
            }
        }
    }
}

/// Two spheres' closed form (`resolve_spheres`, with the collision stage's
/// coefficients `BodyShape::sphere_pair`) against Routh's path (`resolve`,
/// with the collision matrix of the pair's arms and world inertias) for
/// the same pair: 2000 random pairs of unequal spheres (radii 0.1-1,
/// densities 100-10000, rotated: their world inertia is isotropic whatever
/// the rotation), random approach and slip, e in [0, 1], mu in [0, 1.5]. The impulses agree within 1e-12 of their size (the path
/// integrates a K whose slip direction does not turn, so its pieces are
/// exact; what is left is the rounding of its contact frame), and the two
/// agree on sticking except within 1e-9 of the threshold, where rounding
/// may decide either way. Also the energy: never gained (1e-12 of the
/// impact's kinetic energy scale).
#[test]
fn sphere_closed_form_is_the_path_of_two_spheres() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(77);
    let (mut stuck, mut slid) = (0, 0);
    for _ in 0..2000 {
        // Two sphere classes as the collision stage sees them (BodyShape),
        // densities 0.1-10 times 1000 kg/m3.
        let mut shape = || {
            let class = ParticleClass {
                name: "bead".into(),
                length: 0.0,
                diameter: rng.random_range(0.2..2.0),
                density: 1000.0 * 10f64.powf(rng.random_range(-1.0..1.0)),
                n_elements: 1,
            };
            BodyShape::of(&class)
        };
        let (s1, s2) = (shape(), shape());
        let (m1, m2) = (s1.mass(), s2.mass());
        let (r1, r2) = (s1.radius, s2.radius);
        let n = normal3(&mut rng).normalize();
        let rot = |rng: &mut Xoshiro256PlusPlus| {
            Quat::from_scaled_axis(normal3(rng) * rng.random_range(0.0..3.0))
                .to_rotation_matrix()
                .into_inner()
        };
        let mut b1 = sphere(m1, r1, Vec3::zeros(), Vec3::zeros(), -n * r1);
        let mut b2 = sphere(m2, r2, Vec3::zeros(), Vec3::zeros(), n * r2);
        (b1.rot, b2.rot) = (rot(&mut rng), rot(&mut rng));
        let un = -rng.random_range(0.01..3.0);
        let t = normal3(&mut rng);
        let t = (t - n * n.dot(&t)).normalize();
        let u = n * un + t * rng.random_range(0.0..6.0);
        let law = ImpactLaw {
            restitution: rng.random_range(0.0..1.0),
            friction: rng.random_range(0.0..1.5),
        };
        let k = collision_matrix(&b1.contact(), &b2.contact());
        let path = resolve(&k, &u, &n, &law);
        // The collision stage's coefficients of the pair.
        let (a, b) = s1.sphere_pair(&s2);
        let closed = resolve_spheres(a, b, &u, &n, &law);
        let scale = path.impulse.norm();
        assert!(
            (closed.impulse - path.impulse).norm() <= 1e-12 * scale,
            "{:?} against {:?}",
            closed.impulse,
            path.impulse
        );
        let slip = (u - n * un).norm();
        let threshold = law.friction * (a + b) * (1.0 + law.restitution) * -un / a;
        if (slip - threshold).abs() > 1e-9 * threshold {
            assert_eq!(closed.stuck, path.stuck, "slip {slip} against {threshold}");
            if closed.stuck { stuck += 1 } else { slid += 1 }
        }
        let energy_scale = 0.5 * u.norm_squared() / a;
        assert!(closed.energy_change <= 1e-12 * energy_scale);
    }
    // Both regimes were exercised.
    assert!(stuck > 200 && slid > 200, "{stuck} stuck, {slid} slid");
}

/// Orientation-averaged cross-section of capsules equals the mean
/// cross-section of convex bodies (S1+S2)/4 + M1 M2/(8 pi).
#[test]
fn cross_section_averages_to_convex_body_formula() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
    let (h1, r1, h2, r2) = (2.0, 0.25, 0.7, 0.4);
    let n = 200_000;
    let mut sum = 0.0;
    let mut sum2 = 0.0;
    for _ in 0..n {
        let c1 = Capsule {
            centre: Vec3::zeros(),
            axis: normal3(&mut rng).normalize(),
            half_len: h1,
            radius: r1,
        };
        let c2 = Capsule {
            centre: Vec3::zeros(),
            axis: normal3(&mut rng).normalize(),
            half_len: h2,
            radius: r2,
        };
        let s = cross_section(&c1, &c2, &normal3(&mut rng).normalize());
        sum += s;
        sum2 += s * s;
    }
    let mean = sum / n as f64;
    let sd = ((sum2 / n as f64 - mean * mean) / n as f64).sqrt();
    let exact = mean_cross_section(h1, r1, h2, r2);
    println!("mean cross-section MC {mean} +- {sd}, formula {exact}");
    // 4 standard errors of the Monte Carlo mean.
    assert!(
        (mean - exact).abs() < 4.0 * sd,
        "{mean} vs {exact} (sd {sd})"
    );
    // Spheres: pi (R1 + R2)^2 exactly.
    let s = Capsule {
        centre: Vec3::zeros(),
        axis: Vec3::z(),
        half_len: 0.0,
        radius: r1,
    };
    let t = Capsule { radius: r2, ..s };
    let exact = std::f64::consts::PI * (r1 + r2).powi(2);
    assert!((cross_section(&s, &t, &Vec3::x()) - exact).abs() < 1e-14);
    assert!((mean_cross_section(0.0, r1, 0.0, r2) - exact).abs() < 1e-14);
}

/// Uniform samples of the excluded surface: every sample is a touching
/// configuration (axis distance R1 + R2, normal along the closest-point
/// vector), and the flux identity holds: S <max(0, -g^.n)> equals the
/// projected cross-section sigma(g^) (so the thinned samples give the
/// orientation-resolved collision rate). For spheres the thinned normals
/// have <-n.g^> = 2/3 (impact parameter uniform on the disc).
#[test]
fn surface_samples_touch_and_reproduce_cross_section() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
    for case in 0..6 {
        let (h1, h2) = match case {
            0 => (0.0, 0.0),
            1 => (0.0, 0.9),
            _ => (1.5, 0.9),
        };
        let c1 = Capsule {
            centre: Vec3::zeros(),
            axis: normal3(&mut rng).normalize(),
            half_len: h1,
            radius: 0.2,
        };
        let mut c2 = Capsule {
            axis: normal3(&mut rng).normalize(),
            half_len: h2,
            radius: 0.3,
            ..c1
        };
        if case == 5 {
            c2.axis = c1.axis; // parallel axes: the degenerate parallelogram
        }
        let gh = normal3(&mut rng).normalize();
        let area = excluded_surface_area(&c1, &c2);
        let n = 200_000;
        let (mut sum, mut sum2, mut cos_sum, mut cos_w) = (0.0, 0.0, 0.0, 0.0);
        for i in 0..n {
            let mut u = || rng.random::<f64>();
            let c = sample_surface_contact(&c1, &c2, &mut u);
            let x1 = c.arm2 - c.arm1;
            let (d1, d2) = (c1.axis * c1.half_len, c2.axis * c2.half_len);
            if i < 300 {
                // Independent brute-force distance (ternary searches, 1e-9).
                let d = seg_dist(&x1, &d1, &d2);
                assert!((d - 0.5).abs() < 1e-9, "case {case}: gap {d}");
            }
            let gap = axis_gap(&x1, &d1, &d2);
            assert!(
                (gap.norm() - 0.5).abs() < 1e-12,
                "case {case}: {}",
                gap.norm()
            );
            assert!((gap / gap.norm() - c.normal).norm() < 1e-9, "normal");
            let f = (-gh.dot(&c.normal)).max(0.0);
            sum += f;
            sum2 += f * f;
            cos_sum += f * f;
            cos_w += f;
        }
        let mean = sum / n as f64;
        let se = ((sum2 / n as f64 - mean * mean) / n as f64).sqrt();
        let sigma = cross_section(&c1, &c2, &gh);
        println!(
            "case {case}: S <max(0,-g.n)> = {:.5} +- {:.5}, sigma = {sigma:.5}",
            area * mean,
            area * se
        );
        // 4 standard errors of the Monte Carlo mean.
        assert!((area * mean - sigma).abs() < 4.0 * area * se, "case {case}");
        if case == 0 {
            // Weighted by the approach rate: <cos> = 2/3; standard error
            // ~1e-3 at 2e5 samples, the band 0.005 is ~5 of them.
            let mean_cos = cos_sum / cos_w;
            assert!((mean_cos - 2.0 / 3.0).abs() < 0.005, "{mean_cos}");
        }
    }
}

/// Two spheres' contacts drawn from their kernel directly (what the pairing
/// uses for sphere pairs): the normal is a unit vector, the arms are the
/// radii along it, every contact approaches, and the normals follow the
/// hard-sphere impact distribution, the impact parameter uniform on the
/// disc: mu = -g^.n has mu^2 uniform on [0, 1], so <mu> = 2/3 and
/// P(mu < 1/2) = 1/4, and the mean normal is -2/3 g^ (no transverse bias),
/// the same as the thinned surface samples above.
#[test]
fn sphere_contacts_follow_the_hard_sphere_impact_distribution() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
    let (r1, r2) = (0.2, 0.3);
    for _ in 0..4 {
        let g = normal3(&mut rng) * 3.0;
        let gh = g.normalize();
        let n = 1_000_000;
        let (mut mu_sum, mut below_half) = (0.0, 0usize);
        let mut normal_sum = Vec3::zeros();
        for _ in 0..n {
            let mut u = || rng.random::<f64>();
            let c = sample_sphere_contact(r1, r2, &g, &mut u);
            assert!((c.normal.norm() - 1.0).abs() < 1e-12, "{}", c.normal.norm());
            assert!((c.arm1 + c.normal * r1).norm() < 1e-15, "arm1 {:?}", c.arm1);
            assert!((c.arm2 - c.normal * r2).norm() < 1e-15, "arm2 {:?}", c.arm2);
            let mu = -gh.dot(&c.normal);
            assert!(mu >= 0.0, "a receding contact: mu {mu}");
            mu_sum += mu;
            below_half += usize::from(mu < 0.5);
            normal_sum += c.normal;
        }
        let nf = n as f64;
        let mean_mu = mu_sum / nf;
        let frac = below_half as f64 / nf;
        let transverse = (normal_sum / nf + gh * mean_mu).norm();
        println!(
            "sphere contacts: <mu> {mean_mu:.5}, P(mu < 1/2) {frac:.5}, transverse {transverse:.2e}"
        );
        // Standard errors at 1e6 samples: <mu> sqrt(1/18 / n) = 2.4e-4, the
        // fraction sqrt(0.25 * 0.75 / n) = 4.3e-4, each transverse
        // component sqrt(<(1 - mu^2) cos^2 phi> / n) = 5e-4: the bands are 5
        // of them (the transverse mean's length exceeds 5 sigma with
        // probability exp(-12.5)).
        assert!((mean_mu - 2.0 / 3.0).abs() < 1.2e-3, "<mu> {mean_mu}");
        assert!((frac - 0.25).abs() < 2.2e-3, "P(mu < 1/2) {frac}");
        assert!(transverse < 2.5e-3, "transverse {transverse}");
    }
}

/// Distance between segments x + s d1 and t d2, s, t in [-1, 1] (brute
/// force over a fine grid refined by ternary search: independent of the
/// library's closest-point routine).
fn seg_dist(x: &Vec3, d1: &Vec3, d2: &Vec3) -> f64 {
    let f = |s: f64, t: f64| (x + d1 * s - d2 * t).norm();
    // For fixed s the distance is convex in t: ternary search nested.
    let best_t = |s: f64| {
        let (mut a, mut b) = (-1.0, 1.0);
        for _ in 0..100 {
            let m1 = a + (b - a) / 3.0;
            let m2 = b - (b - a) / 3.0;
            if f(s, m1) < f(s, m2) { b = m2 } else { a = m1 }
        }
        f(s, 0.5 * (a + b))
    };
    let (mut a, mut b) = (-1.0, 1.0);
    for _ in 0..100 {
        let m1 = a + (b - a) / 3.0;
        let m2 = b - (b - a) / 3.0;
        if best_t(m1) < best_t(m2) {
            b = m2
        } else {
            a = m1
        }
    }
    best_t(0.5 * (a + b))
}
