//! `cylflow pareto DIR`: run time against error for the points of a sweep
//! (`scripts/pareto`), as a CSV and a plot with the Pareto front.
//!
//! Inputs in DIR: `points.txt` (`name,knob,value` per run, the knob that run
//! changed from the default; knob `default` for the default run and `noise`
//! for the default run with another seed) and `bed_report.csv`
//! ([`super::bed`]: wall time, dp over the weight, mean particle height,
//! mean vertical particle velocity).
//!
//! The error of a point, by [`Target`]:
//! - [`Target::Weight`]: `|dp/W - 1|`, against the weight a fluidized bed
//!   carries;
//! - [`Target::Correlation`]: `|dp/dp_c - 1|`, against a correlation's
//!   pressure drop dp_c (a packed bed's Ergun), given to bed-report as its
//!   `--weight`;
//! - [`Target::Settling`]: `|w/w_t - 1|`, the particles' mean downward
//!   speed w (minus the mean vertical velocity) over the terminal velocity
//!   w_t (`cylflow settling`) that a settling column's particles must fall
//!   at;
//! - [`Target::Reference`]: the larger of the relative differences of the
//!   mean particle height and of dp from the knob's reference run (its
//!   finest value, or the default for knobs without one), so that a setting
//!   is judged by both the solids distribution and the pressure drop.
//!
//! The `noise` runs give the floor: their mean error against the default is
//! what a time average over the window scatters by itself (the scenes are
//! chaotic), drawn as a dashed line. A point is on the front when no other
//! point is both faster and more accurate.

use crate::error::{Error, Result};
use plotters::prelude::*;
use std::collections::BTreeMap;
use std::path::Path;

/// What the errors are measured against.
#[derive(Clone, Debug, PartialEq)]
pub enum Target {
    /// The bed's buoyant weight: dp/W = 1.
    Weight,
    /// A correlation's pressure drop, by its name (bed-report's `--weight`
    /// holds its value): dp/dp_c = 1.
    Correlation(String),
    /// The terminal velocity (m/s, downward positive): -w / w_t = 1.
    Settling(f64),
    /// Per knob, the run to compare with (`*` for any other knob).
    Reference(BTreeMap<String, String>),
}

/// One run of the sweep, measured.
#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    pub name: String,
    pub knob: String,
    pub value: String,
    pub wall: f64,
    pub dp_over_weight: f64,
    pub height: f64,
    /// The mean vertical particle velocity (m/s; NaN where the report has
    /// none).
    pub velocity_z: f64,
    /// NaN for a reference run (no error against itself).
    pub error: f64,
    pub reference: String,
    pub on_front: bool,
}

/// Reads the sweep in `dir`, computes the errors and the front.
pub fn points(dir: &Path, target: &Target) -> Result<Vec<Point>> {
    let list = dir.join("points.txt");
    let text = std::fs::read_to_string(&list).map_err(|e| Error::io(&list, e))?;
    let report = dir.join("bed_report.csv");
    let csv = std::fs::read_to_string(&report).map_err(|e| Error::io(&report, e))?;
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let column = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .ok_or_else(|| Error::input(&report, name, "a column of cylflow bed-report's CSV"))
    };
    let (c_run, c_wall, c_dp, c_h) = (
        column("run")?,
        column("wall_s")?,
        column("dp_over_weight")?,
        column("mean_particle_height_m")?,
    );
    // Only the settling target needs the velocity: older reports lack it.
    let c_w = match target {
        Target::Settling(_) => Some(column("mean_particle_velocity_z_m_s")?),
        _ => header
            .iter()
            .position(|h| *h == "mean_particle_velocity_z_m_s"),
    };
    let mut measured = BTreeMap::new();
    for line in lines {
        let f: Vec<&str> = line.split(',').collect();
        let num = |i: usize| -> Result<f64> {
            f.get(i).and_then(|v| v.parse().ok()).ok_or_else(|| {
                Error::input(&report, header[i], format!("a number in the row `{line}`"))
            })
        };
        let run = f.get(c_run).copied().unwrap_or_default().to_string();
        let w = match c_w {
            Some(c) => num(c)?,
            None => f64::NAN,
        };
        measured.insert(run, (num(c_wall)?, num(c_dp)?, num(c_h)?, w));
    }
    let mut pts = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        let [name, knob, value] = f[..] else {
            return Err(Error::input(
                &list,
                format!("line {}", n + 1),
                "name,knob,value",
            ));
        };
        let &(wall, dp, h, w) = measured
            .get(name)
            .ok_or_else(|| Error::input(&report, name, "a row for every run of points.txt"))?;
        pts.push(Point {
            name: name.into(),
            knob: knob.into(),
            value: value.into(),
            wall,
            dp_over_weight: dp,
            height: h,
            velocity_z: w,
            error: f64::NAN,
            reference: String::new(),
            on_front: false,
        });
    }
    let by_name: BTreeMap<String, (f64, f64)> = pts
        .iter()
        .map(|p| (p.name.clone(), (p.dp_over_weight, p.height)))
        .collect();
    // dp over a known value (the weight, or a correlation's drop) against 1.
    let ratio = |p: &mut Point, against: &str| {
        p.error = (p.dp_over_weight - 1.0).abs();
        p.reference = against.into();
    };
    for p in &mut pts {
        match target {
            Target::Weight => ratio(p, "weight"),
            Target::Correlation(name) => ratio(p, name),
            Target::Settling(w_t) => {
                p.error = (-p.velocity_z / w_t - 1.0).abs();
                p.reference = "terminal velocity".into();
            }
            Target::Reference(refs) => {
                let r = refs.get(&p.knob).or_else(|| refs.get("*")).ok_or_else(|| {
                    Error::Runtime(format!("pareto: no --reference for the knob {}", p.knob))
                })?;
                let &(dp_r, h_r) = by_name.get(r).ok_or_else(|| {
                    Error::Runtime(format!(
                        "pareto: the reference run {r} is not in points.txt"
                    ))
                })?;
                p.reference = r.clone();
                if *r != p.name {
                    p.error = difference((p.dp_over_weight, p.height), (dp_r, h_r));
                }
            }
        }
    }
    // The default against each knob's reference: its worst error.
    if let Target::Reference(refs) = target {
        let finest: Vec<(f64, f64)> = pts
            .iter()
            .filter(|p| p.knob != "default" && p.knob != "noise")
            .filter_map(|p| refs.get(&p.knob).and_then(|r| by_name.get(r)).copied())
            .collect();
        if let Some(d) = pts.iter_mut().find(|p| p.knob == "default")
            && !finest.is_empty()
        {
            let at = (d.dp_over_weight, d.height);
            d.error = finest
                .iter()
                .map(|&r| difference(at, r))
                .fold(0.0, f64::max);
            d.reference = "each knob's finest".into();
        }
    }
    mark_front(&mut pts);
    Ok(pts)
}

/// The larger relative difference of (dp over the weight, mean height)
/// from a reference run's.
fn difference((dp, h): (f64, f64), (dp_r, h_r): (f64, f64)) -> f64 {
    let rel = |a: f64, b: f64| ((a - b) / b).abs();
    rel(h, h_r).max(rel(dp, dp_r))
}

/// Marks the points no other point beats in both wall time and error
/// (the noise runs are replicates, not settings: not candidates).
fn mark_front(pts: &mut [Point]) {
    let cand: Vec<(usize, f64, f64)> = pts
        .iter()
        .enumerate()
        .filter(|(_, p)| p.knob != "noise" && p.error.is_finite() && p.error > 0.0)
        .map(|(i, p)| (i, p.wall, p.error))
        .collect();
    for &(i, w, e) in &cand {
        let beaten = cand
            .iter()
            .any(|&(j, w2, e2)| j != i && w2 <= w && e2 <= e && (w2 < w || e2 < e));
        pts[i].on_front = !beaten;
    }
}

/// The statistical floor: the mean error of the `noise` runs.
pub fn noise_floor(pts: &[Point]) -> Option<f64> {
    let e: Vec<f64> = pts
        .iter()
        .filter(|p| p.knob == "noise" && p.error.is_finite())
        .map(|p| p.error)
        .collect();
    (!e.is_empty()).then(|| e.iter().sum::<f64>() / e.len() as f64)
}

/// `pareto.csv` and `pareto.png` in `dir`; returns the points.
pub fn report(dir: &Path, scene: &str, target: &Target) -> Result<Vec<Point>> {
    let pts = points(dir, target)?;
    let mut csv = String::from(
        "scene,name,knob,value,wall_s,dp_over_weight,mean_particle_height_m,\
         mean_particle_velocity_z_m_s,error,reference,on_front\n",
    );
    for p in &pts {
        csv += &format!(
            "{scene},{},{},{},{:.3},{:.5},{:.6},{:.6},{:.6},{},{}\n",
            p.name,
            p.knob,
            p.value,
            p.wall,
            p.dp_over_weight,
            p.height,
            p.velocity_z,
            p.error,
            p.reference,
            p.on_front
        );
    }
    crate::output::write_atomic(&dir.join("pareto.csv"), csv.as_bytes())?;
    plot(&dir.join("pareto.png"), scene, target, &pts)?;
    Ok(pts)
}

/// Error (log) against wall time (log), one colour per knob.
fn plot(path: &Path, scene: &str, target: &Target, pts: &[Point]) -> Result<()> {
    crate::output::plot::font()?;
    let shown: Vec<&Point> = pts
        .iter()
        .filter(|p| p.error.is_finite() && p.error > 0.0)
        .collect();
    if shown.is_empty() {
        return Err(Error::Runtime(format!(
            "{}: no point with a finite, non-zero error to plot",
            path.display()
        )));
    }
    let floor = noise_floor(pts);
    let (mut w1, mut e0, mut e1) = (0.0f64, f64::INFINITY, 0.0f64);
    for p in &shown {
        (w1, e0, e1) = (w1.max(p.wall), e0.min(p.error), e1.max(p.error));
    }
    if let Some(f) = floor {
        (e0, e1) = (e0.min(f), e1.max(f));
    }
    // Wall times span less than two decades: a linear axis from 0 keeps its
    // labels (plotters draws none on a log axis that short).
    let (w0, w1, e0, e1) = (0.0, w1 * 1.1, e0 / 2.0, e1 * 2.0);
    let tmp = path.with_extension("tmp.png");
    let fail = |e: String| Error::Runtime(format!("{}: plotting failed: {e}", path.display()));
    let what = match target {
        Target::Weight => "error |dp/W - 1|".to_string(),
        Target::Correlation(name) => format!("error |dp/dp_{name} - 1|"),
        Target::Settling(_) => "error |w / w_terminal - 1|, w the mean downward speed".to_string(),
        Target::Reference(_) => "error (height, dp) vs the knob's finest".to_string(),
    };
    {
        let root = BitMapBackend::new(&tmp, (1200, 800)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                if floor.is_some() {
                    format!(
                        "{scene}: run time against error, one knob at a time \
                         (below the dashed line: within the seeds' scatter)"
                    )
                } else {
                    format!("{scene}: run time against error, one knob at a time")
                },
                ("sans-serif", 24),
            )
            .margin(20)
            .x_label_area_size(50)
            .y_label_area_size(80)
            .build_cartesian_2d(w0..w1, (e0..e1).log_scale())
            .map_err(|e| fail(e.to_string()))?;
        chart
            .configure_mesh()
            .x_desc("wall time (s)")
            .y_desc(what.as_str())
            .label_style(("sans-serif", 16))
            .draw()
            .map_err(|e| fail(e.to_string()))?;
        let palette = [
            BLUE,
            RED,
            GREEN,
            MAGENTA,
            CYAN,
            RGBColor(230, 140, 0),
            RGBColor(120, 60, 0),
        ];
        let mut knobs: Vec<&str> = shown
            .iter()
            .map(|p| p.knob.as_str())
            .filter(|k| *k != "default" && *k != "noise")
            .collect();
        knobs.sort();
        knobs.dedup();
        for (k, knob) in knobs.iter().enumerate() {
            let colour = palette[k % palette.len()];
            let series: Vec<&&Point> = shown.iter().filter(|p| p.knob == *knob).collect();
            chart
                .draw_series(
                    series
                        .iter()
                        .map(|p| Circle::new((p.wall, p.error), 6, colour.filled())),
                )
                .map_err(|e| fail(e.to_string()))?
                .label(*knob)
                .legend(move |(x, y)| Circle::new((x + 10, y), 6, colour.filled()));
            chart
                .draw_series(series.iter().map(|p| {
                    EmptyElement::at((p.wall, p.error))
                        + Text::new(p.value.clone(), (9, -16), ("sans-serif", 15))
                }))
                .map_err(|e| fail(e.to_string()))?;
        }
        if let Some(d) = shown.iter().find(|p| p.knob == "default") {
            chart
                .draw_series([Cross::new((d.wall, d.error), 10, BLACK.stroke_width(3))])
                .map_err(|e| fail(e.to_string()))?
                .label("default")
                .legend(|(x, y)| Cross::new((x + 10, y), 6, BLACK.stroke_width(3)));
        }
        let mut front: Vec<(f64, f64)> = shown
            .iter()
            .filter(|p| p.on_front)
            .map(|p| (p.wall, p.error))
            .collect();
        front.sort_by(|a, b| a.0.total_cmp(&b.0));
        chart
            .draw_series(LineSeries::new(front, BLACK.stroke_width(2)))
            .map_err(|e| fail(e.to_string()))?
            .label("Pareto front")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
        if let Some(f) = floor {
            chart
                .draw_series(DashedLineSeries::new(
                    [(w0, f), (w1, f)],
                    8,
                    6,
                    BLACK.mix(0.5).stroke_width(2),
                ))
                .map_err(|e| fail(e.to_string()))?
                .label("statistical noise (other seeds)")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.mix(0.5)));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 16))
            .draw()
            .map_err(|e| fail(e.to_string()))?;
        root.present().map_err(|e| fail(e.to_string()))?;
    }
    std::fs::rename(&tmp, path).map_err(|e| Error::io(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pt(name: &str, knob: &str, wall: f64, error: f64) -> Point {
        Point {
            name: name.into(),
            knob: knob.into(),
            value: String::new(),
            wall,
            dp_over_weight: 1.0,
            height: 0.1,
            velocity_z: f64::NAN,
            error,
            reference: String::new(),
            on_front: false,
        }
    }

    /// The front is the set nobody beats in both coordinates: (1, 0.1),
    /// (2, 0.01) and (8, 0.001) are on it; (3, 0.05) is beaten by (2, 0.01);
    /// the noise replicate and the zero-error reference are not candidates.
    #[test]
    fn front_is_the_non_dominated_set() {
        let mut p = vec![
            pt("a", "k", 1.0, 0.1),
            pt("b", "k", 2.0, 0.01),
            pt("c", "k", 3.0, 0.05),
            pt("d", "k", 8.0, 0.001),
            pt("e", "noise", 0.5, 1e-4),
            pt("f", "k", 0.1, f64::NAN),
        ];
        mark_front(&mut p);
        let on: Vec<&str> = p
            .iter()
            .filter(|p| p.on_front)
            .map(|p| p.name.as_str())
            .collect();
        assert_eq!(on, ["a", "b", "d"]);
        assert_eq!(noise_floor(&p), Some(1e-4));
    }

    /// Errors from the files: against the weight, and against each knob's
    /// reference (the larger of the height and dp differences; the
    /// reference itself has none; the default takes its worst).
    #[test]
    fn errors_from_the_sweep_files() {
        let dir = std::env::temp_dir().join(format!("cylflow-pareto-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(
            dir.join("points.txt"),
            "default,default,0\nfine,n,16\ncoarse,n,1\nseed2,noise,2\n",
        )
        .unwrap();
        std::fs::write(
            dir.join("bed_report.csv"),
            "run,wall_s,dp_over_weight,mean_particle_height_m\n\
             default,10,0.98,0.100\nfine,40,1.00,0.102\ncoarse,5,0.90,0.101\nseed2,10,0.99,0.1001\n",
        )
        .unwrap();
        let w = points(&dir, &Target::Weight).unwrap();
        let e: Vec<f64> = w.iter().map(|p| p.error).collect();
        for (a, b) in e.iter().zip([0.02, 0.0, 0.1, 0.01]) {
            assert!((a - b).abs() < 1e-12, "{e:?}");
        }
        let refs = BTreeMap::from([
            ("n".to_string(), "fine".to_string()),
            ("*".into(), "default".into()),
        ]);
        let r = points(&dir, &Target::Reference(refs)).unwrap();
        // coarse: height 0.101 vs 0.102 (0.98 %), dp 0.90 vs 1.00 (10 %).
        assert!((r[2].error - 0.1).abs() < 1e-12, "{:?}", r[2]);
        assert!(
            r[1].error.is_nan(),
            "the reference has no error against itself"
        );
        // default: height 1.96 %, dp 2 % from `fine`.
        assert!((r[0].error - 0.02).abs() < 1e-12, "{:?}", r[0]);
        // seed2 against the default: height 0.1 %, dp 1.02 %.
        assert!((r[3].error - 0.01 / 0.98).abs() < 1e-12, "{:?}", r[3]);
        // Without the velocity column the settling target names it.
        let e = points(&dir, &Target::Settling(2.0))
            .unwrap_err()
            .to_string();
        assert!(e.contains("mean_particle_velocity_z_m_s"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// Settling errors: the mean velocity (downward, negative) against the
    /// terminal velocity 2 m/s: -1.9 is 5 % slow, -2.1 5 % fast.
    #[test]
    fn settling_errors_against_the_terminal_velocity() {
        let dir = std::env::temp_dir().join(format!("cylflow-pareto-w-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("points.txt"), "default,default,0\nfast,n,2\n").unwrap();
        std::fs::write(
            dir.join("bed_report.csv"),
            "run,wall_s,dp_over_weight,mean_particle_height_m,mean_particle_velocity_z_m_s\n\
             default,10,1,0.1,-1.9\nfast,5,1,0.1,-2.1\n",
        )
        .unwrap();
        let p = points(&dir, &Target::Settling(2.0)).unwrap();
        for (p, e) in p.iter().zip([0.05, 0.05]) {
            assert!((p.error - e).abs() < 1e-12, "{p:?}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
