//! PNG line charts (plotters, bitmap backend), for the reports people look
//! at rather than read: dp(t) of beds side by side, and the like.
//!
//! Text needs a TrueType font: DejaVu Sans, from Debian's
//! `fonts-dejavu-core` (installed by `scripts/setup`), registered once.

use crate::error::{Error, Result};
use plotters::prelude::*;
use std::path::Path;
use std::sync::OnceLock;

/// Where Debian puts DejaVu Sans.
pub const FONT: &str = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";

/// Registers the font under "sans-serif" (once); errors name the file.
fn font() -> Result<()> {
    static DONE: OnceLock<std::result::Result<(), String>> = OnceLock::new();
    DONE.get_or_init(|| {
        let bytes = std::fs::read(FONT).map_err(|e| {
            format!("{FONT}: {e} (the plots need DejaVu Sans: apt-get install fonts-dejavu-core)")
        })?;
        let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
        plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
            .map_err(|_| format!("{FONT}: not a usable TrueType font"))
    })
    .clone()
    .map_err(Error::Runtime)
}

/// One line of a chart.
pub struct Series<'a> {
    pub name: &'a str,
    pub points: &'a [(f64, f64)],
}

/// A line chart of `series` written to `path` (through a temporary file,
/// renamed, so that a failed plot leaves nothing half-written); `hline`
/// draws a dashed reference level.
pub fn line_chart(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    hline: Option<f64>,
) -> Result<()> {
    font()?;
    let mut lo = (f64::INFINITY, f64::INFINITY);
    let mut hi = (f64::NEG_INFINITY, f64::NEG_INFINITY);
    let mut ys = Vec::new();
    for s in series {
        for &(x, y) in s.points {
            if x.is_finite() && y.is_finite() {
                lo.0 = lo.0.min(x);
                hi.0 = hi.0.max(x);
                ys.push(y);
            }
        }
    }
    // The y range spans the 0.2 to 99.8 % quantiles of all points, so that
    // one series' start-up spike does not flatten the others (what lies
    // beyond is clipped at the frame).
    ys.sort_by(f64::total_cmp);
    if !ys.is_empty() {
        let at = |q: f64| ys[((ys.len() - 1) as f64 * q).round() as usize];
        (lo.1, hi.1) = (at(0.002), at(0.998));
    }
    if let Some(h) = hline {
        lo.1 = lo.1.min(h);
        hi.1 = hi.1.max(h);
    }
    if !(lo.0 < hi.0) {
        return Err(Error::Runtime(format!(
            "{}: nothing to plot (no finite points)",
            path.display()
        )));
    }
    if !(lo.1 < hi.1) {
        (lo.1, hi.1) = (lo.1 - 1.0, hi.1 + 1.0);
    }
    let pad = 0.05 * (hi.1 - lo.1);
    // (The encoder picks the format from the extension: keep .png last.)
    let tmp = path.with_extension("tmp.png");
    let fail = |e: String| Error::Runtime(format!("{}: plotting failed: {e}", path.display()));
    {
        let root = BitMapBackend::new(&tmp, (1200, 600)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 24))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d(lo.0..hi.0, (lo.1 - pad)..(hi.1 + pad))
            .map_err(|e| fail(e.to_string()))?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .label_style(("sans-serif", 16))
            .draw()
            .map_err(|e| fail(e.to_string()))?;
        let palette = [BLUE, RED, GREEN, MAGENTA, CYAN, BLACK];
        for (k, s) in series.iter().enumerate() {
            let colour = palette[k % palette.len()];
            chart
                .draw_series(LineSeries::new(
                    s.points
                        .iter()
                        .copied()
                        .filter(|(x, y)| x.is_finite() && y.is_finite()),
                    colour.stroke_width(1),
                ))
                .map_err(|e| fail(e.to_string()))?
                .label(s.name)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour));
        }
        if let Some(h) = hline {
            chart
                .draw_series(DashedLineSeries::new(
                    [(lo.0, h), (hi.0, h)],
                    8,
                    6,
                    BLACK.stroke_width(1),
                ))
                .map_err(|e| fail(e.to_string()))?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 16))
            .draw()
            .map_err(|e| fail(e.to_string()))?;
        root.present().map_err(|e| fail(e.to_string()))?;
    }
    std::fs::rename(&tmp, path).map_err(|e| Error::io(path, e))
}
