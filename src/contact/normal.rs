//! Linear spring-dashpot normal law (seed: "Linear dashpot model").

/// f_n = max(0, k_n ξ_n + γ_n ξ̇_n): overlap ξ_n > 0 (m), overlap rate ξ̇_n = u_n (m/s, > 0 when
/// approaching). The clamp removes the attraction the dashpot would give while the grains separate.
#[inline]
pub fn linear_spring_dashpot(stiffness: f64, damping: f64, overlap: f64, overlap_rate: f64) -> f64 {
    (stiffness * overlap + damping * overlap_rate).max(0.0)
}
