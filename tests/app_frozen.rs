//! The `cylflow` binary on a frozen-gas scene (real processes, real files):
//! `check` validates and summarises, `run` writes ParaView output and
//! checkpoints, a restart from a written time reproduces the uninterrupted
//! run bit for bit, and bad input gives a clear error and a non-zero exit.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn cylflow(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cylflow"))
        .args(args)
        .output()
        .expect("start cylflow")
}

fn text(o: &Output) -> String {
    common::output_text(o)
}

/// A scratch copy of tests/cases/settling_box with its mesh, and the cloud
/// dictionary edited by `edit`.
fn case(name: &str, edit: impl Fn(String) -> String) -> PathBuf {
    let src = common::repo_root().join("tests/cases/settling_box");
    let dir = common::scratch_case(&src, name);
    common::run_foam("blockMesh", &dir, &[]);
    let dict = dir.join("constant/cylinderCloudProperties");
    let t = std::fs::read_to_string(&dict).unwrap();
    std::fs::write(&dict, edit(t)).unwrap();
    dir
}

fn set_end(t: String, end: &str) -> String {
    t.replace("endTime 0.1;", &format!("endTime {end};"))
}

/// Frozen turbulence too, so that the random streams of the dispersion model
/// are part of what the restart must reproduce.
fn turbulent(t: String) -> String {
    t.replace("U (0 0 0); }", "U (0 0 0); k 0.02; epsilon 0.5; }")
        .replace("model none;", "model Langevin;")
}

fn run(dir: &Path, extra: &[&str]) -> String {
    common::run_cylflow(dir, extra)
}

#[test]
fn check_summarises_the_scene() {
    let dir = case("frozen_check", |t| t);
    let o = cylflow(&["check", dir.to_str().unwrap()]);
    let out = text(&o);
    assert!(o.status.success(), "{out}");
    assert!(out.contains("128 cells"), "{out}");
    assert!(out.contains("60 cylinders, 240 elements"), "{out}");
    assert!(
        out.contains("skipped: packing, turbulence, deposit"),
        "{out}"
    );
    // The numbers that decide the time step agree with each other (to the
    // 4 significant digits printed): a frozen run steps at its deltaT (it
    // has no coupling step to divide into subSteps), dt_p / tau_p.
    let after = |key: &str| common::number_after(&out, key);
    let (dt, tau, ratio) = (
        after("dt_p = "),
        after("tau_p = "),
        after("dt_p / tau_p = "),
    );
    assert_eq!(dt, 1e-4, "{out}");
    assert!(out.contains("(run.deltaT of the frozen gas)"), "{out}");
    assert!((ratio - dt / tau).abs() <= 1e-3 * ratio, "{out}");
    assert!(
        out.contains("particle Courant v_t dt_p / dx_min = "),
        "{out}"
    );
}

/// A cloud of beads is reported as spheres, with no cylinder length, and a
/// run's closing line gives the end time as set, not the sum of its steps.
#[test]
fn beads_are_called_spheres_and_times_print_as_set() {
    let dir = case("frozen_spheres", |t| {
        set_end(t, "0.01").replace(
            "pellet { length 0.01; diameter 0.003; density 800; nElements 4; number 60; }",
            "bead { shape sphere; diameter 0.003; density 2500; number 60; }",
        )
    });
    let o = cylflow(&["check", dir.to_str().unwrap()]);
    let out = text(&o);
    assert!(o.status.success(), "{out}");
    assert!(out.contains("bead     60 spheres, d = 0.003 m"), "{out}");
    assert!(out.contains("60 spheres, 60 elements"), "{out}");
    assert!(!out.contains("cylinders"), "{out}");
    let log = run(&dir, &[]);
    assert!(log.contains("frozen gas, 60 spheres"), "{log}");
    // The end time as set in `run { endTime 0.01; }`.
    assert!(log.contains("done at t = 0.01 s;"), "{log}");
}

/// Inputs that used to hang or be called valid: `check` refuses each at
/// once, naming the file, the entry and what was expected.
#[test]
fn check_refuses_impossible_runs_at_once() {
    let cases: [(&str, &str, &str, &str); 16] = [
        (
            "run { endTime 0.1; deltaT 1e-4; writeInterval 0.02; }",
            "",
            "run",
            "needs `run {",
        ),
        // One pellet is 5.65e-5 kg: 1e-9 kg rounds to none.
        (
            "number 60;",
            "totalMass 1e-9;",
            "classes.pellet.totalMass",
            "no particle",
        ),
        ("nu 1.5e-5;", "nu -1;", "gas.nu", "positive"),
        ("rho 1.2;", "rho 0;", "gas.rho", "positive"),
        (
            "diameter 0.003;",
            "diameter 1e-300;",
            "classes.pellet.diameter",
            "1e-7 to 1e1 m",
        ),
        (
            "density 800;",
            "density 1e308;",
            "classes.pellet.density",
            "kg/m3",
        ),
        (
            "velocity    (0 0 0);",
            "velocity    (1e308 0 0);",
            "injection.velocity",
            "finite",
        ),
        (
            "walls { restitution 0.8;",
            "walls { restitution 1.5;",
            "walls.restitution",
            "not in [0, 1]",
        ),
        // 100000 pellets of 7.07e-8 m3 in a 4.5e-5 m3 box: 157x the box.
        ("number 60;", "number 100000;", "injection", "would fill"),
        (
            "min         (-0.015 -0.015 0.02);\n    max         (0.015 0.015 0.07);",
            "min         (1 1 1);\n    max         (1.03 1.03 1.05);",
            "injection",
            "outside the mesh",
        ),
        ("deltaT 1e-4;", "deltaT 1e-300;", "run.deltaT", "steps"),
        (
            "deltaT 1e-4;",
            "deltaT 1;",
            "run.deltaT",
            "deltaT <= endTime",
        ),
        (
            "orientation random;",
            "orientation vertcal;",
            "injection.orientation",
            "unknown name 'vertcal'; expected one of: random, vertical, horizontal",
        ),
        // (settling_box says `outflow error;`.)
        (
            "run {",
            "recycle { min (0 0 0.01); max (0.01 0.01 0.02); }\nrun {",
            "recycle",
            "without `outflow recycle;`",
        ),
        (
            "outflow     error;",
            "outflow recycle;\nrecycle { min (0 0 0.01); max (0.01 0.01 0.01); }",
            "recycle.max",
            "max > min",
        ),
        (
            "outflow     error;",
            "outflow recycle;\nrecycle { min (1 1 1); max (1.01 1.01 1.01); }",
            "recycle",
            "outside the mesh",
        ),
    ];
    for (k, (from, to, entry, phrase)) in cases.iter().enumerate() {
        let dir = case(&format!("frozen_refused_{k}"), |t| {
            assert!(t.contains(from), "settling_box has no `{from}`");
            t.replace(from, to)
        });
        let o = cylflow(&["check", dir.to_str().unwrap()]);
        let out = text(&o);
        assert!(!o.status.success(), "check accepted `{to}`:\n{out}");
        assert!(
            out.contains(&format!(
                "{}: {entry}",
                dir.join("constant/cylinderCloudProperties").display()
            )),
            "file and entry `{entry}` not named: {out}"
        );
        assert!(out.contains(phrase), "no `{phrase}` in: {out}");
    }
}

/// A table of particles must agree with the classes and the mesh: each
/// error names the table's line (or the class) and what was expected.
#[test]
fn tables_that_disagree_with_the_mesh_or_the_classes_are_refused() {
    // Two vertical pellets (L = 10 mm, d = 3 mm) in the 40 x 40 x 80 mm box.
    let good = "pellet 0 0 0.02 0 0 1\npellet 0.01 0 0.02 0 0 1\n";
    let cases: [(&str, &str, &str, &str); 5] = [
        (good, "number 2;", "", ""),
        (
            "pellet 0 0 0.02 0 0 1\npellet 0.5 0 0.02 0 0 1\n",
            "number 2;",
            "line 2",
            "is outside the mesh",
        ),
        // Its lower end cap 2 mm below the floor.
        (
            "pellet 0 0 0.02 0 0 1\npellet 0.01 0 0.003 0 0 1\n",
            "number 2;",
            "line 2",
            "pokes through the boundary",
        ),
        (
            "pellet 0 0 0.02 0 0 1\n# a copy\npellet 0 0 0.02 0 0 1\n",
            "number 2;",
            "line 3",
            "overlaps the one of line 1",
        ),
        (good, "number 60;", "classes.pellet", "the table"),
    ];
    for (k, (table, number, entry, phrase)) in cases.iter().enumerate() {
        let dir = case(&format!("frozen_table_{k}"), |t| {
            let from = t.find("injection").unwrap();
            let to = from + t[from..].find('}').unwrap() + 1;
            format!(
                "{}injection {{ type file; file \"t.txt\"; }}{}",
                &t[..from],
                &t[to..]
            )
            .replace("number 60;", number)
        });
        std::fs::write(dir.join("t.txt"), table).unwrap();
        let o = cylflow(&["check", dir.to_str().unwrap()]);
        let out = text(&o);
        if entry.is_empty() {
            assert!(o.status.success(), "{out}");
            continue;
        }
        assert!(
            !o.status.success(),
            "check accepted table {table:?}:\n{out}"
        );
        assert!(
            out.contains(&format!(": {entry}: ")),
            "`{entry}` not named: {out}"
        );
        assert!(out.contains(phrase), "no `{phrase}` in: {out}");
    }
}

#[test]
fn run_writes_paraview_series_and_checkpoints() {
    let dir = case("frozen_output", |t| set_end(t, "0.02"));
    let log = run(&dir, &[]);
    assert!(log.contains("stage times"), "{log}");
    let pvd = std::fs::read_to_string(dir.join("particles/cylinders.pvd")).unwrap();
    for t in ["0", "0.02"] {
        assert!(pvd.contains(&format!("cylinders_{t}.vtp")), "{pvd}");
        assert!(dir.join(t).join("cylflow.state").is_file());
    }
    // Written time names are exact (counted in whole steps): no 0.0200000001.
    assert!(!dir.join("0.020000000000000004").exists());
}

#[test]
fn restart_reproduces_the_uninterrupted_run_bit_for_bit() {
    let full = case("frozen_full", |t| set_end(turbulent(t), "0.04"));
    run(&full, &[]);
    let split = case("frozen_split", |t| set_end(turbulent(t), "0.02"));
    run(&split, &[]);
    let dict = split.join("constant/cylinderCloudProperties");
    let t = std::fs::read_to_string(&dict).unwrap();
    std::fs::write(&dict, t.replace("endTime 0.02;", "endTime 0.04;")).unwrap();
    let log = run(&split, &["--restart", "latestTime"]);
    assert!(log.contains("collisions"), "{log}");
    // The whole state (positions, velocities, quaternions, angular
    // velocities, cells, turbulence streams, counters) must agree exactly:
    // every random stream is derived from (seed, entity, step), not from
    // history, and the checkpoint carries all state the step reads.
    let a = std::fs::read(full.join("0.04/cylflow.state")).unwrap();
    let b = std::fs::read(split.join("0.04/cylflow.state")).unwrap();
    assert!(a == b, "restarted run differs from the uninterrupted one");
}

#[test]
fn bad_input_is_a_clear_error_not_a_panic() {
    let cases: [(&str, &str, &str); 7] = [
        ("seed        7;", "seed        7;\nsubSteps 0;", "subSteps"),
        (
            "seed        7;",
            "seed        7;\nplates { grid { point (0 0 0.01); normal (0 0 0); } }",
            "plates.grid.normal",
        ),
        // The injection box starts at z = 0.02: a plate at 0.05 has
        // particles behind it.
        (
            "seed        7;",
            "seed        7;\nplates { grid { point (0 0 0.05); normal (0 0 1); } }",
            "plates.grid",
        ),
        ("density 800;", "density -800;", "classes.pellet.density"),
        ("dragModel Gidaspow;", "dragModel Magic;", "dragModel"),
        (
            "outflow     error;",
            "outflow     error;\nbogus 1;",
            "bogus",
        ),
        // A misspelt choice is an error, not the other choice.
        ("outflow     error;", "outflow     recylce;", "outflow"),
    ];
    for (k, (from, to, entry)) in cases.iter().enumerate() {
        let dir = case(&format!("frozen_bad_{k}"), |t| t.replace(from, to));
        let o = cylflow(&["run", dir.to_str().unwrap(), "--no-progress"]);
        let out = text(&o);
        assert!(!o.status.success(), "accepted bad input `{to}`:\n{out}");
        assert!(
            out.contains("cylinderCloudProperties"),
            "no file named: {out}"
        );
        assert!(out.contains(entry), "entry `{entry}` not named: {out}");
        assert!(
            !common::shows_a_panic(&out),
            "panic shown to the user: {out}"
        );
    }
    // `check` reads the same dictionary the same way: the misspelt
    // `outflow` is no more valid there than for `run`.
    let dir = case("frozen_bad_check", |t| {
        t.replace("outflow     error;", "outflow     recylce;")
    });
    let o = cylflow(&["check", dir.to_str().unwrap()]);
    let out = text(&o);
    assert!(
        !o.status.success(),
        "check accepted `outflow recylce;`:\n{out}"
    );
    assert!(out.contains("outflow") && out.contains("recylce"), "{out}");
}

/// A reader that closes the pipe before the report ends (`cylflow check
/// CASE | head -1`) ends cylflow by SIGPIPE, as any Unix filter, not by a
/// panic in println! (Rust ignores SIGPIPE unless told otherwise).
#[test]
fn a_closed_pipe_ends_the_report_quietly() {
    use std::os::unix::process::ExitStatusExt;
    use std::process::Stdio;
    let dir = case("frozen_closed_pipe", |t| t);
    let mut child = Command::new(env!("CARGO_BIN_EXE_cylflow"))
        .args(["check", dir.to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start cylflow");
    // Close the read end before cylflow writes its first line.
    drop(child.stdout.take());
    let out = child.wait_with_output().expect("wait for cylflow");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!common::shows_a_panic(&err), "{err}");
    assert_eq!(
        out.status.signal(),
        Some(libc::SIGPIPE),
        "{:?}: {err}",
        out.status
    );
}

/// A run of many short steps on two threads (one pellet: a few microseconds
/// per step) keeps the workers' stacks flat. The pool's keep-warm jobs used
/// to run the next step's inside their own poll, one frame deeper per step,
/// until the stack overflowed and the process aborted (exit 134; reproduced
/// here with 128 KiB worker stacks, and once with the default 2 MiB in
/// `cylflow stress`). 50,000 steps.
#[test]
fn many_short_steps_on_two_threads_do_not_overflow_the_stack() {
    let dir = case("short_steps", |t| {
        t.replace("number 60;", "number 1;").replace(
            "run { endTime 0.1; deltaT 1e-4; writeInterval 0.02; }",
            "run { endTime 0.5; deltaT 1e-5; writeInterval 0.5; }",
        )
    });
    let out = Command::new(env!("CARGO_BIN_EXE_cylflow"))
        .args([
            "run",
            dir.to_str().unwrap(),
            "--threads",
            "2",
            "--no-progress",
        ])
        .env("RUST_MIN_STACK", "131072")
        .output()
        .expect("start cylflow");
    assert!(out.status.success(), "{:?}:\n{}", out.status, text(&out));
    assert!(text(&out).contains("done at t = 0.5 s"), "{}", text(&out));
}
