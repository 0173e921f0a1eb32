//! `cylflow settling CASE`: the terminal velocity each class of a case
//! settles at under the case's own drag law, gas and gravity, at the case's
//! mean voidage: the reference of the settling column of `scripts/pareto`
//! (its measured mean particle velocity, from `cylflow bed-report`, against
//! this number).
//!
//! The voidage is the mesh's: `1 - sum V_p / V_mesh`, the volume fraction a
//! perfectly spread suspension would give every cell, so that the errors
//! the engine makes by counting a particle into its own cell (the
//! self-seen voidage of a dilute suspension) show up as errors. In a dilute
//! column the hindered-settling corrections this reference leaves out (the
//! gas displaced upward, the suspension's own buoyancy) are of the order of
//! the solids fraction `1 - alpha`, and the harness keeps that at 0.2 %.

use crate::error::{Error, Result};
use crate::physics::drag::GasState;
use crate::physics::drag::terminal::{Settling, terminal_slip};
use crate::scene::build_engine;
use std::path::Path;

/// One class's settling in still gas.
#[derive(Clone, Debug, PartialEq)]
pub struct ClassSettling {
    pub class: String,
    /// The terminal slip (m/s) and the relaxation time m / K at it (s).
    pub velocity: f64,
    pub relaxation_time: f64,
    /// The voidage the drag was evaluated at.
    pub voidage: f64,
}

/// The terminal velocity of each class of `case`, falling as `settling`
/// says, at the mesh's mean voidage (1 without a mesh).
pub fn terminal_velocities(case: &Path, settling: Settling) -> Result<Vec<ClassSettling>> {
    let (engine, props) = build_engine(case, None, None)?;
    let gp = engine.stages.gas_props;
    let cloud = &engine.state.cloud;
    let solids: f64 = cloud
        .class
        .iter()
        .map(|&k| cloud.classes[k as usize].volume())
        .sum();
    let voidage = match &engine.stages.mesh {
        Some(m) => 1.0 - solids / m.cell_volumes().iter().sum::<f64>(),
        None => 1.0,
    };
    if !(voidage > 0.0) {
        return Err(Error::Runtime(format!(
            "settling: {}: the particles fill the whole mesh (voidage {voidage})",
            case.display()
        )));
    }
    let gas = GasState::new(voidage, gp.rho, gp.rho * gp.nu);
    let g = props.gravity().norm();
    Ok(cloud
        .classes
        .iter()
        .map(|c| {
            let (velocity, relaxation_time) =
                terminal_slip(props.forces.drag_model, c, &gas, g, settling);
            ClassSettling {
                class: c.name.clone(),
                velocity,
                relaxation_time,
                voidage,
            }
        })
        .collect())
}
