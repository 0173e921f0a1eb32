//! The commands of the `cylflow` binary: `run` (frozen gas or coupled with
//! cylflowFoam, [`crate::frozen`], [`crate::coupled`]) and `check`
//! ([`crate::check`]). Logs say what each stage did; long runs show a
//! progress bar with simulated time and ETA on a terminal, plain log lines
//! otherwise.

use crate::error::Result;
use crate::exchange::Transport;
pub use crate::scene::RunOptions;
use crate::scene::thread_pool;
use std::path::Path;

/// `cylflow run CASE`.
pub fn run(case: &Path, opts: &RunOptions) -> Result<()> {
    let pool = thread_pool(opts.threads)?;
    let coupled = !opts.frozen && crate::coupled::transport_of(case)? != Transport::None;
    // The whole run on a worker of the pool, so that the stages' parallel
    // loops start from inside it: called from outside, each of them handed
    // its work over to the pool and waited for it to finish, tens of
    // microseconds each on the 2-core test machine, several per step.
    pool.install(|| {
        if coupled {
            crate::coupled::run(case, opts)
        } else {
            crate::frozen::run(case, opts)
        }
    })
}

/// `cylflow check CASE`.
pub fn check(case: &Path) -> Result<()> {
    crate::check::run(case)
}
