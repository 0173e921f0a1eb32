//! Reports computed from finished runs: [`bed`], the statistics of fluidized
//! beds run side by side (cylflow, MPPICFoam, DPMFoam); [`pareto`], run time
//! against error over the points of a sweep (`scripts/pareto`); [`stress`],
//! the engine's numerical stability stress suite (`cylflow stress`);
//! [`packed`], the lattice bed and Ergun's pressure drop of the packed-bed
//! checks; [`settling`], the terminal velocity of a case's classes (the
//! settling column's reference).

pub mod bed;
pub mod packed;
pub mod pareto;
pub mod settling;
pub mod stress;
