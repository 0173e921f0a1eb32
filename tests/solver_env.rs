//! `cylflow solver-env`: the environment the engine gives the gas solver,
//! as shell exports a batch job evaluates before starting cylflowFoam
//! itself; a value the user's environment sets is kept.

use std::process::Command;

fn eval_in_bash(preset: Option<&str>) -> String {
    let mut cmd = Command::new("bash");
    cmd.arg("-c").arg(format!(
        "eval \"$('{}' solver-env)\"; echo \"$MALLOC_TOP_PAD_ $MALLOC_TRIM_THRESHOLD_\"",
        env!("CARGO_BIN_EXE_cylflow")
    ));
    cmd.env_remove("MALLOC_TOP_PAD_")
        .env_remove("MALLOC_TRIM_THRESHOLD_");
    if let Some(v) = preset {
        cmd.env("MALLOC_TOP_PAD_", v);
    }
    let out = cmd.output().expect("run bash");
    assert!(out.status.success(), "{out:?}");
    String::from_utf8(out.stdout).unwrap().trim().to_string()
}

#[test]
fn solver_env_exports_the_malloc_settings_and_keeps_the_users() {
    let want: Vec<&str> = cylflow::solver_process::SOLVER_MALLOC_ENV
        .iter()
        .map(|(_, v)| *v)
        .collect();
    assert_eq!(eval_in_bash(None), want.join(" "));
    assert_eq!(eval_in_bash(Some("4096")), format!("4096 {}", want[1]));
}
