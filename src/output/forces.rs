//! `forces.csv`: the normal force distribution, `f_over_mean_lo,f_over_mean_hi,
//! probability_density,mean_normal_force` (the last bin's upper edge is `inf`), and beside it the
//! same as a PNG (log density against f_n/⟨f_n⟩).

use super::plot::{self, Figure, Series};
use super::write_atomic;
use crate::measure::forces::ForceDistribution;
use std::path::Path;

pub fn write(path: &Path, d: &ForceDistribution) -> std::io::Result<()> {
    write_atomic(path, |w| {
        writeln!(w, "f_over_mean_lo,f_over_mean_hi,probability_density,mean_normal_force")?;
        for (k, (&lo, &pd)) in d.edges.iter().zip(&d.density).enumerate() {
            let hi = if k + 1 < d.edges.len() { (lo + d.width).to_string() } else { "inf".into() };
            writeln!(w, "{lo},{hi},{pd},{}", d.mean)?;
        }
        Ok(())
    })?;
    let n = d.edges.len().saturating_sub(1);
    let points = d.edges[..n].iter().zip(&d.density).map(|(&lo, &pd)| (lo + 0.5 * d.width, pd)).collect();
    plot::write(
        &path.with_extension("png"),
        &Figure {
            title: "Normal force distribution",
            x_label: "f_n / <f_n>",
            y_label: "probability density",
            log_x: false,
            log_y: true,
            series: vec![Series { label: format!("<f_n> = {:.3e} N", d.mean), points, markers: true }],
        },
    )
}
