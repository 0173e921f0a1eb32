//! Particle-wall impacts: restitution and the stick-slide law of a sphere,
//! a tilted cylinder hitting on its rim, and no tunnelling at 20 m/s in a
//! thin box made of mesh-like polygon faces.

use cylflow::contacts::BodyShape;
use cylflow::contacts::walls::{WallPolygon, WallSet, WallSettings, support_arm};
use cylflow::state::{Cloud, ParticleClass, Quat, Vec3};
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;
use rand_xoshiro::Xoshiro256PlusPlus;

fn class(length: f64, diameter: f64) -> ParticleClass {
    ParticleClass {
        name: "p".into(),
        length,
        diameter,
        density: 1000.0,
        n_elements: 3,
    }
}

fn one(class: ParticleClass, pos: Vec3, vel: Vec3, q: Quat, omega: Vec3) -> Cloud {
    let mut c = Cloud {
        classes: vec![class],
        ..Default::default()
    };
    c.push(0, 0, pos, vel, q, omega);
    c
}

/// Floor z = 0, domain z > 0.
fn floor() -> WallSet {
    WallSet::from_planes([(Vec3::zeros(), -Vec3::z())])
}

/// A sphere hitting the floor obliquely: u_n' = -e u_n; it sticks iff
/// |u_t| <= 7/2 mu (1 + e) |u_n| (then u_t' = 0, v_t' = v_t - 2/7 u_t), else
/// slides with dv_t = -mu (1 + e) |u_n| t^ and the matching spin change.
#[test]
fn sphere_on_wall_restitution_and_stick_slide_threshold() {
    let (d, e, mu) = (2e-3, 0.8, 0.25);
    let r = 0.5 * d;
    let shape = BodyShape::of(&class(0.0, d));
    let un = 3.0;
    let thr = 3.5 * mu * (1.0 + e) * un;
    let settings = WallSettings {
        restitution: e,
        friction: mu,
    };
    for &f in &[0.3, 1.0 - 1e-6, 1.0 + 1e-6, 3.0] {
        let ut = thr * f;
        // Half the slip from translation along x, half from spin about y:
        // w x (-r z) = (-r w_y) x... choose w_y so that it adds +ut/2 along x.
        let vel = Vec3::new(0.5 * ut, 0.0, -un);
        let omega = Vec3::new(0.0, -0.5 * ut / r, 0.0);
        let mut c = one(
            class(0.0, d),
            Vec3::new(0.0, 0.0, r + 1e-4),
            vel,
            Quat::identity(),
            omega,
        );
        let mut walls = floor();
        let s = walls.run(&settings, &mut c, 1e-3);
        assert_eq!(s.hits, 1);
        let arm = -Vec3::z() * r;
        let u1 = c.vel[0] + c.omega[0].cross(&arm);
        // Exact linear impact path: round-off tolerances.
        assert!((c.vel[0].z - e * un).abs() < 1e-12, "v_z' = {}", c.vel[0].z);
        if f < 1.0 {
            assert_eq!(s.sticking, 1, "f = {f} must stick");
            assert!(u1.x.abs() < 1e-12 * ut, "u_t' = {}", u1.x);
            assert!((c.vel[0].x - (0.5 * ut - 2.0 / 7.0 * ut)).abs() < 1e-12 * ut);
        } else {
            assert_eq!(s.sticking, 0, "f = {f} must slide");
            let dv = -mu * (1.0 + e) * un;
            assert!((c.vel[0].x - (0.5 * ut + dv)).abs() < 1e-12 * ut);
            // Spin: dw = (r x J)/I with J_t = m dv along x, r = -R z.
            let m = shape.mass();
            let i = 1.0 / shape.inv_inertia_body.x;
            let dwy = (arm.cross(&Vec3::new(m * dv, 0.0, 0.0))).y / i;
            assert!((c.omega[0].y - (omega.y + dwy)).abs() < 1e-9 * omega.y.abs());
            // Sliding continues in the same direction, reduced by 7/2 mu (1+e) u_n.
            assert!((u1.x - (ut - thr)).abs() < 1e-9 * ut);
        }
    }
}

/// A tilted cylinder hitting the floor on its rim: frictionless, the
/// contact point's normal velocity reverses with factor e (u_n linear in
/// the normal impulse), momentum changes along the normal only, and the
/// angular momentum about the contact point is conserved; with friction the
/// energy does not increase.
#[test]
fn tilted_cylinder_rim_impact() {
    let cl = class(6e-3, 1e-3);
    let shape = BodyShape::of(&cl);
    let q = Quat::from_axis_angle(&Vec3::y_axis(), 0.7);
    let axis = q * Vec3::z();
    let arm = support_arm(&shape, &axis, &-Vec3::z());
    let z0 = -arm.z + 1e-5; // 10 um above the floor
    for &(e, mu) in &[(0.7, 0.0), (1.0, 0.0), (0.7, 0.4)] {
        let vel = Vec3::new(1.5, -0.4, -2.0);
        let omega = Vec3::new(30.0, -10.0, 5.0); // body frame
        let mut c = one(cl.clone(), Vec3::new(0.0, 0.0, z0), vel, q, omega);
        let m = shape.mass();
        let rot = q.to_rotation_matrix().into_inner();
        let ib = nalgebra::Matrix3::from_diagonal(&shape.inv_inertia_body.map(|x| 1.0 / x));
        let iw = rot * ib * rot.transpose();
        let energy = |c: &Cloud| {
            let w = c.q[0] * c.omega[0];
            0.5 * m * c.vel[0].norm_squared() + 0.5 * w.dot(&(iw * w))
        };
        // Impact within the drift: the particle moves 10 um in 5 us; the
        // orientation changes by |w| t ~ 2e-4 rad before contact.
        let dt = 1e-4;
        let mut walls = floor();
        let w_world = q * omega;
        let e0 = energy(&c);
        let s = walls.run(
            &WallSettings {
                restitution: e,
                friction: mu,
            },
            &mut c,
            dt,
        );
        assert_eq!(s.hits, 1);
        if mu == 0.0 {
            // Contact configuration at the impact: the returned impulse acts
            // there; reconstruct it from the momentum change.
            let j = (c.vel[0] - vel) * m;
            assert!(j.x.abs() < 1e-12 * j.z.abs() && j.y.abs() < 1e-12 * j.z.abs());
            // u_n' = -e u_n at the rim point of the impact orientation,
            // found from the sweep: recompute it like the wall code.
            let t_hit = 1e-5 / -(vel + w_world.cross(&arm)).z; // first-order estimate
            let rot_hit = nalgebra::Rotation3::new(w_world * t_hit);
            let arm_hit = support_arm(&shape, &(rot_hit * axis), &-Vec3::z());
            let un0 = (vel + w_world.cross(&arm_hit)).z;
            let w1 = (rot_hit.matrix() * rot) * c.omega[0];
            let w0 = (rot_hit.matrix() * rot) * omega;
            let un1 = (c.vel[0] + w1.cross(&arm_hit)).z;
            // The impact time is found by interpolation, the estimate here is
            // first order: the arm differs by ~|w| t |r| (t - t_est) ~ 1e-9 m,
            // so 1e-4 relative on u_n.
            assert!(
                (un1 + e * un0).abs() < 1e-4 * un0.abs(),
                "u_n' {un1} vs {}",
                -e * un0
            );
            // Angular momentum about the contact point (impact orientation).
            let iw_hit = rot_hit.matrix() * iw * rot_hit.matrix().transpose();
            let l0 = iw_hit * w0 - arm_hit.cross(&(m * vel));
            let l1 = iw_hit * w1 - arm_hit.cross(&(m * c.vel[0]));
            // Same 1e-4 from the reconstructed arm.
            assert!((l1 - l0).norm() < 1e-4 * l0.norm(), "{l0:?} vs {l1:?}");
            if e == 1.0 {
                assert!((energy(&c) - e0).abs() < 1e-9 * e0, "elastic impact energy");
            }
        }
        assert!(energy(&c) <= e0 * (1.0 + 1e-12), "energy increased");
    }
}

/// Axis-aligned box [0, a] x [0, b] x [0, h] as quadrilateral wall faces,
/// each side split into 2 x 2 quads (like mesh faces).
fn box_faces(a: f64, b: f64, h: f64) -> Vec<WallPolygon> {
    let size = Vec3::new(a, b, h);
    let mut faces = vec![];
    for k in 0..3 {
        let (i, j) = ((k + 1) % 3, (k + 2) % 3);
        for side in [0.0, 1.0] {
            let mut n = Vec3::zeros();
            n[k] = if side == 0.0 { -1.0 } else { 1.0 };
            for si in 0..2 {
                for sj in 0..2 {
                    let corner = |ui: f64, uj: f64| {
                        let mut p = Vec3::zeros();
                        p[k] = side * size[k];
                        p[i] = ui * size[i];
                        p[j] = uj * size[j];
                        p
                    };
                    let (u0, u1) = (si as f64 * 0.5, si as f64 * 0.5 + 0.5);
                    let (v0, v1) = (sj as f64 * 0.5, sj as f64 * 0.5 + 0.5);
                    let vertices = vec![
                        corner(u0, v0),
                        corner(u1, v0),
                        corner(u1, v1),
                        corner(u0, v1),
                    ];
                    let centre = vertices.iter().sum::<Vec3>() / 4.0;
                    faces.push(WallPolygon {
                        vertices,
                        centre,
                        normal_out: n,
                    });
                }
            }
        }
    }
    faces
}

/// 20 m/s cylinders and spheres in a 20 x 20 x 5 mm box, step 1e-4 s (2 mm
/// per step, 40% of the thickness): no centroid ever leaves the box and no
/// particle point goes beyond a wall by more than a small overlap.
#[test]
fn no_tunnelling_at_20_m_per_s_in_a_thin_box() {
    let (a, b, h) = (0.02, 0.02, 0.005);
    let mut walls = WallSet::from_faces(box_faces(a, b, h)).unwrap();
    assert_eq!(walls.len(), 24);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(8);
    let mut c = Cloud {
        classes: vec![class(3e-3, 0.5e-3), class(0.0, 1e-3)],
        ..Default::default()
    };
    for i in 0..400 {
        let dir = Vec3::new(
            rng.sample(StandardNormal),
            rng.sample(StandardNormal),
            rng.sample(StandardNormal),
        )
        .normalize();
        let q = Quat::from_quaternion(nalgebra::Quaternion::new(
            rng.sample(StandardNormal),
            rng.sample(StandardNormal),
            rng.sample(StandardNormal),
            rng.sample(StandardNormal),
        ));
        let cls = (i % 2) as u32;
        // Start well inside: cylinders lie nearly flat (axis tilted < 30 deg
        // from the plane) so that they fit the 5 mm gap.
        let q = if cls == 0 {
            let tilt = Quat::from_axis_angle(
                &Vec3::x_axis(),
                std::f64::consts::FRAC_PI_2 + rng.random_range(-0.5..0.5),
            );
            Quat::from_axis_angle(&Vec3::z_axis(), rng.random_range(0.0..6.3)) * tilt
        } else {
            q
        };
        let pos = Vec3::new(
            rng.random_range(0.004..a - 0.004),
            rng.random_range(0.004..b - 0.004),
            rng.random_range(0.0022..h - 0.0022),
        );
        c.push(i, cls, pos, dir * 20.0, q, Vec3::zeros());
    }
    let settings = WallSettings {
        restitution: 0.8,
        friction: 0.3,
    };
    let dt = 1e-4;
    let (mut hits, mut worst_pen, mut worst_rel) = (0, f64::NEG_INFINITY, f64::NEG_INFINITY);
    for step in 0..300 {
        let before = (c.pos[288], c.vel[288], c.omega[288], c.axis(288));
        hits += walls.run(&settings, &mut c, dt).hits;
        if std::env::var("DBG").is_ok() {
            println!(
                "{step}: {:?} -> v {:?} w {:?}",
                before, c.vel[288], c.omega[288]
            );
        }
        // Drift: centroid linear, orientation rotated about w (world).
        for i in 0..c.len() {
            let w = c.q[i] * c.omega[i];
            c.pos[i] += c.vel[i] * dt;
            c.q[i] = Quat::from_scaled_axis(w * dt) * c.q[i];
        }
        for i in 0..c.len() {
            let x = c.pos[i];
            assert!(
                x.x > 0.0 && x.x < a && x.y > 0.0 && x.y < b && x.z > 0.0 && x.z < h,
                "particle {i} left the box: {x:?}"
            );
            let shape = BodyShape::of(c.class_of(i));
            let axis = c.axis(i);
            for k in 0..3 {
                for (sgn, wall) in [(-1.0, 0.0), (1.0, [a, b, h][k])] {
                    let mut n = Vec3::zeros();
                    n[k] = sgn;
                    let p = x + support_arm(&shape, &axis, &n);
                    let pen = sgn * (p[k] - wall);
                    worst_pen = worst_pen.max(pen);
                    worst_rel = worst_rel.max(pen / shape.radius);
                }
            }
        }
    }
    // worst_pen < 0 means every particle kept a gap to every wall.
    println!("{hits} wall hits; worst penetration {worst_pen:e} m ({worst_rel:.3} radii)");
    assert!(hits > 1000, "the particles must hit the walls");
    // Overlap only from the rotation between sweep samples and from the
    // linear interpolation of the impact time (the drift rotation is the one
    // the sweep assumes, so it is second order): bound it by 5% of a radius.
    assert!(worst_rel < 0.05, "penetration {worst_rel} radii");
}

/// A cylinder dropped into the corner of a box of mesh faces (floor meets a
/// side wall), its lower end across the side wall's plane (as an impact
/// or an injection can leave it): its floor contact point is then beyond
/// the floor polygon it stands on, and it must still bounce off the floor,
/// not fall through. Checked: the centroid never goes below the floor, and
/// after 0.3 s of bouncing (e = 0.3) it is still more than half a radius
/// above it. (Lying flat across the side wall it settles 0.13 mm = 0.13 r
/// too low: a resting contact that the impulse scheme lets sink, recorded
/// in issue #3 as open; this test is about not falling through.)
#[test]
fn cylinder_in_a_corner_does_not_fall_through_the_floor() {
    let mesh = cylflow::mesh::Mesh::box_mesh([4, 4, 4], [0.0, 0.0, 0.0], [0.04, 0.04, 0.04])
        .expect("box mesh");
    let mut walls = WallSet::from_faces(mesh.wall_faces().map(|f| WallPolygon {
        vertices: f.vertices().collect(),
        centre: f.centre,
        normal_out: f.normal,
    }))
    .expect("walls");
    let c = class(0.01, 0.002);
    let r = 0.001;
    // Axis tilted 20 degrees down towards +x: the lowest rim point (the
    // first to touch the floor) is at the +x end, beyond the wall x = 0.04.
    let a = Vec3::new(20f64.to_radians().cos(), 0.0, -20f64.to_radians().sin());
    let q = Quat::rotation_between(&Vec3::z(), &a).expect("rotation");
    let mut cloud = one(
        c,
        Vec3::new(0.0355, 0.02, 0.003),
        Vec3::zeros(),
        q,
        Vec3::zeros(),
    );
    let settings = WallSettings {
        restitution: 0.3,
        friction: 0.3,
    };
    let (dt, g) = (1e-4, Vec3::new(0.0, 0.0, -9.81));
    for _ in 0..3000 {
        cloud.vel[0] += g * dt;
        walls.run(&settings, &mut cloud, dt);
        cloud.pos[0] += cloud.vel[0] * dt;
        let w = cloud.omega_world(0);
        cloud.q[0] = Quat::from_scaled_axis(w * dt) * cloud.q[0];
        assert!(
            cloud.pos[0].z > 0.0,
            "fell through the floor: {:?}",
            cloud.pos[0]
        );
    }
    assert!(
        cloud.pos[0].z > 0.5 * r,
        "centroid {:?} below half a radius above the floor, axis {:?}",
        cloud.pos[0],
        cloud.axis(0)
    );
}
