//! cylflow: a two-way coupled CFD-DEM engine for cylindrical particles in gas.
//!
//! The model is the paper "Study on two-way coupling of gas-solid two-phase flow
//! of cylindrical particles" (section 2): every cylinder is a chain of discrete
//! elements along its axis, each element feels the local gas, element forces sum
//! to a force and a torque on the rigid body, cylinders collide by rigid impact
//! dynamics with modified Nanbu pairing, and the elements' volume and drag go
//! back to the gas solver (OpenFOAM's `cylflowFoam`) each coupling step.
//!
//! Module map (one stage of the particle step each, see [`pipeline`]):
//! - [`foam`]: the OpenFOAM file formats (dictionaries through serde, polyMesh, fields).
//! - [`mesh`]: cell geometry as OpenFOAM computes it, point location, wall
//!   faces, elements sorted by cell.
//! - [`config`]: the case settings under `constant/`.
//! - [`state`]: the particle state, structure of arrays.
//! - [`block`]: a contiguous range of particles as disjoint views of the
//!   state, the unit each stage works on and the parallel split.
//! - [`gas`]: the gas fields the particles see (frozen or from the exchange).
//! - [`physics`]: element placement, drag models, per-element forces, torques.
//! - [`dynamics`]: translation and rotation integrators (quaternions), Euler angles.
//! - [`contacts`]: the impulse law, the Nanbu pairing between particles and
//!   the impacts on the mesh's wall faces and plates.
//! - [`packing`]: the limited solids-stress correction of dense beds.
//! - [`substeps`]: the particle steps per coupling step (`subSteps N` or
//!   `auto`).
//! - [`turbulence`]: the gas velocity fluctuations the elements see.
//! - [`coupling`]: per-cell volume fraction, drag and turbulence sources.
//! - [`exchange`]: the shared-memory and file transports of `openfoam/EXCHANGE.md`.
//! - [`output`]: VTK/ParaView output, checkpoints and PNG plots.
//! - [`report`]: statistics of finished runs (`cylflow bed-report`).
//! - [`post`]: the riser statistics of a finished run (`cylflow post`).
//!
//! Driving a run: [`app`] dispatches the commands ([`check`] validates a
//! case); [`scene`] builds the
//! engine from a case (mesh, gas, particles, stages) and holds what both
//! runs share (progress, output, the checkpoint's engine state); [`frozen`]
//! runs it in a frozen gas, [`coupled`] with cylflowFoam. [`times`] prints
//! times as messages and OpenFOAM's time directories name them.
//!
//! The modules form layers without import circles: `scripts/module_cycles`
//! (run by `scripts/test`) checks it. The state and the time formats are
//! leaves; a block views the state; physics computes on blocks; dynamics
//! integrates what physics computed; the pipeline runs the stages; the scene
//! builds a pipeline; the frozen and coupled runs drive it.

pub mod app;
pub mod block;
pub mod check;
pub mod config;
pub mod contacts;
pub mod coupled;
pub mod coupling;
pub mod dynamics;
pub mod error;
pub mod exchange;
pub mod foam;
pub mod frozen;
pub mod gas;
pub mod injection;
pub mod lanes;
pub mod mesh;
pub mod output;
pub mod packing;
pub mod physics;
pub mod pipeline;
pub mod post;
pub mod report;
pub mod rng;
pub mod scene;
pub mod solver_process;
pub mod state;
pub mod substeps;
pub mod times;
pub mod turbulence;
