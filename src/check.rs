//! `cylflow check CASE`: validates every input the run would read (the
//! cloud, the mesh, the coupling settings and the solver's time control)
//! and prints the scene and the numbers that decide its settings: the
//! terminal velocity and relaxation time of each class, dt_p / tau_p, the
//! particle Courant number and the sub-steps they need.

use crate::config::CloudProperties;
use crate::contacts::CollisionModel;
use crate::error::{Error, Result};
use crate::exchange::Transport;
use crate::scene::build_engine;
use crate::substeps::{BOUNDS, SubSteps};
use crate::times::display_time;
use crate::turbulence::Dispersion;
use std::path::Path;

/// `cylflow check CASE`: validates every input and prints the scene.
pub fn run(case: &Path) -> Result<()> {
    let (engine, props) = build_engine(case, None, None)?;
    let coupled = crate::coupled::transport_of(case)?;
    let gp = engine.stages.gas_props;
    println!("case        {}", case.display());
    match &engine.stages.mesh {
        Some(m) => {
            let walls = m.wall_faces().count();
            let b = m.bbox();
            println!(
                "mesh        {} cells, {} faces, {} wall faces, bounding box ({:.4} {:.4} {:.4}) .. ({:.4} {:.4} {:.4}) m",
                m.n_cells(),
                m.n_faces(),
                walls,
                b.min.x,
                b.min.y,
                b.min.z,
                b.max.x,
                b.max.y,
                b.max.z
            );
        }
        None => println!("mesh        none (unbounded analytic gas)"),
    }
    if coupled == Transport::None && props.run.is_none() {
        return Err(Error::input(
            CloudProperties::path(case),
            "run",
            "a frozen-gas run (transport none or no couplingProperties) needs \
             `run { endTime ..; deltaT ..; writeInterval ..; }`",
        ));
    }
    // The particle step: the coupling step (`interval` fluid steps) over
    // the sub-steps (coupled), or the frozen run's step.
    let mut fluid_dt = props.run.as_ref().map(|r| r.delta_t);
    // With adjustTimeStep: maxCo and maxParticleCo.
    let mut adjustable = None;
    if coupled != Transport::None {
        // What a coupled run reads besides the cloud: the coupling settings
        // (transport_of read them), the solver's time control, and the mesh
        // that both sides must share.
        let control = crate::coupled::ControlDict::read(case)?;
        let settings = crate::exchange::CouplingSettings::read(case)?;
        let interval = settings.interval;
        fluid_dt = Some(control.coupling_step(&settings));
        if control.adjust_time_step {
            adjustable = Some((control.max_co, settings.max_particle_co, interval));
        }
        if engine.stages.mesh.is_none() {
            return Err(crate::coupled::no_mesh_error(case, coupled));
        }
        println!(
            "control     deltaT {} s to endTime {} s ({} fluid steps), coupled every {} \
             (interval {interval})",
            display_time(control.delta_t),
            display_time(control.end_time),
            (control.end_time / control.delta_t).round(),
            if interval == 1 {
                "fluid step".to_string()
            } else {
                format!("{interval} fluid steps")
            }
        );
    }
    println!(
        "gas         rho = {} kg/m3, nu = {} m2/s, transport {}",
        gp.rho,
        gp.nu,
        coupled.name()
    );
    let l_min = engine
        .stages
        .mesh
        .as_ref()
        .map(|m| m.bbox().extent().min())
        .unwrap_or(f64::INFINITY);
    // What each class asks of the particle step (the rule of `subSteps
    // auto`), and the smallest cell's edge, for the particles' Courant
    // number (none without a mesh).
    let (needs, rule, dx) = crate::scene::sub_step_needs(&engine, &props);
    let dx_min = engine.stages.mesh.is_some().then_some(dx);
    // A coupled run takes `subSteps` particle steps per fluid step; a frozen
    // run steps at its own deltaT (`subSteps` is per coupling step, and a
    // frozen run has none).
    let (dt_p, step_source) = if coupled != Transport::None {
        let n = fluid_dt.map(|dt| props.sub_steps.count(&rule, dt));
        (
            fluid_dt.zip(n).map(|(dt, n)| dt / n as f64),
            match (props.sub_steps, n) {
                (SubSteps::Auto, Some(n)) => {
                    format!(
                        "subSteps auto: {n} sub-step{}",
                        if n == 1 { "" } else { "s" }
                    )
                }
                _ => format!("{} sub-steps", props.sub_steps),
            },
        )
    } else {
        (fluid_dt, "run.deltaT of the frozen gas".to_string())
    };
    let mut total_mass = 0.0;
    let mut number_density_sigma = 0.0;
    let volume = engine
        .stages
        .mesh
        .as_ref()
        .map(|m| m.cell_volumes().iter().sum::<f64>());
    for (ci, c) in engine.state.cloud.classes.iter().enumerate() {
        let n = engine
            .state
            .cloud
            .class
            .iter()
            .filter(|&&k| k as usize == ci)
            .count();
        total_mass += n as f64 * c.mass();
        let (v_t, tau) = (needs[ci].terminal_velocity, needs[ci].relaxation_time);
        if c.is_sphere() {
            println!(
                "class {:<8} {n} spheres, d = {} m, rho_p = {} kg/m3, mass {:.4e} kg",
                c.name,
                c.diameter,
                c.density,
                c.mass()
            );
        } else {
            println!(
                "class {:<8} {n} cylinders, L = {} m, d = {} m (L/d = {:.2}), rho_p = {} kg/m3, \
                 {} elements, mass {:.4e} kg, d_v = {:.4e} m",
                c.name,
                c.length,
                c.diameter,
                c.length / c.diameter,
                c.density,
                c.n_elements,
                c.mass(),
                c.equivalent_diameter()
            );
        }
        println!(
            "            terminal velocity {v_t:.4} m/s in still gas ({:?} drag, orientation \
             average), relaxation time tau_p = {tau:.4e} s, Stokes number tau_p v_t / L_min = {:.3e}",
            props.forces.drag_model,
            tau * v_t / l_min
        );
        if let Some(dt) = dt_p {
            // What decides the time step: the drag is integrated exactly
            // (any dt / tau_p is stable, accurate below about 0.1), the
            // particles should cross at most one cell per step for the
            // locate and the walls to stay cheap (Courant below 1).
            let courant = dx_min.map_or(String::new(), |dx| {
                format!(
                    ", particle Courant v_t dt_p / dx_min = {:.3e} (dx_min = {dx:.3e} m)",
                    v_t * dt / dx
                )
            });
            println!(
                "            time step dt_p = {} s ({step_source}): dt_p / tau_p = {:.3e}{courant}",
                display_time(dt),
                dt / tau
            );
        }
        if let Some(v) = volume {
            let (h, r) = (0.5 * (c.length - c.diameter).max(0.0), 0.5 * c.diameter);
            number_density_sigma +=
                n as f64 / v * crate::contacts::geometry::mean_cross_section(h, r, h, r);
        }
    }
    println!(
        "particles   {} {}, {} elements, total mass {:.4e} kg",
        engine.state.cloud.len(),
        engine.state.cloud.noun(),
        engine.state.cloud.n_elements_total(),
        total_mass
    );
    if let (Some(dt), Some(_), true) = (fluid_dt, dx_min, coupled != Transport::None) {
        // The fewest sub-steps that keep every class within the bounds (not
        // capped: the advice for a fixed count says what the bounds ask).
        let needed_sub_steps = rule.needed_uncapped(dt);
        let (max_ratio, max_courant) = BOUNDS;
        let set = props.sub_steps.count(&rule, dt);
        let advice = match needed_sub_steps.cmp(&set) {
            std::cmp::Ordering::Less => "fewer would do",
            std::cmp::Ordering::Equal => "as set",
            std::cmp::Ordering::Greater => "more than set: raise subSteps, or set subSteps auto",
        };
        println!(
            "sub-steps   {} set, {needed_sub_steps} needed for dt_p / tau_p <= {max_ratio} and \
             particle Courant <= {max_courant} in every class ({advice})",
            props.sub_steps
        );
    }
    if let (Some((max_co, max_particle_co, interval)), Some(dx)) = (adjustable, dx_min) {
        // What the engine will tell the solver, estimated from the fastest
        // class's terminal velocity in the smallest cell (the run uses the
        // particles' own speeds, crate::coupled::max_coupling_dt).
        let v_max = needs
            .iter()
            .map(|n| n.terminal_velocity)
            .filter(|v| v.is_finite())
            .fold(0.0, f64::max);
        let particles = if v_max > 0.0 {
            max_particle_co * dx / v_max
        } else {
            f64::INFINITY
        };
        let sub_steps = crate::coupled::sub_step_bound(props.sub_steps, &rule);
        let coupling_dt = particles.min(sub_steps);
        let bound = if coupling_dt.is_finite() {
            format!(
                "about {} s per coupling step: {}{}",
                display_time(coupling_dt),
                if sub_steps < particles {
                    format!(
                        "the {} sub-steps set within dt_p / tau_p and the particle Courant \
                         number (subSteps auto lifts it)",
                        props.sub_steps
                    )
                } else {
                    "the fastest class's terminal velocity in the smallest cell".to_string()
                },
                if interval > 1 {
                    format!(
                        ", a fluid step of {} s",
                        display_time(coupling_dt / f64::from(interval))
                    )
                } else {
                    String::new()
                }
            )
        } else {
            "no bound from the particles while no class settles".to_string()
        };
        println!(
            "adjustable  adjustTimeStep yes: the solver takes the longest step within maxCo \
             {max_co} of the gas and maxParticleCo {max_particle_co} cells per coupling step of \
             the particles ({bound}); deltaT is only the first step"
        );
    }
    if volume.is_some() && number_density_sigma > 0.0 {
        // Kinetic theory: f = n sigma <g> per particle (Chapman & Cowling), with the
        // domain-mean number density and the mean cross-section of randomly
        // oriented pairs; <g> is set by the flow, so the rate is given per m/s.
        println!(
            "collisions  expected {:.3e} per particle per second per m/s of mean relative speed \
             (n sigma, domain average)",
            number_density_sigma
        );
    }
    let stages = [
        ("locate", engine.stages.mesh.is_some()),
        ("gather", true),
        ("forces", true),
        ("integrate", true),
        (
            "collide",
            props.collisions.collision_model != CollisionModel::None
                && engine.state.cloud.len() > 1,
        ),
        ("packing", engine.stages.packing.is_some()),
        ("walls", !engine.stages.walls.is_empty()),
        (
            "turbulence",
            !matches!(engine.stages.dispersion, Dispersion::None(_)),
        ),
        ("deposit", coupled != Transport::None),
    ];
    if let Some(p) = &engine.stages.packing {
        let rho_max = engine
            .state
            .cloud
            .classes
            .iter()
            .map(|c| c.density)
            .fold(0.0, f64::max);
        let cap = p.stress_cap(rho_max);
        println!(
            "packing     {:?}; the stress is used up to {:.4e} Pa (the hydrostatic stress of a \
             bed at close packing filling the mesh's height), reached at theta = {:.5}",
            p.model,
            cap,
            p.model.fraction_at(cap)
        );
    }
    let on: Vec<&str> = stages.iter().filter(|s| s.1).map(|s| s.0).collect();
    let off: Vec<&str> = stages.iter().filter(|s| !s.1).map(|s| s.0).collect();
    println!(
        "stages      run: {}; skipped: {}",
        on.join(", "),
        off.join(", ")
    );
    println!("check       all inputs are valid");
    Ok(())
}
