//! The one scheduler of the particle step: a plan of passes over blocks of
//! particles ([`crate::block`]), and between the passes the stages that need
//! every particle at once.
//!
//! Locate, forces, integrate, the packing corrections and walls (with the
//! drift) read and write only their own particle's state and the gas (the
//! corrections: the packing's fields of the step, fixed by then), so a
//! pass runs any run of them
//! on one block after the other, the blocks in parallel: one trip over the
//! particle arrays and one hand-off to the thread pool per pass, with the
//! same numbers as one stage per pass ("staged", [`StepOptions::fuse_stages`]
//! off, which tests and benchmarks compare against). What separates passes:
//!
//! - gather, before the forces: an analytic gas is sampled and the turbulent
//!   eddies advanced for all particles at once;
//! - collide and the packing's part over all particles, before the walls:
//!   collisions pair particles across blocks, and the packing's stress needs
//!   every particle's solids fraction; the packing's per-particle
//!   corrections then run in the walls' pass, before the walls, which sweep
//!   the drift these impulses changed.
//!
//! A stage the scene does not need is not in the plan: no gather without an
//! analytic gas or dispersion, no collide without collisions, no packing
//! without solids stress.
//!
//! [`StepOptions::fuse_stages`]: super::StepOptions::fuse_stages

use super::outflow::{Outflow, StepAt, apply_outflow};
use super::stats::RunCounters;
use crate::block::{self, Block, BlockParts};
use crate::contacts::walls::{WallChunk, WallSet, WallSettings, WallStats};
use crate::error::{Error, Result};
use crate::mesh::Mesh;
use crate::packing::Packing;
use crate::physics::drag::ClassConstants;
use crate::physics::{ForceCtx, GasAt};
use crate::state::Vec3;
use std::time::{Duration, Instant};

/// A stage that works on a block of particles, in step order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BlockStage {
    /// Stage 1: element positions and cells.
    Locate = 0,
    /// Stage 3: element forces, their sums, the drag linearisation.
    Forces = 1,
    /// Stage 4: the 6-DOF kick and the coming drift.
    Integrate = 2,
    /// The packing correction's part per particle (after its part over
    /// all particles, [`Item::Packing`]): each particle's velocity change
    /// into its velocity and drift.
    Pack = 3,
    /// Stage 6 and the drift: wall impacts on the coming displacement, then
    /// the particles move.
    Walls = 4,
}

/// The block stages, in step order.
const BLOCK_STAGES: [BlockStage; 5] = [
    BlockStage::Locate,
    BlockStage::Forces,
    BlockStage::Integrate,
    BlockStage::Pack,
    BlockStage::Walls,
];

impl BlockStage {
    fn name(self) -> &'static str {
        match self {
            BlockStage::Locate => "locate",
            BlockStage::Forces => "forces",
            BlockStage::Integrate => "integrate",
            BlockStage::Pack => "packing corrections",
            BlockStage::Walls => "walls, drift",
        }
    }
}

/// The block stages one pass runs on each block, in step order.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Pass(u8);

impl Pass {
    pub const fn of(stages: &[BlockStage]) -> Pass {
        let mut bits = 0u8;
        let mut i = 0;
        while i < stages.len() {
            bits |= 1 << stages[i] as u8;
            i += 1;
        }
        Pass(bits)
    }

    pub fn has(self, s: BlockStage) -> bool {
        self.0 & (1 << s as u8) != 0
    }

    fn stages(self) -> impl Iterator<Item = BlockStage> {
        BLOCK_STAGES.into_iter().filter(move |&s| self.has(s))
    }

    fn len(self) -> usize {
        self.0.count_ones() as usize
    }

    /// The stages after the locate (what a block that stopped at a
    /// particle outside the mesh still has to run).
    fn after_locate(self) -> Pass {
        Pass(self.0 & !(1 << BlockStage::Locate as u8))
    }

    /// "locate, forces, integrate", for messages.
    pub fn name(self) -> String {
        self.stages()
            .map(BlockStage::name)
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// One item of a step's plan.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Item {
    /// A pass over the blocks of particles.
    Blocks(Pass),
    /// Stage 2 over all particles: the analytic gas's samples, the eddies.
    Gather,
    /// Stage 5: the collisions.
    Collide,
    /// The packing correction of dense beds: its part over all particles
    /// (the cell fields and the implicit stress); each particle's share
    /// follows in the walls' pass ([`BlockStage::Pack`]).
    Packing,
}

impl Item {
    /// "locate, forces", "collide", ..., for messages.
    pub fn name(self) -> String {
        match self {
            Item::Blocks(p) => p.name(),
            Item::Gather => "gather".into(),
            Item::Collide => "collide".into(),
            Item::Packing => "packing".into(),
        }
    }
}

/// What decides a step's plan.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Needs {
    /// Several stages per pass (else one: "staged").
    pub fuse: bool,
    /// A gather stage: an analytic gas or turbulent dispersion.
    pub gather: bool,
    pub collide: bool,
    pub packing: bool,
}

/// A step's plan: at most 8 items, no allocation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Plan {
    items: [Option<Item>; 8],
}

impl Plan {
    /// The plan of a step with these needs.
    pub fn of(n: Needs) -> Plan {
        use BlockStage::*;
        let mut plan = Plan::default();
        let mut at = 0;
        let mut push = |item: Item| {
            plan.items[at] = Some(item);
            at += 1;
        };
        // The walls join the last pass unless an impulse stage comes
        // between it and them.
        let impulses = n.collide || n.packing;
        let walls: &[BlockStage] = if impulses { &[] } else { &[Walls] };
        match (n.fuse, n.gather) {
            (true, false) => push(Item::Blocks(pass(&[Locate, Forces, Integrate], walls))),
            (true, true) => {
                push(Item::Blocks(Pass::of(&[Locate])));
                push(Item::Gather);
                push(Item::Blocks(pass(&[Forces, Integrate], walls)));
            }
            (false, gather) => {
                push(Item::Blocks(Pass::of(&[Locate])));
                if gather {
                    push(Item::Gather);
                }
                push(Item::Blocks(Pass::of(&[Forces])));
                push(Item::Blocks(Pass::of(&[Integrate])));
            }
        }
        if n.collide {
            push(Item::Collide);
        }
        if n.packing {
            push(Item::Packing);
            if !n.fuse {
                push(Item::Blocks(Pass::of(&[Pack])));
            }
        }
        if impulses || !n.fuse {
            // The packing's per-particle part rides on the walls' pass:
            // the same order (pack, then walls, particle by particle), one
            // trip over the velocities and drifts instead of two (dense
            // bed, one thread: a pass of its own was 17 ns per bead-step).
            let pack: &[BlockStage] = if n.packing && n.fuse { &[Pack] } else { &[] };
            push(Item::Blocks(pass(pack, &[Walls])));
        }
        plan
    }

    pub fn items(&self) -> impl Iterator<Item = Item> + '_ {
        self.items.iter().map_while(|i| *i)
    }

    /// Whether a pass runs two or more stages.
    pub fn fuses(&self) -> bool {
        self.items()
            .any(|i| matches!(i, Item::Blocks(p) if p.len() > 1))
    }

    /// "locate, forces, integrate | collide | walls, drift": the passes and
    /// stages in order, for the end-of-run log.
    pub fn describe(&self) -> String {
        self.items().map(Item::name).collect::<Vec<_>>().join(" | ")
    }
}

/// `first` followed by `more`.
fn pass(first: &[BlockStage], more: &[BlockStage]) -> Pass {
    Pass(Pass::of(first).0 | Pass::of(more).0)
}

/// Particles per block of a pass. A pass of several stages: at least 16
/// blocks per thread, so that a thread that starts late (waking a sleeping
/// worker took 25-35 us on the 2-core test machine) or finishes early
/// steals blocks from the other instead of waiting for it (and falls asleep
/// less often at the end of a pass), and between 32 and 256 cylinders (of 4
/// elements, 6-50 us of work: far above the cost of a task, and at most
/// ~90 kB of particle and element data, which stays in the cache from the
/// locate to the walls). Measured with step_best, 1e3 cylinders on 2
/// threads: blocks of 256 gave 25 M element-steps/s, of 64 gave 29-38 M;
/// 1e4: 31 and 40 M; criterion, 1e3 on 2 threads, blocks of 125 / 64 / 32:
/// 35-40 / 36-39 / 38-40 M.
///
/// A pass of the walls alone (after the collisions or the packing; with
/// the packing's per-particle part, or that part alone) takes
/// blocks of 2048: most particles leave the wall stage at its broad phase,
/// tens of ns each, and blocks of 256 cost the dense bed 2 ns per
/// particle-step more in tasks (16.5 against 14.6 ns, one thread); a pass
/// of the locate alone (before a gather) 1024, ~10 us of work.
pub fn leaf_size(pass: Pass, n: usize, threads: usize) -> usize {
    use BlockStage::*;
    const WALLS_PASSES: [Pass; 3] = [
        Pass::of(&[Walls]),
        Pass::of(&[Pack, Walls]),
        Pass::of(&[Pack]),
    ];
    if WALLS_PASSES.contains(&pass) {
        2048
    } else if pass == Pass::of(&[Locate]) {
        1024
    } else {
        (n / (16 * threads.max(1))).clamp(32, 256)
    }
}

/// What a pass reads besides the blocks: the mesh (None: an unbounded
/// analytic gas), the class constants, the force stage's inputs when it has
/// the forces, the walls when it has them, the step length, and for a
/// particle outside the mesh the outflow policy.
pub struct PassCtx<'a, G> {
    pub pass: Pass,
    pub mesh: Option<&'a Mesh>,
    pub consts: &'a [ClassConstants],
    pub forces: Option<ForceCtx<'a, G>>,
    pub walls: Option<(&'a WallSet, &'a WallSettings)>,
    /// The packing stage, prepared for this step, when the pass has its
    /// per-particle part.
    pub packing: Option<&'a Packing>,
    pub dt: f64,
}

/// What the blocks of a pass report: their wall impacts, the thread time
/// spent in each block stage, and the particle ranges of blocks that
/// stopped after the locate (a particle outside the mesh; empty, so not
/// allocated, in the common case).
#[derive(Default)]
struct PassOut {
    walls: WallStats,
    packing_impulse: Vec3,
    thread_time: [Duration; BLOCK_STAGES.len()],
    stopped: Vec<std::ops::Range<usize>>,
}

impl PassOut {
    fn sum(mut a: PassOut, b: PassOut) -> PassOut {
        a.walls = a.walls.sum(b.walls);
        a.packing_impulse += b.packing_impulse;
        for (x, y) in a.thread_time.iter_mut().zip(b.thread_time) {
            *x += y;
        }
        a.stopped.extend(b.stopped);
        a
    }
}

/// The wall-clock time of a pass shared out among its stages in proportion
/// to the threads' time in each, and its wall impacts.
pub struct PassTimes {
    pub wall_time: [Duration; BLOCK_STAGES.len()],
    pub walls: WallStats,
    /// The momentum the packing corrections of the pass add up to (kg m/s).
    pub packing_impulse: Vec3,
}

impl<G: GasAt> PassCtx<'_, G> {
    /// The stages after the locate on one block.
    fn advance(&self, pass: Pass, mut b: Block, out: &mut PassOut) -> Result<()> {
        if pass.has(BlockStage::Forces)
            && let Some(f) = &self.forces
        {
            let t = Instant::now();
            f.block(b.reborrow())?;
            out.thread_time[BlockStage::Forces as usize] += t.elapsed();
        }
        if pass.has(BlockStage::Integrate) {
            let t = Instant::now();
            crate::dynamics::advance_block(self.consts, b.reborrow(), self.dt)?;
            out.thread_time[BlockStage::Integrate as usize] += t.elapsed();
        }
        if pass.has(BlockStage::Pack) {
            let (Some(p), Some(mesh)) = (self.packing, self.mesh) else {
                return Err(Error::Runtime(
                    "particle step: a pass with the packing corrections but no packing \
                     stage or no mesh"
                        .into(),
                ));
            };
            let t = Instant::now();
            out.packing_impulse += p.correct_block(mesh, self.consts, &mut b, self.dt)?;
            out.thread_time[BlockStage::Pack as usize] += t.elapsed();
        }
        if pass.has(BlockStage::Walls) {
            let t = Instant::now();
            if let Some((w, settings)) = self.walls {
                out.walls = out
                    .walls
                    .sum(w.chunk(settings, self.dt, wall_chunk(&mut b)));
            }
            crate::dynamics::drift_block(&mut b);
            out.thread_time[BlockStage::Walls as usize] += t.elapsed();
        }
        Ok(())
    }

    /// One block: the locate if the pass has it (a block with a particle
    /// outside the mesh stops there), then the other stages.
    fn leaf(&self, mut b: Block) -> Result<PassOut> {
        let mut out = PassOut::default();
        if self.pass.has(BlockStage::Locate) {
            let t = Instant::now();
            let lost = match self.mesh {
                Some(m) => crate::mesh::locate_block(m, self.consts, b.reborrow())?,
                None => {
                    crate::mesh::element_positions_block(self.consts, b.reborrow())?;
                    0
                }
            };
            out.thread_time[BlockStage::Locate as usize] = t.elapsed();
            if lost > 0 {
                out.stopped.push(b.first..b.first + b.len());
                return Ok(out);
            }
        }
        self.advance(self.pass.after_locate(), b, &mut out)?;
        Ok(out)
    }

    /// The pass over all particles, the blocks in parallel. A block that
    /// stopped at a particle outside the mesh runs the rest of its stages
    /// once the outflow policy has placed or rejected that particle.
    pub fn run(
        &self,
        mut parts: BlockParts<'_>,
        outflow: Outflow,
        at: StepAt,
        counters: &mut RunCounters,
    ) -> Result<PassTimes> {
        let start = Instant::now();
        let all = parts.all()?;
        let leaf = leaf_size(self.pass, all.len(), rayon::current_num_threads());
        let mut out = block::for_each(all, leaf, &|b| self.leaf(b), &PassOut::sum)?;
        if !out.stopped.is_empty() {
            let mesh = self.mesh.ok_or_else(|| {
                Error::Runtime("particle step: a particle lost without a mesh".into())
            })?;
            apply_outflow(mesh, outflow, at, parts.cloud, counters)?;
            let rest = self.pass.after_locate();
            for r in std::mem::take(&mut out.stopped) {
                self.advance(rest, parts.all()?.range(r)?, &mut out)?;
            }
        }
        // The pass's wall-clock time, shared out by the threads' times.
        let wall = start.elapsed();
        let busy: Duration = out.thread_time.iter().sum();
        let share = |t: Duration| {
            if busy.is_zero() {
                Duration::ZERO
            } else {
                wall.mul_f64(t.as_secs_f64() / busy.as_secs_f64())
            }
        };
        Ok(PassTimes {
            wall_time: out.thread_time.map(share),
            walls: out.walls,
            packing_impulse: out.packing_impulse,
        })
    }
}

/// The wall stage's view of a block: impacts change its velocities, body
/// angular velocities and drifts.
fn wall_chunk<'b>(b: &'b mut Block) -> WallChunk<'b> {
    WallChunk {
        v: b.vel,
        w: b.omega,
        x: b.pos,
        q: b.q,
        class: b.class,
        drift: Some(b.drift),
        cell: Some(b.cell),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every combination of needs gives a plan that fits its array, runs
    /// each block stage once, in step order, ends with the walls, and has
    /// the packing corrections exactly when it has the packing, after its
    /// part over all particles.
    #[test]
    fn every_plan_runs_each_stage_once_in_order() {
        for bits in 0..16u8 {
            let needs = Needs {
                fuse: bits & 1 != 0,
                gather: bits & 2 != 0,
                collide: bits & 4 != 0,
                packing: bits & 8 != 0,
            };
            let plan = Plan::of(needs);
            let stages: Vec<BlockStage> = plan
                .items()
                .filter_map(|i| match i {
                    Item::Blocks(p) => Some(p),
                    _ => None,
                })
                .flat_map(Pass::stages)
                .collect();
            let expected: Vec<BlockStage> = BLOCK_STAGES
                .into_iter()
                .filter(|&s| s != BlockStage::Pack || needs.packing)
                .collect();
            assert_eq!(stages, expected, "{needs:?}: {}", plan.describe());
            let items: Vec<Item> = plan.items().collect();
            assert!(
                matches!(items.last(), Some(Item::Blocks(p)) if p.has(BlockStage::Walls)),
                "{needs:?}: {}",
                plan.describe()
            );
            let at = |f: &dyn Fn(&Item) -> bool| items.iter().position(f);
            if needs.packing {
                let prepare = at(&|i| *i == Item::Packing).expect("the packing item");
                let pack = at(&|i| matches!(i, Item::Blocks(p) if p.has(BlockStage::Pack)));
                assert!(pack > Some(prepare), "{needs:?}: {}", plan.describe());
            }
            assert_eq!(plan.fuses(), needs.fuse, "{needs:?}: {}", plan.describe());
        }
    }
}
