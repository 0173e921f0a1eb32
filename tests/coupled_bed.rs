//! Coupled bed tests (issue #4): `cylflow run` with the real cylflowFoam on
//! a 20 mm x 20 mm x 80 mm column (`tests/cases/bed_box`, 4 mm cells), checked
//! against the textbook bed laws:
//!
//! - packed bed below minimum fluidization: Ergun (1952),
//!   `dp/L = 150 mu U (1-eps)^2 / (eps^3 (Phi d_v)^2) + 1.75 rho U^2 (1-eps) / (eps^3 Phi d_v)`.
//!
//! - fluidized plateau: at twice the minimum fluidization velocity the
//!   time-averaged pressure drop equals the buoyant bed weight over the
//!   cross-section, `dp = N V_p (rho_p - rho_g) g / A`;
//! - minimum fluidization velocity from a velocity ramp against Wen & Yu
//!   (1966): `Re_mf = sqrt(33.7^2 + 0.0408 Ar) - 33.7`.
//!
//! # The free beds
//!
//! 12000 spheres (d = 1 mm, 1000 kg/m3: Geldart B, Wen-Yu U_mf = 0.262 m/s,
//! terminal velocity about 4 m/s) rest on a particle-only distributor plate
//! (`plates`, at z = 8 mm: two gas-only cell layers under the bed, so the
//! written inlet pressure is the plenum pressure and the bed does not touch
//! the inlet face, whose `fixedFluxPressure` sets snGrad p = 0 and would
//! halve the Gauss pressure gradient of a bed's first layer). They carry the
//! Harris-Crighton solids stress (`solidsStress`, P_s 5 Pa, beta 3,
//! theta_cp 0.62, eps 0.05): the stochastic Nanbu pairing has no enduring
//! contacts, and without the stress the bed collapses into one overlapping
//! layer. The outlet is a screen for the particles (`wallPatches
//! (outlet)`). Measured sensitivities at 2 U_mf (dp / weight, 0.2-0.6 s):
//! P_s 1 Pa 0.82 (the bed compacts onto the plate), 3 Pa 0.93, 5 Pa 0.97,
//! 20 Pa 0.87, 100 Pa 0.60 (the stress, not the gas, then holds the bed on
//! the plate): what the plate carries is the particle pressure at its face.
//! The solver side that makes the plateau come out (issue #4, in
//! cylflowFoam's pEqn.H): the cell velocity from the face fluxes
//! (`cellVelocity flux;` in the case's couplingProperties; the default
//! momentum form gave alpha U_z = 0.19 m/s in the bottom layer against 0.52,
//! and 0.93 of the weight with everything else as here) and the
//! harmonic face coefficient of the pressure equation (the linear one lost
//! most of the first bed half-cell's pressure drop); before them the same
//! bed gave 0.60 and 0.88 of the weight.
//!
//! # How the particles are represented
//!
//! The sphere beds are beds of true spheres (`shape sphere;`: one element,
//! volume pi d^3/6, sphericity 1, isotropic drag, collision and wall shape the
//! sphere), compared with the laws at Phi = 1 and d_v = d. The cylinder bed
//! uses L = 3 d rods of three elements, compared with Ergun on the
//! surface-volume diameter Phi d_v (Kunii & Levenspiel, Fluidization
//! Engineering, 2nd ed. 1991, eq. 3.5; Gidaspow 1994 writes his Ergun branch
//! with phi_s d_p too, and so does the engine, `physics::drag::gidaspow`),
//! Phi = pi d_v^2 / (pi d L + pi d^2 / 2) the sphericity.
//!
//! # How the fixed (restrained) bed is made
//!
//! The Ergun tests hold the bed in place the way a fixed-bed experiment does
//! (a restrained bed; Ergun is a fixed-bed law), so that the voidage is
//! exactly known and uniform: the particles
//! are placed on a lattice (voidage 0.43-0.49, see the beds) by
//! `injection { type file; }`, with gravity off and a density (1e9 kg/m3) so
//! large that the drag cannot move them (acceleration about 1e-6 m/s2,
//! displacement below 1e-7 m over the run). The lattice puts the same
//! particles in every bed cell, so the counted gas fraction is exactly
//! uniform over the bed and the voidage read back from the written alpha
//! is the one Ergun is evaluated with. Orientations cycle over z, x, y from
//! cell layer to cell layer, so that every layer is laterally uniform and the
//! layers are in series: the drop over any three consecutive layers is then
//! exactly that of the orientation average (par + 2 perp)/3, which the
//! isotropic correlations are normalised to. (Cycling from cell to cell
//! instead, the gas bypasses the high-resistance cells of a layer and the
//! rod bed's interior gradient came out 5.6 % under Ergun: parallel, not
//! series, resistances.)
//!
//! # Reading the pressure drop
//!
//! cylflowFoam absorbs the alpha-weighted gravity term into p
//! (`openfoam/cylflowFoam/cylflowFoam.C`, UEqn.H: `-alpha grad p` and no g),
//! so the written kinematic p has no hydrostatic part and the bed's pressure
//! drop is `rhoGas (p_inlet - p_outlet)` with p_outlet = 0 (the gas-only
//! freeboard adds a laminar duct loss of about 0.04 Pa, 0.1 % of the
//! smallest drop here). The inlet p is `fixedFluxPressure`, whose written
//! face value is the pressure at the distributor face; the function object
//! `inletPressure` of `system/controlDict` logs its area average every step,
//! `inletFlux` the superficial volumetric flux (phi = alphaf U.Sf).

mod common;

use cylflow::report::packed::{Lattice, ergun_diameter, ergun_gradient};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Air at 20 C (constant/transportProperties, couplingProperties).
const RHO_GAS: f64 = 1.2;
const NU_GAS: f64 = 1.5e-5;
const MU_GAS: f64 = RHO_GAS * NU_GAS;
/// Column cross-section (20 mm x 20 mm), cell size and cells per layer.
const AREA: f64 = 0.02 * 0.02;
const CELL: f64 = 0.004;
const CELLS_PER_LAYER: usize = 25;
const LAYERS: usize = 20;

/// A scratch copy of `tests/cases/bed_box` with its mesh, the cloud
/// dictionary `cloud`, the inlet velocity boundary `inlet_u` (an OpenFOAM
/// patch entry body) and the end time.
fn bed_case(name: &str, cloud: &str, inlet_u: &str, end_time: f64) -> PathBuf {
    common::ensure_built();
    let src = common::repo_root().join("tests/cases/bed_box");
    let dir = common::scratch_case(&src, name);
    common::run_foam("blockMesh", &dir, &[]);
    std::fs::write(dir.join("constant/cylinderCloudProperties"), cloud).expect("write cloud");
    let u_path = dir.join("0/U");
    let u = std::fs::read_to_string(&u_path).expect("read 0/U");
    let u = u.replace(
        "inlet  { type fixedValue; value uniform (0 0 0.1); }",
        &format!("inlet  {{ {inlet_u} }}"),
    );
    std::fs::write(&u_path, u).expect("write 0/U");
    common::set_entry(&dir, "system/controlDict", "endTime", &end_time.to_string());
    dir
}

/// Runs the coupled case to its end; returns the wall time in seconds.
fn run_coupled(case: &Path) -> f64 {
    let t0 = Instant::now();
    common::run_cylflow(case, &[]);
    t0.elapsed().as_secs_f64()
}

/// A `surfaceFieldValue` time series (time, value) written by the function
/// object `name` of the case's controlDict.
fn series(case: &Path, name: &str) -> Vec<(f64, f64)> {
    let path = case.join(format!("postProcessing/{name}/0/surfaceFieldValue.dat"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| {
            let mut it = l.split_whitespace().map(|w| {
                w.parse::<f64>()
                    .unwrap_or_else(|_| panic!("{}: bad number `{w}`", path.display()))
            });
            (
                it.next().expect("time column"),
                it.next().expect("value column"),
            )
        })
        .collect()
}

/// The internal field of a written scalar field (e.g. `p`, `alpha`).
fn scalar_field(case: &Path, time: &str, name: &str) -> Vec<f64> {
    let path = case.join(time).join(name);
    let f = common::read_field(&path);
    let e = f.entry("internalField").expect("internalField");
    if e.uniform {
        vec![e.values[0]; CELLS_PER_LAYER * LAYERS]
    } else {
        e.values.clone()
    }
}

/// Cross-section averages per cell layer (blockMesh orders cells x fastest,
/// then y, then z).
fn layer_means(f: &[f64]) -> Vec<f64> {
    f.chunks(CELLS_PER_LAYER)
        .map(|c| c.iter().sum::<f64>() / c.len() as f64)
        .collect()
}

/// Result of a fixed-bed run.
struct PackedBed {
    /// Whole-bed drop rho (p_inlet - p_outlet) at the end (Pa).
    dp: f64,
    /// Pressure gradient between interior bed layers (Pa/m).
    interior_gradient: f64,
    /// Voidage: mean written alpha over the bed cells, and its spread.
    eps: f64,
    eps_spread: f64,
    /// Bed height (m) and superficial velocity (m/s).
    height: f64,
    u: f64,
    /// Per cell layer from the inlet: mean written gas velocity U_z and
    /// mean alpha.
    layer_u: Vec<f64>,
    layer_alpha: Vec<f64>,
    wall_time: f64,
}

/// The fixed bed: `layers` = 10 cell layers (40 mm) from 8 mm above the inlet,
/// so that gas-only cells lie below and above it. Superficial velocity 0.2
/// m/s, below the beds' minimum fluidization at any realistic density (the
/// bed is held, so only the flow regime matters: Re_p = 16..27, both Ergun
/// terms count).
fn packed_bed(name: &str, class_dict: &str, class: &str, across: usize, along: usize) -> PackedBed {
    const FIRST: usize = 2;
    const LAYERS_BED: usize = 10;
    const U: f64 = 0.2;
    let (table, n) = Lattice::bed_box(class, FIRST, LAYERS_BED, across, along).table();
    let cloud = format!(
        "FoamFile {{ version 2.0; format ascii; class dictionary; object cylinderCloudProperties; }}\n\
         // A restrained (fixed) bed: see tests/coupled_bed.rs for why.\n\
         seed 1;\ngravity (0 0 0);\noutflow error;\nwallPatches (inlet);\n\
         classes {{ {class_dict} number {n}; }} }}\n\
         injection {{ type file; file \"bed.txt\"; }}\n\
         forces {{ dragModel Gidaspow; }}\n\
         collisions {{ collisionModel none; }}\n\
         walls {{ restitution 0.3; friction 0.5; }}\n"
    );
    // 0.1 s = 200 steps: the inlet pressure is steady to 1e-4 after 0.05 s
    // (viscous relaxation of the interstitial flow, d^2/nu ~ 0.3 ms, and of
    // the gas cells, (4 mm)^2/nu ~ 1 s, whose weak drift does not reach p).
    let case = bed_case(
        name,
        &cloud,
        &format!("type fixedValue; value uniform (0 0 {U});"),
        0.1,
    );
    std::fs::write(case.join("bed.txt"), table).expect("write bed.txt");
    common::set_entry(&case, "system/controlDict", "writeInterval", "200");
    let wall_time = run_coupled(&case);
    let times = common::written_times(&case);
    let last = times.last().expect("a written time");
    let alpha = scalar_field(&case, last, "alpha");
    let bed_cells = &alpha[FIRST * CELLS_PER_LAYER..(FIRST + LAYERS_BED) * CELLS_PER_LAYER];
    let eps = bed_cells.iter().sum::<f64>() / bed_cells.len() as f64;
    let eps_spread = bed_cells
        .iter()
        .map(|a| (a - eps).abs())
        .fold(0.0, f64::max);
    let p = layer_means(&scalar_field(&case, last, "p"));
    // Interior: 3 layers in from each bed edge, away from the cells at the
    // bed's edges, where the solver's cell velocity departs from the flux
    // (the layer velocities printed below). From the centre of layer lo to
    // that of hi = lo + 3: one whole layer of each orientation.
    let (lo, hi) = (FIRST + 3, FIRST + LAYERS_BED - 4);
    let interior_gradient = RHO_GAS * (p[lo] - p[hi]) / ((hi - lo) as f64 * CELL);
    let p_in = series(&case, "inletPressure")
        .last()
        .expect("inlet pressure samples")
        .1;
    let flux = series(&case, "inletFlux").last().expect("flux samples").1;
    let u_field = common::read_field(&case.join(last).join("U"));
    let u_entry = u_field.entry("internalField").expect("U internalField");
    let u_z: Vec<f64> = u_entry.values.chunks(3).map(|v| v[2]).collect();
    PackedBed {
        layer_u: layer_means(&u_z),
        layer_alpha: layer_means(&alpha),
        dp: RHO_GAS * p_in,
        interior_gradient,
        eps,
        eps_spread,
        height: LAYERS_BED as f64 * CELL,
        // The inlet face's area vector points out of the domain.
        u: -flux / AREA,
        wall_time,
    }
}

/// Checks a fixed bed against Ergun with effective diameter `d_eff`; the
/// interior gradient within `interior_tol`.
///
/// Tolerances:
/// - interior gradient within 2 % for a bed of uniform drag (spheres): the
///   lattice makes the voidage and the
///   gas velocity exactly uniform away from the bed edges, so Ergun's
///   gradient is reproduced up to the pressure solver's tolerance (1e-8
///   absolute, relTol 0.01 per corrector) and the no-slip side walls
///   (a Brinkman layer of thickness sqrt(mu eps / K) ~ 0.1 mm of the 20 mm
///   width, under 1 %);
/// - whole-bed drop within 15 % (issue #4): covers the non-uniform voidage
///   at the bed surfaces and walls of a real bed; here the surfaces are
///   sharp and the remaining error is the solver's treatment of the cells
///   at the edges of the bed (their gas velocity, hence their drag, is off:
///   the layer velocities printed below).
fn check_ergun(what: &str, bed: &PackedBed, d_eff: f64, interior_tol: f64) {
    let grad = ergun_gradient(bed.u, bed.eps, d_eff, RHO_GAS, MU_GAS);
    let dp = grad * bed.height;
    eprintln!(
        "{what}: U = {:.4} m/s, eps = {:.4} (spread {:.1e}), d_eff = {:.4e} m, run {:.1} s\n  \
         interior dp/L = {:.1} Pa/m, Ergun {:.1} Pa/m, ratio {:.4}\n  \
         bed dp = {:.3} Pa, Ergun {:.3} Pa, ratio {:.4}\n  \
         per cell layer from the inlet: U_z {:.3?}, alpha {:.3?}",
        bed.u,
        bed.eps,
        bed.eps_spread,
        d_eff,
        bed.wall_time,
        bed.interior_gradient,
        grad,
        bed.interior_gradient / grad,
        bed.dp,
        dp,
        bed.dp / dp,
        bed.layer_u,
        bed.layer_alpha
    );
    assert!(
        (bed.u - 0.2).abs() < 1e-6,
        "{what}: superficial velocity {} m/s, expected the 0.2 m/s of the gas-only inlet",
        bed.u
    );
    assert!(
        bed.eps_spread < 1e-9,
        "{what}: bed voidage not uniform (spread {})",
        bed.eps_spread
    );
    assert!(
        (bed.interior_gradient / grad - 1.0).abs() < interior_tol,
        "{what}: interior pressure gradient {:.1} Pa/m, Ergun {:.1} Pa/m",
        bed.interior_gradient,
        grad
    );
    assert!(
        (bed.dp / dp - 1.0).abs() < 0.15,
        "{what}: bed pressure drop {:.3} Pa, Ergun {:.3} Pa (ratio {:.3})",
        bed.dp,
        dp,
        bed.dp / dp
    );
}

/// The sphere size of the fixed sphere bed: 2 x 2 x 2 spheres of 1.98 mm
/// per 4 mm cell on a 2 mm simple cubic lattice (nearly touching, the
/// densest the lattice takes without overlap), eps = 1 - 8 pi d^3 / (6 (4 mm)^3)
/// = 0.4919.
const BEAD: f64 = 0.00198;

/// The rods of the cylinder bed: L = 3 d = 3.6 mm, d = 1.2 mm, three elements,
/// 3 x 3 parallel rods per 4 mm cell, eps = 1 - 9 pi d^2 L / (4 (4 mm)^3) = 0.4274.
const ROD_D: f64 = 0.0012;
const ROD_L: f64 = 0.0036;

#[test]
fn packed_bed_of_spheres_follows_ergun() {
    let bed = packed_bed(
        "bed_packed_spheres",
        &format!("bead {{ shape sphere; diameter {BEAD}; density 1e9;"),
        "bead",
        2,
        2,
    );
    check_ergun("packed spheres", &bed, BEAD, 0.02);
}

#[test]
fn packed_bed_of_cylinders_follows_ergun_on_phi_dv() {
    let bed = packed_bed(
        "bed_packed_rods",
        &format!("rod {{ length {ROD_L}; diameter {ROD_D}; density 1e9; nElements 3;"),
        "rod",
        3,
        1,
    );
    // Interior within 2 %, as for the spheres: the rod layers alternate
    // between end-on and broadside resistance, drag jumps at which the
    // solver's former cell-centred velocity correction missed flux / alpha
    // by up to 17 % (ratio 0.955 then); with the flux-reconstructed cell
    // velocity and the harmonic face coefficient the measured ratio is
    // 0.99.
    check_ergun("packed rods", &bed, ergun_diameter(ROD_L, ROD_D), 0.02);
}

// ------------------------------------------------------------ free beds

/// The free-bed spheres: d = 1 mm, 1000 kg/m3, 12000 of them.
const FREE_D: f64 = 0.001;
const FREE_RHO: f64 = 1000.0;
const FREE_N: usize = 12000;
/// The distributor plate (m above the inlet): two gas-only cell layers.
const PLATE_Z: f64 = 0.008;

/// Buoyant weight of the free bed over the cross-section (Pa).
fn free_bed_weight() -> f64 {
    FREE_N as f64 * std::f64::consts::PI / 6.0 * FREE_D.powi(3) * (FREE_RHO - RHO_GAS) * 9.81 / AREA
}

/// Wen & Yu (1966) minimum fluidization velocity of the free-bed spheres.
fn wen_yu_umf() -> f64 {
    let ar = FREE_D.powi(3) * RHO_GAS * (FREE_RHO - RHO_GAS) * 9.81 / (MU_GAS * MU_GAS);
    let re = (33.7f64 * 33.7 + 0.0408 * ar).sqrt() - 33.7;
    re * MU_GAS / (RHO_GAS * FREE_D)
}

/// A free bed: the spheres on a 1.25 mm lattice (16 x 16 per layer, theta
/// 0.27) above the plate, from which they settle onto it, gravity on.
fn free_bed(name: &str, inlet_u: &str, end_time: f64) -> PathBuf {
    let cloud = format!(
        "FoamFile {{ version 2.0; format ascii; class dictionary; object cylinderCloudProperties; }}\n\
         // A free bed on a distributor plate: see tests/coupled_bed.rs.\n\
         seed 3;\ngravity (0 0 -9.81);\nsubSteps 5;\noutflow error;\n\
         wallPatches (outlet);\n\
         plates {{ distributor {{ point (0 0 {PLATE_Z}); normal (0 0 1); }} }}\n\
         classes {{ bead {{ shape sphere; diameter {FREE_D}; density {FREE_RHO}; number {FREE_N}; }} }}\n\
         injection {{ type file; file \"bed.txt\"; }}\n\
         forces {{ dragModel Gidaspow; }}\n\
         collisions {{ collisionModel NanbuBabovsky; restitution 0.9; friction 0.3; }}\n\
         walls {{ restitution 0.9; friction 0.3; }}\n\
         solidsStress {{ model HarrisCrighton; Ps 5; beta 3; thetaCp 0.62; eps 0.05; }}\n"
    );
    let case = bed_case(name, &cloud, inlet_u, end_time);
    let spacing = 0.00125;
    let mut table = String::new();
    for k in 0..FREE_N {
        let (i, j, l) = (k % 16, (k / 16) % 16, k / 256);
        let x = -0.01 + spacing * (i as f64 + 0.5);
        let y = -0.01 + spacing * (j as f64 + 0.5);
        let z = PLATE_Z + 0.0008 + spacing * l as f64;
        table.push_str(&format!("bead {x:.6} {y:.6} {z:.6} 0 0 1\n"));
    }
    std::fs::write(case.join("bed.txt"), table).expect("write bed.txt");
    // Only the final time is written: the checks read the logged series.
    let steps = (end_time / 5e-4).round() as u64;
    common::set_entry(
        &case,
        "system/controlDict",
        "writeInterval",
        &steps.to_string(),
    );
    case
}

/// Time average of `series` over t0 < t <= t1.
fn time_average(series: &[(f64, f64)], t0: f64, t1: f64) -> f64 {
    let v: Vec<f64> = series
        .iter()
        .filter(|(t, _)| *t > t0 && *t <= t1)
        .map(|(_, v)| *v)
        .collect();
    assert!(!v.is_empty(), "no samples in ({t0}, {t1}]");
    v.iter().sum::<f64>() / v.len() as f64
}

/// 0.6 s at 2 U_mf (Wen-Yu): the bed settles onto the plate within about
/// 0.1 s and bubbles; the pressure drop averaged over 0.2-0.6 s (800 fluid
/// steps, about 40 bubble periods of a 30 mm bed) equals the buoyant
/// weight over the area within 5 % (the tolerance). Measured 0.978;
/// the rest is the particle pressure at the plate (the solids stress and
/// the impacts of a bubbling bed, see the module doc), which the
/// experimental plateau also shows as a deficit of a few per cent.
#[test]
fn fluidized_bed_carries_its_buoyant_weight() {
    // Rounded as the boundary dictionary writes it.
    let u = (2.0 * wen_yu_umf() * 1e4).round() / 1e4;
    let case = free_bed(
        "bed_fluidized",
        &format!("type fixedValue; value uniform (0 0 {u:.4});"),
        0.6,
    );
    let wall = run_coupled(&case);
    let dp = time_average(&series(&case, "inletPressure"), 0.2, 0.6) * RHO_GAS;
    let flux = -time_average(&series(&case, "inletFlux"), 0.2, 0.6) / AREA;
    let w = free_bed_weight();
    eprintln!(
        "fluidized bed: U = {u:.4} m/s (2 U_mf, Wen-Yu), superficial {flux:.4} m/s, \
         dp = {dp:.2} Pa, buoyant weight / area = {w:.2} Pa, ratio {:.4}, run {wall:.1} s",
        dp / w
    );
    assert!(
        (flux / u - 1.0).abs() < 1e-6,
        "inlet flux {flux} m/s, expected {u}"
    );
    // The plate holds: no sphere through it at the end. A body resting on
    // a wall under gravity sinks by about g dt^2 per DEM step before the
    // impulse acts (1e-7 m at dt = 1e-4 s; measured 3.2e-7 m): 1e-6 m.
    let last = common::written_times(&case)
        .last()
        .cloned()
        .expect("a written time");
    let state = cylflow::output::checkpoint::path(&case, &last);
    let (cloud, _) = cylflow::output::checkpoint::read::<cylflow::scene::EngineState>(&state)
        .unwrap_or_else(|e| panic!("{}: {e}", state.display()));
    assert_eq!(cloud.len(), FREE_N);
    let lowest = cloud.pos.iter().map(|x| x.z).fold(f64::INFINITY, f64::min);
    assert!(
        lowest >= PLATE_Z + 0.5 * FREE_D - 1e-6,
        "a sphere fell through the plate: lowest centre at z = {lowest}"
    );
    assert!(
        (dp / w - 1.0).abs() < 0.05,
        "fluidized bed: dp {dp:.2} Pa against the buoyant weight / area {w:.2} Pa (ratio {:.4})",
        dp / w
    );
}

/// A linear ramp of the inlet velocity, 0 for the first 0.15 s (the bed
/// settles on the plate), then rising at 0.42 m/s per s (quasi-steady: the
/// gas relaxes in milliseconds and the bed's dp follows within a few 0.01 s)
/// to 1.1 U_mf (Wen-Yu). U_mf is read as Kunii & Levenspiel (Fluidization
/// Engineering, 2nd ed. 1991, ch. 3) read a dp-U diagram: where the
/// fixed-bed line meets the plateau dp = W/A (the plateau itself is the
/// other test). The fixed-bed line is the least-squares line through the
/// origin over the lower half of the branch (dp < W/2), where the bed is
/// still packed; the measured branch is slightly concave (the bed loosens
/// before it fluidizes), so Ergun's convex form a U + b U^2 would not fit
/// it. Against Wen & Yu within 20 % (the tolerance; Wen-Yu's own
/// scatter against measured U_mf is about 30 %). Measured 1.15 (0.300 m/s;
/// 1.16 with the engine before spheres collided through their own kernel,
/// so the rise from the 1.05 of earlier versions came before it); the
/// model's own expectation, Ergun at its packed voidage (theta near
/// theta_cp = 0.62, eps = 0.4), is 0.283 m/s, 8 % above Wen-Yu's 0.262
/// m/s, and the ramp reads a little above it because the bed loosens
/// before it lifts (the concave branch above).
#[test]
fn minimum_fluidization_velocity_from_a_ramp() {
    let umf = wen_yu_umf();
    let (t0, rate) = (0.15, 0.42);
    let u1 = 1.1 * umf;
    let t1 = t0 + u1 / rate;
    let case = free_bed(
        "bed_ramp",
        &format!(
            "type uniformFixedValue; uniformValue table \
             ((0 (0 0 0)) ({t0} (0 0 0)) ({t1:.6} (0 0 {u1:.6})));"
        ),
        (t1 * 1e3).round() / 1e3,
    );
    let wall = run_coupled(&case);
    let w = free_bed_weight();
    let p = series(&case, "inletPressure");
    let u_at = |t: f64| if t <= t0 { 0.0 } else { rate * (t - t0) };
    let (mut suu, mut sup, mut n) = (0.0, 0.0, 0);
    for &(t, pk) in &p {
        let (u, dp) = (u_at(t), pk * RHO_GAS);
        if t > t0 + 0.05 && dp < 0.5 * w {
            suu += u * u;
            sup += u * dp;
            n += 1;
        }
    }
    assert!(n > 50, "too few packed-bed samples ({n})");
    let slope = sup / suu;
    let u_mf = w / slope;
    let end = time_average(&p, t1 - 0.05, t1) * RHO_GAS;
    eprintln!(
        "velocity ramp: fixed-bed line dp = {slope:.1} U ({n} samples), weight / area \
         {w:.2} Pa, dp at the ramp's end ({u1:.3} m/s) {end:.2} Pa, U_mf = {u_mf:.4} m/s, \
         Wen-Yu {umf:.4} m/s, ratio {:.4}, run {wall:.1} s",
        u_mf / umf
    );
    assert!(
        (u_mf / umf - 1.0).abs() < 0.2,
        "U_mf {u_mf:.4} m/s against Wen-Yu {umf:.4} m/s (ratio {:.3})",
        u_mf / umf
    );
}
