//! The distribution of normal forces normalised by their mean, P(f_n/⟨f_n⟩), over the touching
//! particle pairs (each pair once): a histogram of probability densities.

use crate::cpu::ContactState;
use crate::math::Dim;
use crate::state::Particles;

/// Bins of width `width` from 0 up to `max` (in units of the mean force); a last bin holds the
/// rest. Returns (bin lower edges, probability densities) and the mean force (N).
pub fn normal_force_distribution<D: Dim>(p: &Particles<D>, domain: &crate::boundary::Domain<D>, c: &ContactState<D>, width: f64, max: f64) -> (Vec<f64>, Vec<f64>, f64) {
    let mut forces = vec![];
    for i in 0..p.len() {
        for k in c.list.row(i) {
            let j = c.list.partner[k] as usize;
            let f = c.slot_force[k];
            if j < i || f == D::zero() {
                continue;
            }
            let d = domain.minimum_image(p.position[j] - p.position[i]);
            forces.push(-D::dot(f, d) / D::norm(d));
        }
    }
    let bins = (max / width).ceil() as usize + 1;
    let edges: Vec<f64> = (0..bins).map(|b| b as f64 * width).collect();
    if forces.is_empty() {
        return (edges, vec![0.0; bins], 0.0);
    }
    let mean = forces.iter().sum::<f64>() / forces.len() as f64;
    let mut counts = vec![0usize; bins];
    for f in &forces {
        counts[((f / mean / width) as usize).min(bins - 1)] += 1;
    }
    let density = counts.iter().map(|&c| c as f64 / (forces.len() as f64 * width)).collect();
    (edges, density, mean)
}
