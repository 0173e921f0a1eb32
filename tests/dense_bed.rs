//! Dense beds that hold (issue #12), with the real cylflowFoam: a bed of
//! the Goldschmidt examples' glass beads (2.5 mm, 2526 kg/m3: Geldart D),
//! poured from their loose 3 mm lattice (solids fraction 0.30) onto a
//! particle-only distributor plate, fluidized at twice the Wen & Yu (1966)
//! minimum fluidization velocity for 1 s, once with the default dense-phase
//! settings (`solidsStress { model HarrisCrighton; }`) and once with the
//! Harris-Crighton constants of OpenFOAM's MPPICFoam Goldschmidt example
//! (P_s 10 Pa, beta 2, theta_cp 0.65, eps 1e-7), which made the explicit
//! stress of earlier versions blow up within 0.07 s. Each run must:
//! - finish (no particle leaves the closed box: `outflow error`);
//! - carry the bed's buoyant weight `W = N V_p (rho_p - rho_g) g`: over
//!   0.4-1 s the gas's mean push on the bed, the time-averaged pressure drop
//!   times the area less the rate of change of the bed's upward momentum
//!   (`<dp> A - (P_z(1 s) - P_z(0.4 s)) / 0.6 s`, from the checkpoints),
//!   equals W within 5 % (the tolerance; what the walls and the
//!   plate carry, measured 1-2 %, is the rest; measured 0.991 with the
//!   default dense phase, 0.998 with MPPICFoam's constants). The momentum term is what
//!   a slugging bed needs: in this 50 mm column of Geldart D beads dp swings
//!   between 0.5 and 2 W with a period of ~0.4 s, so the plain average over
//!   a 0.6 s window carries the phase of the slug (measured 0.95-1.11 W
//!   depending on where the window starts; MPPICFoam's full bed gives 1.13
//!   over 0.5-1 s and 1.00 over 1-2 s). The plain ratio is printed too;
//!   the Goldschmidt comparison (`scripts/goldschmidt`) averages it over 4 s.
//! - keep every bead above the plate.
//!
//! The case is `tests/cases/goldschmidt` narrowed to 1 x 5 x 30 cells
//! (15 x 50 x 300 mm) with 4800 beads (5 x 16 x 60 on the lattice): the
//! same cells (10 mm), beads and particle step (one per fluid step of
//! 2e-4 s) as the full bed, a fifth of its cost.

mod common;

use std::path::{Path, PathBuf};
use std::time::Instant;

const RHO_GAS: f64 = 1.2;
const NU_GAS: f64 = 1.568e-5;
const D: f64 = 0.0025;
const RHO_P: f64 = 2526.0;
const N: usize = 4800;
const AREA: f64 = 0.015 * 0.05;

/// Wen & Yu (1966): Re_mf = sqrt(33.7^2 + 0.0408 Ar) - 33.7.
fn wen_yu_umf() -> f64 {
    let mu = RHO_GAS * NU_GAS;
    let ar = RHO_GAS * (RHO_P - RHO_GAS) * 9.81 * D.powi(3) / (mu * mu);
    ((33.7f64 * 33.7 + 0.0408 * ar).sqrt() - 33.7) * mu / (RHO_GAS * D)
}

/// Buoyant weight over the cross-section (Pa).
fn weight() -> f64 {
    N as f64 * std::f64::consts::PI / 6.0 * D.powi(3) * (RHO_P - RHO_GAS) * 9.81 / AREA
}

/// The narrowed Goldschmidt case with `stress` as its solidsStress entry.
fn bed(name: &str, stress: &str) -> PathBuf {
    common::ensure_built();
    let root = common::repo_root();
    let dir = common::scratch_case(&root.join("tests/cases/goldschmidt"), name);
    let mesh = dir.join("system/blockMeshDict");
    let text = std::fs::read_to_string(&mesh).expect("read blockMeshDict");
    let text = text
        .replace("-75", "-25")
        .replace(" 75 ", " 25 ")
        .replace("450", "300")
        .replace("(1 15 45)", "(1 5 30)");
    std::fs::write(&mesh, text).expect("write blockMeshDict");
    let cloud = dir.join("constant/cylinderCloudProperties");
    let text = std::fs::read_to_string(&cloud).expect("read cylinderCloudProperties");
    let text = text
        .replace("number 24750;", &format!("number {N};"))
        .replace("solidsStress { model HarrisCrighton; }", stress);
    std::fs::write(&cloud, text).expect("write cylinderCloudProperties");
    let out = std::process::Command::new(root.join("scripts/goldschmidt-beads"))
        .args([dir.to_str().unwrap(), "5", "16", "60"])
        .output()
        .expect("run scripts/goldschmidt-beads");
    assert!(out.status.success(), "{}", common::output_text(&out));
    let u = (2.0 * wen_yu_umf() * 1e4).round() / 1e4;
    let u_file = dir.join("0/U");
    let text = std::fs::read_to_string(&u_file).expect("read 0/U");
    std::fs::write(
        &u_file,
        text.replace("uniform (0 0 1.875)", &format!("uniform (0 0 {u})")),
    )
    .expect("write 0/U");
    common::run_foam("blockMesh", &dir, &[]);
    common::set_entry(&dir, "system/controlDict", "endTime", "1");
    // Every 0.2 s: the checkpoints at the window's ends (0.4 s, 1 s).
    common::set_entry(&dir, "system/controlDict", "writeInterval", "1000");
    dir
}

/// Runs the case; checks the weight and the plate; returns dp / weight.
fn fluidize(case: &Path, what: &str) -> f64 {
    let t0 = Instant::now();
    let log = common::run_cylflow(case, &[]);
    let wall = t0.elapsed().as_secs_f64();
    let series = cylflow::report::bed::pressure_series(case).expect("pressure series");
    let window: Vec<f64> = series
        .iter()
        .filter(|(t, _)| *t > 0.4 && *t <= 1.0)
        .map(|p| p.1 * RHO_GAS)
        .collect();
    assert!(window.len() > 2000, "{} pressure samples", window.len());
    let dp = window.iter().sum::<f64>() / window.len() as f64;
    let ratio = dp / weight();
    let state = |time: &str| {
        let path = cylflow::output::checkpoint::path(case, time);
        cylflow::output::checkpoint::read::<cylflow::scene::EngineState>(&path)
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
            .0
    };
    let momentum = |c: &cylflow::state::Cloud| -> f64 {
        (0..c.len())
            .map(|i| c.class_of(i).mass() * c.vel[i].z)
            .sum()
    };
    let (start, cloud) = (state("0.4"), state("1"));
    let dp_dt = (momentum(&cloud) - momentum(&start)) / 0.6;
    let carried = (dp * AREA - dp_dt) / (weight() * AREA);
    let lowest = cloud.pos.iter().map(|x| x.z).fold(f64::INFINITY, f64::min);
    eprintln!(
        "{what}: U = {:.4} m/s (2 U_mf), <dp> {dp:.1} Pa, weight {:.1} Pa, ratio {ratio:.4}; \
         bed momentum change {dp_dt:.4} N, gas push less it over W {carried:.4}; \
         lowest bead centre {lowest:.5} m, run {wall:.1} s\n{}",
        2.0 * wen_yu_umf(),
        weight(),
        log.lines()
            .filter(|l| l.contains("done at") || l.contains("packing:"))
            .collect::<Vec<_>>()
            .join("\n")
    );
    assert_eq!(cloud.len(), N, "{what}: beads lost");
    // The plate is at z = 0.01 m: no bead centre below it by its radius
    // (the wall stage sweeps each bead's actual displacement).
    assert!(
        lowest >= 0.01 + 0.5 * D - 1e-9,
        "{what}: a bead below the plate: lowest centre at z = {lowest}"
    );
    assert!(
        (carried - 1.0).abs() < 0.05,
        "{what}: the gas carries {carried:.4} of the buoyant weight (<dp> {dp:.1} Pa, \
         weight per area {:.1} Pa, bed momentum change {dp_dt:.4} N)",
        weight()
    );
    carried
}

#[test]
fn poured_bed_with_the_default_dense_phase_carries_its_weight() {
    let case = bed(
        "dense_bed_default",
        "solidsStress { model HarrisCrighton; }",
    );
    fluidize(&case, "default dense phase");
}

#[test]
fn poured_bed_with_mppicfoam_constants_carries_its_weight() {
    let case = bed(
        "dense_bed_mppic",
        "solidsStress { model HarrisCrighton; Ps 10; beta 2; thetaCp 0.65; eps 1e-7; }",
    );
    fluidize(&case, "MPPICFoam's constants");
}
