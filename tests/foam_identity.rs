//! Identity of the gas solver: with the coupling off (`transport none;` in
//! constant/couplingProperties) cylflowFoam must be Debian's pisoFoam, bit for
//! bit, and its decomposed run must be its serial run up to round-off.
//!
//! The cases are run as real OpenFOAM processes (scripts/setup has built
//! build/bin/cylflowFoam; the README's test command runs it first). Each run
//! is a few time steps, a second or so of OpenFOAM on one core.

mod common;

use common::*;
use std::path::{Path, PathBuf};

/// Debian's solver, by absolute path, so that nothing in build/bin stands in
/// for it.
const PISO_FOAM: &str = "/usr/bin/pisoFoam";

/// Every field pisoFoam writes for an incompressible k-epsilon case.
const FIELDS: [&str; 6] = ["U", "p", "k", "epsilon", "nut", "phi"];

/// The RAS cavity of Debian's openfoam-examples (copied at test time).
const CAVITY: &str = "/usr/share/doc/openfoam-examples/examples/incompressible/pisoFoam/RAS/cavity";

/// Makes the written fields exact: 17 significant digits print every double
/// so that it reads back to the same double, uncompressed, in ascii.
fn exact_output(case: &Path, end_time: &str, write_interval: &str) {
    for (entry, value) in [
        ("endTime", end_time),
        ("writeControl", "timeStep"),
        ("writeInterval", write_interval),
        ("writeFormat", "ascii"),
        ("writePrecision", "17"),
        ("writeCompression", "off"),
    ] {
        set_entry(case, "system/controlDict", entry, value);
    }
}

/// A scratch copy of the repository's riser case (inputs only), meshed, with
/// exact output and the given end time and write interval (in steps).
fn riser_case(name: &str, end_time: &str, write_interval: &str) -> PathBuf {
    let case = scratch_case(&repo_root().join("foam_case"), name);
    strip_to_inputs(&case);
    exact_output(&case, end_time, write_interval);
    // foam_case is the coupled riser; the identity is about the gas alone.
    set_entry(&case, "constant/couplingProperties", "transport", "none");
    run_foam("blockMesh", &case, &[]);
    case
}

/// A copy of `case` (mesh included) under another scratch name, for the other
/// solver: both then start from the same files.
fn twin(case: &Path, name: &str) -> PathBuf {
    scratch_case(case, name)
}

/// Asserts that every field in `FIELDS` of every written time of `ours`
/// equals `reference`'s bit for bit, and that both wrote the same times.
fn assert_identical(ours: &Path, reference: &Path, label: &str) {
    let times = written_times(ours);
    assert_eq!(
        times,
        written_times(reference),
        "{label}: cylflowFoam and pisoFoam wrote different times"
    );
    assert!(!times.is_empty(), "{label}: no time was written");
    let mut compared = 0;
    for time in &times {
        for field in FIELDS {
            let a = ours.join(time).join(field);
            let b = reference.join(time).join(field);
            assert!(
                b.is_file(),
                "{label}: pisoFoam did not write {}",
                b.display()
            );
            assert!(
                a.is_file(),
                "{label}: cylflowFoam did not write {}",
                a.display()
            );
            if let Err(diff) = compare_exact(&read_field(&a), &read_field(&b)) {
                panic!(
                    "{label}: field {field} at time {time} differs between cylflowFoam ({}) and pisoFoam ({}): {diff}",
                    a.display(),
                    b.display()
                );
            }
            compared += 1;
        }
    }
    assert_eq!(compared, times.len() * FIELDS.len());
}

/// The riser: velocity inlet, pressure outlet, k-epsilon with wall functions,
/// 9600 cells. 20 steps from the plug-flow start (the most transient part of
/// the run, where the wall boundary layers form), written every 10 steps.
#[test]
fn riser_cylflowfoam_equals_pisofoam_bitwise() {
    ensure_built();
    let ours = riser_case("identity-riser-cylflow", "0.02", "10");
    let reference = twin(&ours, "identity-riser-piso");
    set_entry(&reference, "system/controlDict", "application", "pisoFoam");
    run_foam("cylflowFoam", &ours, &[]);
    run_foam(PISO_FOAM, &reference, &[]);
    assert_eq!(written_times(&ours), ["0.01", "0.02"]);
    assert_identical(&ours, &reference, "riser");
}

/// The RAS cavity of the OpenFOAM examples: lid-driven, walls only, 400
/// cells. 50 steps of 5 ms, written every 25.
#[test]
fn cavity_cylflowfoam_equals_pisofoam_bitwise() {
    ensure_built();
    let ours = scratch_example(Path::new(CAVITY), "identity-cavity-cylflow");
    exact_output(&ours, "0.25", "25");
    // The coupling is off, as in the riser: the same settings file.
    std::fs::copy(
        repo_root().join("foam_case/constant/couplingProperties"),
        ours.join("constant/couplingProperties"),
    )
    .expect("copy couplingProperties");
    set_entry(&ours, "constant/couplingProperties", "transport", "none");
    set_entry(&ours, "system/controlDict", "application", "cylflowFoam");
    run_foam("blockMesh", &ours, &[]);
    let reference = twin(&ours, "identity-cavity-piso");
    set_entry(&reference, "system/controlDict", "application", "pisoFoam");
    run_foam("cylflowFoam", &ours, &[]);
    run_foam(PISO_FOAM, &reference, &[]);
    assert_eq!(written_times(&ours), ["0.125", "0.25"]);
    assert_identical(&ours, &reference, "cavity");
}

/// Linear solvers for the serial/parallel comparison. The riser's own
/// settings (incomplete-Cholesky PCG for p, Gauss-Seidel smoothing for the
/// rest) depend on the decomposition: the DIC factors and the Gauss-Seidel
/// sweeps take each processor's cells alone and in its own order, so serial and parallel runs differ at the level of the
/// solver tolerance (1e-6), whatever the solver does. Krylov solvers with a
/// diagonal (Jacobi) preconditioner perform the same arithmetic on any
/// decomposition except for the summation order of the global dot products.
/// What is left is where the iterations stop: the final residuals differ
/// between decompositions by round-off, and so does the solution by about
/// the tolerance; the tolerances are therefore near the round-off floor
/// (1e-12 for p, 1e-14 for U, k, epsilon; measured: nut, the most sensitive
/// field, then differs by 2e-12 relative, against 3e-10 with tolerances 100
/// times larger). PCG takes about 300 iterations for p here, 1.3 s of CPU for
/// the 20 steps. With these settings any error of the solver's own parallel
/// code shows up above the round-off.
const DECOMPOSITION_INVARIANT_SOLVERS: &str = r#"FoamFile
{
    version     2.0;
    format      ascii;
    class       dictionary;
    object      fvSolution;
}

solvers
{
    p
    {
        solver          PCG;
        preconditioner  diagonal;
        tolerance       1e-12;
        relTol          0;
    }

    pFinal
    {
        $p;
    }

    "(U|k|epsilon)"
    {
        solver          PBiCGStab;
        preconditioner  diagonal;
        tolerance       1e-14;
        relTol          0;
    }
}

PISO
{
    nCorrectors     2;
    nNonOrthogonalCorrectors 0;
}
"#;

/// Largest relative difference allowed between the decomposed and the serial
/// run (per field, max |a - b| / max |a|). Round-off alone (see
/// `DECOMPOSITION_INVARIANT_SOLVERS`) gave at most 2e-12 (nut; U, p, phi
/// below 1e-13) in 20 steps, 50 times below this bound, while a real error
/// of the parallel code (a missing processor-face contribution, a wrong
/// gather or scatter) changes fields by 1e-3 or more.
const PARALLEL_TOLERANCE: f64 = 1e-10;

/// The riser on 2 ranks (decomposePar, mpirun -np 2 cylflowFoam -parallel,
/// reconstructPar) against the same case in serial.
#[test]
fn riser_parallel_matches_serial() {
    ensure_built();
    let serial = riser_case("parallel-riser-serial", "0.02", "10");
    std::fs::write(
        serial.join("system/fvSolution"),
        DECOMPOSITION_INVARIANT_SOLVERS,
    )
    .expect("write fvSolution");
    let parallel = twin(&serial, "parallel-riser-decomposed");
    run_foam("cylflowFoam", &serial, &[]);

    run_foam("decomposePar", &parallel, &[]);
    run_foam(
        "mpirun",
        &parallel,
        &[
            "-np",
            "2",
            "--oversubscribe",
            // shared 2-core machines: do not spin while waiting
            "--mca",
            "mpi_yield_when_idle",
            "1",
            "cylflowFoam",
            "-parallel",
        ],
    );
    run_foam("reconstructPar", &parallel, &[]);

    let times = written_times(&serial);
    assert_eq!(times, ["0.01", "0.02"]);
    assert_eq!(
        written_times(&parallel),
        times,
        "reconstructPar gave other times than the serial run"
    );
    let mut report = Vec::new();
    let mut failures = Vec::new();
    for time in &times {
        for field in FIELDS {
            let a = read_field(&serial.join(time).join(field));
            let b = read_field(&parallel.join(time).join(field));
            let (rel, at) = max_relative_difference(&a, &b).unwrap_or_else(|e| {
                panic!("field {field} at time {time}: serial and reconstructed parallel differ in structure: {e}")
            });
            report.push(format!("{field}@{time} {rel:.1e}"));
            // A NaN difference is a failure too.
            if rel.is_nan() || rel > PARALLEL_TOLERANCE {
                failures.push(format!(
                    "field {field} at time {time}: {rel:e} relative, largest at {at}"
                ));
            }
        }
    }
    eprintln!(
        "parallel vs serial, max relative difference: {}",
        report.join(", ")
    );
    assert!(
        failures.is_empty(),
        "the 2-rank run differs from the serial run by more than {PARALLEL_TOLERANCE:e} relative:\n{}",
        failures.join("\n")
    );
}
