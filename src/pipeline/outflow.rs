//! Particles whose centroid left the mesh through an open boundary: put
//! back into an injection box (a riser's return leg), or an error naming
//! the particle (closed beds).

use super::stats::RunCounters;
use crate::error::{Error, Result};
use crate::mesh::Mesh;
use crate::rng::{Purpose, stream};
use crate::state::{Cloud, Vec3};
use rand::RngExt;

/// Where particles that leave through an open boundary go.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Outflow {
    /// Back into this box at this velocity, keeping the particle count (the
    /// return leg of a circulating bed).
    Recycle { lo: Vec3, hi: Vec3, velocity: Vec3 },
    /// A particle leaving the domain is an error (closed beds).
    Error,
}

/// Which step a stage runs in: the run's seed, the step index and the time
/// at its start (for random streams and messages).
#[derive(Clone, Copy)]
pub(super) struct StepAt {
    pub seed: u64,
    pub step: u64,
    pub time: f64,
}

/// The outflow policy for the particles whose centroid left the mesh
/// (`cell == u32::MAX` after the locate): put back into the injection box,
/// or an error naming the particle.
pub(super) fn apply_outflow(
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
