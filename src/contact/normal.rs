//! Normal laws: the linear spring-dashpot (seed: "Linear dashpot model") and Hertz's law (seed:
//! "the nonlinear Hertz law"), both as f_n = max(0, k(ξ_n) ξ_n + γ_n ξ̇_n) with a stiffness k that
//! is constant (linear) or k = K √(R* ξ_n) (Hertz, K = 4/3 E*), and a dashpot γ_n = γ₀ + 2ζ √(m k).
//! With Hertz's k, γ_n grows as ξ_n^¼ (Tsuji's form), which makes the restitution independent of
//! the impact speed.

use serde::{Deserialize, Serialize};

/// Which normal law a pair follows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum NormalLaw {
    /// k = k_n, N/m.
    #[default]
    Linear,
    /// k = K √(R* ξ_n): K = 4/3 E* (Pa), R* the reduced radius.
    Hertz,
}

impl NormalLaw {
    /// What the law's stiffness coefficient is multiplied by at overlap ξ_n (m) and reduced radius
    /// R* (m): 1 (linear) or √(R* ξ_n) (Hertz, m).
    #[inline(always)]
    pub fn stiffness_factor(self, overlap: f64, reduced_radius: f64) -> f64 {
        match self {
            NormalLaw::Linear => 1.0,
            NormalLaw::Hertz => (reduced_radius * overlap).sqrt(),
        }
    }
    /// The tangent stiffness ∂f/∂ξ of a spring of (secant) stiffness k at ξ_n: k (linear) or 3/2 k
    /// (Hertz, f ∝ ξ^{3/2}), N/m.
    #[inline]
    pub fn tangent_stiffness(self, stiffness: f64) -> f64 {
        match self {
            NormalLaw::Linear => stiffness,
            NormalLaw::Hertz => 1.5 * stiffness,
        }
    }
    /// The elastic energy ∫ f dξ of a spring of stiffness k (at ξ_n) compressed by ξ_n: k ξ²/2
    /// (linear) or 2/5 k ξ² (Hertz, f ∝ ξ^{3/2}), J.
    #[inline]
    pub fn energy(self, stiffness: f64, overlap: f64) -> f64 {
        let share = match self {
            NormalLaw::Linear => 0.5,
            NormalLaw::Hertz => 0.4,
        };
        share * stiffness * overlap * overlap
    }
}

/// f_n = max(0, k ξ_n + γ ξ̇_n): overlap ξ_n > 0 (m), overlap rate ξ̇_n = u_n (m/s, > 0 when
/// approaching), k the stiffness at ξ_n. The clamp removes the attraction the dashpot would give
/// while the grains separate.
#[inline]
pub fn linear_spring_dashpot(stiffness: f64, damping: f64, overlap: f64, overlap_rate: f64) -> f64 {
    (stiffness * overlap + damping * overlap_rate).max(0.0)
}

/// The binary collision of Hertz's clamped law with damping ratio ζ, in units where the force is
/// x^{3/2} + 2ζ x^{1/4} ẋ (m = 1) and the impact speed is 1: (restitution, contact time τ, largest
/// overlap). For a pair of reduced mass m, K √R* = k_H and impact speed v, lengths scale by
/// L = (m v²/k_H)^{2/5} and times by L/v. Integrated by RK4 until the force vanishes.
pub fn hertz_collision(damping_ratio: f64) -> (f64, f64, f64) {
    let z = damping_ratio;
    let force = |x: f64, v: f64| if x > 0.0 { (x * x.sqrt() + 2.0 * z * x.sqrt().sqrt() * v).max(0.0) } else { 0.0 };
    let (mut x, mut v, mut t, mut deepest) = (0.0f64, 1.0f64, 0.0f64, 0.0f64);
    let h = 1e-3;
    loop {
        let a = |x: f64, v: f64| -force(x, v);
        let (k1x, k1v) = (v, a(x, v));
        let (k2x, k2v) = (v + 0.5 * h * k1v, a(x + 0.5 * h * k1x, v + 0.5 * h * k1v));
        let (k3x, k3v) = (v + 0.5 * h * k2v, a(x + 0.5 * h * k2x, v + 0.5 * h * k2v));
        let (k4x, k4v) = (v + h * k3v, a(x + h * k3x, v + h * k3v));
        let nx = x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        let nv = v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        deepest = deepest.max(nx);
        // The contact ends where x^{5/4} + 2ζ v (the force over x^{1/4}) or x itself reaches 0.
        let g = |x: f64, v: f64| if x > 0.0 { x.powf(1.25) + 2.0 * z * v } else { x };
        if t > 0.0 && (nx <= 0.0 || g(nx, nv) <= 0.0) {
            let (g0, g1) = (g(x, v), g(nx, nv));
            let s = if g0 > g1 { g0 / (g0 - g1) } else { 1.0 };
            return (-(v + s * (nv - v)), t + s * h, deepest);
        }
        (x, v, t) = (nx, nv, t + h);
    }
}

/// The least restitution [`hertz_damping_ratio`] maps (ζ ≈ 5.4; below, the step of
/// [`hertz_collision`] no longer resolves the dashpot).
pub const HERTZ_LEAST_RESTITUTION: f64 = 0.01;

/// Inverts [`hertz_collision`] by bisection: the ζ that gives `restitution` ∈
/// [[`HERTZ_LEAST_RESTITUTION`], 1].
pub fn hertz_damping_ratio(restitution: f64) -> f64 {
    if restitution >= 1.0 {
        return 0.0;
    }
    assert!(restitution >= HERTZ_LEAST_RESTITUTION, "Hertz's damping is mapped for e_n ≥ {HERTZ_LEAST_RESTITUTION}");
    let mut hi = 1.0;
    while hertz_collision(hi).0 > restitution {
        hi *= 2.0;
    }
    crate::material::falling_root(|z| hertz_collision(z).0, restitution, hi, 50)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Undamped: the largest overlap (5/4)^{2/5} from the energy, 1/2 = 2/5 x^{5/2}, and the contact
    /// time 2 x_max ∫₀¹ (1 − u^{5/2})^{−1/2} du = 2 x_max · (2/5) B(2/5, 1/2), with Γ(2/5) =
    /// 2.2181595437577, Γ(9/10) = 1.0686287021193, Γ(1/2) = √π.
    #[test]
    fn undamped_hertz_collision_matches_its_closed_form() {
        let (e, t, x) = hertz_collision(0.0);
        let x_max = 1.25f64.powf(0.4);
        let beta = 2.218_159_543_757_7 * std::f64::consts::PI.sqrt() / 1.068_628_702_119_3;
        let t_exact = 2.0 * x_max * 0.4 * beta;
        assert!((e - 1.0).abs() < 1e-6, "{e}");
        assert!((x - x_max).abs() < 1e-6, "{x} vs {x_max}");
        assert!((t - t_exact).abs() < 1e-4 * t_exact, "{t} vs {t_exact}");
    }

    #[test]
    fn hertz_damping_inverts_the_collision() {
        let mut last = 0.0;
        for e in [0.9, 0.7, 0.5, 0.3, 0.1] {
            let z = hertz_damping_ratio(e);
            assert!(z > last, "ζ rises as e falls: {z} at e = {e}");
            last = z;
            assert!((hertz_collision(z).0 - e).abs() < 1e-9, "e = {e}: ζ = {z}");
        }
    }
}
