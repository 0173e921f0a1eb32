//! The engine's clock: the time and the step index, advanced by
//! [`super::Engine::step`] alone.
//!
//! A driver only anchors it to a time it owns: the coupled run to the
//! solver's time at each export, a frozen run to its grid of whole steps
//! from t = 0. After `k` steps of `dt` from an anchor at `origin` the time
//! is `origin + k dt`, not a sum of `k` steps, so that the written times
//! stay the names the user set (`0.3`, not `0.30000000000000004`).

/// The time (s) and the number of steps since the start of the run (the
/// random streams' step index, part of the checkpoint).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Clock {
    origin: f64,
    /// Steps of `dt` since `origin`.
    ticks: u64,
    /// The step length the anchor counts in (NaN: none yet).
    dt: f64,
    time: f64,
    step: u64,
}

impl Default for Clock {
    fn default() -> Self {
        Clock::at(0.0, 0)
    }
}

impl Clock {
    /// A clock at `time`, `step` steps into the run.
    pub fn at(time: f64, step: u64) -> Self {
        Clock {
            origin: time,
            ticks: 0,
            dt: f64::NAN,
            time,
            step,
        }
    }

    /// The time (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Steps since the start of the run.
    pub fn step(&self) -> u64 {
        self.step
    }

    /// Counts the coming steps of `dt` from `origin + ticks dt`: the time
    /// becomes that (the step index is unchanged). `dt` NaN: the next
    /// step's.
    pub fn anchor(&mut self, origin: f64, ticks: u64, dt: f64) {
        self.origin = origin;
        self.ticks = ticks;
        self.dt = dt;
        self.time = if ticks == 0 {
            origin
        } else {
            origin + ticks as f64 * dt
        };
    }

    /// One step of `dt` done. A step of another length than the anchor's
    /// counts from the current time.
    pub(super) fn tick(&mut self, dt: f64) {
        if dt != self.dt {
            self.anchor(self.time, 0, dt);
        }
        self.ticks += 1;
        self.step += 1;
        self.time = self.origin + self.ticks as f64 * self.dt;
    }
}

#[cfg(test)]
mod tests {
    use super::Clock;

    #[test]
    fn steps_count_from_the_anchor_without_summing() {
        let mut c = Clock::default();
        for _ in 0..3 {
            c.tick(0.1);
        }
        // Not the sum 0.1 + 0.1 + 0.1.
        assert_eq!(c.time(), 3.0 * 0.1);
        assert_eq!(c.step(), 3);
        // A frozen run restarted at step 30 of 1e-3 s: (30 + k) * 1e-3.
        let mut c = Clock::at(0.03, 30);
        c.anchor(0.0, 30, 1e-3);
        c.tick(1e-3);
        assert_eq!(c.time(), 31.0 * 1e-3);
        assert_eq!(c.step(), 31);
        // A coupling step: from the solver's time, sub-steps of dt / 4.
        let mut c = Clock::at(0.0, 0);
        c.anchor(0.7, 0, 0.25e-3);
        for _ in 0..4 {
            c.tick(0.25e-3);
        }
        assert_eq!(c.time(), 0.7 + 4.0 * 0.25e-3);
        // Another step length starts counting from the current time.
        let t = c.time();
        c.tick(1e-3);
        assert_eq!(c.time(), t + 1e-3);
        assert_eq!(c.step(), 5);
    }
}
