//! Regularized Coulomb friction with a tangential spring (seed: "Regularized Coulomb law"), whose
//! stiffness is constant (linear) or Mindlin's, κ_t = 8 G* √(R* ξ_n), growing with the contact
//! radius as Hertz's normal stiffness does.

use crate::math::Dim;
use serde::{Deserialize, Serialize};

/// How the tangential spring's stiffness follows the contact.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TangentialLaw {
    /// κ_t, N/m.
    #[default]
    Linear,
    /// κ_t = K_t √(R* ξ_n), K_t = 8 G* (Pa).
    Mindlin,
}

impl TangentialLaw {
    /// What the stiffness coefficient is multiplied by at overlap ξ_n and reduced radius R* (m):
    /// 1 (linear) or √(R* ξ_n) (Mindlin, m).
    #[inline(always)]
    pub fn stiffness_factor(self, overlap: f64, reduced_radius: f64) -> f64 {
        match self {
            TangentialLaw::Linear => 1.0,
            TangentialLaw::Mindlin => (reduced_radius * overlap).sqrt(),
        }
    }
}

/// f_t = −sign(u_t) min(|κ_t ξ_t + γ_t u_t|, μ f_n), with the spring ξ_t carried by the contact.
///
/// `spring` is ξ_t from the previous step; it is first rotated into the current tangent plane
/// (normal `n`, keeping its length), then advanced by `increment`, the tangential displacement of
/// the contact point over the step (leap-frog: u_t(t − δt/2) δt, the motion the positions made,
/// so a sticking elastic contact stores and returns its energy to second order; the extrapolated
/// u_t(t) would make it first order). The dashpot reads u_t(t). When the trial force exceeds the
/// Coulomb limit the contact slides: the force is truncated to μ f_n and the spring shortened to
/// match it, so sticking resumes without a jump. `normal_force` is what the limit is taken on: f_n,
/// or f_n + f_a with adhesion. Returns (f_t on the first grain, new ξ_t).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn coulomb_spring<D: Dim>(
    spring: D::Vector,
    increment: D::Vector,
    tangential_velocity: D::Vector,
    n: D::Vector,
    stiffness: f64,
    damping: f64,
    friction: f64,
    normal_force: f64,
) -> (D::Vector, D::Vector) {
    let rotated = super::turned_into_plane(spring, spring - n * D::dot(spring, n), D::norm);
    let spring = rotated + increment;
    let trial = -(spring * stiffness) - tangential_velocity * damping;
    let trial_norm = D::norm(trial);
    let limit = friction * normal_force;
    if trial_norm <= limit {
        return (trial, spring);
    }
    let force = if trial_norm > 0.0 { trial * (limit / trial_norm) } else { trial };
    let spring = if stiffness > 0.0 { -(force + tangential_velocity * damping) * (1.0 / stiffness) } else { spring };
    (force, spring)
}
