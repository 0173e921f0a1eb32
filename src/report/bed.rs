//! `cylflow bed-report`: the statistics of fluidized-bed runs side by side,
//! from what each run wrote, so that cylflow and OpenFOAM's own MPPICFoam and
//! DPMFoam are measured the same way (`scripts/goldschmidt` runs the three on
//! OpenFOAM's Goldschmidt bed and calls this).
//!
//! Per run (a case directory):
//! - the bed pressure drop dp(t): the area average of p on the inlet patch
//!   logged by the function object `bottomPressure` (a `surfaceFieldValue`,
//!   every step) times the gas density (the three solvers' p is kinematic);
//!   MPPICFoam and DPMFoam keep the gas's own hydrostatic part in p, which is
//!   subtracted (`rho_g |g| H`, H the mesh height); cylflowFoam absorbs
//!   gravity into p (it has none);
//! - over the window `from..to` (for a run that ended earlier, the part it
//!   covers, or its second half): the mean of dp over the buoyant weight per
//!   area, the standard deviation of dp (the pressure fluctuation), and its
//!   dominant frequency (the peak of the amplitude spectrum of dp resampled
//!   on a uniform grid, rustfft);
//! - the bed expansion: the mean particle height, the solids-weighted mean
//!   of the cell centres' height, `sum (1 - alpha) V z / sum (1 - alpha) V`,
//!   from the gas volume fraction written at the times in the window
//!   (`alpha.air` for the OpenFOAM solvers, `alpha` for cylflowFoam);
//! - the mean vertical particle velocity over the checkpoints written in
//!   the window (cylflow runs; NaN for the others): the settling column's
//!   measure, against its terminal velocity (`cylflow settling`);
//! - run time: `run-time.txt` in the case (`wall-seconds cores`, written by
//!   the script that ran it), per simulated second in total and per core.
//!
//! It writes `bed_report.csv` (one row per run) and `dp.png` (dp(t) over the
//! weight for all runs) into the output directory.

use crate::error::{Error, Result};
use crate::mesh::Mesh;
use crate::output::plot::{Series, line_chart};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// What to compute.
#[derive(Clone, Debug)]
pub struct ReportOptions {
    /// Buoyant weight of the bed over the cross-section (Pa).
    pub weight: f64,
    /// Gas density (kg/m3): p is kinematic.
    pub rho_gas: f64,
    /// |g| (m/s2), for the OpenFOAM solvers' hydrostatic part.
    pub g: f64,
    /// The averaging window (s), after the start-up.
    pub from: f64,
    pub to: f64,
}

/// One run's figures.
#[derive(Clone, Debug)]
pub struct BedStats {
    pub name: String,
    /// Wall seconds of the whole run, its cores and the simulated time.
    pub wall: f64,
    pub cores: f64,
    pub simulated: f64,
    pub dp_over_weight: f64,
    pub dp_std: f64,
    pub frequency: f64,
    pub mean_height: f64,
    /// The mean of the particles' vertical velocity over the checkpoints in
    /// the window (m/s; NaN without checkpoints).
    pub mean_velocity_z: f64,
    pub samples: usize,
    pub fields: usize,
    /// The window the figures are averaged over (s).
    pub window: (f64, f64),
    /// The extremes of the gas fraction over all written times, and the
    /// lowest particle centre (cylflow runs: from the checkpoints; NaN for
    /// the others).
    pub alpha_min: f64,
    pub alpha_max: f64,
    pub lowest: f64,
}

impl BedStats {
    /// Wall seconds per simulated second, and core seconds per simulated second.
    pub fn wall_per_second(&self) -> f64 {
        self.wall / self.simulated
    }
    pub fn core_seconds_per_second(&self) -> f64 {
        self.wall * self.cores / self.simulated
    }
}

/// The pressure series (time, kinematic p) of a case, merged over its
/// `postProcessing/bottomPressure/*/surfaceFieldValue*.dat` files (a restart
/// writes a new one; later files win at equal times).
pub fn pressure_series(case: &Path) -> Result<Vec<(f64, f64)>> {
    let root = case.join("postProcessing").join("bottomPressure");
    let mut files = Vec::new();
    let dirs = std::fs::read_dir(&root).map_err(|e| Error::io(&root, e))?;
    for d in dirs {
        let d = d.map_err(|e| Error::io(&root, e))?.path();
        if let Ok(entries) = std::fs::read_dir(&d) {
            for f in entries.flatten() {
                let p = f.path();
                let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
                if name.starts_with("surfaceFieldValue") && name.ends_with(".dat") {
                    let t = f.metadata().and_then(|m| m.modified()).ok();
                    files.push((t, p));
                }
            }
        }
    }
    if files.is_empty() {
        return Err(Error::input(
            &root,
            "surfaceFieldValue*.dat",
            "no pressure series: the case needs the function object `bottomPressure` \
             (surfaceFieldValue, areaAverage of p on the inlet patch, every step)",
        ));
    }
    files.sort();
    let mut merged: BTreeMap<i64, (f64, f64)> = BTreeMap::new();
    for (_, p) in &files {
        let text = std::fs::read_to_string(p).map_err(|e| Error::io(p, e))?;
        for (k, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let mut it = line.split_whitespace();
            let parse = |w: Option<&str>| w.and_then(|w| w.parse::<f64>().ok());
            match (parse(it.next()), parse(it.next())) {
                (Some(t), Some(v)) if t.is_finite() && v.is_finite() => {
                    merged.insert((t * 1e9).round() as i64, (t, v));
                }
                _ => {
                    return Err(Error::input(
                        p,
                        format!("line {}", k + 1),
                        format!("expected `time value`, found `{line}`"),
                    ));
                }
            }
        }
    }
    Ok(merged.into_values().collect())
}

/// The written times of a case (directory names that are numbers) in
/// `from..=to`, ascending.
fn times_in(case: &Path, from: f64, to: f64) -> Result<Vec<(f64, PathBuf)>> {
    let mut out = crate::output::time_directories(case)?;
    out.retain(|(t, _)| *t >= from - 1e-9 && *t <= to + 1e-9);
    Ok(out)
}

/// Mean and standard deviation of the samples of `series` in `from..=to`.
fn mean_std(series: &[(f64, f64)], from: f64, to: f64) -> (f64, f64, usize) {
    let v: Vec<f64> = series
        .iter()
        .filter(|(t, _)| *t >= from && *t <= to)
        .map(|p| p.1)
        .collect();
    let n = v.len();
    if n == 0 {
        return (f64::NAN, f64::NAN, 0);
    }
    let m = v.iter().sum::<f64>() / n as f64;
    let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / n as f64;
    (m, var.sqrt(), n)
}

/// The dominant frequency (Hz) of `series` over `from..to`: resampled
/// linearly at its median spacing, mean removed, the peak of the amplitude
/// spectrum above zero frequency.
pub fn dominant_frequency(series: &[(f64, f64)], from: f64, to: f64) -> f64 {
    let w: Vec<(f64, f64)> = series
        .iter()
        .copied()
        .filter(|(t, _)| *t >= from && *t <= to)
        .collect();
    if w.len() < 8 {
        return f64::NAN;
    }
    let mut gaps: Vec<f64> = w.windows(2).map(|p| p[1].0 - p[0].0).collect();
    gaps.sort_by(f64::total_cmp);
    let dt = gaps[gaps.len() / 2];
    if !(dt > 0.0) {
        return f64::NAN;
    }
    let n = ((w[w.len() - 1].0 - w[0].0) / dt).floor() as usize + 1;
    let mut samples = Vec::with_capacity(n);
    let mut j = 0;
    for i in 0..n {
        let t = w[0].0 + i as f64 * dt;
        while j + 2 < w.len() && w[j + 1].0 < t {
            j += 1;
        }
        let (a, b) = (w[j], w[(j + 1).min(w.len() - 1)]);
        let v = if b.0 > a.0 {
            a.1 + (b.1 - a.1) * ((t - a.0) / (b.0 - a.0)).clamp(0.0, 1.0)
        } else {
            a.1
        };
        samples.push(v);
    }
    let mean = samples.iter().sum::<f64>() / n as f64;
    let mut buf: Vec<rustfft::num_complex::Complex<f64>> = samples
        .iter()
        .map(|v| rustfft::num_complex::Complex::new(v - mean, 0.0))
        .collect();
    let mut planner = rustfft::FftPlanner::new();
    planner.plan_fft_forward(n).process(&mut buf);
    let (k, _) = buf[1..n / 2]
        .iter()
        .enumerate()
        .map(|(k, c)| (k + 1, c.norm()))
        .fold((0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
    k as f64 / (n as f64 * dt)
}

/// Mean particle height (m) from the gas fraction field `alpha_name` of the
/// written times in the window.
fn mean_height(
    case: &Path,
    mesh: &Mesh,
    alpha_name: &str,
    from: f64,
    to: f64,
) -> Result<(f64, usize)> {
    let (vol, centres) = (mesh.cell_volumes(), mesh.cell_centres());
    let mut sum = 0.0;
    let mut n = 0;
    for (_, dir) in times_in(case, from, to)? {
        let p = dir.join(alpha_name);
        if !(p.exists() || dir.join(format!("{alpha_name}.gz")).exists()) {
            continue;
        }
        let alpha = crate::foam::read_vol_field_scalar(&p, mesh.n_cells())?;
        let (mut sz, mut s) = (0.0, 0.0);
        for c in 0..mesh.n_cells() {
            let w = (1.0 - alpha[c]).max(0.0) * vol[c];
            sz += w * centres[c].z;
            s += w;
        }
        if s > 0.0 {
            sum += sz / s;
            n += 1;
        }
    }
    Ok((if n > 0 { sum / n as f64 } else { f64::NAN }, n))
}

/// What the written times hold beyond the window's averages.
struct Extremes {
    /// The gas fraction's extremes over all written times.
    alpha_min: f64,
    alpha_max: f64,
    /// The lowest particle centre over all written checkpoints.
    lowest: f64,
    /// The mean vertical particle velocity (m/s) over the checkpoints in
    /// the window, every particle at every time weighted alike.
    mean_velocity_z: f64,
}

/// [`Extremes`] in one pass over the written times (each checkpoint read
/// once); NaN where there is nothing to measure (the particle figures of
/// MPPICFoam and DPMFoam runs, which write no checkpoints).
fn extremes(
    case: &Path,
    mesh: &Mesh,
    alpha_name: &str,
    (from, to): (f64, f64),
) -> Result<Extremes> {
    let (mut lo, mut hi, mut z) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY);
    let (mut w_sum, mut w_n) = (0.0, 0usize);
    let in_window = times_in(case, from, to)?;
    for (t, dir) in times_in(case, f64::NEG_INFINITY, f64::INFINITY)? {
        let p = dir.join(alpha_name);
        if p.exists() || dir.join(format!("{alpha_name}.gz")).exists() {
            for a in crate::foam::read_vol_field_scalar(&p, mesh.n_cells())? {
                lo = lo.min(a);
                hi = hi.max(a);
            }
        }
        let state = dir.join(crate::output::checkpoint::FILE_NAME);
        if state.exists() {
            let (cloud, _) = crate::output::checkpoint::read::<crate::scene::EngineState>(&state)?;
            z = cloud.pos.iter().map(|x| x.z).fold(z, f64::min);
            if in_window.iter().any(|(tw, _)| *tw == t) {
                w_sum += cloud.vel.iter().map(|v| v.z).sum::<f64>();
                w_n += cloud.len();
            }
        }
    }
    let nan_if = |v: f64| if v.is_finite() { v } else { f64::NAN };
    Ok(Extremes {
        alpha_min: nan_if(lo),
        alpha_max: nan_if(hi),
        lowest: nan_if(z),
        mean_velocity_z: if w_n > 0 {
            w_sum / w_n as f64
        } else {
            f64::NAN
        },
    })
}

/// `run-time.txt` of a case: wall seconds and cores (NaN if absent).
fn run_time(case: &Path) -> Result<(f64, f64)> {
    let p = case.join("run-time.txt");
    let Ok(text) = std::fs::read_to_string(&p) else {
        return Ok((f64::NAN, f64::NAN));
    };
    let v: Vec<f64> = text
        .split_whitespace()
        .filter_map(|w| w.parse().ok())
        .collect();
    match v.as_slice() {
        [wall, cores, ..] => Ok((*wall, *cores)),
        _ => Err(Error::input(
            &p,
            "contents",
            format!("expected `wall-seconds cores`, found `{}`", text.trim()),
        )),
    }
}

/// The figures of one run.
pub fn run_stats(
    name: &str,
    case: &Path,
    o: &ReportOptions,
) -> Result<(BedStats, Vec<(f64, f64)>)> {
    let mesh = Mesh::read_case(case)?;
    let cylflow = case.join("constant/cylinderCloudProperties").exists();
    let height = {
        let (lo, hi) = mesh
            .points()
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), p| {
                (l.min(p.z), h.max(p.z))
            });
        hi - lo
    };
    let offset = if cylflow {
        0.0
    } else {
        o.rho_gas * o.g * height
    };
    let dp: Vec<(f64, f64)> = pressure_series(case)?
        .into_iter()
        .map(|(t, p)| (t, o.rho_gas * p - offset))
        .collect();
    // A run that ended before the window's end (DPMFoam, whose soft-sphere
    // steps are 10 times shorter, is run for less time) is averaged over
    // the part of the window it covers, or if it ended before the window,
    // over its second half.
    let end = dp.last().map_or(0.0, |p| p.0);
    let (from, to) = if end >= o.to {
        (o.from, o.to)
    } else if end > o.from {
        (o.from, end)
    } else {
        (0.5 * end, end)
    };
    let (m, sd, n) = mean_std(&dp, from, to);
    if n == 0 {
        return Err(Error::Runtime(format!(
            "{}: no pressure samples in {}..{} s (the series ends at {} s)",
            case.display(),
            o.from,
            o.to,
            dp.last().map_or(0.0, |p| p.0)
        )));
    }
    let alpha = if cylflow { "alpha" } else { "alpha.air" };
    let (h, fields) = mean_height(case, &mesh, alpha, from, to)?;
    let (wall, cores) = run_time(case)?;
    let Extremes {
        alpha_min,
        alpha_max,
        lowest,
        mean_velocity_z,
    } = extremes(case, &mesh, alpha, (from, to))?;
    let stats = BedStats {
        name: name.to_string(),
        wall,
        cores,
        simulated: end,
        window: (from, to),
        dp_over_weight: m / o.weight,
        dp_std: sd,
        frequency: dominant_frequency(&dp, from, to),
        mean_height: h,
        mean_velocity_z,
        samples: n,
        fields,
        alpha_min,
        alpha_max,
        lowest,
    };
    Ok((stats, dp))
}

/// The report: figures per run, `bed_report.csv` and `dp.png` in `out`.
pub fn report(runs: &[(String, PathBuf)], o: &ReportOptions, out: &Path) -> Result<Vec<BedStats>> {
    if !(o.weight > 0.0 && o.from < o.to) {
        return Err(Error::Runtime(format!(
            "bed-report: expected a positive weight and from < to, got weight {} Pa, window {}..{} s",
            o.weight, o.from, o.to
        )));
    }
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    let mut stats = Vec::new();
    let mut curves = Vec::new();
    for (name, case) in runs {
        let (s, dp) = run_stats(name, case, o)?;
        // dp / weight, at most ~4000 points per curve for the plot.
        let step = (dp.len() / 4000).max(1);
        curves.push(
            dp.iter()
                .step_by(step)
                .map(|&(t, v)| (t, v / o.weight))
                .collect::<Vec<_>>(),
        );
        stats.push(s);
    }
    let mut csv = String::from(
        "run,wall_s,cores,simulated_s,wall_s_per_s,core_s_per_s,window_from_s,window_to_s,\
         dp_over_weight,dp_std_Pa,dominant_frequency_Hz,mean_particle_height_m,\
         mean_particle_velocity_z_m_s,pressure_samples,alpha_fields,alpha_min,alpha_max,lowest_particle_z_m\n",
    );
    for s in &stats {
        csv += &format!(
            "{},{:.3},{},{:.4},{:.3},{:.3},{:.4},{:.4},{:.4},{:.2},{:.3},{:.5},{:.6},{},{},{:.4},{:.6},{:.6}\n",
            s.name,
            s.wall,
            s.cores,
            s.simulated,
            s.wall_per_second(),
            s.core_seconds_per_second(),
            s.window.0,
            s.window.1,
            s.dp_over_weight,
            s.dp_std,
            s.frequency,
            s.mean_height,
            s.mean_velocity_z,
            s.samples,
            s.fields,
            s.alpha_min,
            s.alpha_max,
            s.lowest
        );
    }
    crate::output::write_atomic(&out.join("bed_report.csv"), csv.as_bytes())?;
    let series: Vec<Series> = stats
        .iter()
        .zip(&curves)
        .map(|(s, c)| Series {
            name: &s.name,
            points: c,
        })
        .collect();
    line_chart(
        &out.join("dp.png"),
        "Bed pressure drop over the buoyant weight per area",
        "t (s)",
        "dp / (W / A)",
        &series,
        Some(1.0),
    )?;
    Ok(stats)
}

/// The report as a plain-text table, one row per run.
pub fn table(stats: &[BedStats]) -> String {
    let mut t = format!(
        "{:<12} {:>10} {:>6} {:>12} {:>14} {:>13} {:>9} {:>9} {:>8} {:>10}\n",
        "run",
        "wall (s)",
        "cores",
        "wall/sim s",
        "core s/sim s",
        "window (s)",
        "dp/W",
        "std (Pa)",
        "f (Hz)",
        "z_mean (m)"
    );
    for s in stats {
        t += &format!(
            "{:<12} {:>10.1} {:>6} {:>12.1} {:>14.1} {:>6.2}-{:<6.2} {:>9.4} {:>9.1} {:>8.2} {:>10.4}\n",
            s.name,
            s.wall,
            s.cores,
            s.wall_per_second(),
            s.core_seconds_per_second(),
            s.window.0,
            s.window.1,
            s.dp_over_weight,
            s.dp_std,
            s.frequency,
            s.mean_height
        );
    }
    t
}
