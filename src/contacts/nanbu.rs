//! Stochastic pairing: the modified Nanbu method with pairwise updates
//! (Babovsky 1986, "On a simulation scheme for the Boltzmann equation",
//! Math. Methods Appl. Sci. 8, 223).
//!
//! In each collision cell with N particles of weight W (real particles per
//! simulated particle, 1 for DEM) in volume V, the particles are shuffled
//! into floor(N/2) disjoint random pairs; pair (i, j) collides with
//! probability `c_N P_ij`, `P_ij = W sigma_ij g_ij dt / V` (see the kernel
//! below for sigma_ij g_ij), and both partners
//! are updated by the impulse law, so momentum is conserved exactly and the
//! cost is linear in N. `c_N = N (N - 1) / (2 floor(N/2))` makes the expected
//! number of collisions in the cell `N (N - 1)/2 P` (the Boltzmann rate):
//! `c_N = N - 1` for even N (Babovsky's factor) and `N` for odd N, where one
//! random particle sits out.
//!
//! Collision kernel with rotation: the pair's collision rate is the flux of
//! relative positions through the surface of its excluded body,
//! `int max(0, -u.n) dA` with u the contact-point velocity including
//! rotation ([`super::geometry`]; for non-rotating bodies this is
//! `g sigma(g^)` with the orientation-resolved cross-section, for spheres
//! `g pi (R_1 + R_2)^2`). Two spheres collide with probability
//! `c_N W pi rho^2 |g| dt / V`, and their contact is drawn from the kernel
//! itself ([`super::geometry::sample_sphere_contact`]: the impact parameter
//! uniform on the disc). Any other pair is sampled by thinning: the pair is a
//! candidate with probability `c_N W S_b g_b dt / V` (S_b the largest
//! excluded surface area of the two shapes over orientations,
//! `g_b = |g| + h_1 |w_1,t| + h_2 |w_2,t|` a bound of the normal approach
//! speed, w_t the transverse angular velocity), is kept with probability `S_ij / S_b` (S_ij the area at
//! the actual orientations), then a uniform point of the excluded surface is
//! drawn and kept with probability `max(0, -u.n)/g_b`. A rotating rod thus
//! collides through the sweep of its ends, which a centroid-velocity kernel
//! would miss (and which would let rotational energy pile up). Sampled by
//! thinning too, spheres would be candidates 4 times as often as they
//! collide (`S_b = 4 pi rho^2`, and `<max(0, cos)> = 1/4` over the sphere),
//! and their cells would need 4 times the sub-steps below: in the
//! Goldschmidt bed that was half the stage.
//!
//! Automatic sub-cycling: the step is split per cell so that every pair's
//! candidate probability (for spheres, its collision probability) stays
//! below `maxProbability`; the sub-step is
//! chosen from the bound `c_N W S_max g_max dt_sub / V` with `g_max = a_(1)
//! + a_(2)`, the two largest reaches `a_k = |v_k - <v>| + h_k |w_k,t|` of the
//! cell's particles, and the largest `S_b` of the cell's
//! shapes (`pi rho^2` in a cell of spheres), computed from the velocities at the start of each
//! sub-step (each particle collides at most once per sub-step, so the bound
//! holds for every pair drawn). The bound does not depend on the random
//! pairing, so the sub-cycling does not bias the collision rate; nothing is
//! capped. Within a sub-step only the pairs that can be candidates are
//! drawn (a partial shuffle, `collide_cell`): the same process, at the
//! fraction `maxProbability` of the shuffling in a busy cell.
//!
//! Random streams: each cell's stream is a xoshiro256++ seeded by a hash of
//! (seed, cell key, step), so results do not depend on how rayon splits the
//! cells among threads: the run is bitwise identical on any thread count.

use super::BodyShape;
use super::geometry::{
    Capsule, excluded_surface_area, sample_sphere_contact, sample_surface_contact,
};
use super::impulse::{ContactBody, ImpactLaw, collision_matrix, resolve, resolve_spheres};
use crate::error::{Error, Result};
use crate::state::{Cloud, Quat, Vec3};
use nalgebra::Matrix3;
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use rayon::prelude::*;
use serde::Deserialize;
use std::f64::consts::PI;

/// Collision model name (`collisionModel NanbuBabovsky;` or `none`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
pub enum CollisionModel {
    #[default]
    NanbuBabovsky,
    #[serde(rename = "none")]
    None,
}

/// Collision cells.
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize)]
#[serde(rename_all = "camelCase", deny_unknown_fields)]
pub enum CollisionCells {
    /// The gas cells: `cloud.cell` and the cell volumes passed to
    /// [`CollisionStage::run`]. Particles with an unknown cell do not collide.
    #[default]
    Mesh,
    /// A uniform cubic grid of side `spacing` (m) aligned with the origin,
    /// cell volume `spacing^3`. Meant for boxes whose sides are multiples of
    /// the spacing (a grid cell cut by a wall has a smaller real volume, which
    /// this mode ignores).
    Grid { spacing: f64 },
}

/// Settings of the collision stage (`collisions { ... }` of
/// `constant/cylinderCloudProperties`).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(rename_all = "camelCase", deny_unknown_fields)]
pub struct CollisionSettings {
    #[serde(default)]
    pub collision_model: CollisionModel,
    /// Stronge's energetic coefficient of restitution, in [0, 1].
    #[serde(default = "default_restitution")]
    pub restitution: f64,
    /// Coulomb friction coefficient, >= 0.
    #[serde(default = "default_friction")]
    pub friction: f64,
    #[serde(default)]
    pub cells: CollisionCells,
    /// Real particles per simulated particle (W).
    #[serde(default = "default_weight")]
    pub weight: f64,
    /// Largest collision probability of a pair per sub-step (in (0, 1]).
    #[serde(default = "default_max_probability")]
    pub max_probability: f64,
}

fn default_restitution() -> f64 {
    0.9
}
fn default_friction() -> f64 {
    0.3
}
fn default_weight() -> f64 {
    1.0
}
fn default_max_probability() -> f64 {
    0.5
}

impl Default for CollisionSettings {
    fn default() -> Self {
        CollisionSettings {
            collision_model: CollisionModel::default(),
            restitution: default_restitution(),
            friction: default_friction(),
            cells: CollisionCells::default(),
            weight: default_weight(),
            max_probability: default_max_probability(),
        }
    }
}

impl CollisionSettings {
    /// Check the ranges; `file` names the dictionary in the error.
    pub fn validate(&self, file: &std::path::Path) -> Result<()> {
        let bad = |entry: &str, msg: String| Err(Error::input(file, entry, msg));
        if !(0.0..=1.0).contains(&self.restitution) {
            return bad(
                "collisions.restitution",
                format!("{} is not in [0, 1]", self.restitution),
            );
        }
        if !(self.friction >= 0.0 && self.friction.is_finite()) {
            return bad(
                "collisions.friction",
                format!("{} is not a finite number >= 0", self.friction),
            );
        }
        if !(self.weight > 0.0 && self.weight.is_finite()) {
            return bad(
                "collisions.weight",
                format!("{} is not a finite number > 0", self.weight),
            );
        }
        if !(self.max_probability > 0.0 && self.max_probability <= 1.0) {
            return bad(
                "collisions.maxProbability",
                format!("{} is not in (0, 1]", self.max_probability),
            );
        }
        if let CollisionCells::Grid { spacing } = self.cells
            && !(spacing > 0.0 && spacing.is_finite())
        {
            return bad(
                "collisions.cells",
                format!("Grid spacing {spacing} is not a finite length > 0"),
            );
        }
        Ok(())
    }
}

/// Counters of one call of [`CollisionStage::run`] (integers: identical on
/// any thread count).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CollisionStats {
    /// Pairs of the sub-steps' pairings, floor(N/2) per cell and sub-step
    /// (most are never drawn: see `collide_cell`).
    pub pairs: u64,
    /// Pairs accepted by the majorant test (before thinning by the
    /// contact approach rate; for two spheres, which are not thinned, the
    /// collisions themselves).
    pub candidates: u64,
    /// Collisions (impulses applied).
    pub collisions: u64,
    /// Collisions that ended sticking.
    pub sticking: u64,
    /// Collisions with slip reversal.
    pub reversed: u64,
    /// Impacts that used the frictionless fallback.
    pub fallbacks: u64,
    /// Particles without a known cell (Mesh mode), not collided.
    pub unlocated: u64,
    /// Sum over cells of the sub-steps, and the largest count of one cell.
    pub substeps: u64,
    pub max_substeps: u64,
}

impl CollisionStats {
    fn add(mut self, o: Self) -> Self {
        self.pairs += o.pairs;
        self.candidates += o.candidates;
        self.collisions += o.collisions;
        self.sticking += o.sticking;
        self.reversed += o.reversed;
        self.fallbacks += o.fallbacks;
        self.unlocated += o.unlocated;
        self.substeps += o.substeps;
        self.max_substeps = self.max_substeps.max(o.max_substeps);
        self
    }
}

/// Particle state copied into cell order for the step. The orientation,
/// which only a candidate pair reads, is copied beside the slots
/// (`CollisionStage::orient`, at the slot's place `at` in cell order) and
/// not into them: 32 bytes less per slot to sort and shuffle, and read from
/// cell order rather than from the cloud's particle order, where each read
/// was a cache miss (a fifth of the stage in the dense bed at a 0.4 ms step).
#[derive(Clone, Copy, Debug)]
struct Slot {
    key: u64,
    idx: u32,
    class: u32,
    at: u32,
    vel: Vec3,
    omega: Vec3,
    /// Whether an impulse changed it (only those are written back).
    hit: bool,
}

/// The collision stage, holding its reusable buffers.
pub struct CollisionStage {
    settings: CollisionSettings,
    law: ImpactLaw,
    n_cells: usize,
    shapes: Vec<BodyShape>,
    counts: Vec<u32>,
    slots: Vec<Slot>,
    orient: Vec<Quat>,
    /// The counting sort's places, and a second set for the orientations'
    /// scatter beside the slots'.
    places: Vec<u32>,
    places2: Vec<u32>,
}

const GRID_BITS: u32 = 21;
const GRID_OFFSET: i64 = 1 << (GRID_BITS - 1);

/// Seed of the random stream of (seed, cell key, step): the project's
/// stream derivation ([`crate::rng`]) with the collision purpose.
pub fn stream_seed(seed: u64, cell_key: u64, step: u64) -> u64 {
    crate::rng::stream_seed(seed, crate::rng::Purpose::Collisions, cell_key, step)
}

/// A uniform index in `0..n` by Lemire's multiply-shift (the high word of
/// a 64 x 64-bit product): no 64-bit division, which at 40-90 cycles per
/// draw was a large part of the shuffle of a dense cell. Its bias, below
/// n / 2^64, is far beyond anything a run can resolve.
#[inline]
fn below(rng: &mut Xoshiro256PlusPlus, n: usize) -> usize {
    ((u128::from(rng.next_u64()) * n as u128) >> 64) as usize
}

/// Uniform double in [0, 1) from the top 53 bits.
#[inline]
fn uniform(rng: &mut Xoshiro256PlusPlus) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

impl CollisionStage {
    /// A stage for a mesh of `n_cells` cells (ignored in Grid mode).
    pub fn new(settings: CollisionSettings, n_cells: usize) -> Self {
        let law = ImpactLaw {
            restitution: settings.restitution,
            friction: settings.friction,
        };
        CollisionStage {
            settings,
            law,
            n_cells,
            shapes: Vec::new(),
            counts: Vec::new(),
            slots: Vec::new(),
            orient: Vec::new(),
            places: Vec::new(),
            places2: Vec::new(),
        }
    }

    pub fn settings(&self) -> &CollisionSettings {
        &self.settings
    }

    /// Whether [`Self::run`] does anything for a cloud of `n` particles
    /// over `dt`.
    pub fn is_active(&self, n: usize, dt: f64) -> bool {
        self.settings.collision_model != CollisionModel::None && n >= 2 && dt > 0.0
    }

    /// Collide the particles of every cell over `dt`. `cell_volumes` are the
    /// mesh cell volumes (Mesh mode; unused in Grid mode). `step` and `seed`
    /// select the random streams.
    pub fn run(
        &mut self,
        cloud: &mut Cloud,
        cell_volumes: &[f64],
        dt: f64,
        step: u64,
        seed: u64,
    ) -> Result<CollisionStats> {
        self.run_before_drift(cloud, cell_volumes, dt, step, seed, None)
    }

    /// [`Self::run`] in a particle step that moves the particles after its
    /// impulses ([`crate::pipeline`]): each particle's velocity change,
    /// times `dt`, is also added to its coming drift `drift[i]`.
    pub fn run_before_drift(
        &mut self,
        cloud: &mut Cloud,
        cell_volumes: &[f64],
        dt: f64,
        step: u64,
        seed: u64,
        mut drift: Option<&mut [Vec3]>,
    ) -> Result<CollisionStats> {
        if drift.as_ref().is_some_and(|d| d.len() != cloud.len()) {
            return Err(Error::Runtime(format!(
                "collisions: {} drifts for {} particles",
                drift.as_ref().map_or(0, |d| d.len()),
                cloud.len()
            )));
        }
        if !self.is_active(cloud.len(), dt) {
            return Ok(CollisionStats::default());
        }
        self.shapes.clear();
        self.shapes.extend(cloud.classes.iter().map(BodyShape::of));
        let unlocated = self.sort_into_cells(cloud, cell_volumes)?;

        let shapes = &self.shapes;
        let law = self.law;
        let weight = self.settings.weight;
        let pmax = self.settings.max_probability;
        let cells = self.settings.cells;
        let q = &self.orient;
        let stats = self
            .slots
            .par_chunk_by_mut(|a, b| a.key == b.key)
            .map(|cell| {
                // A cell of one particle has no pair: no stream to seed
                // (the mesh cells' sort leaves such particles out already;
                // a grid cell can still hold one).
                if cell.len() < 2 {
                    return Ok(CollisionStats::default());
                }
                let key = cell[0].key;
                let volume = match cells {
                    CollisionCells::Mesh => cell_volumes[key as usize],
                    CollisionCells::Grid { spacing } => spacing * spacing * spacing,
                };
                let mut rng = Xoshiro256PlusPlus::seed_from_u64(stream_seed(seed, key, step));
                collide_cell(cell, q, shapes, &law, weight / volume, pmax, dt, &mut rng)
            })
            .try_reduce(CollisionStats::default, |a, b| Ok(a.add(b)))?;

        for s in self.slots.iter().filter(|s| s.hit) {
            let i = s.idx as usize;
            if let Some(d) = drift.as_deref_mut() {
                d[i] += (s.vel - cloud.vel[i]) * dt;
            }
            cloud.vel[i] = s.vel;
            cloud.omega[i] = s.omega;
        }
        Ok(CollisionStats { unlocated, ..stats })
    }

    /// Fill `slots` in cell order (ascending key, then particle index).
    fn sort_into_cells(&mut self, cloud: &Cloud, cell_volumes: &[f64]) -> Result<u64> {
        let n = cloud.len();
        let slot = |i: usize, key: u64, at: usize| Slot {
            key,
            idx: i as u32,
            at: at as u32,
            class: cloud.class[i],
            vel: cloud.vel[i],
            omega: cloud.omega[i],
            hit: false,
        };
        match self.settings.cells {
            CollisionCells::Mesh => {
                if cell_volumes.len() < self.n_cells {
                    return Err(Error::Runtime(format!(
                        "collisions: {} cell volumes given for {} cells",
                        cell_volumes.len(),
                        self.n_cells
                    )));
                }
                // Counting sort (stable, linear) of the particles that share
                // their cell with another: a particle alone in its cell has
                // no pair, so it gets no slot to fill, visit and skip (in
                // the riser most occupied cells hold one stalk; in a dense
                // bed every cell holds dozens and all are kept).
                self.counts.clear();
                self.counts.resize(self.n_cells, 0);
                let mut unlocated = 0;
                for &c in &cloud.cell {
                    if (c as usize) < self.n_cells {
                        self.counts[c as usize] += 1;
                    } else {
                        unlocated += 1;
                    }
                }
                // Each kept cell's first place; NO_PLACE for the others.
                self.places.clear();
                self.places.resize(self.n_cells, NO_PLACE);
                let mut len = 0;
                for (place, &n) in self.places.iter_mut().zip(&self.counts) {
                    if n >= 2 {
                        *place = len;
                        len += n;
                    }
                }
                // Every place is written below: a length that stays (the
                // usual step) costs no pass over the buffers.
                let len = len as usize;
                self.slots.resize(len, slot(0, u64::MAX, 0));
                self.orient.resize(len, Quat::identity());
                // The slots and the orientations scattered side by side (in
                // the dense bed the sort was a fifth of the stage, serial;
                // the two scatters on two threads made the stage about 7 %
                // faster there).
                self.places2.clone_from(&self.places);
                let (slots, orient) = (&mut self.slots, &mut self.orient);
                let (places, places2) = (&mut self.places, &mut self.places2);
                rayon::join(
                    || {
                        scatter(&cloud.cell, places, |i, c, at| {
                            slots[at] = slot(i, c as u64, at)
                        })
                    },
                    || scatter(&cloud.cell, places2, |i, _, at| orient[at] = cloud.q[i]),
                );
                Ok(unlocated)
            }
            CollisionCells::Grid { spacing } => {
                self.slots.clear();
                self.orient.clear();
                let inv = 1.0 / spacing;
                for i in 0..n {
                    let p = cloud.pos[i] * inv;
                    let mut key = 0u64;
                    for k in 0..3 {
                        let c = p[k].floor();
                        let ic = c as i64 + GRID_OFFSET;
                        if !(c.is_finite() && (0..(1i64 << GRID_BITS)).contains(&ic)) {
                            return Err(Error::Runtime(format!(
                                "collisions: particle {} at {:?} is outside the collision grid \
                                 (2^{GRID_BITS} cells of {spacing} m per direction)",
                                cloud.id[i], cloud.pos[i]
                            )));
                        }
                        key |= (ic as u64) << (GRID_BITS * k as u32);
                    }
                    self.slots.push(slot(i, key, 0));
                }
                self.slots.sort_unstable_by_key(|s| (s.key, s.idx));
                for (at, s) in self.slots.iter_mut().enumerate() {
                    s.at = at as u32;
                    self.orient.push(cloud.q[s.idx as usize]);
                }
                Ok(0)
            }
        }
    }
}

/// The place of a cell whose particles the counting sort leaves out.
const NO_PLACE: u32 = u32::MAX;

/// The scatter of a counting sort: particle `i` of a located cell `c`
/// (`c < places.len()`) whose place is not [`NO_PLACE`] goes to the next
/// place of its cell, `put(i, c, place)`; `places` starts at each kept
/// cell's first place.
fn scatter(cells: &[u32], places: &mut [u32], mut put: impl FnMut(usize, u32, usize)) {
    for (i, &c) in cells.iter().enumerate() {
        if let Some(at) = places.get_mut(c as usize).filter(|at| **at != NO_PLACE) {
            put(i, c, *at as usize);
            *at += 1;
        }
    }
}

/// Collision sub-steps of one cell in one step beyond which the stage
/// stops with an error instead of running on (so that a velocity blow-up
/// elsewhere cannot become a hang here); physical scenes need a handful.
const MAX_SUBSTEPS: u64 = 100_000;

/// Collide one cell over `dt` with sub-cycling; `w_over_v = W / V`.
#[allow(clippy::too_many_arguments)]
fn collide_cell(
    cell: &mut [Slot],
    q: &[Quat],
    shapes: &[BodyShape],
    law: &ImpactLaw,
    w_over_v: f64,
    pmax: f64,
    dt: f64,
    rng: &mut Xoshiro256PlusPlus,
) -> Result<CollisionStats> {
    let n = cell.len();
    let mut stats = CollisionStats::default();
    if n < 2 {
        return Ok(stats);
    }
    let npair = n / 2;
    let c_n = (n * (n - 1)) as f64 / (2 * npair) as f64;
    // The largest half-length and radius of the cell's shapes: their
    // candidate area bounds every pair's (`candidate_area`).
    let (mut hmax, mut rmax) = (0.0_f64, 0.0_f64);
    for s in cell.iter() {
        let sh = &shapes[s.class as usize];
        hmax = hmax.max(sh.half_len);
        rmax = rmax.max(sh.radius);
    }
    let max_shape = BodyShape {
        half_len: hmax,
        radius: rmax,
        ..shapes[cell[0].class as usize]
    };
    let area_max = candidate_area(&max_shape, &max_shape);
    let mut t_left = dt;
    let mut substeps = 0u64;
    while t_left > 0.0 {
        let mean = cell.iter().map(|s| s.vel).sum::<Vec3>() / n as f64;
        // Bound of the contact approach speed of any pair: with a particle's
        // reach a_k = |v_k - <v>| + h_k |w_k,t|, a pair (i, j) approaches at
        // most at a_i + a_j (the pair bound below), so at most at the sum of
        // the two largest reaches, a_1 + a_2 (i != j). The bound before,
        // 2 max |v_k - <v>| + 2 h_max max |w_k,t|, counted the fastest
        // particle twice: one fast bead could double its cell's sub-steps
        // (over the Goldschmidt bed, 5 % fewer sub-steps than with it).
        let (mut a1, mut a2) = (0.0_f64, 0.0_f64);
        for s in cell.iter() {
            let dv2 = (s.vel - mean).norm_squared();
            // f64::max ignores NaN: test the values themselves.
            if !(s.vel.norm_squared() + s.omega.norm_squared()).is_finite() {
                return Err(Error::Runtime(format!(
                    "collisions: non-finite velocity {:?} or angular velocity {:?} \
                     (particle index {})",
                    s.vel, s.omega, s.idx
                )));
            }
            // Spheres only: the reaches' squares, in the same order, and
            // two roots per cell instead of one per particle.
            let a = if hmax == 0.0 {
                dv2
            } else {
                dv2.sqrt() + shapes[s.class as usize].half_len * s.omega.xy().norm()
            };
            if a > a1 {
                (a1, a2) = (a, a1);
            } else if a > a2 {
                a2 = a;
            }
        }
        if hmax == 0.0 {
            (a1, a2) = (a1.sqrt(), a2.sqrt());
        }
        let g_max = a1 + a2;
        if !g_max.is_finite() {
            return Err(Error::Runtime(format!(
                "collisions: velocity spread overflows (cell of particle index {})",
                cell[0].idx
            )));
        }
        if g_max == 0.0 {
            break;
        }
        let rate_max = c_n * w_over_v * area_max * g_max;
        let dt_cap = pmax / rate_max;
        let dt_sub = if dt_cap >= t_left { t_left } else { dt_cap };
        substeps += 1;
        if substeps > MAX_SUBSTEPS {
            // Not a hang: a cell this busy means velocities far beyond any
            // the gas and the walls can give (a blow-up upstream).
            return Err(Error::Runtime(format!(
                "collisions: a cell of {n} particles (particle index {}) needs more than \
                 {MAX_SUBSTEPS} collision sub-steps in one step: a particle approaches the \
                 cell's mean motion at {a1:.3e} m/s (its speed relative to the mean plus its \
                 transverse spin times its half-length), far beyond the scene's; check the gas \
                 fields and the forces that produced them, or raise collisions.maxProbability",
                cell[0].idx
            )));
        }
        let pfac = c_n * w_over_v * dt_sub;
        // The sub-step's floor(N/2) random disjoint pairs, drawn lazily.
        // Pair k is a candidate if u_k < p_k, its own bound below, and
        // every p_k is at most `p_any` (the bound of the sub-step, with
        // room for rounding). The u_k do not depend on the pairing, so the
        // pairs with u_k < p_any are a uniform random set of disjoint pairs
        // whoever they are: only those are drawn (the next two places of a
        // partial Fisher-Yates shuffle) and tested. The same process as
        // shuffling the whole cell and testing every pair: one uniform per
        // pair slot still, but the shuffle's draws and swaps and the pair
        // tests only for the fraction p_any <= maxProbability of the
        // slots (most sub-steps of a dense cell run at that bound).
        let p_any = rate_max * dt_sub * (1.0 + 1e-9);
        let mut drawn = 0;
        stats.pairs += npair as u64;
        for _ in 0..npair {
            let u = uniform(rng);
            if u >= p_any {
                continue;
            }
            cell.swap(drawn, drawn + below(rng, n - drawn));
            cell.swap(drawn + 1, drawn + 1 + below(rng, n - drawn - 1));
            let (a, b) = cell.split_at_mut(drawn + 1);
            let s1 = &mut a[drawn];
            let s2 = &mut b[0];
            drawn += 2;
            let sh1 = &shapes[s1.class as usize];
            let sh2 = &shapes[s2.class as usize];
            // Majorant of the pair's contact approach speed and of its
            // excluded surface (any orientation): the rejection of most pairs
            // costs no rotation. On a capsule the arm is r = s a + R n
            // (|s| <= h), so rotation adds n.(w x r) = s n.(w x a) to the
            // normal approach: at most h |w_transverse| (axial spin and the
            // radius add only tangential velocity; spheres: nothing, and
            // their test squared needs no root).
            let dv = s1.vel - s2.vel;
            let area_bound = candidate_area(sh1, sh2);
            let p_per_speed = pfac * area_bound;
            let spheres = sh1.half_len == 0.0 && sh2.half_len == 0.0;
            // Spheres: the pair collides with probability
            // p_per_speed |g|, their exact kernel (pi rho^2 |g|), and the
            // contact is drawn from it (no thinning, every candidate
            // collides). Capsules: a candidate with probability
            // p_per_speed g_bound, thinned below.
            let g_bound = if spheres {
                if u * u >= p_per_speed * p_per_speed * dv.norm_squared() {
                    continue;
                }
                None
            } else {
                let g = dv.norm()
                    + s1.omega.xy().norm() * sh1.half_len
                    + s2.omega.xy().norm() * sh2.half_len;
                if u >= p_per_speed * g {
                    continue;
                }
                Some(g)
            };
            let rot1 = q[s1.at as usize].to_rotation_matrix().into_inner();
            let rot2 = q[s2.at as usize].to_rotation_matrix().into_inner();
            let c = match g_bound {
                None => sample_sphere_contact(sh1.radius, sh2.radius, &dv, || uniform(rng)),
                Some(_) => {
                    let cap1 = Capsule {
                        centre: Vec3::zeros(),
                        axis: rot1.column(2).into_owned(),
                        half_len: sh1.half_len,
                        radius: sh1.radius,
                    };
                    let cap2 = Capsule {
                        axis: rot2.column(2).into_owned(),
                        half_len: sh2.half_len,
                        radius: sh2.radius,
                        ..cap1
                    };
                    // Thinning by the orientation-resolved excluded surface.
                    if uniform(rng) * area_bound >= excluded_surface_area(&cap1, &cap2) {
                        continue;
                    }
                    sample_surface_contact(&cap1, &cap2, || uniform(rng))
                }
            };
            stats.candidates += 1;
            let w1 = rot1 * s1.omega;
            let w2 = rot2 * s2.omega;
            let u = s1.vel + w1.cross(&c.arm1) - s2.vel - w2.cross(&c.arm2);
            let approach = -u.dot(&c.normal);
            // Capsules: thinning by the contact approach rate
            // max(0, -u.n)/g_bound. Spheres approach at |g| mu > 0 by
            // construction (a spin adds no normal velocity).
            let kept = match g_bound {
                None => approach > 0.0,
                Some(g) => approach > 0.0 && uniform(rng) * g < approach,
            };
            if !kept {
                continue;
            }
            let pair = Pair {
                rot1: &rot1,
                rot2: &rot2,
            };
            impact_pair(s1, s2, sh1, sh2, &c, &u, &pair, law, &mut stats);
        }
        t_left = if dt_sub >= t_left {
            0.0
        } else {
            t_left - dt_sub
        };
    }
    stats.substeps = substeps;
    stats.max_substeps = substeps;
    Ok(stats)
}

/// The area of a pair's candidate probability per unit approach speed
/// (`S_b` of the module doc): for two spheres their cross-section
/// `pi rho^2`, whose kernel is sampled exactly; otherwise the largest
/// excluded surface of the two shapes over orientations (crossed axes),
/// `8 h_1 h_2 + 4 pi rho (h_1 + h_2) + 4 pi rho^2`, thinned by the pair's
/// orientations and contact. It grows with each shape's h and R (from
/// `pi rho^2` to at least `4 pi rho^2` once an h is positive), so that of
/// the cell's largest shape bounds every pair's.
fn candidate_area(a: &BodyShape, b: &BodyShape) -> f64 {
    let rho = a.radius + b.radius;
    if a.half_len == 0.0 && b.half_len == 0.0 {
        PI * rho * rho
    } else {
        8.0 * a.half_len * b.half_len + 4.0 * PI * rho * (a.half_len + b.half_len + rho)
    }
}

/// Body->world rotation matrices of a pair.
struct Pair<'a> {
    rot1: &'a Matrix3<f64>,
    rot2: &'a Matrix3<f64>,
}

/// Apply the impact of a sampled, approaching contact (`u` its contact
/// velocity).
#[allow(clippy::too_many_arguments)]
fn impact_pair(
    s1: &mut Slot,
    s2: &mut Slot,
    sh1: &BodyShape,
    sh2: &BodyShape,
    c: &super::geometry::Contact,
    u: &Vec3,
    pair: &Pair,
    law: &ImpactLaw,
    stats: &mut CollisionStats,
) {
    let imp = if sh1.is_sphere() && sh2.is_sphere() {
        // Two spheres: the closed form (arms along the normal, isotropic
        // inertia), not Routh's path.
        debug_assert!(
            (c.arm1 + c.normal * sh1.radius).norm() <= 1e-9 * sh1.radius
                && (c.arm2 - c.normal * sh2.radius).norm() <= 1e-9 * sh2.radius,
            "sphere contact arms off the normal"
        );
        let (a, b) = sh1.sphere_pair(sh2);
        resolve_spheres(a, b, u, &c.normal, law)
    } else {
        let b1 = ContactBody {
            inv_mass: sh1.inv_mass,
            inv_inertia: ContactBody::world_inv_inertia(pair.rot1, &sh1.inv_inertia_body),
            arm: c.arm1,
        };
        let b2 = ContactBody {
            inv_mass: sh2.inv_mass,
            inv_inertia: ContactBody::world_inv_inertia(pair.rot2, &sh2.inv_inertia_body),
            arm: c.arm2,
        };
        resolve(&collision_matrix(&b1, &b2), u, &c.normal, law)
    };
    let j = imp.impulse;
    s1.vel += j * sh1.inv_mass;
    s2.vel -= j * sh2.inv_mass;
    (s1.hit, s2.hit) = (true, true);
    // Body-frame angular velocity jump: I_b^-1 R^T (r x J).
    s1.omega += (pair.rot1.transpose() * c.arm1.cross(&j)).component_mul(&sh1.inv_inertia_body);
    s2.omega -= (pair.rot2.transpose() * c.arm2.cross(&j)).component_mul(&sh2.inv_inertia_body);
    stats.collisions += 1;
    stats.sticking += imp.stuck as u64;
    stats.reversed += imp.reversed as u64;
    stats.fallbacks += imp.fallback as u64;
}
