//! Building an [`Engine`] from the settings of each stage: the wall set
//! from the mesh's wall faces, the extra wall patches and the plates; the
//! cell neighbours of the spreading deposit; the workspace sized once.

use super::clock::Clock;
use super::outflow::Outflow;
use super::stats::RunReport;
use super::{Engine, ParticleState, Stages, StepOptions, Workspace};
use crate::contacts::CollisionStage;
use crate::contacts::walls::{WallSet, WallSettings};
use crate::coupling::{CellNeighbours, Deposit};
use crate::error::{Error, Result};
use crate::gas::{GasProperties, GasSource, Interpolation};
use crate::mesh::Mesh;
use crate::physics::{ForceSettings, ForceWorkspace, GasSample};
use crate::state::{Cloud, Vec3};
use crate::turbulence::Dispersion;

/// A particle-only plane as a wall polygon: the plane's section of the
/// mesh's bounding box grown on every side by a tenth of its diagonal or
/// twice the largest body's bounding radius `reach`, whichever is more, so
/// that it spans any cross-section of the mesh and its edges lie beyond the
/// reach of any particle in it. Its outward normal points away from the
/// particles. (The square of twice the diagonal it is clipped from, kept
/// whole, stretched the wall index over the whole square: 172 x 172 x 82
/// index cells for the 15 x 150 x 450 mm Goldschmidt box instead of its own
/// few thousand, 0.12 s of each run's start.) A plane that misses the grown
/// box keeps the square: it holds no particle either way. The centre stays
/// the point of the plane nearest the box's centre, so that the plane's
/// offset keeps its bits; on an oblique plate in a slender box it may lie
/// outside the section, and the fan of triangles about it that the inside
/// test reads ([`WallSet::from_faces`]) then also covers some of the plane
/// outside the grown box, where no particle is.
fn plate_polygon(m: &Mesh, p: Vec3, n: Vec3, reach: f64) -> crate::contacts::walls::WallPolygon {
    let bbox = m.bbox();
    let mid = bbox.centre();
    let centre = mid - n * n.dot(&(mid - p));
    let half = bbox.extent().norm();
    // Any direction not along n gives the first tangent.
    let e = if n.x.abs() < 0.9 {
        Vec3::x()
    } else {
        Vec3::y()
    };
    let t1 = n.cross(&e).normalize();
    let t2 = n.cross(&t1);
    let square: Vec<Vec3> = [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)]
        .iter()
        .map(|&(a, b)| centre + half * (a * t1 + b * t2))
        .collect();
    let grow = (0.1 * half).max(2.0 * reach);
    let section = clip_to_box(square.clone(), &bbox.inflated(grow));
    let vertices = if section.len() >= 3 { section } else { square };
    crate::contacts::walls::WallPolygon {
        vertices,
        centre,
        normal_out: -n,
    }
}

/// The convex polygon `poly` clipped to the box `b`, one face plane of
/// the box after the other (Sutherland & Hodgman, Comm. ACM 17 (1974) 32);
/// empty, or fewer than three points, where it misses the box. A vertex on
/// a clip plane is kept once (no crossing is added beside it).
fn clip_to_box(mut poly: Vec<Vec3>, b: &crate::mesh::Aabb) -> Vec<Vec3> {
    for k in 0..3 {
        for (bound, keep_below) in [(b.min[k], false), (b.max[k], true)] {
            // Signed distance inside the plane x_k = bound.
            let inside = |v: &Vec3| {
                if keep_below {
                    bound - v[k]
                } else {
                    v[k] - bound
                }
            };
            let mut out = Vec::with_capacity(poly.len() + 1);
            for (j, a) in poly.iter().enumerate() {
                let b = &poly[(j + 1) % poly.len()];
                let (da, db) = (inside(a), inside(b));
                if da >= 0.0 {
                    out.push(*a);
                }
                if (da > 0.0 && db < 0.0) || (da < 0.0 && db > 0.0) {
                    out.push(a + (b - a) * (da / (da - db)));
                }
            }
            poly = out;
        }
    }
    poly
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
                crate::contacts::CollisionSettings {
                    collision_model: crate::contacts::CollisionModel::None,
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

impl Engine {
    /// The engine of a scene: its particles located in the mesh.
    pub fn new(s: EngineSetup) -> Result<Self> {
        let walls = match &s.mesh {
            Some(m) => {
                let mut polys: Vec<crate::contacts::walls::WallPolygon> = m
                    .wall_faces()
                    .map(|f| crate::contacts::walls::WallPolygon {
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
                        polys.push(crate::contacts::walls::WallPolygon {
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
                let reach = s
                    .cloud
                    .classes
                    .iter()
                    .map(|c| crate::contacts::BodyShape::of(c).bounding_radius())
                    .fold(0.0, f64::max);
                polys.extend(s.plates.iter().map(|&(p, n)| plate_polygon(m, p, n, reach)));
                let mut set = WallSet::from_faces(polys)?;
                // Per-cell face lists that cover a sweep of up to one body
                // size beyond the body (faster particles take the grid).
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
            state: ParticleState {
                cloud: s.cloud,
                clock: Clock::default(),
                tau_p: Vec::new(),
            },
            stages: Stages {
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
                packing: None,
            },
            report: RunReport::default(),
            options: StepOptions::default(),
            elements_kept: false,
            work: Workspace {
                forces: ForceWorkspace::new(),
                samples: Vec::new(),
                elem_fluct: Vec::new(),
                seen_k: Vec::new(),
                seen_eps: Vec::new(),
                rel_speed: Vec::new(),
                elem_volume: Vec::new(),
                cell_volumes,
            },
        };
        e.size_workspace();
        e.locate_all()?;
        Ok(e)
    }

    /// Sizes the workspace and the per-particle state for the cloud, once:
    /// no step allocates.
    fn size_workspace(&mut self) {
        let cloud = &self.state.cloud;
        let (n, ne) = (cloud.len(), cloud.n_elements_total());
        let st = &self.stages;
        let rest = GasSample::at_rest(
            st.gas_props.rho,
            st.gas_props.rho * st.gas_props.nu,
            st.gravity,
        );
        // Stored samples only for an analytic gas (cell fields are read by
        // the force stage directly, see [`crate::gas::CellGas`]).
        let stored = if matches!(st.gas, GasSource::Analytic(_)) {
            ne
        } else {
            0
        };
        let w = &mut self.work;
        w.samples.resize(stored, rest);
        w.elem_fluct.resize(ne, Vec3::zeros());
        w.seen_k.resize(n, 0.0);
        w.seen_eps.resize(n, 0.0);
        w.rel_speed.resize(n, 0.0);
        crate::coupling::element_volumes(cloud, &mut w.elem_volume);
        w.forces.prepare(cloud);
        self.state.tau_p.resize(n, f64::INFINITY);
    }
}
