//! The run-time-against-error harness end to end on a tiny scene: the
//! Goldschmidt bed of `scripts/pareto`, shortened to 2 ms (10 fluid steps,
//! the real solver and engine), swept with its own knobs.
//!
//! - Run on this machine two points at a time (`--jobs 2`), it writes one
//!   row per point into pareto.csv, with a wall time and a finite error
//!   each, the defaults and a front marked, and draws pareto.png.
//! - Run as a Slurm job array would run it (`scripts/pareto.sbatch` under
//!   bash with the variables Slurm sets: Slurm is not on this machine, the
//!   script and the processes are the real ones), a point's task makes the
//!   same case run again, and the collecting job refuses to collect while a
//!   point has not run, naming it.
//!
//! The errors of a 2 ms window mean nothing physically (the bed has not
//! started to move); what is checked is that the harness measures and
//! collects every point.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn script(name: &str) -> PathBuf {
    common::repo_root().join("scripts").join(name)
}

/// A command with the engine of this build (not a release build made by
/// the script).
fn command(program: &Path) -> Command {
    let mut c = Command::new("bash");
    c.arg(program).env("CYLFLOW", env!("CARGO_BIN_EXE_cylflow"));
    c
}

fn run(mut c: Command, what: &str) -> Output {
    let out = c.output().unwrap_or_else(|e| panic!("start {what}: {e}"));
    assert!(
        out.status.success(),
        "{what} failed:\n{}",
        common::output_text(&out)
    );
    out
}

/// The rows of pareto.csv as (run, wall, error, front) by its header.
fn rows(csv: &Path) -> Vec<(String, f64, f64, bool)> {
    let text = std::fs::read_to_string(csv).unwrap_or_else(|e| panic!("{}: {e}", csv.display()));
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("a header").split(',').collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .unwrap_or_else(|| panic!("no column {name} in {header:?}"))
    };
    let (run, wall, error, front) = (col("name"), col("wall_s"), col("error"), col("on_front"));
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (
                f[run].to_string(),
                f[wall].parse().unwrap(),
                f[error].parse().unwrap(),
                f[front] == "true",
            )
        })
        .collect()
}

#[test]
fn the_harness_sweeps_a_tiny_bed_locally_and_as_a_job_array() {
    common::ensure_built();
    let out = common::repo_root().join("target/test-cases/pareto");
    if out.exists() {
        std::fs::remove_dir_all(&out).unwrap();
    }
    let out_arg = out.to_str().unwrap();

    // On this machine, two points at a time.
    let mut c = command(&script("pareto"));
    c.args([
        "--scene",
        "bed",
        "--end",
        "0.002",
        "--threads",
        "1",
        "--jobs",
        "2",
        "--out",
        out_arg,
    ]);
    run(c, "scripts/pareto --jobs 2");
    let bed = out.join("bed");
    let tasks: Vec<String> = std::fs::read_to_string(bed.join("tasks.txt"))
        .unwrap()
        .lines()
        .map(String::from)
        .collect();
    assert_eq!(tasks.len(), 10, "the bed's points: {tasks:?}");
    let table = rows(&bed.join("pareto.csv"));
    let names: Vec<&str> = table.iter().map(|r| r.0.as_str()).collect();
    assert_eq!(names, tasks, "one row per point, in the points' order");
    for (name, wall, error, _) in &table {
        assert!(*wall > 0.0, "{name}: wall {wall}");
        assert!(error.is_finite() && *error >= 0.0, "{name}: error {error}");
    }
    assert!(table.iter().any(|r| r.3), "no point on the front");
    let png = std::fs::read(bed.join("pareto.png")).expect("pareto.png");
    assert!(
        png.len() > 1000 && png.starts_with(b"\x89PNG"),
        "pareto.png is not a drawn PNG ({} bytes)",
        png.len()
    );

    // As a Slurm array: two points not run yet.
    for k in [3, 7] {
        std::fs::remove_file(bed.join(&tasks[k]).join("run-time.txt")).unwrap();
    }
    let mut c = command(&script("pareto.sbatch"));
    c.args(["bed", out_arg]);
    let refused = c.output().expect("start the collecting job");
    let log = common::output_text(&refused);
    assert!(
        !refused.status.success(),
        "collected with points missing:\n{log}"
    );
    assert!(
        log.contains("2 points not run") && log.contains(&tasks[3]) && log.contains(&tasks[7]),
        "the refusal does not name the missing points:\n{log}"
    );
    for k in [3, 7] {
        let mut c = command(&script("pareto.sbatch"));
        c.args(["bed", out_arg])
            .env("SLURM_ARRAY_TASK_ID", k.to_string())
            .env("SLURM_CPUS_PER_TASK", "1");
        run(c, &format!("array task {k}"));
        let time = std::fs::read_to_string(bed.join(&tasks[k]).join("run-time.txt")).unwrap();
        assert!(time.ends_with(" 1\n"), "task {k} ran on 1 core: {time:?}");
    }
    let mut c = command(&script("pareto.sbatch"));
    c.args(["bed", out_arg]);
    run(c, "the collecting job");
    assert_eq!(rows(&bed.join("pareto.csv")).len(), 10);

    // A task beyond the array is an error naming the range.
    let mut c = command(&script("pareto.sbatch"));
    c.args(["bed", out_arg]).env("SLURM_ARRAY_TASK_ID", "10");
    let beyond = c.output().expect("start a task");
    let log = common::output_text(&beyond);
    assert!(
        !beyond.status.success() && log.contains("0 to 9"),
        "task 10 of 10 points:\n{log}"
    );
}
