//! `grading.csv` (per class: target and sample grain counts and cumulative volume fractions),
//! `grading_summary.csv` (the seed's descriptors of target and sample) and `grading.png` (target
//! and sample h(d)).

use super::plot::{self, Figure, Series};
use super::write_atomic;
use crate::scene::GradingReport;
use std::path::Path;

/// Cumulative volume fraction of `diameters` at or below `d` (volume ∝ d^dim).
fn sample_h(diameters: &[f64], d: f64, dim: usize) -> f64 {
    let v = |x: f64| x.powi(dim as i32);
    let total: f64 = diameters.iter().map(|&x| v(x)).sum();
    diameters.iter().filter(|&&x| x <= d).map(|&x| v(x)).sum::<f64>() / total
}

pub fn write(dir: &Path, reports: &[GradingReport], dim: usize) -> std::io::Result<()> {
    write_atomic(&dir.join("grading.csv"), |w| {
        let mut c = csv::Writer::from_writer(w);
        c.write_record(["group", "class", "d_lo", "d_hi", "n_target", "n_sample", "h_target", "h_sample"])?;
        for r in reports {
            for (k, cl) in r.classes.iter().enumerate() {
                c.write_record([
                    r.group.clone(),
                    k.to_string(),
                    cl.d_lo.to_string(),
                    cl.d_hi.to_string(),
                    cl.target.to_string(),
                    cl.count.to_string(),
                    r.grading.volume_fraction_below(cl.d_hi, dim).to_string(),
                    sample_h(&r.diameters, cl.d_hi, dim).to_string(),
                ])?;
            }
        }
        c.flush()
    })?;
    write_atomic(&dir.join("grading_summary.csv"), |w| {
        let mut c = csv::Writer::from_writer(w);
        c.write_record(["group", "of", "d_min", "d_max", "d10", "d30", "d60", "c_u", "c_c", "span"])?;
        for r in reports {
            for (of, d) in [("target", &r.target), ("sample", &r.sample)] {
                c.write_record([
                    r.group.clone(),
                    of.to_string(),
                    d.d_min.to_string(),
                    d.d_max.to_string(),
                    d.d10.to_string(),
                    d.d30.to_string(),
                    d.d60.to_string(),
                    d.uniformity.to_string(),
                    d.curvature.to_string(),
                    d.span.to_string(),
                ])?;
            }
        }
        c.flush()
    })?;
    if reports.is_empty() {
        return Ok(());
    }
    let mut series = vec![];
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for r in reports {
        let (d0, d1) = r.grading.bounds();
        lo = lo.min(d0);
        hi = hi.max(d1);
        let curve = (0..=200).map(|k| d0 + (d1 - d0) * k as f64 / 200.0).map(|d| (1e3 * d, r.grading.volume_fraction_below(d, dim)));
        let target = std::iter::once((1e3 * d0, 0.0)).chain(curve).collect();
        let mut sorted = r.diameters.clone();
        sorted.sort_by(f64::total_cmp);
        let step = (sorted.len() / 200).max(1);
        let sample = sorted.iter().step_by(step).chain(sorted.last()).map(|&d| (1e3 * d, sample_h(&r.diameters, d, dim))).collect();
        series.push(Series { label: format!("{} target", r.group), points: target, markers: false });
        series.push(Series { label: format!("{} sample ({} grains)", r.group, r.diameters.len()), points: sample, markers: true });
    }
    plot::write(
        &dir.join("grading.png"),
        &Figure {
            title: "Grading: cumulative volume fraction h(d)",
            x_label: "d (mm)",
            y_label: "h(d)",
            log_x: hi > 3.0 * lo,
            log_y: false,
            series,
        },
    )
}
