//! Adhesion (seed, "Extensions": "the complementarity relations are shifted"): a touching
//! contact pulls with a constant force f_a. In MD the normal force is f_n = f_rep − f_a, f_rep the
//! normal law's repulsion (≥ 0), so a contact holds up to a pull of f_a and the Coulomb limit is
//! μ (f_n + f_a) = μ f_rep; in contact dynamics Signorini's condition is shifted to f_n ≥ −f_a
//! (`cd::local::solve`). A contact pulls only while the grains touch (ξ_n > 0): no force acts at a
//! distance, and once apart the grains stay apart.

/// f_n = f_rep − f_a: the normal force of a touching contact whose normal law gives `repulsion`.
#[inline(always)]
pub fn normal_force(repulsion: f64, adhesion: f64) -> f64 {
    repulsion - adhesion
}
