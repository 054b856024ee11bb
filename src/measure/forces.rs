//! The distribution of normal forces normalised by their mean, P(f_n/⟨f_n⟩), over the touching
//! particle pairs (each pair once): a histogram of probability densities.

use crate::contacts::ContactState;
use crate::math::Dim;
use crate::state::Particles;

/// A histogram of f_n/⟨f_n⟩: bins of `width` from 0; the last holds everything above.
pub struct ForceDistribution {
    /// Lower edge of each bin.
    pub edges: Vec<f64>,
    pub width: f64,
    /// Probability density per bin (Σ density · width = 1).
    pub density: Vec<f64>,
    /// ⟨f_n⟩, N.
    pub mean: f64,
}

/// Bins of width `width` from 0 up to `max` (in units of the mean force); a last bin holds the
/// rest.
pub fn normal_force_distribution<D: Dim>(p: &Particles<D>, domain: &crate::boundary::Domain<D>, c: &ContactState<D>, width: f64, max: f64) -> ForceDistribution {
    let forces: Vec<f64> = c.touching_pairs(p, domain).map(|(_, _, l, f)| -D::dot(f, l) / D::norm(l)).collect();
    let bins = (max / width).ceil() as usize + 1;
    let edges: Vec<f64> = (0..bins).map(|b| b as f64 * width).collect();
    if forces.is_empty() {
        return ForceDistribution { edges, width, density: vec![0.0; bins], mean: 0.0 };
    }
    let mean = forces.iter().sum::<f64>() / forces.len() as f64;
    let mut counts = vec![0usize; bins];
    for f in &forces {
        counts[((f / mean / width) as usize).min(bins - 1)] += 1;
    }
    let density = counts.iter().map(|&c| c as f64 / (forces.len() as f64 * width)).collect();
    ForceDistribution { edges, width, density, mean }
}
