//! `cylflow run` in a frozen gas: the engine stepped to the end time in the
//! gas of [`crate::scene::build_engine`], writing at the case's write times.

use crate::config::CloudProperties;
use crate::error::{Error, Result};
use crate::output::Writer;
use crate::scene::{Progress, RunOptions, build_engine, restart_file, write_output};
use crate::times::{display_time, time_name};
use std::path::Path;

pub fn run(case: &Path, opts: &RunOptions) -> Result<()> {
    let restart = match &opts.restart {
        Some(w) => Some(restart_file(case, w)?),
        None => None,
    };
    let (mut engine, props) = build_engine(case, None, restart.as_deref())?;
    let file = CloudProperties::path(case);
    let run = props.run.clone().ok_or_else(|| {
        Error::input(
            &file,
            "run",
            "a frozen-gas run needs `run { endTime ..; deltaT ..; writeInterval ..; }`",
        )
    })?;
    eprintln!(
        "cylflow: frozen gas, {} {} ({} elements), dt = {} s to t = {} s",
        engine.state.cloud.len(),
        engine.state.cloud.noun(),
        engine.state.cloud.n_elements_total(),
        run.delta_t,
        run.end_time
    );
    let mut out = Writer::new(case)?;
    if restart.is_none() {
        let name = time_name(engine.time(), 6);
        write_output(&mut engine, &mut out, &name)?;
    }
    let mut progress = Progress::new(engine.time(), run.end_time, opts.progress);
    // Times are counted in whole steps from the start (no drift from
    // summing dt), so write times land exactly on the written names.
    let t_start = engine.time();
    let n_steps = ((run.end_time - t_start) / run.delta_t).round() as u64;
    let write_every = ((run.write_interval / run.delta_t).round() as u64).max(1);
    let start_step = (t_start / run.delta_t).round() as u64;
    // A frozen gas receives nothing: no step needs the element forces.
    engine.options.keep_element_forces = false;
    engine.state.clock.anchor(0.0, start_step, run.delta_t);
    for k in 1..=n_steps {
        engine.step(run.delta_t)?;
        out.check()?;
        if (start_step + k).is_multiple_of(write_every) {
            let name = time_name(engine.time(), 6);
            write_output(&mut engine, &mut out, &name)?;
        }
        progress.update(engine.time(), "");
    }
    progress.finish();
    let written = out.finish()?;
    eprintln!(
        "cylflow: done at t = {} s; {}; stage times:\n{}",
        display_time(engine.time()),
        engine.schedule_report(),
        engine.report.times.report()
    );
    eprintln!(
        "cylflow: {}; particles in {written}",
        engine.counters_report()
    );
    Ok(())
}
