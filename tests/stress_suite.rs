//! The engine's stability stress suite, short variant (`cylflow stress
//! --short`, a real process): every scene holds its bound (the suite's
//! module, `cylflow::report::stress`, states each bound and why), the table
//! lists every scene, and the CSV and markdown files are written.

use std::process::Command;

#[test]
fn the_short_stress_suite_holds_every_bound() {
    let out_dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("stress-short");
    let out = Command::new(env!("CARGO_BIN_EXE_cylflow"))
        .args(["stress", "--short", "--out", out_dir.to_str().unwrap()])
        .output()
        .expect("start cylflow stress");
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{table}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rows: Vec<&str> = table
        .lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| scene"))
        .collect();
    for scene in ["relaxation", "free tumbling", "collisions"] {
        assert!(
            rows.iter()
                .filter(|r| r.starts_with(&format!("| {scene} |")))
                .count()
                >= 3,
            "too few {scene} rows:\n{table}"
        );
    }
    assert!(rows.iter().all(|r| r.ends_with("| pass |")), "{table}");
    let csv = std::fs::read_to_string(out_dir.join("stress.csv")).expect("stress.csv");
    assert_eq!(csv.lines().count(), rows.len() + 1, "{csv}");
    let md = std::fs::read_to_string(out_dir.join("stress.md")).expect("stress.md");
    assert_eq!(md.lines().count(), rows.len() + 2, "{md}");
}
