//! The force stage's fast kernel (elements in lanes, gathered in pairs,
//! one-element particles side by side) against its plain statement,
//! `cylflow::physics::reference::particle_forces`, bit for bit: the force,
//! torque and linearisation of every particle, and the force and drag
//! coefficients of every element, for every drag law and each option
//! (anisotropic or isotropic element drag, pressure gradient, buoyancy,
//! rotational resistance, pitching torque), on random particles of 1 to 9
//! elements (spheres, stubs, stalks) in random gas. Bit for bit, because
//! the kernel is meant to be the same arithmetic in another order of
//! evaluation across elements, not an approximation of it.

use cylflow::physics::drag::{ClassConstants, DragModelName};
use cylflow::physics::pitching_torque::PitchingTorqueModel;
use cylflow::physics::reference::particle_forces;
use cylflow::physics::{ElementDrag, ForceSettings, ForceWorkspace, GasSample, compute_forces};
use cylflow::state::{Cloud, ParticleClass, Quat, Vec3};

/// A small deterministic generator (splitmix64), so that the scene is the
/// same on every run.
struct Rand(u64);

impl Rand {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
    fn vec(&mut self, s: f64) -> Vec3 {
        Vec3::new(self.range(-s, s), self.range(-s, s), self.range(-s, s))
    }
}

fn scene(r: &mut Rand) -> (Cloud, Vec<GasSample>) {
    let class = |name: &str, length: f64, diameter: f64, n_elements: usize| ParticleClass {
        name: name.into(),
        length,
        diameter,
        density: 600.0,
        n_elements,
    };
    let mut cloud = Cloud {
        classes: vec![
            class("sphere", 0.0, 2.5e-3, 1),
            class("stub", 3e-3, 2e-3, 1),
            class("stalk", 8e-3, 2e-3, 4),
            class("rod3", 6e-3, 1e-3, 3),
            class("rod9", 20e-3, 2e-3, 9),
        ],
        ..Default::default()
    };
    // The classes interleaved, then runs of one-element particles (24
    // spheres, 12 stubs), which the kernel takes several at a time.
    let classes = (0..60u32).map(|k| k % 5).chain([0; 24]).chain([1; 12]);
    for (id, class) in classes.enumerate() {
        let q = Quat::from_scaled_axis(r.vec(3.0));
        cloud.push(id as u64, class, r.vec(0.05), r.vec(2.0), q, r.vec(200.0));
    }
    let n = cloud.n_elements_total();
    // A quarter of the elements in dense gas (Gidaspow's Ergun branch), in
    // runs of 8 so that whole groups of lanes are dense (the kernel takes a
    // group side by side when all its lanes are in one branch), and single
    // ones (groups that mix the branches).
    let mut dense = false;
    let gas = (0..n)
        .map(|e| {
            let mut g =
                GasSample::at_rest(r.range(0.8, 1.4), r.range(1.2e-5, 2.4e-5), Vec3::zeros());
            g.u = r.vec(6.0);
            if e % 8 == 0 {
                dense = r.next() < 0.2;
            }
            g.alpha = if dense || r.next() < 0.05 {
                r.range(0.4, 0.8)
            } else {
                r.range(0.8, 1.0)
            };
            g.grad_p = r.vec(50.0);
            g
        })
        .collect();
    (cloud, gas)
}

#[test]
fn the_kernel_is_the_reference_bit_for_bit() {
    let mut r = Rand(2026);
    let gravity = Vec3::new(0.0, 0.0, -9.81);
    let bits = |v: &Vec3| [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()];
    let mut checked = 0;
    for &drag_model in DragModelName::ALL {
        for element_drag in [ElementDrag::Anisotropic, ElementDrag::Isotropic] {
            for (pressure_gradient, buoyancy) in [(true, false), (false, true), (false, false)] {
                for rotational_resistance in [true, false] {
                    for pitching_torque in
                        [PitchingTorqueModel::None, PitchingTorqueModel::Zastawny]
                    {
                        let settings = ForceSettings {
                            drag_model,
                            element_drag,
                            pressure_gradient,
                            buoyancy,
                            rotational_resistance,
                            pitching_torque,
                        };
                        let (mut cloud, gas) = scene(&mut r);
                        let mut ws = ForceWorkspace::new();
                        compute_forces(&mut cloud, &gas, &settings, gravity, &mut ws)
                            .unwrap_or_else(|e| panic!("{settings:?}: {e}"));
                        let gas_ref: &[GasSample] = &gas;
                        for i in 0..cloud.len() {
                            let cc = ClassConstants::new(cloud.class_of(i));
                            let want =
                                particle_forces(&cloud, i, &gas_ref, &cc, &settings, gravity)
                                    .unwrap_or_else(|e| panic!("{settings:?}: {e}"));
                            let what =
                                format!("{settings:?}, particle {i} ({})", cloud.class_of(i).name);
                            assert_eq!(bits(&cloud.force[i]), bits(&want.force), "force, {what}");
                            assert_eq!(
                                bits(&cloud.torque[i]),
                                bits(&want.torque),
                                "torque, {what}"
                            );
                            let l = ws.lin[i];
                            let lin = |l: &cylflow::physics::Linearisation| {
                                [l.trans_par, l.trans_perp, l.rot_transverse, l.rot_axial]
                                    .map(f64::to_bits)
                            };
                            assert_eq!(lin(&l), lin(&want.lin), "linearisation, {what}");
                            for (j, e) in cloud.elements(i).enumerate() {
                                assert_eq!(
                                    bits(&cloud.elem_force[e]),
                                    bits(&want.elem_force[j]),
                                    "element {j} force, {what}"
                                );
                                let b = ws.elem_beta[e];
                                let w = want.elem_beta[j];
                                assert_eq!(
                                    [b.par, b.perp, b.eff].map(f64::to_bits),
                                    [w.par, w.perp, w.eff].map(f64::to_bits),
                                    "element {j} drag coefficients, {what}"
                                );
                                assert_eq!(
                                    bits(&b.drag),
                                    bits(&w.drag),
                                    "element {j} drag, {what}"
                                );
                            }
                            checked += 1;
                        }
                    }
                }
            }
        }
    }
    // Every drag law x 2 x 3 x 2 x 2 option sets x 96 particles.
    assert_eq!(checked, DragModelName::ALL.len() * 24 * 96);
}
