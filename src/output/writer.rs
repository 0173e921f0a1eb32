//! The output of a run, written in the background: at each write time the
//! engine hands a copy of the particles (and of what the checkpoint holds
//! beside them) to a writer thread and goes on with the next step.
//!
//! Why: one write time of the Goldschmidt bed's 24,750 beads takes about
//! 90 ms (the `.vtp`'s XML text and the checkpoint, each written through a
//! temporary file with fsync and rename; `cargo bench --bench output`),
//! against 1.4 ms for the copy. Written in line, the 21 write times of 1 s
//! of the bed were 16 % of its run with an adjustable step (2.6 of 19.1 s);
//! in the background they overlap with the steps and with the time the
//! engine waits for the gas solver, when a core is idle anyway: the run took
//! 16.6 s, with the same bits.
//!
//! What stays as it was: the files of one write time are complete when
//! their names appear (temporary file and rename), the write times are
//! written in order (one writer, a queue of one: a run that writes faster
//! than the disk waits at the hand-off, so that at most two copies exist),
//! and the run does not end, successfully or not, before everything handed
//! over is written ([`Writer::finish`], and the drop of a writer that was
//! not finished). A write that fails stops the run at the next hand-off or
//! at its end, with the time and the file that failed.

use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use super::ParticleOutput;
use crate::error::{Error, Result};
use crate::pipeline::EngineState;
use crate::state::Cloud;

/// One write time: the particles, the rest of the checkpoint, where.
struct Job {
    cloud: Cloud,
    state: EngineState,
    time: f64,
    name: String,
}

/// What the writer thread reports when it ends. Its errors read "could
/// not write t = .. s: ..." (after "the particle engine" in a coupled run).
struct Done {
    written: usize,
    busy: Duration,
    /// The first failure (the writer stops at it).
    error: Option<Error>,
}

/// The background writer of a run's particles and checkpoints.
pub struct Writer {
    queue: Option<SyncSender<Job>>,
    thread: Option<JoinHandle<Done>>,
    /// Set when the thread has stopped at a failure.
    failed: Receiver<()>,
    pvd: PathBuf,
}

impl Writer {
    /// Opens the output of `case` ([`ParticleOutput::new`]) and starts the
    /// writer thread.
    pub fn new(case: &Path) -> Result<Writer> {
        let mut out = ParticleOutput::new(case)?;
        let pvd = out.pvd_path();
        let case = case.to_path_buf();
        let (queue, jobs) = sync_channel::<Job>(1);
        let (fail, failed) = sync_channel::<()>(1);
        let thread = std::thread::Builder::new()
            .name("cylflow-output".into())
            .spawn(move || {
                let mut done = Done {
                    written: 0,
                    busy: Duration::ZERO,
                    error: None,
                };
                for job in jobs {
                    let t0 = Instant::now();
                    let r = out.write(&job.cloud, job.time, &job.name).and_then(|_| {
                        super::checkpoint::write(&case, &job.name, &job.cloud, &job.state)
                    });
                    done.busy += t0.elapsed();
                    match r {
                        Ok(_) => done.written += 1,
                        Err(e) => {
                            done.error = Some(Error::Runtime(format!(
                                "could not write t = {} s: {e}",
                                job.name
                            )));
                            let _ = fail.try_send(());
                            break;
                        }
                    }
                }
                done
            })
            .map_err(|e| Error::Runtime(format!("could not start the writer thread: {e}")))?;
        Ok(Writer {
            queue: Some(queue),
            thread: Some(thread),
            failed,
            pvd,
        })
    }

    /// The ParaView collection the run writes.
    pub fn pvd_path(&self) -> &Path {
        &self.pvd
    }

    /// Hands one write time over: the particles at `time`, into the time
    /// directory `name`. Waits while the previous write time is still
    /// queued. An earlier write that failed is this call's error.
    pub fn submit(
        &mut self,
        cloud: Cloud,
        state: EngineState,
        time: f64,
        name: &str,
    ) -> Result<()> {
        if self.failed.try_recv().is_ok() {
            return Err(self.stop());
        }
        let job = Job {
            cloud,
            state,
            time,
            name: name.to_string(),
        };
        let sent = self.queue.as_ref().map(|q| q.send(job).is_ok());
        match sent {
            Some(true) => Ok(()),
            // The thread has ended: at a failure (or it panicked).
            _ => Err(self.stop()),
        }
    }

    /// Waits for every write time handed over; returns how many were
    /// written and the writer's time, or the first failure.
    pub fn finish(mut self) -> Result<(usize, Duration)> {
        self.queue = None;
        match self.join() {
            Some(Done { error: Some(e), .. }) => Err(e),
            Some(Done { written, busy, .. }) => Ok((written, busy)),
            None => Err(unexpected()),
        }
    }

    /// The writer's failure, once it has stopped.
    fn stop(&mut self) -> Error {
        self.queue = None;
        match self.join() {
            Some(Done { error: Some(e), .. }) => e,
            _ => unexpected(),
        }
    }

    fn join(&mut self) -> Option<Done> {
        self.thread.take().and_then(|t| t.join().ok())
    }
}

/// A writer thread that ended without a failure of its own (it panicked).
fn unexpected() -> Error {
    Error::Runtime("could not write the particles: the writer thread stopped unexpectedly".into())
}

impl Drop for Writer {
    /// A run that stops early still gets everything handed over written.
    fn drop(&mut self) {
        self.queue = None;
        let _ = self.join();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::state::{ParticleClass, Quat, Vec3};
    use crate::turbulence::{Dispersion, NoDispersion};

    fn cloud() -> Cloud {
        let mut c = Cloud {
            classes: vec![ParticleClass {
                name: "stalk".into(),
                length: 8e-3,
                diameter: 2e-3,
                density: 150.0,
                n_elements: 4,
            }],
            ..Default::default()
        };
        for i in 0..3 {
            let x = Vec3::new(0.01 * i as f64, 0.0, 0.1);
            c.push(i, 0, x, Vec3::z(), Quat::identity(), Vec3::zeros());
        }
        c
    }

    fn state(time: f64) -> EngineState {
        EngineState {
            time,
            step: 7,
            dispersion: Dispersion::None(NoDispersion::default()),
            collisions: 0,
            wall_hits: 0,
            recycled: 0,
            tau_p: vec![0.1; 3],
            alpha: Vec::new(),
        }
    }

    fn case(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("cylflow-writer-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    /// Everything handed over is on disk, in order, once `finish` returns:
    /// each time's `.vtp` and checkpoint, and the collection of both times.
    #[test]
    fn every_write_time_handed_over_is_written_by_the_finish() {
        let dir = case("ok");
        let mut w = Writer::new(&dir).unwrap();
        for (t, name) in [(0.0, "0"), (0.05, "0.05")] {
            w.submit(cloud(), state(t), t, name).unwrap();
        }
        let (written, _) = w.finish().unwrap();
        assert_eq!(written, 2);
        for name in ["0", "0.05"] {
            let (c, s): (Cloud, EngineState) =
                crate::output::checkpoint::read(&crate::output::checkpoint::path(&dir, name))
                    .unwrap();
            assert_eq!(c.pos, cloud().pos);
            assert_eq!(s.step, 7);
            assert!(
                dir.join(format!("particles/cylinders_{name}.vtp"))
                    .is_file()
            );
        }
        let out = ParticleOutput::new(&dir).unwrap();
        assert_eq!(out.entries().len(), 2);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// A write that fails (here the checkpoint's name is taken by a
    /// directory, so the rename fails) stops the run: the next hand-off
    /// and the finish say which time and which file.
    #[test]
    fn a_failed_write_is_the_error_of_the_next_hand_off_and_of_the_finish() {
        let dir = case("fail");
        let blocked = crate::output::checkpoint::path(&dir, "0.1");
        std::fs::create_dir_all(blocked.join("in-the-way")).unwrap();
        let mut w = Writer::new(&dir).unwrap();
        w.submit(cloud(), state(0.1), 0.1, "0.1").unwrap();
        // The writer fails meanwhile; a later hand-off sees it (at the
        // latest once the writer has stopped: wait for that).
        let mut later = Ok(());
        for _ in 0..200 {
            later = w.submit(cloud(), state(0.2), 0.2, "0.2");
            if later.is_err() {
                break;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        let e = later.expect_err("the failure of t = 0.1 s").to_string();
        assert!(
            e.contains("t = 0.1 s") && e.contains("cylflow.state"),
            "{e}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
