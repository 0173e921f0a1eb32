//! Starting and watching the gas solver `cylflowFoam` (serial, or
//! `mpirun -np N cylflowFoam -parallel` when the case is decomposed) for
//! `cylflow run`. Its output goes to `CASE/log.cylflowFoam`, as OpenFOAM users
//! expect from `runApplication`.

use crate::error::{Error, Result};
use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

/// A running solver process (killed on drop unless it already ended).
pub struct SolverProcess {
    child: Child,
    pub log: PathBuf,
    pub description: String,
}

/// Locates an executable: `build/bin` of the checkout the binary was built in
/// (so a development build finds its own solver), then `PATH`.
pub fn find_solver() -> PathBuf {
    let local = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("build")
        .join("bin")
        .join("cylflowFoam");
    if local.is_file() {
        local
    } else {
        PathBuf::from("cylflowFoam")
    }
}

/// Number of subdomains of a decomposed case (processorN folders), 0 if serial.
pub fn decomposed_ranks(case: &Path) -> usize {
    let mut n = 0;
    while case.join(format!("processor{n}")).is_dir() {
        n += 1;
    }
    n
}

/// glibc malloc settings for the solver (unless the user's environment sets
/// them): OpenFOAM allocates and frees its temporary fields every step, and
/// with glibc's defaults each free at the top of the heap gives the pages
/// back (`brk`) only for the next step to fault them in again. On the
/// Goldschmidt bed (675 cells) that churn was 45 % of the gas step alone
/// (5.3 -> 2.9 ms per step with these settings) and a third of the coupled
/// run's wait for the gas (0.5 s, 2500 steps: 18.7 -> 11.9 s); the fields
/// written are bit for bit the same (it changes where memory comes from,
/// not the arithmetic). The cost is up to 64 MB of heap kept per process.
pub const SOLVER_MALLOC_ENV: [(&str, &str); 2] = [
    ("MALLOC_TOP_PAD_", "67108864"),
    ("MALLOC_TRIM_THRESHOLD_", "67108864"),
];

/// The shell lines that give a solver started outside the engine (a batch
/// job's `srun cylflowFoam`) the same environment: `eval "$(cylflow
/// solver-env)"`. A variable the environment already sets is kept.
pub fn solver_env_script() -> String {
    let mut s = String::new();
    for (name, value) in SOLVER_MALLOC_ENV {
        s.push_str(&format!("export {name}=${{{name}:-{value}}}\n"));
    }
    s
}

impl SolverProcess {
    /// Starts the solver in `case` with the coupling channel `channel`.
    pub fn start(case: &Path, channel: &str, ranks: usize) -> Result<Self> {
        let solver = find_solver();
        let log = case.join("log.cylflowFoam");
        let out = File::create(&log).map_err(|e| Error::io(&log, e))?;
        let err = out.try_clone().map_err(|e| Error::io(&log, e))?;
        let mut cmd;
        let description;
        if ranks > 1 {
            cmd = Command::new("mpirun");
            cmd.args(["-np", &ranks.to_string(), "--oversubscribe"]);
            // Open MPI forwards these to ranks on other nodes only when named.
            for (name, _) in SOLVER_MALLOC_ENV {
                cmd.args(["-x", name]);
            }
            cmd.arg(&solver).arg("-parallel");
            description = format!("mpirun -np {ranks} {} -parallel", solver.display());
        } else {
            cmd = Command::new(&solver);
            description = solver.display().to_string();
        }
        if let Some(bin) = solver.parent().filter(|p| !p.as_os_str().is_empty()) {
            let lib = bin.with_file_name("lib");
            let ld = match std::env::var("LD_LIBRARY_PATH") {
                Ok(v) if !v.is_empty() => format!("{}:{v}", lib.display()),
                _ => lib.display().to_string(),
            };
            cmd.env("LD_LIBRARY_PATH", ld);
        }
        if std::env::var_os("WM_PROJECT_DIR").is_none() {
            // Debian's OpenFOAM finds its etc files only through this.
            cmd.env("WM_PROJECT_DIR", "/usr/share/openfoam");
        }
        for (name, value) in SOLVER_MALLOC_ENV {
            if std::env::var_os(name).is_none() {
                cmd.env(name, value);
            }
        }
        cmd.env("CYLFLOW_CHANNEL", channel)
            .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
            .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
            .current_dir(case)
            .stdin(Stdio::null())
            .stdout(out)
            .stderr(err);
        let child = cmd.spawn().map_err(|e| {
            Error::Coupling(format!(
                "cannot start the gas solver `{description}`: {e} (run scripts/setup to build it)"
            ))
        })?;
        Ok(SolverProcess {
            child,
            log,
            description,
        })
    }

    /// `Some(success)` once the solver has exited.
    pub fn poll(&mut self) -> Option<bool> {
        match self.child.try_wait() {
            Ok(Some(status)) => Some(status.success()),
            Ok(None) => None,
            Err(_) => Some(false),
        }
    }

    /// Waits for the solver to exit; returns whether it succeeded.
    pub fn wait(&mut self) -> bool {
        self.child.wait().map(|s| s.success()).unwrap_or(false)
    }

    /// The last lines of the solver log, for error messages.
    pub fn log_tail(&self, lines: usize) -> String {
        let text = std::fs::read_to_string(&self.log).unwrap_or_default();
        let all: Vec<&str> = text.lines().collect();
        all[all.len().saturating_sub(lines)..].join("\n")
    }

    /// Stops the solver (SIGTERM to the process, which mpirun forwards).
    pub fn kill(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

impl Drop for SolverProcess {
    fn drop(&mut self) {
        self.kill();
    }
}
