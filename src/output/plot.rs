//! Line plots as PNG (plotters, with the DejaVu Sans font embedded, so no system fonts are
//! needed): the grading curve, the force distribution, and the studies of `sable bench`.

use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

/// One curve: its legend, points (x, y), and whether it is drawn as markers instead of a line.
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    pub markers: bool,
}

/// A figure: title, axis labels, and logarithmic axes where asked (non-positive values are then
/// left out).
pub struct Figure<'a> {
    pub title: &'a str,
    pub x_label: &'a str,
    pub y_label: &'a str,
    pub log_x: bool,
    pub log_y: bool,
    pub series: Vec<Series>,
}

const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

pub(super) fn register_font() {
    static FONT: Once = Once::new();
    FONT.call_once(|| {
        // The embedded font is valid; registration cannot fail for it.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular());
    });
}

fn bounds(values: impl Iterator<Item = f64>, log: bool) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite() && (!log || *v > 0.0))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if !lo.is_finite() {
        return (if log { 0.1 } else { 0.0 }, 1.0);
    }
    if log {
        (lo / 1.5, hi * 1.5)
    } else if hi > lo {
        let pad = 0.05 * (hi - lo);
        (lo - pad, hi + pad)
    } else {
        (lo - 0.5 * lo.abs().max(1.0), hi + 0.5 * hi.abs().max(1.0))
    }
}

/// A tick label: on a log axis the value rounded to 3 significant digits (1e-5, 0.001, 2000),
/// on a linear one as plotters would print it, trimmed.
fn tick(v: f64, log: bool) -> String {
    if log {
        let s = format!("{v:.2e}");
        let (mantissa, exponent) = s.split_once('e').unwrap_or((&s, "0"));
        let mantissa = mantissa.trim_end_matches('0').trim_end_matches('.');
        let exponent: i32 = exponent.parse().unwrap_or(0);
        if (-3..=4).contains(&exponent) {
            let x: f64 = format!("{mantissa}e{exponent}").parse().unwrap_or(v);
            return format!("{x}");
        }
        return format!("{mantissa}e{exponent}");
    }
    let s = format!("{v:.3}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

pub(super) fn err(e: impl std::fmt::Display) -> std::io::Error {
    std::io::Error::other(e.to_string())
}

/// Draws the figure into a 800 × 560 PNG at `path`, atomically.
pub fn write(path: &Path, f: &Figure) -> std::io::Result<()> {
    let (width, height) = (800, 560);
    let mut rgb = vec![0u8; (width * height * 3) as usize];
    draw(&mut rgb, (width, height), f)?;
    super::write_png(path, width, height, &rgb)
}

fn draw(rgb: &mut [u8], size: (u32, u32), f: &Figure) -> std::io::Result<()> {
    register_font();
    let all = || f.series.iter().flat_map(|s| s.points.iter());
    let (x0, x1) = bounds(all().map(|p| p.0), f.log_x);
    let (y0, y1) = bounds(all().map(|p| p.1), f.log_y);
    let root = BitMapBackend::with_buffer(rgb, size).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let mut builder = ChartBuilder::on(&root);
    builder.caption(f.title, ("sans-serif", 22)).margin(15).x_label_area_size(45).y_label_area_size(70);
    macro_rules! draw {
        ($chart:expr) => {{
            let mut chart = $chart;
            chart
                .configure_mesh()
                .x_desc(f.x_label)
                .y_desc(f.y_label)
                .x_label_formatter(&|x| tick(*x, f.log_x))
                .y_label_formatter(&|y| tick(*y, f.log_y))
                .label_style(("sans-serif", 15))
                .draw()
                .map_err(err)?;
            for (k, s) in f.series.iter().enumerate() {
                let color = COLORS[k % COLORS.len()];
                let keep = |p: &&(f64, f64)| (!f.log_x || p.0 > 0.0) && (!f.log_y || p.1 > 0.0) && p.0.is_finite() && p.1.is_finite();
                let pts: Vec<(f64, f64)> = s.points.iter().filter(keep).cloned().collect();
                let anno = if s.markers {
                    chart.draw_series(pts.iter().map(|&p| Circle::new(p, 4, color.filled()))).map_err(err)?
                } else {
                    chart.draw_series(LineSeries::new(pts, color.stroke_width(2))).map_err(err)?
                };
                anno.label(s.label.clone()).legend(move |(x, y)| Rectangle::new([(x, y - 4), (x + 16, y + 4)], color.filled()));
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 15))
                .draw()
                .map_err(err)?;
        }};
    }
    match (f.log_x, f.log_y) {
        (false, false) => draw!(builder.build_cartesian_2d(x0..x1, y0..y1).map_err(err)?),
        (true, false) => draw!(builder.build_cartesian_2d((x0..x1).log_scale(), y0..y1).map_err(err)?),
        (false, true) => draw!(builder.build_cartesian_2d(x0..x1, (y0..y1).log_scale()).map_err(err)?),
        (true, true) => draw!(builder.build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale()).map_err(err)?),
    }
    root.present().map_err(err)
}
