//! `grading.csv` (per class: target and sample grain counts and cumulative volume fractions) and
//! `grading_summary.csv` (the seed's descriptors of target and sample).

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
    })
}
