//! The output of a run, written in the background: at each write time the
//! engine hands a copy of the particles (and of what the checkpoint holds
//! beside them) to a writer thread and goes on with the next step.
//!
//! Why: one write time of the Goldschmidt bed's 24,750 beads takes about
//! 90 ms (the `.vtp`'s XML text and the checkpoint, each written through a
//! temporary file with fsync and rename; `cargo bench --bench output`),
//! against 1.4 ms for the copy. Written in line, the output stage took 2.6
//! s (14 %) of a 19.1 s run of 1 s of the bed with an adjustable step (21
//! write times); in the background the copies take 0.03 s and the writer's
//! 2.2 s overlap with the steps and, with a serial gas solver, with the
//! time the engine waits for it, when the second core is idle. (With the
//! gas decomposed, or `--threads` at the core count, the writer shares the
//! cores with them for those 2.2 s.) The run took 16.6 s, the same bits
//! (measured when the writer came; README, Benchmarks, for what the writes
//! still cost the steps beside them).
//!
//! What stays as it was: the files of one write time are complete when
//! their names appear (temporary file and rename), the write times are
//! written in order (one writer; a hand-off waits until it has finished the
//! write time before, so that at most one is being written and one waits),
//! and the run does not end, successfully or not, before everything handed
//! over is written ([`Writer::finish`], and the drop of a writer that was
//! not finished). A write that fails stops the run at the next step
//! ([`Writer::check`]), or at the next hand-off or the end if those come
//! first, with the time and the file that failed. What a run cannot do is finish writing when it is killed
//! (SIGKILL, or a batch system's SIGTERM): then the write time under way is
//! lost, as it was when the engine wrote in line. The time directories
//! before it are complete; a restart goes on from the latest of them
//! (`startFrom startTime; startTime T;`: `cylflow run` says so when the
//! latest time has gas fields but no checkpoint).

use std::path::{Path, PathBuf};
use std::sync::mpsc::{SyncSender, sync_channel};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use super::ParticleOutput;
use crate::error::{Error, Result};
use crate::pipeline::EngineState;
use crate::state::Cloud;

/// One write time: the particles, the rest of the checkpoint (its time
/// the write time's), where.
struct Job {
    cloud: Cloud,
    state: EngineState,
    name: String,
}

/// A write time that could not be written: the error of the writer, and of
/// a coupled run that cannot name the time directory ("the particle engine
/// could not write t = .. s: ...").
pub fn write_failure(time: f64, e: impl std::fmt::Display) -> Error {
    Error::Runtime(format!(
        "could not write t = {} s: {e}",
        crate::times::display_time(time)
    ))
}

/// What the writer thread reports when it ends. Its errors read "could
/// not write t = .. s: ..." (after "the particle engine" in a coupled run).
struct Done {
    written: usize,
    busy: Duration,
    /// The first failure (the writer stops at it).
    error: Option<Error>,
}

/// What a run wrote: its ParaView collection, the write times and the
/// writer's time. Displayed for the end-of-run log: "PVD (N write times,
/// X s of writing in the background)".
#[derive(Debug)]
pub struct Written {
    pub pvd: PathBuf,
    pub times: usize,
    pub busy: Duration,
}

impl std::fmt::Display for Written {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} ({} write time{}, {:.2} s of writing in the background)",
            self.pvd.display(),
            self.times,
            if self.times == 1 { "" } else { "s" },
            self.busy.as_secs_f64()
        )
    }
}

/// The background writer of a run's particles and checkpoints.
pub struct Writer {
    queue: Option<SyncSender<Job>>,
    thread: Option<JoinHandle<Done>>,
    /// What the thread ended with, once joined: the write times and the
    /// writer's time, or the failure (kept for later hand-offs and the
    /// finish).
    ended: Option<std::result::Result<(usize, Duration), String>>,
    pvd: PathBuf,
}

impl Writer {
    /// Opens the output of `case` ([`ParticleOutput::new`]) and starts the
    /// writer thread.
    pub fn new(case: &Path) -> Result<Writer> {
        let mut out = ParticleOutput::new(case)?;
        let pvd = out.pvd_path();
        let case = case.to_path_buf();
        // A rendezvous: a hand-off waits until the writer takes it.
        // Once the thread has stopped at a failure, its end of the channel
        // is gone and the next hand-off is refused.
        let (queue, jobs) = sync_channel::<Job>(0);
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
                    let time = job.state.time;
                    let r = out.write(&job.cloud, time, &job.name).and_then(|_| {
                        super::checkpoint::write(&case, &job.name, &job.cloud, &job.state)
                    });
                    done.busy += t0.elapsed();
                    match r {
                        Ok(_) => done.written += 1,
                        Err(e) => {
                            done.error = Some(write_failure(time, e));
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
            ended: None,
            pvd,
        })
    }

    /// Hands one write time over: the particles at `state.time`, into the
    /// time directory `name`. Waits while the writer is still busy with the
    /// write time before. An earlier write that failed is this call's error.
    pub fn submit(&mut self, cloud: Cloud, state: EngineState, name: &str) -> Result<()> {
        super::pvd::check_time(state.time, name).map_err(|e| write_failure(state.time, e))?;
        let job = Job {
            cloud,
            state,
            name: name.to_string(),
        };
        match self.queue.as_ref().map(|q| q.send(job).is_ok()) {
            Some(true) => Ok(()),
            // The thread has ended: at a failure (or it panicked).
            _ => Err(self.stopped()),
        }
    }

    /// The writer's failure, if it has stopped at one: the run calls this
    /// every step, so that a write that failed stops the run at once rather
    /// than a whole write interval later, at the next hand-off (`Ok` while
    /// the thread runs: a load of its state, no wait).
    pub fn check(&mut self) -> Result<()> {
        if self.thread.as_ref().is_some_and(|t| !t.is_finished()) {
            return Ok(());
        }
        Err(self.stopped())
    }

    /// Why a thread that ended before the run closed it ended: its failure,
    /// or (it panicked) that it stopped unexpectedly.
    fn stopped(&mut self) -> Error {
        match self.end() {
            Err(msg) => Error::Runtime(msg.clone()),
            Ok(_) => unexpected(),
        }
    }

    /// Waits for every write time handed over; returns what was written,
    /// or the first failure.
    pub fn finish(mut self) -> Result<Written> {
        match self.end().clone() {
            Ok((times, busy)) => Ok(Written {
                pvd: std::mem::take(&mut self.pvd),
                times,
                busy,
            }),
            Err(msg) => Err(Error::Runtime(msg)),
        }
    }

    /// Closes the hand-offs and waits for the thread (once): what it ended
    /// with.
    fn end(&mut self) -> &std::result::Result<(usize, Duration), String> {
        let (queue, thread) = (&mut self.queue, &mut self.thread);
        self.ended.get_or_insert_with(|| {
            *queue = None;
            match thread.take().map(JoinHandle::join) {
                Some(Ok(Done {
                    error: None,
                    written,
                    busy,
                })) => Ok((written, busy)),
                Some(Ok(Done { error: Some(e), .. })) => Err(e.to_string()),
                _ => Err(unexpected().to_string()),
            }
        })
    }
}

/// A writer thread that ended without a failure of its own (it panicked).
fn unexpected() -> Error {
    Error::Runtime("could not write the particles: the writer thread stopped unexpectedly".into())
}

impl Drop for Writer {
    /// A run that stops early still gets everything handed over written.
    fn drop(&mut self) {
        let _ = self.end();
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
            w.submit(cloud(), state(t), name).unwrap();
        }
        let written = w.finish().unwrap();
        assert_eq!(written.times, 2);
        assert_eq!(written.pvd, dir.join("particles/cylinders.pvd"));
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

    /// A writer handed t = 0.1 s in a case where its checkpoint's name is
    /// taken by a directory, so that its rename fails.
    fn failing_writer(name: &str) -> (PathBuf, Writer) {
        let dir = case(name);
        let blocked = crate::output::checkpoint::path(&dir, "0.1");
        std::fs::create_dir_all(blocked.join("in-the-way")).unwrap();
        let mut w = Writer::new(&dir).unwrap();
        w.submit(cloud(), state(0.1), "0.1").unwrap();
        (dir, w)
    }

    /// `f` until it fails, for at most 10 s: the last result.
    fn until_err(mut f: impl FnMut() -> Result<()>) -> Result<()> {
        let mut r = Ok(());
        for _ in 0..1000 {
            r = f();
            if r.is_err() {
                break;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        r
    }

    /// A write that fails (here the checkpoint's name is taken by a
    /// directory, so the rename fails) stops the run: the next hand-off
    /// and the finish say which time and which file.
    #[test]
    fn a_failed_write_is_the_error_of_the_next_hand_off_and_of_the_finish() {
        let (dir, mut w) = failing_writer("fail");
        // The writer fails meanwhile; a later hand-off sees it (at the
        // latest once the writer has stopped: wait for that).
        let later = until_err(|| w.submit(cloud(), state(0.2), "0.2"));
        let e = later.expect_err("the failure of t = 0.1 s").to_string();
        assert!(
            e.contains("t = 0.1 s") && e.contains("cylflow.state"),
            "{e}"
        );
        let e = w.finish().expect_err("the finish fails too").to_string();
        assert!(e.contains("t = 0.1 s"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// A time the output cannot name is refused at its hand-off, as the
    /// error of that time, and the writer goes on with the next.
    #[test]
    fn a_bad_time_name_is_refused_at_the_hand_off() {
        let dir = case("name");
        let mut w = Writer::new(&dir).unwrap();
        let e = w
            .submit(cloud(), state(0.1), "a/b")
            .expect_err("a name with a slash")
            .to_string();
        assert!(e.contains("t = 0.1 s") && e.contains("'a/b'"), "{e}");
        w.submit(cloud(), state(0.2), "0.2").unwrap();
        assert_eq!(w.finish().unwrap().times, 1);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// The failure is known without another hand-off: `check`, which the
    /// run calls every step, returns it once the writer has stopped, and
    /// keeps returning it; while the writer works it is `Ok`.
    #[test]
    fn a_failed_write_is_seen_by_the_next_check() {
        let idle = case("check-idle");
        let mut w = Writer::new(&idle).unwrap();
        assert!(w.check().is_ok(), "a writer at work is fine");
        assert_eq!(w.finish().unwrap().times, 0);
        std::fs::remove_dir_all(&idle).unwrap();
        let (dir, mut w) = failing_writer("check");
        let seen = until_err(|| w.check());
        let e = seen.expect_err("the failure of t = 0.1 s").to_string();
        assert!(
            e.contains("t = 0.1 s") && e.contains("cylflow.state"),
            "{e}"
        );
        let again = w.check().expect_err("still failed").to_string();
        assert_eq!(again, e);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
