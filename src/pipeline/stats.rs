//! What a run did: the wall-clock time of each stage and the counters of
//! the impulse stages, for the end-of-run log.

use crate::contacts::CollisionStats;
use crate::contacts::walls::WallStats;
use crate::packing::PackingStats;
use crate::state::Vec3;
use std::time::Duration;

/// Wall-clock time spent in each stage since the start of the run.
#[derive(Clone, Copy, Debug, Default)]
pub struct StageTimes {
    pub locate: Duration,
    pub gather: Duration,
    pub forces: Duration,
    pub integrate: Duration,
    pub collide: Duration,
    pub walls: Duration,
    /// The packing correction of dense beds.
    pub packing: Duration,
    pub deposit: Duration,
    /// Copying fields to and from the exchange (shm views or files).
    pub exchange: Duration,
    /// Waiting for the gas solver's next export: its own step time, not
    /// the engine's; kept apart so the stage shares above are the engine's.
    pub gas_wait: Duration,
    pub output: Duration,
}

impl StageTimes {
    pub fn total(&self) -> Duration {
        self.locate
            + self.gather
            + self.forces
            + self.integrate
            + self.collide
            + self.walls
            + self.packing
            + self.deposit
            + self.exchange
            + self.output
    }

    /// One line per stage with its share, for the end-of-run log.
    pub fn report(&self) -> String {
        let total = self.total().as_secs_f64().max(1e-12);
        let rows = [
            ("locate", self.locate),
            ("gather", self.gather),
            ("forces", self.forces),
            ("integrate", self.integrate),
            ("collide", self.collide),
            ("packing", self.packing),
            ("walls", self.walls),
            ("deposit", self.deposit),
            ("exchange", self.exchange),
            ("output", self.output),
        ];
        let wait = self.gas_wait.as_secs_f64();
        rows.iter()
            .map(|(name, d)| {
                format!(
                    "  {name:<10} {:>10.3} s  {:>5.1} %",
                    d.as_secs_f64(),
                    100.0 * d.as_secs_f64() / total
                )
            })
            .chain(
                (wait > 0.0).then(|| {
                    format!("  waiting for the gas solver {wait:.3} s (its own step time)")
                }),
            )
            .collect::<Vec<_>>()
            .join("\n")
    }
}

/// Counters accumulated over the run.
#[derive(Clone, Copy, Debug, Default)]
pub struct RunCounters {
    pub steps: u64,
    pub collisions: u64,
    pub wall_hits: u64,
    /// Particles that left the domain through an open boundary and were put
    /// back into the injection region (a riser's return leg).
    pub recycled: u64,
    /// Steps that ran two or more stages in one pass over the blocks of
    /// particles (`pipeline/schedule.rs`).
    pub fused_steps: u64,
    /// Conjugate-gradient iterations of the packing's stress solve, and the
    /// largest velocity correction it made (m/s; [`crate::packing`]).
    pub packing_iterations: u64,
    pub packing_max_correction: f64,
    /// Drifts the wall stage had to stop ([`crate::contacts::walls::WallStats::stopped`]).
    pub wall_stops: u64,
    /// The momentum the walls and plates gave the particles (kg m/s): their
    /// impacts, and their packing contacts with the cells' solids.
    pub wall_impulse: Vec3,
    pub packing_wall_impulse: Vec3,
    /// The momentum the packing's corrections gave the particles (kg m/s).
    pub packing_impulse: Vec3,
}

/// The run's stage times and counters, and the last step's impulse stages.
#[derive(Clone, Debug, Default)]
pub struct RunReport {
    pub times: StageTimes,
    pub counters: RunCounters,
    pub last_collisions: CollisionStats,
    pub last_walls: WallStats,
    pub last_packing: PackingStats,
}
