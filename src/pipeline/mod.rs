//! The particle step, as section 2 of the paper describes it, one stage per
//! module and a timer per stage:
//!
//! 1. locate    ([`crate::mesh`]): elements and centroids in mesh cells;
//! 2. gather    ([`crate::gas`], [`crate::turbulence`]): the gas each element
//!    feels, with the turbulent fluctuation from k and epsilon (cell fields
//!    are read in place by the force stage through [`crate::gas::CellGas`]:
//!    a stored copy per element was the step's largest memory stream);
//! 3. forces    ([`crate::physics`]): element drag, pressure gradient,
//!    buoyancy, summed to a force and a torque about the centroid;
//! 4. integrate ([`crate::dynamics`]): 6-DOF rigid dynamics, quaternions;
//! 5. collide   ([`crate::contacts`]): modified Nanbu pairing, rigid impacts;
//!    then the packing correction of dense beds ([`crate::packing`]);
//! 6. walls     ([`crate::contacts::walls`]): impacts on the mesh's wall faces, for the
//!    coming drift (so that nothing tunnels), then the drift;
//! 7. deposit   ([`crate::coupling`]): once per coupling step, the per-cell
//!    volume fraction, Ksl, Us and k-epsilon sources for the gas.
//!
//! The exchange with the gas solver (stage 8) is driven by
//! [`crate::coupled`].
//!
//! An [`Engine`] is the particle state ([`ParticleState`]: the cloud, the
//! clock, what a checkpoint holds), the stages with their settings
//! ([`Stages`]), the options of the step ([`StepOptions`]), the run's
//! report ([`RunReport`]) and a workspace of scratch buffers sized once.
//! [`Engine::step`] runs the step's plan (`schedule.rs`): passes over blocks
//! of particles for the stages that read only their own particle, and
//! between them the stages that need all particles at once.

mod clock;
mod outflow;
mod schedule;
mod setup;
mod stats;

pub use clock::Clock;
pub use outflow::Outflow;
pub use setup::EngineSetup;
pub use stats::{RunCounters, RunReport, StageTimes};

use crate::block::BlockParts;
use crate::contacts::CollisionStage;
use crate::contacts::walls::{WallSet, WallSettings, WallStats};
use crate::coupling::{CellFields, CellNeighbours, Deposit, DepositStats, ElementData, GasCells};
use crate::error::{Error, Result};
use crate::gas::{CellGas, GasProperties, GasSource, Interpolation};
use crate::mesh::Mesh;
use crate::physics::{ForceCtx, ForceSettings, ForceWorkspace, GasAt, GasSample};
use crate::state::{Cloud, Vec3};
use crate::turbulence::{Dispersion, SeenGas, TurbulentDispersion};
use outflow::StepAt;
use rayon::prelude::*;
use schedule::{BlockStage, Item, Needs, Pass, PassCtx, Plan};
use std::time::Instant;

/// Runs one stage and adds its wall-clock time to the stage's timer.
macro_rules! stage {
    ($timer:expr, $call:expr) => {{
        let t0 = Instant::now();
        let r = $call;
        $timer += t0.elapsed();
        r
    }};
}

/// The particles and everything else their next step depends on: what a
/// checkpoint holds (with the dispersion's eddies and the gas's voidage,
/// which live with their stages).
pub struct ParticleState {
    pub cloud: Cloud,
    /// The time and the step index; [`Engine::step`] advances it.
    pub clock: Clock,
    /// Particle response times of the last force stage (turbulence input;
    /// part of the checkpoint so that a restart continues bit for bit).
    pub tau_p: Vec<f64>,
}

/// The stages of the step and their settings, in step order.
pub struct Stages {
    /// The mesh (None: an unbounded analytic gas).
    pub mesh: Option<Mesh>,
    /// Stage 2: the gas (cell fields or analytic) and its properties.
    pub gas: GasSource,
    pub gas_props: GasProperties,
    pub gravity: Vec3,
    /// The run's seed of every random stream.
    pub seed: u64,
    pub interpolation: Interpolation,
    /// Stage 2: turbulent dispersion (settings and each particle's eddy).
    pub dispersion: Dispersion,
    /// Stage 3.
    pub force_settings: ForceSettings,
    /// Stage 5.
    pub collisions: CollisionStage,
    /// The packing correction of dense beds (`solidsStress` of the case
    /// dictionary, [`crate::packing`]), every step; None when off.
    pub packing: Option<crate::packing::Packing>,
    /// Stage 6: the wall faces and plates, and the impact law.
    pub walls: WallSet,
    pub wall_settings: WallSettings,
    /// Particles that leave through an open boundary.
    pub outflow: Outflow,
    /// Stage 7, and the cell neighbours of its spreading.
    pub deposit: Deposit,
    pub neighbours: Option<CellNeighbours>,
}

/// How the next steps run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StepOptions {
    /// Whether the steps keep each element's force and drag coefficient
    /// (`cloud.elem_force`, `ForceWorkspace::elem_beta`) for
    /// [`Engine::deposit`]. Only the deposit reads them, so the coupling
    /// loop keeps them on the last sub-step of a coupling step alone and a
    /// frozen-gas run never: 48 bytes per element and step not written.
    pub keep_element_forces: bool,
    /// Run several block stages in one pass over the blocks of particles
    /// (`schedule.rs`); false runs one stage per pass ("staged"). The
    /// numbers are the same either way (tests and benchmarks compare).
    pub fuse_stages: bool,
}

impl Default for StepOptions {
    fn default() -> Self {
        StepOptions {
            keep_element_forces: true,
            fuse_stages: true,
        }
    }
}

/// Scratch buffers of the step, sized once (no allocation inside a step).
struct Workspace {
    forces: ForceWorkspace,
    /// An analytic gas's sample per element (empty for cell fields).
    samples: Vec<GasSample>,
    elem_fluct: Vec<Vec3>,
    seen_k: Vec<f64>,
    seen_eps: Vec<f64>,
    rel_speed: Vec<f64>,
    elem_volume: Vec<f64>,
    cell_volumes: Vec<f64>,
}

/// Everything that moves the particles of one run.
pub struct Engine {
    pub state: ParticleState,
    pub stages: Stages,
    pub options: StepOptions,
    pub report: RunReport,
    /// Whether the last step kept the element forces (checked by the
    /// deposit).
    elements_kept: bool,
    work: Workspace,
}

/// What a checkpoint holds beside the cloud: everything else the next step
/// depends on, so that a restart continues bit for bit.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct EngineState {
    pub time: f64,
    pub step: u64,
    pub dispersion: Dispersion,
    pub collisions: u64,
    pub wall_hits: u64,
    pub recycled: u64,
    pub tau_p: Vec<f64>,
    /// The gas volume fraction the particles see (the last deposit), so
    /// that the first step after a restart uses the same voidage in the drag.
    pub alpha: Vec<f64>,
}

impl Engine {
    /// What a checkpoint holds beside the cloud (written with it by
    /// [`crate::output::checkpoint::write`]).
    pub fn checkpoint_state(&self) -> EngineState {
        EngineState {
            time: self.state.clock.time(),
            step: self.state.clock.step(),
            dispersion: self.stages.dispersion.clone(),
            collisions: self.report.counters.collisions,
            wall_hits: self.report.counters.wall_hits,
            recycled: self.report.counters.recycled,
            tau_p: self.state.tau_p.clone(),
            alpha: match &self.stages.gas {
                GasSource::Cells(f) => f.alpha.clone(),
                GasSource::Analytic(_) => Vec::new(),
            },
        }
    }

    /// Continues from a checkpoint's state (the cloud is the checkpoint's
    /// too): the clock, the random streams' step, the dispersion state, the
    /// counters, and the voidage the particles saw.
    pub fn restore(&mut self, s: EngineState) {
        self.state.clock = Clock::at(s.time, s.step);
        self.stages.dispersion = s.dispersion;
        if s.tau_p.len() == self.state.tau_p.len() {
            self.state.tau_p = s.tau_p;
        }
        if !s.alpha.is_empty() {
            self.set_alpha(&s.alpha);
        }
        self.report.counters = RunCounters {
            steps: 0,
            collisions: s.collisions,
            wall_hits: s.wall_hits,
            recycled: s.recycled,
            ..Default::default()
        };
    }

    /// The time (s).
    pub fn time(&self) -> f64 {
        self.state.clock.time()
    }

    /// What the step needs this time (see `schedule.rs`).
    fn needs(&self, dt: f64) -> Needs {
        Needs {
            fuse: self.options.fuse_stages,
            gather: matches!(self.stages.gas, GasSource::Analytic(_))
                || !matches!(self.stages.dispersion, Dispersion::None(_)),
            collide: self.stages.collisions.is_active(self.state.cloud.len(), dt),
            packing: self.stages.packing.is_some() && self.stages.mesh.is_some(),
        }
    }

    /// One particle step of length `dt`: the algorithm of section 2.
    ///
    /// Kick, impulses, drift: the integrator changes the velocities and
    /// orientations and computes each particle's displacement over the step
    /// (its drift); the collisions, the packing correction and the walls
    /// then change the velocities and the drift alike (an impulse's velocity
    /// change times dt), and the particles move last. The wall stage sweeps
    /// the very displacement the particle then makes, whatever force caused
    /// it, so no centroid crosses a wall or a plate
    /// ([`crate::contacts::walls::WallChunk`]).
    ///
    /// On an error the particle state is partly advanced (some particles
    /// or blocks of particles may have moved, others not), so a run stops
    /// there; it restarts from its last written time.
    pub fn step(&mut self, dt: f64) -> Result<()> {
        let plan = Plan::of(self.needs(dt));
        let (step, time) = (self.state.clock.step(), self.state.clock.time());
        // (The stage's name only on an error: no allocation in a step.)
        let at = |item: Item| move |e: Error| e.in_stage(&item.name(), step, time);
        // Set again once the stages that write the element forces are done.
        self.elements_kept = false;
        // The workspace for this cloud, once per step (the passes' blocks
        // check the lengths).
        self.work.forces.prepare(&self.state.cloud);
        self.work.forces.skip_elements = !self.options.keep_element_forces;
        let mut walls = WallStats::default();
        let mut collisions = Default::default();
        for item in plan.items() {
            match item {
                Item::Blocks(pass) => {
                    let w = self.blocks(pass, dt).map_err(at(item))?;
                    walls = walls.sum(w);
                }
                Item::Gather => {
                    stage!(self.report.times.gather, self.gather(dt)).map_err(at(item))?
                }
                Item::Collide => {
                    collisions =
                        stage!(self.report.times.collide, self.collide(dt)).map_err(at(item))?;
                }
                Item::Packing => {
                    stage!(self.report.times.packing, self.pack(dt)).map_err(at(item))?
                }
            }
        }
        self.elements_kept = self.options.keep_element_forces;
        let c = &mut self.report.counters;
        c.collisions += collisions.collisions;
        c.wall_hits += walls.hits;
        c.wall_stops += walls.stopped;
        c.wall_impulse += walls.impulse;
        c.fused_steps += u64::from(plan.fuses());
        c.steps += 1;
        self.report.last_collisions = collisions;
        self.report.last_walls = walls;
        self.state.clock.tick(dt);
        crate::block::keep_warm();
        Ok(())
    }

    /// One pass over the blocks of particles (see `schedule.rs`); its
    /// stages' timers get their shares of its wall-clock time.
    fn blocks(&mut self, pass: Pass, dt: f64) -> Result<WallStats> {
        let at = self.step_at();
        let Engine {
            state,
            stages,
            report,
            work,
            ..
        } = self;
        let cloud = &mut state.cloud;
        if pass.has(BlockStage::Integrate) {
            crate::dynamics::check(cloud, &work.forces, dt)?;
        }
        if pass.has(BlockStage::Walls) && !stages.walls.is_empty() {
            stages.walls.prepare(&cloud.classes);
        }
        let (n_elements, store) = (cloud.n_elements_total(), !work.forces.skip_elements);
        let (parts, consts) = work.forces.split(cloud);
        let inputs = (consts, store, n_elements, dt);
        let counters = &mut report.counters;
        let times = match &stages.gas {
            GasSource::Cells(f) => {
                let turbulent = !matches!(stages.dispersion, Dispersion::None(_));
                let gas = cell_gas(
                    f,
                    stages.gas_props.rho,
                    stages.interpolation,
                    stages.mesh.as_ref(),
                    turbulent.then_some(&work.elem_fluct[..]),
                    n_elements,
                );
                run_pass(&gas, pass, stages, inputs, parts, at, counters)?
            }
            GasSource::Analytic(_) => {
                let gas: &[GasSample] = &work.samples;
                run_pass(&gas, pass, stages, inputs, parts, at, counters)?
            }
        };
        let t = &mut report.times;
        let [locate, forces, integrate, packing, walls] = times.wall_time;
        t.locate += locate;
        t.forces += forces;
        t.integrate += integrate;
        t.packing += packing;
        t.walls += walls;
        if pass.has(BlockStage::Pack) {
            report.counters.packing_impulse += times.packing_impulse;
            report.last_packing.impulse = times.packing_impulse;
        }
        Ok(times.walls)
    }

    /// Locates every particle (at construction and after a restart).
    fn locate_all(&mut self) -> Result<()> {
        self.blocks(Pass::of(&[BlockStage::Locate]), 1.0)
            .map(|_| ())
    }

    /// Stage 5: the collisions, their impulses into the coming drift.
    fn collide(&mut self, dt: f64) -> Result<crate::contacts::CollisionStats> {
        self.stages.collisions.run_before_drift(
            &mut self.state.cloud,
            &self.work.cell_volumes,
            dt,
            self.state.clock.step(),
            self.stages.seed,
            Some(&mut self.work.forces.drift),
        )
    }

    /// The packing correction's part over all particles (the particles'
    /// velocities and drifts take theirs in the next pass,
    /// [`BlockStage::Pack`]).
    fn pack(&mut self, dt: f64) -> Result<()> {
        let (Some(p), Some(mesh)) = (self.stages.packing.as_mut(), self.stages.mesh.as_ref())
        else {
            return Ok(());
        };
        let pstats = p.prepare(mesh, &self.work.elem_volume, &self.state.cloud, dt)?;
        let c = &mut self.report.counters;
        c.packing_iterations += pstats.iterations;
        c.packing_max_correction = c.packing_max_correction.max(pstats.max_correction);
        c.packing_wall_impulse += pstats.wall_impulse;
        self.report.last_packing = pstats;
        Ok(())
    }

    fn step_at(&self) -> StepAt {
        StepAt {
            seed: self.stages.seed,
            step: self.state.clock.step(),
            time: self.state.clock.time(),
        }
    }

    /// One line for the end-of-run log: what the impulse stages did.
    pub fn counters_report(&self) -> String {
        let c = &self.report.counters;
        let mut line = format!(
            "{} collisions, {} wall impacts, {} recycled",
            c.collisions, c.wall_hits, c.recycled
        );
        if self.stages.packing.is_some() {
            line += &format!(
                "; packing: {:.1} solver iterations per step, largest correction {:.3e} m/s, \
                 solids fraction up to {:.3} in the last step",
                c.packing_iterations as f64 / c.steps.max(1) as f64,
                c.packing_max_correction,
                self.report.last_packing.max_theta
            );
        }
        if self.state.clock.time() > 0.0 && c.wall_impulse != Vec3::zeros() {
            let f = c.wall_impulse / self.state.clock.time();
            line += &format!(
                "; mean force of the wall impacts ({:.4e} {:.4e} {:.4e}) N",
                f.x, f.y, f.z
            );
        }
        if self.state.clock.time() > 0.0 && c.packing_wall_impulse != Vec3::zeros() {
            let (f, g) = (
                c.packing_wall_impulse / self.state.clock.time(),
                c.packing_impulse / self.state.clock.time(),
            );
            line += &format!(
                "; mean force of the walls on the packed solids ({:.4e} {:.4e} {:.4e}) N, \
                 of the packing on the particles ({:.4e} {:.4e} {:.4e}) N",
                f.x, f.y, f.z, g.x, g.y, g.z
            );
        }
        if c.wall_stops > 0 {
            line += &format!(
                "; {} drifts stopped at a wall (still crossing after {} impacts in one step, \
                 or between the sweep's samples; the velocity into the wall reflected)",
                c.wall_stops,
                crate::contacts::walls::MAX_HITS_PER_STEP
            );
        }
        line
    }

    /// One line for the end-of-run log: how the steps ran (the plan of a
    /// step of the run's length; `dt` only decides whether collisions are
    /// on).
    pub fn schedule_report(&self) -> String {
        let plan = Plan::of(self.needs(1.0));
        format!(
            "particle step: {} (\"|\" separates the passes over blocks of particles \
             and the stages over all particles; {} of {} steps ran stages side by side)",
            plan.describe(),
            self.report.counters.fused_steps,
            self.report.counters.steps
        )
    }

    /// Stage 2: the gas every element sees. Cell fields are read by the
    /// force stage itself ([`CellGas`]); an analytic gas is sampled here into
    /// one [`GasSample`] per element. Plus the turbulent fluctuation of each
    /// particle (one eddy per cylinder, see [`crate::turbulence`]).
    fn gather(&mut self, dt: f64) -> Result<()> {
        let analytic = matches!(self.stages.gas, GasSource::Analytic(_));
        if let GasSource::Analytic(a) = &self.stages.gas {
            crate::gas::gather(
                &self.state.cloud,
                a,
                self.stages.gas_props,
                &mut self.work.samples,
            );
        }
        if matches!(self.stages.dispersion, Dispersion::None(_)) {
            return Ok(());
        }
        // Per-particle k, epsilon (element average), slip speed and response
        // time (m / mean drag coefficient of the last step), particle by
        // particle in parallel (each reads only its own elements: the same
        // bits on any thread count; serial, it was a tenth of the riser's
        // gather stage, the rest being the eddies' own advance).
        {
            let Engine {
                state,
                stages,
                work,
                ..
            } = &mut *self;
            let cloud = &state.cloud;
            let cells = match &stages.gas {
                GasSource::Cells(f) => Some(cell_gas(
                    f,
                    stages.gas_props.rho,
                    stages.interpolation,
                    stages.mesh.as_ref(),
                    None,
                    cloud.n_elements_total(),
                )),
                GasSource::Analytic(_) => None,
            };
            // Without the turbulent fluctuation (an analytic gas's samples
            // get it below).
            let (samples, lin) = (&work.samples, &work.forces.lin);
            let gas_at = |e: usize| match &cells {
                Some(g) => g.at(e, cloud.elem_cell[e], &cloud.elem_pos[e]),
                None => samples[e],
            };
            let seen = (
                &mut work.seen_k[..],
                &mut work.seen_eps[..],
                &mut work.rel_speed[..],
                &mut state.tau_p[..],
            );
            seen.into_par_iter()
                .enumerate()
                .for_each(|(i, (k_i, eps_i, w_i, tau_i))| {
                    let r = cloud.elements(i);
                    let n = r.len() as f64;
                    let (mut k, mut eps, mut u) = (0.0, 0.0, Vec3::zeros());
                    for e in r {
                        let g = gas_at(e);
                        k += g.k;
                        eps += g.epsilon;
                        u += g.u;
                    }
                    *k_i = k / n;
                    *eps_i = eps / n;
                    *w_i = (u / n - cloud.vel[i]).norm();
                    let l = &lin[i];
                    let beta = (l.trans_par + 2.0 * l.trans_perp) / 3.0;
                    *tau_i = if beta > 0.0 {
                        cloud.class_of(i).mass() / beta
                    } else {
                        f64::INFINITY
                    };
                });
        }
        let seen = SeenGas {
            ids: &self.state.cloud.id,
            k: &self.work.seen_k,
            epsilon: &self.work.seen_eps,
            rel_speed: &self.work.rel_speed,
            tau_p: &self.state.tau_p,
        };
        self.stages
            .dispersion
            .advance(&seen, dt, self.state.clock.step(), self.stages.seed)?;
        crate::turbulence::element_fluctuations(
            &self.state.cloud,
            self.stages.dispersion.fluctuations(),
            &mut self.work.elem_fluct,
        )?;
        if analytic {
            for (s, f) in self.work.samples.iter_mut().zip(&self.work.elem_fluct) {
                s.u += f;
            }
        }
        Ok(())
    }

    /// Stage 7: the import block for the gas solver from the element forces
    /// of the last step (EXCHANGE.md units). `gas_u` is the exported U (3n).
    pub fn deposit(
        &mut self,
        gas_u: &[f64],
        gas_k: &[f64],
        gas_eps: &[f64],
        gas_nu: &[f64],
        turbulent: bool,
        out: &mut CellFields,
    ) -> Result<DepositStats> {
        if !self.elements_kept {
            return Err(Error::Runtime(
                "deposit: the last particle step did not keep the element forces \
                 (set Engine::options.keep_element_forces before the step that precedes a deposit)"
                    .into(),
            ));
        }
        let start = Instant::now();
        // The drag alone, as the force stage computed it: the gas carries the
        // pressure (or buoyancy) part itself, through -alpha grad p in Eq. 2.
        let elems = ElementData {
            cell: &self.state.cloud.elem_cell,
            volume: &self.work.elem_volume,
            drag: &self.work.forces.elem_beta,
            fluct: &self.work.elem_fluct,
        };
        let gas = GasCells {
            volume: &self.work.cell_volumes,
            u: gas_u,
            k: gas_k,
            epsilon: gas_eps,
            nu: gas_nu,
            turbulent,
        };
        let stats = self
            .stages
            .deposit
            .run(&elems, &gas, self.stages.neighbours.as_ref(), out)?;
        self.report.times.deposit += start.elapsed();
        Ok(stats)
    }

    /// Writes the gas volume fraction the particles will see next (the one
    /// just deposited), so that the drag laws use the local voidage.
    pub fn set_alpha(&mut self, alpha: &[f64]) {
        if let GasSource::Cells(f) = &mut self.stages.gas {
            f.alpha.clear();
            f.alpha.extend_from_slice(alpha);
        }
    }
}

/// A pass with the force stage's view of the gas (generic: cell fields
/// read in place, or an analytic gas's samples); `inputs` are the class
/// constants, whether the forces keep the element forces, the element count
/// and the step.
fn run_pass<G: GasAt>(
    gas: &G,
    pass: Pass,
    stages: &Stages,
    inputs: (&[crate::physics::drag::ClassConstants], bool, usize, f64),
    parts: BlockParts<'_>,
    at: StepAt,
    counters: &mut RunCounters,
) -> Result<schedule::PassTimes> {
    let (consts, store_elements, n_elements, dt) = inputs;
    let forces = pass
        .has(BlockStage::Forces)
        .then(|| {
            ForceCtx::new(
                gas,
                consts,
                &stages.force_settings,
                stages.gravity,
                store_elements,
                n_elements,
            )
        })
        .transpose()?;
    let with_walls = pass.has(BlockStage::Walls) && !stages.walls.is_empty();
    PassCtx {
        pass,
        mesh: stages.mesh.as_ref(),
        consts,
        forces,
        walls: with_walls.then_some((&stages.walls, &stages.wall_settings)),
        packing: stages
            .packing
            .as_ref()
            .filter(|_| pass.has(BlockStage::Pack)),
        dt,
    }
    .run(parts, stages.outflow, at, counters)
}

/// The cell-field view of the gas for the force stage and the per-element
/// reads of the other stages, with the element fluctuations `fluct` if any.
fn cell_gas<'a>(
    f: &'a crate::gas::CellFields,
    rho: f64,
    interpolation: Interpolation,
    mesh: Option<&'a Mesh>,
    fluct: Option<&'a [Vec3]>,
    n: usize,
) -> CellGas<'a> {
    let centres = match (interpolation, mesh) {
        (Interpolation::Linear, Some(m)) => Some(m.cell_centres()),
        _ => None,
    };
    CellGas {
        fields: f,
        rho,
        centres,
        fluct,
        n,
    }
}
