//! `forces.csv`: the normal force distribution, `f_over_mean_lo,f_over_mean_hi,
//! probability_density,mean_normal_force` (the last bin's upper edge is `inf`).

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
    })
}
