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
//! 5. collide   ([`crate::collide`]): modified Nanbu pairing, rigid impacts;
//! 6. walls     ([`crate::walls`]): impacts on the mesh's wall faces, for the
//!    coming drift (so that nothing tunnels);
//! 7. deposit   ([`crate::coupling`]): once per coupling step, the per-cell
//!    volume fraction, Ksl, Us and k-epsilon sources for the gas.
//!
//! The exchange with the gas solver (stage 8) is driven by [`crate::app`].
//!
//! Stages 1, 3 and 4 work on a [`Block`] of particles, stage 6 on a chunk
//! of one. When none of them needs all particles at once (no turbulent
//! dispersion or solids stress, cell gas fields on a mesh) [`Engine::step`]
//! runs them block by block ([`Engine::fuse_stages`]), stage 6 with them
//! when there are no collisions (else after the collisions, over all
//! particles), with the same numbers as running each stage over all
//! particles before the next.

use crate::block::{self, Block};
use crate::collide::{CollisionStage, CollisionStats};
use crate::coupling::{CellFields, CellNeighbours, Deposit, DepositStats, ElementData, GasCells};
use crate::error::{Error, Result};
use crate::gas::{CellGas, GasProperties, GasSource, Interpolation};
use crate::mesh::Mesh;
use crate::physics::{ForceSettings, ForceWorkspace, GasAt, GasSample};
use crate::rng::{Purpose, stream};
use crate::state::{Cloud, Vec3};
use crate::turbulence::{Dispersion, SeenGas, TurbulentDispersion};
use crate::walls::{WallChunk, WallSet, WallSettings, WallStats};
use rand::RngExt;
use std::time::{Duration, Instant};

/// Runs one stage and adds its wall-clock time to the stage's timer.
macro_rules! stage {
    ($timer:expr, $call:expr) => {{
        let t0 = Instant::now();
        let r = $call;
        $timer += t0.elapsed();
        r
    }};
}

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
    /// Steps that ran locate, forces and integrate block by block
    /// ([`Engine::fuse_stages`]).
    pub fused_steps: u64,
    /// Conjugate-gradient iterations of the packing's stress solve, and the
    /// largest velocity correction it made (m/s; [`crate::packing`]).
    pub packing_iterations: u64,
    pub packing_max_correction: f64,
    /// Drifts the wall stage had to stop ([`crate::walls::WallStats::stopped`]).
    pub wall_stops: u64,
    /// The momentum the walls and plates gave the particles (kg m/s): their
    /// impacts, and their packing contacts with the cells' solids.
    pub wall_impulse: Vec3,
    pub packing_wall_impulse: Vec3,
    /// The momentum the packing's corrections gave the particles (kg m/s).
    pub packing_impulse: Vec3,
}

/// Where particles that leave through an open boundary go.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Outflow {
    /// Back into this box at this velocity, keeping the particle count (the
    /// return leg of a circulating bed).
    Recycle { lo: Vec3, hi: Vec3, velocity: Vec3 },
    /// A particle leaving the domain is an error (closed beds).
    Error,
}

/// Everything that moves the particles of one run.
pub struct Engine {
    pub cloud: Cloud,
    pub mesh: Option<Mesh>,
    pub gas: GasSource,
    pub gas_props: GasProperties,
    pub gravity: Vec3,
    pub seed: u64,
    pub interpolation: Interpolation,
    pub force_settings: ForceSettings,
    pub wall_settings: WallSettings,
    pub dispersion: Dispersion,
    pub collisions: CollisionStage,
    pub walls: WallSet,
    pub deposit: Deposit,
    pub neighbours: Option<CellNeighbours>,
    pub outflow: Outflow,
    pub time: f64,
    pub step: u64,
    pub times: StageTimes,
    pub counters: RunCounters,
    pub last_collisions: CollisionStats,
    pub last_walls: WallStats,
    /// The packing correction of dense beds (`solidsStress` of the case
    /// dictionary, [`crate::packing`]), every step; None when off.
    pub packing: Option<crate::packing::Packing>,
    pub last_packing: crate::packing::PackingStats,
    /// Whether the next steps keep each element's force and drag
    /// coefficient (`cloud.elem_force`, `ForceWorkspace::elem_beta`) for
    /// [`Engine::deposit`]. Only the deposit reads them, so the coupling
    /// loop keeps them on the last sub-step of a coupling step alone and a
    /// frozen-gas run never: 48 bytes per element and step not written.
    /// True by default (every step keeps them).
    pub keep_element_forces: bool,
    /// Whether the last step kept them (checked by the deposit).
    elements_kept: bool,
    /// Run locate, forces, integrate and walls block by block of particles
    /// (one pass over the particle arrays and one hand-off to the thread
    /// pool per step, see [`crate::block`]) when no stage of the step needs
    /// all particles at once: no collisions (else the walls run after
    /// them), turbulent dispersion or solids stress, cell gas fields on a
    /// mesh. True by default. The numbers are the same either way; false
    /// runs each stage over all particles before the next (tests and
    /// benchmarks compare the two).
    pub fuse_stages: bool,
    // Reusable per-step buffers (sized once: no allocation inside a step).
    forces: ForceWorkspace,
    samples: Vec<GasSample>,
    elem_fluct: Vec<Vec3>,
    seen_k: Vec<f64>,
    seen_eps: Vec<f64>,
    rel_speed: Vec<f64>,
    /// Particle response times of the last force stage (turbulence input;
    /// part of the checkpoint so that a restart continues bit for bit).
    pub tau_p: Vec<f64>,
    elem_volume: Vec<f64>,
    cell_volumes: Vec<f64>,
}

/// A particle-only plane as a wall polygon: the square in the plane, centred
/// on the point nearest the mesh centre, whose side is twice the mesh's
/// diagonal, so that it spans any cross-section of the mesh. Its outward
/// normal points away from the particles.
fn plate_polygon(m: &Mesh, p: Vec3, n: Vec3) -> crate::walls::WallPolygon {
    let (lo, hi) = m.points().iter().fold(
        (Vec3::repeat(f64::INFINITY), Vec3::repeat(f64::NEG_INFINITY)),
        |(lo, hi), q| (lo.inf(q), hi.sup(q)),
    );
    let mid = 0.5 * (lo + hi);
    let centre = mid - n * n.dot(&(mid - p));
    let half = (hi - lo).norm();
    // Any direction not along n gives the first tangent.
    let e = if n.x.abs() < 0.9 {
        Vec3::x()
    } else {
        Vec3::y()
    };
    let t1 = n.cross(&e).normalize();
    let t2 = n.cross(&t1);
    crate::walls::WallPolygon {
        vertices: [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)]
            .iter()
            .map(|&(a, b)| centre + half * (a * t1 + b * t2))
            .collect(),
        centre,
        normal_out: -n,
    }
}

/// The per-stage settings an [`Engine`] is built from.
pub struct EngineSetup {
    pub cloud: Cloud,
    pub mesh: Option<Mesh>,
    pub gas: GasSource,
    pub gas_props: GasProperties,
    pub gravity: Vec3,
    pub seed: u64,
    pub interpolation: Interpolation,
    pub force_settings: ForceSettings,
    pub wall_settings: WallSettings,
    pub dispersion: Dispersion,
    pub collisions: CollisionStage,
    pub deposit: Deposit,
    pub outflow: Outflow,
    pub spreading: bool,
    /// Non-wall patches the particles bounce off as if they were walls (an
    /// inlet that is a gas distributor plate, for example).
    pub extra_wall_patches: Vec<String>,
    /// Particle-only planes (point, unit normal towards the particles) that
    /// the gas passes: `plates` of the cloud dictionary.
    pub plates: Vec<(Vec3, Vec3)>,
}

impl EngineSetup {
    /// A frozen-gas scene with the stages' plain defaults: seed 1, the cell
    /// value of the gas, the default forces and walls, no dispersion, no
    /// collisions, the default deposit, `Outflow::Error`, no spreading, no
    /// extra wall patches or plates. Benchmarks and tests change what they
    /// study with struct update syntax.
    pub fn frozen(
        cloud: Cloud,
        mesh: Mesh,
        gas: GasSource,
        gas_props: GasProperties,
        gravity: Vec3,
    ) -> Result<Self> {
        let n_cells = mesh.n_cells();
        Ok(EngineSetup {
            cloud,
            mesh: Some(mesh),
            gas,
            gas_props,
            gravity,
            seed: 1,
            interpolation: Interpolation::Cell,
            force_settings: ForceSettings::default(),
            wall_settings: WallSettings::default(),
            dispersion: Dispersion::None(Default::default()),
            collisions: CollisionStage::new(
                crate::collide::CollisionSettings {
                    collision_model: crate::collide::CollisionModel::None,
                    ..Default::default()
                },
                n_cells,
            ),
            deposit: Deposit::new(crate::coupling::CouplingSettings::default())?,
            outflow: Outflow::Error,
            spreading: false,
            extra_wall_patches: Vec::new(),
            plates: Vec::new(),
        })
    }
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
            time: self.time,
            step: self.step,
            dispersion: self.dispersion.clone(),
            collisions: self.counters.collisions,
            wall_hits: self.counters.wall_hits,
            recycled: self.counters.recycled,
            tau_p: self.tau_p.clone(),
            alpha: match &self.gas {
                GasSource::Cells(f) => f.alpha.clone(),
                GasSource::Analytic(_) => Vec::new(),
            },
        }
    }

    /// Continues from a checkpoint's state (the cloud is the checkpoint's
    /// too): the clock, the random streams' step, the dispersion state, the
    /// counters, and the voidage the particles saw.
    pub fn restore(&mut self, s: EngineState) {
        self.time = s.time;
        self.step = s.step;
        self.dispersion = s.dispersion;
        if s.tau_p.len() == self.tau_p.len() {
            self.tau_p = s.tau_p;
        }
        if !s.alpha.is_empty() {
            self.set_alpha(&s.alpha);
        }
        self.counters = RunCounters {
            steps: 0,
            collisions: s.collisions,
            wall_hits: s.wall_hits,
            recycled: s.recycled,
            ..Default::default()
        };
    }

    pub fn new(s: EngineSetup) -> Result<Self> {
        let walls = match &s.mesh {
            Some(m) => {
                let mut polys: Vec<crate::walls::WallPolygon> = m
                    .wall_faces()
                    .map(|f| crate::walls::WallPolygon {
                        vertices: f.vertices().collect(),
                        centre: f.centre,
                        normal_out: f.normal,
                    })
                    .collect();
                for name in &s.extra_wall_patches {
                    let Some((_, patch)) = m.patch_by_name(name) else {
                        return Err(Error::input(
                            "constant/cylinderCloudProperties",
                            "wallPatches",
                            format!(
                                "no patch `{name}` in constant/polyMesh/boundary; expected one of {:?}",
                                m.patches()
                                    .iter()
                                    .map(|p| p.name.as_str())
                                    .collect::<Vec<_>>()
                            ),
                        ));
                    };
                    for f in patch.faces() {
                        // A boundary face's area vector points out of its
                        // owner cell, out of the domain.
                        let a = m.face_areas()[f];
                        polys.push(crate::walls::WallPolygon {
                            vertices: m
                                .face(f as u32)
                                .iter()
                                .map(|&v| m.points()[v as usize])
                                .collect(),
                            centre: m.face_centres()[f],
                            normal_out: a / a.norm(),
                        });
                    }
                }
                polys.extend(s.plates.iter().map(|&(p, n)| plate_polygon(m, p, n)));
                let mut set = WallSet::from_faces(polys)?;
                // Per-cell face lists that cover a sweep of up to one body
                // size beyond the body (faster particles take the grid).
                let reach = s
                    .cloud
                    .classes
                    .iter()
                    .map(|c| crate::collide::BodyShape::of(c).bounding_radius())
                    .fold(0.0, f64::max);
                if reach > 0.0 {
                    set.index_mesh_cells(m, 2.0 * reach);
                }
                set
            }
            None => WallSet::default(),
        };
        let cell_volumes = s
            .mesh
            .as_ref()
            .map(|m| m.cell_volumes().to_vec())
            .unwrap_or_default();
        let neighbours = match (&s.mesh, s.spreading) {
            (Some(m), true) => Some(CellNeighbours::from_lists(
                &(0..m.n_cells() as u32)
                    .map(|c| m.cell_neighbours(c).collect())
                    .collect::<Vec<Vec<u32>>>(),
            )?),
            _ => None,
        };
        let mut e = Engine {
            cloud: s.cloud,
            mesh: s.mesh,
            gas: s.gas,
            gas_props: s.gas_props,
            gravity: s.gravity,
            seed: s.seed,
            interpolation: s.interpolation,
            force_settings: s.force_settings,
            wall_settings: s.wall_settings,
            dispersion: s.dispersion,
            collisions: s.collisions,
            walls,
            deposit: s.deposit,
            neighbours,
            outflow: s.outflow,
            time: 0.0,
            step: 0,
            times: StageTimes::default(),
            counters: RunCounters::default(),
            last_collisions: CollisionStats::default(),
            last_walls: WallStats::default(),
            packing: None,
            last_packing: Default::default(),
            keep_element_forces: true,
            elements_kept: false,
            fuse_stages: true,
            forces: ForceWorkspace::new(),
            samples: Vec::new(),
            elem_fluct: Vec::new(),
            seen_k: Vec::new(),
            seen_eps: Vec::new(),
            rel_speed: Vec::new(),
            tau_p: Vec::new(),
            elem_volume: Vec::new(),
            cell_volumes,
        };
        e.resize_buffers();
        e.locate()?;
        Ok(e)
    }

    fn resize_buffers(&mut self) {
        let (n, ne) = (self.cloud.len(), self.cloud.n_elements_total());
        let rest = GasSample::at_rest(
            self.gas_props.rho,
            self.gas_props.rho * self.gas_props.nu,
            self.gravity,
        );
        // Stored samples only for an analytic gas (cell fields are read by
        // the force stage directly, see [`CellGas`]).
        let stored = if matches!(self.gas, GasSource::Analytic(_)) {
            ne
        } else {
            0
        };
        self.samples.resize(stored, rest);
        self.elem_fluct.resize(ne, Vec3::zeros());
        self.seen_k.resize(n, 0.0);
        self.seen_eps.resize(n, 0.0);
        self.rel_speed.resize(n, 0.0);
        self.tau_p.resize(n, f64::INFINITY);
        crate::coupling::element_volumes(&self.cloud, &mut self.elem_volume);
        self.forces.prepare(&self.cloud);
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
    /// ([`crate::walls::WallChunk`]).
    ///
    /// On an error the particle state is partly advanced (some particles
    /// or blocks of particles may have moved, others not), so a run stops
    /// there; it restarts from its last written time.
    pub fn step(&mut self, dt: f64) -> Result<()> {
        let fused = self.fused_schedule(dt);
        let (step, time) = (self.step, self.time);
        let at = |stage: &'static str| move |e: Error| e.in_stage(stage, step, time);
        let mut wstats = WallStats::default();
        // Set again once the stages that write the element forces are done.
        self.elements_kept = false;
        match fused {
            None => {
                stage!(self.times.locate, self.locate()).map_err(at("locate"))?;
                stage!(self.times.gather, self.gather(dt)).map_err(at("gather"))?;
                self.forces.skip_elements = !self.keep_element_forces;
                stage!(self.times.forces, self.forces()).map_err(at("forces"))?;
                stage!(
                    self.times.integrate,
                    crate::dynamics::advance(&mut self.cloud, &mut self.forces, dt)
                )
                .map_err(at("integrate"))?;
            }
            // The same stages block by block (see fused_schedule).
            Some(to_the_end) => {
                wstats = self
                    .fused(dt, to_the_end)
                    .map_err(at("locate, forces, integrate (by blocks)"))?;
                self.counters.fused_steps += 1;
            }
        }
        self.elements_kept = self.keep_element_forces;
        let cstats = stage!(
            self.times.collide,
            self.collisions.run_before_drift(
                &mut self.cloud,
                &self.cell_volumes,
                dt,
                self.step,
                self.seed,
                Some(&mut self.forces.drift),
            )
        )
        .map_err(at("collide"))?;
        if let (Some(p), Some(mesh)) = (self.packing.as_mut(), self.mesh.as_ref()) {
            let pstats = stage!(
                self.times.packing,
                p.apply(
                    mesh,
                    &self.elem_volume,
                    &mut self.cloud,
                    &mut self.forces.drift,
                    dt
                )
            )
            .map_err(at("packing"))?;
            self.counters.packing_iterations += pstats.iterations;
            self.counters.packing_max_correction = self
                .counters
                .packing_max_correction
                .max(pstats.max_correction);
            self.counters.packing_wall_impulse += pstats.wall_impulse;
            self.counters.packing_impulse += pstats.impulse;
            self.last_packing = pstats;
        }
        if fused != Some(true) {
            wstats = self.walls_and_drift(dt).map_err(at("walls, drift"))?;
        }
        self.counters.collisions += cstats.collisions;
        self.counters.wall_hits += wstats.hits;
        self.counters.wall_stops += wstats.stopped;
        self.counters.wall_impulse += wstats.impulse;
        self.last_collisions = cstats;
        self.last_walls = wstats;
        self.counters.steps += 1;
        self.step += 1;
        self.time += dt;
        block::keep_warm();
        Ok(())
    }

    /// Stages 6 (walls) and the drift over all particles, block by block in
    /// parallel: each block's wall impacts for the coming drift, then the
    /// drift itself. The walls' timer gets the pass.
    fn walls_and_drift(&mut self, dt: f64) -> Result<WallStats> {
        let start = Instant::now();
        let with_walls = !self.walls.is_empty();
        if with_walls {
            self.walls.prepare(&self.cloud.classes);
        }
        let crate::physics::ForceWorkspace {
            elem_beta,
            lin,
            drift,
            ..
        } = &mut self.forces;
        let walls = with_walls.then_some((&self.walls, &self.wall_settings));
        let all = Block::of(&mut self.cloud, lin, elem_beta, drift)?;
        let stats = block::for_each(
            all,
            WALLS_LEAF,
            &|mut b: Block| {
                let mut stats = WallStats::default();
                if let Some((w, settings)) = walls {
                    stats = w.chunk(settings, dt, wall_chunk(&mut b));
                }
                crate::dynamics::drift_block(&mut b);
                Ok(stats)
            },
            &|a: WallStats, b| a.sum(b),
        )?;
        self.times.walls += start.elapsed();
        Ok(stats)
    }

    /// Whether this step can run stages 1, 3 and 4 block by block of
    /// particles ([`Self::fused`]), and stage 6 (walls) and the drift with
    /// them (`Some(true)`): when none of them needs all particles at once.
    /// Each particle's locate, forces and integration read only its own
    /// state and the gas, and its wall impacts and drift only its own state
    /// after the impulses, so running them per block gives the same numbers
    /// as running them stage by stage. Stage by stage (`None`): without a
    /// mesh, with an analytic gas (its stored samples) or with turbulent
    /// dispersion (its eddies). Collisions pair particles across blocks and
    /// the packing needs every particle's solids fraction, so with either
    /// the walls and the drift run after them, in a second pass of blocks.
    fn fused_schedule(&self, dt: f64) -> Option<bool> {
        self.staged_because()
            .is_none()
            .then(|| !self.collisions.is_active(self.cloud.len(), dt) && self.packing.is_none())
    }

    /// Why the steps run stage by stage (see [`Self::fused_schedule`]), or
    /// None when they run block by block.
    fn staged_because(&self) -> Option<&'static str> {
        if !self.fuse_stages {
            Some("Engine::fuse_stages is off")
        } else if self.mesh.is_none() {
            Some("there is no mesh")
        } else if !matches!(self.gas, GasSource::Cells(_)) {
            Some("the analytic gas is sampled for all elements first")
        } else if !matches!(self.dispersion, Dispersion::None(_)) {
            Some("turbulent dispersion advances all particles' eddies first")
        } else {
            None
        }
    }

    /// One line for the end-of-run log: what the impulse stages did.
    pub fn counters_report(&self) -> String {
        let c = &self.counters;
        let mut line = format!(
            "{} collisions, {} wall impacts, {} recycled",
            c.collisions, c.wall_hits, c.recycled
        );
        if self.packing.is_some() {
            line += &format!(
                "; packing: {:.1} solver iterations per step, largest correction {:.3e} m/s, \
                 solids fraction up to {:.3} in the last step",
                c.packing_iterations as f64 / c.steps.max(1) as f64,
                c.packing_max_correction,
                self.last_packing.max_theta
            );
        }
        if self.time > 0.0 && c.wall_impulse != Vec3::zeros() {
            let f = c.wall_impulse / self.time;
            line += &format!(
                "; mean force of the wall impacts ({:.4e} {:.4e} {:.4e}) N",
                f.x, f.y, f.z
            );
        }
        if self.time > 0.0 && c.packing_wall_impulse != Vec3::zeros() {
            let (f, g) = (
                c.packing_wall_impulse / self.time,
                c.packing_impulse / self.time,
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
                crate::walls::MAX_HITS_PER_STEP
            );
        }
        line
    }

    /// One line for the end-of-run log: how the steps ran.
    pub fn schedule_report(&self) -> String {
        match self.staged_because() {
            None => format!(
                "particle stages: locate, forces, integrate{} block by block in parallel \
                 ({} of {} steps)",
                match (
                    self.collisions.is_active(self.cloud.len(), 1.0),
                    self.packing.is_some()
                ) {
                    (false, false) => ", walls, drift",
                    (true, false) => " (walls and drift after the collisions)",
                    (false, true) => " (walls and drift after the packing)",
                    (true, true) => " (walls and drift after the collisions and the packing)",
                },
                self.counters.fused_steps,
                self.counters.steps
            ),
            Some(why) => {
                format!("particle stages: one after the other over all particles ({why})")
            }
        }
    }

    /// Stages 1 (locate), 3 (forces) and 4 (integrate), and 6 (walls) and
    /// the drift when `to_the_end`, on each block of [`fused_leaf`] particles in turn,
    /// the blocks in parallel: one pass over the particle arrays and one
    /// hand-off to the thread pool per step ([`crate::block`]). Each stage's
    /// timer gets its share of the pass's wall-clock time, in proportion to
    /// the time the threads spent in it.
    ///
    /// A block with a particle outside the mesh stops after the locate; once
    /// the pass is done the outflow policy places or rejects those
    /// particles and the rest of their blocks' stages run.
    fn fused(&mut self, dt: f64, to_the_end: bool) -> Result<WallStats> {
        let start = Instant::now();
        let at = self.step_at();
        let (Some(mesh), GasSource::Cells(fields)) = (self.mesh.as_ref(), &self.gas) else {
            return Err(Error::Runtime(
                "particle step: the fused stages need a mesh and cell gas fields".into(),
            ));
        };
        // (Block::of checks the arrays' lengths.)
        self.forces.prepare(&self.cloud);
        self.forces.skip_elements = !self.keep_element_forces;
        crate::dynamics::check(&self.cloud, &self.forces, dt)?;
        let with_walls = to_the_end && !self.walls.is_empty();
        if with_walls {
            self.walls.prepare(&self.cloud.classes);
        }
        let gas = cell_gas(
            fields,
            self.gas_props.rho,
            self.interpolation,
            Some(mesh),
            None,
            self.cloud.n_elements_total(),
        );
        let crate::physics::ForceWorkspace {
            elem_beta,
            lin,
            drift,
            class_constants,
            skip_elements,
            ..
        } = &mut self.forces;
        let forces = crate::physics::ForceCtx::new(
            &gas,
            class_constants,
            &self.force_settings,
            self.gravity,
            !*skip_elements,
            self.cloud.n_elements_total(),
        )?;
        let walls = with_walls.then_some((&self.walls, &self.wall_settings));
        let all = Block::of(&mut self.cloud, &mut *lin, &mut *elem_beta, &mut *drift)?;
        // Stages 3, 4 and (6, drift) of one block (also the rest of a block
        // that stopped at a particle outside the mesh).
        let advance = |mut b: Block, out: &mut FusedOut| -> Result<()> {
            let t0 = Instant::now();
            forces.block(b.reborrow())?;
            let t1 = Instant::now();
            crate::dynamics::advance_block(class_constants, b.reborrow(), dt)?;
            let t2 = Instant::now();
            if let Some((w, settings)) = walls {
                out.walls = out.walls.sum(w.chunk(settings, dt, wall_chunk(&mut b)));
            }
            if to_the_end {
                crate::dynamics::drift_block(&mut b);
            }
            out.thread_time[1] += t1 - t0;
            out.thread_time[2] += t2 - t1;
            out.thread_time[3] += t2.elapsed();
            Ok(())
        };
        let leaf = |mut b: Block| -> Result<FusedOut> {
            let mut out = FusedOut::default();
            let t0 = Instant::now();
            let lost = crate::mesh::locate_block(mesh, class_constants, b.reborrow())?;
            out.thread_time[0] = t0.elapsed();
            if lost > 0 {
                out.stopped.push(b.first..b.first + b.len());
                return Ok(out);
            }
            advance(b, &mut out)?;
            Ok(out)
        };
        let leaf_size = fused_leaf(all.len(), rayon::current_num_threads());
        let mut out = block::for_each(all, leaf_size, &leaf, &FusedOut::sum)?;
        if !out.stopped.is_empty() {
            apply_outflow(mesh, self.outflow, at, &mut self.cloud, &mut self.counters)?;
            for r in std::mem::take(&mut out.stopped) {
                let all = Block::of(&mut self.cloud, &mut *lin, &mut *elem_beta, &mut *drift)?;
                advance(all.range(r)?, &mut out)?;
            }
        }
        // Wall-clock time of the pass, shared out by the threads' times.
        let wall = start.elapsed();
        let busy: Duration = out.thread_time.iter().sum();
        let share = |t: Duration| {
            if busy.is_zero() {
                Duration::ZERO
            } else {
                wall.mul_f64(t.as_secs_f64() / busy.as_secs_f64())
            }
        };
        self.times.locate += share(out.thread_time[0]);
        self.times.forces += share(out.thread_time[1]);
        self.times.integrate += share(out.thread_time[2]);
        self.times.walls += share(out.thread_time[3]);
        Ok(out.walls)
    }

    /// Stage 1: element positions from the rigid-body state, then their
    /// cells (walking from the previous cell: elements move less than a cell
    /// per step, and most stay in it, which [`Mesh::locate`] answers with its
    /// inner-box test). An element just outside (its centroid is inside) takes the
    /// centroid's cell; a particle whose centroid left the mesh goes to the
    /// outflow policy ([`crate::mesh::locate_block`]).
    fn locate(&mut self) -> Result<()> {
        let Some(mesh) = self.mesh.as_ref() else {
            // Unbounded analytic gas: positions only.
            let cloud = &mut self.cloud;
            for i in 0..cloud.len() {
                let c = cloud.class_of(i);
                let (len, n) = (c.length, c.n_elements);
                let a = cloud.axis(i);
                for (j, e) in cloud.elements(i).enumerate() {
                    cloud.elem_pos[e] =
                        cloud.pos[i] + crate::physics::elements::element_offset(len, n, j) * a;
                }
            }
            return Ok(());
        };
        // (Block::of checks the arrays' lengths.)
        self.forces.prepare(&self.cloud);
        let crate::physics::ForceWorkspace {
            elem_beta,
            lin,
            drift,
            class_constants,
            ..
        } = &mut self.forces;
        let all = Block::of(&mut self.cloud, lin, elem_beta, drift)?;
        let lost = block::for_each(
            all,
            LOCATE_LEAF,
            &|b| crate::mesh::locate_block(mesh, class_constants, b),
            &|a, b| a + b,
        )?;
        if lost > 0 {
            self.handle_outflow()?;
        }
        Ok(())
    }

    fn step_at(&self) -> StepAt {
        StepAt {
            seed: self.seed,
            step: self.step,
            time: self.time,
        }
    }

    fn handle_outflow(&mut self) -> Result<()> {
        let mesh = self.mesh.as_ref().expect("outflow needs a mesh");
        let at = self.step_at();
        apply_outflow(mesh, self.outflow, at, &mut self.cloud, &mut self.counters)
    }

    /// The gas at element `e` without the turbulent fluctuation (the
    /// analytic gas's stored sample has it once the gather stage ran).
    fn element_gas(&self, e: usize) -> GasSample {
        match &self.gas {
            GasSource::Cells(f) => cell_gas(
                f,
                self.gas_props.rho,
                self.interpolation,
                self.mesh.as_ref(),
                None,
                self.cloud.n_elements_total(),
            )
            .at(e, self.cloud.elem_cell[e], &self.cloud.elem_pos[e]),
            GasSource::Analytic(_) => self.samples[e],
        }
    }

    /// Stage 2: the gas every element sees. Cell fields are read by the
    /// force stage itself ([`CellGas`]); an analytic gas is sampled here into
    /// one [`GasSample`] per element. Plus the turbulent fluctuation of each
    /// particle (one eddy per cylinder, see [`crate::turbulence`]).
    fn gather(&mut self, dt: f64) -> Result<()> {
        let analytic = matches!(self.gas, GasSource::Analytic(_));
        if let GasSource::Analytic(a) = &self.gas {
            crate::gas::gather(&self.cloud, a, self.gas_props, &mut self.samples);
        }
        if matches!(self.dispersion, Dispersion::None(_)) {
            return Ok(());
        }
        // Per-particle k, epsilon (element average), slip speed and response
        // time (m / mean drag coefficient of the last step).
        for i in 0..self.cloud.len() {
            let r = self.cloud.elements(i);
            let n = r.len() as f64;
            let (mut k, mut eps, mut u) = (0.0, 0.0, Vec3::zeros());
            for e in r {
                let g = self.element_gas(e);
                k += g.k;
                eps += g.epsilon;
                u += g.u;
            }
            self.seen_k[i] = k / n;
            self.seen_eps[i] = eps / n;
            self.rel_speed[i] = (u / n - self.cloud.vel[i]).norm();
            let lin = &self.forces.lin[i];
            let beta = (lin.trans_par + 2.0 * lin.trans_perp) / 3.0;
            self.tau_p[i] = if beta > 0.0 {
                self.cloud.class_of(i).mass() / beta
            } else {
                f64::INFINITY
            };
        }
        let seen = SeenGas {
            ids: &self.cloud.id,
            k: &self.seen_k,
            epsilon: &self.seen_eps,
            rel_speed: &self.rel_speed,
            tau_p: &self.tau_p,
        };
        self.dispersion.advance(&seen, dt, self.step, self.seed)?;
        crate::turbulence::element_fluctuations(
            &self.cloud,
            self.dispersion.fluctuations(),
            &mut self.elem_fluct,
        )?;
        if analytic {
            for (s, f) in self.samples.iter_mut().zip(&self.elem_fluct) {
                s.u += f;
            }
        }
        Ok(())
    }

    /// Stage 3: element forces, their sums and the drag linearisation
    /// ([`crate::physics`]).
    fn forces(&mut self) -> Result<()> {
        match &self.gas {
            GasSource::Cells(f) => {
                let turbulent = !matches!(self.dispersion, Dispersion::None(_));
                let gas = cell_gas(
                    f,
                    self.gas_props.rho,
                    self.interpolation,
                    self.mesh.as_ref(),
                    turbulent.then_some(&self.elem_fluct[..]),
                    self.cloud.n_elements_total(),
                );
                crate::physics::compute_forces_at(
                    &mut self.cloud,
                    &gas,
                    &self.force_settings,
                    self.gravity,
                    &mut self.forces,
                )
            }
            GasSource::Analytic(_) => crate::physics::compute_forces(
                &mut self.cloud,
                &self.samples,
                &self.force_settings,
                self.gravity,
                &mut self.forces,
            ),
        }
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
                 (set Engine::keep_element_forces before the step that precedes a deposit)"
                    .into(),
            ));
        }
        let start = Instant::now();
        // The drag alone, as the force stage computed it: the gas carries the
        // pressure (or buoyancy) part itself, through -alpha grad p in Eq. 2.
        let elems = ElementData {
            cell: &self.cloud.elem_cell,
            volume: &self.elem_volume,
            drag: &self.forces.elem_beta,
            fluct: &self.elem_fluct,
        };
        let gas = GasCells {
            volume: &self.cell_volumes,
            u: gas_u,
            k: gas_k,
            epsilon: gas_eps,
            nu: gas_nu,
            turbulent,
        };
        let stats = self
            .deposit
            .run(&elems, &gas, self.neighbours.as_ref(), out)?;
        self.times.deposit += start.elapsed();
        Ok(stats)
    }

    /// Writes the gas volume fraction the particles will see next (the one
    /// just deposited), so that the drag laws use the local voidage.
    pub fn set_alpha(&mut self, alpha: &[f64]) {
        if let GasSource::Cells(f) = &mut self.gas {
            f.alpha.clear();
            f.alpha.extend_from_slice(alpha);
        }
    }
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

/// Particles per block of the fused stages ([`Engine::fused`]): at least
/// 16 blocks per thread, so that a thread that starts late (waking a
/// sleeping worker took 25-35 us on the 2-core test machine) or finishes
/// early steals blocks from the other instead of waiting for it (and falls
/// asleep less often at the end of a step), and between 32 and 256
/// cylinders (of 4 elements, 6-50 us of work: far above the cost of a
/// task, and at most ~90 kB of particle and element data, which stays in
/// the cache from the locate to the walls). Measured with step_best, 1e3
/// cylinders on 2 threads: blocks of 256 gave 25 M element-steps/s, of 64
/// gave 29-38 M; 1e4: 31 and 40 M; criterion, 1e3 on 2 threads, blocks of
/// 125 / 64 / 32: 35-40 / 36-39 / 38-40 M.
fn fused_leaf(n: usize, threads: usize) -> usize {
    (n / (16 * threads.max(1))).clamp(32, 256)
}

/// What the blocks of [`Engine::fused`] report: their wall impacts, the
/// thread time spent in locate, forces, integrate and walls, and the
/// particle ranges of blocks that stopped after the locate (a particle
/// outside the mesh; empty, so not allocated, in the common case).
#[derive(Default)]
struct FusedOut {
    walls: WallStats,
    thread_time: [Duration; 4],
    stopped: Vec<std::ops::Range<usize>>,
}

impl FusedOut {
    fn sum(mut a: FusedOut, b: FusedOut) -> FusedOut {
        a.walls = a.walls.sum(b.walls);
        for (x, y) in a.thread_time.iter_mut().zip(b.thread_time) {
            *x += y;
        }
        a.stopped.extend(b.stopped);
        a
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

/// Particles per sequential leaf of the walls-and-drift pass (most leave the
/// wall stage at its broad phase, tens of ns each; see `WALL_TASK` in
/// [`crate::walls`]).
const WALLS_LEAF: usize = 2048;

/// Particles per sequential leaf of the staged locate (a leaf of 1024
/// cylinders is ~10 us of work: far above rayon's per-task cost).
const LOCATE_LEAF: usize = 1024;

/// Which step a stage runs in: the run's seed, the step index and the time
/// at its start (for random streams and messages).
#[derive(Clone, Copy)]
struct StepAt {
    seed: u64,
    step: u64,
    time: f64,
}

/// The outflow policy for the particles whose centroid left the mesh
/// (`cell == u32::MAX` after the locate): put back into the injection box,
/// or an error naming the particle.
fn apply_outflow(
    mesh: &Mesh,
    outflow: Outflow,
    at: StepAt,
    cloud: &mut Cloud,
    counters: &mut RunCounters,
) -> Result<()> {
    for i in 0..cloud.len() {
        if cloud.cell[i] != u32::MAX {
            continue;
        }
        match outflow {
            Outflow::Error => {
                return Err(Error::Runtime(format!(
                    "particle {} left the domain at {:?} (time {} s); a closed bed \
                     expects none to leave (check the wall patches of constant/polyMesh/boundary)",
                    cloud.id[i],
                    cloud.pos[i],
                    crate::times::display_time(at.time)
                )));
            }
            Outflow::Recycle { lo, hi, velocity } => {
                let mut rng = stream(at.seed, Purpose::Injection, cloud.id[i], at.step + 1);
                let mut placed = false;
                for _ in 0..1000 {
                    let x = Vec3::new(
                        lo.x + (hi.x - lo.x) * rng.random::<f64>(),
                        lo.y + (hi.y - lo.y) * rng.random::<f64>(),
                        lo.z + (hi.z - lo.z) * rng.random::<f64>(),
                    );
                    if let Some(c) = mesh.locate(&x, None) {
                        cloud.pos[i] = x;
                        cloud.vel[i] = velocity;
                        cloud.omega[i] = Vec3::zeros();
                        cloud.cell[i] = c;
                        let cl = cloud.class_of(i).clone();
                        let a = cloud.axis(i);
                        for (j, e) in cloud.elements(i).enumerate() {
                            let p = x + crate::physics::elements::element_offset(
                                cl.length,
                                cl.n_elements,
                                j,
                            ) * a;
                            cloud.elem_pos[e] = p;
                            cloud.elem_cell[e] = mesh.locate(&p, Some(c)).unwrap_or(c);
                        }
                        placed = true;
                        break;
                    }
                }
                if !placed {
                    return Err(Error::Runtime(format!(
                        "cannot recycle particle {}: 1000 random points of the recycle box \
                         {lo:?}..{hi:?} all lie outside the mesh; expected a box inside it \
                         (`recycle` or `injection` min/max in constant/cylinderCloudProperties)",
                        cloud.id[i]
                    )));
                }
                counters.recycled += 1;
            }
        }
    }
    Ok(())
}
