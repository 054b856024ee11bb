//! Rolling resistance (seed, "Extensions": a torque against the relative rotation of the grains),
//! as the elastic–plastic spring-dashpot of Ai, Chen, Rotter and Ooi (2011, their model C): a
//! rolling spring of stiffness k_r = 2.25 k_n μ_r² R*² (k_n at the contact, R* its reduced radius)
//! whose torque M^k grows against the relative rotation of the grains and is capped at
//! μ_r R* f_n (the grains roll over each other at that torque), and a dashpot
//! −η_r 2√(I_r k_r) ω_r while the spring holds (none once it slides), with I_r the reduced
//! moment of inertia of the grains about the contact point, 1/I_r = Σ 1/(I + m r²). The spring's
//! torque M^k is the contact's rolling history. Unlike Ai et al., who cap the spring alone, the
//! whole torque is capped at μ_r R* f_n: their dashpot exceeds the limit while a fast-spinning
//! contact loads its spring (13 times over for a disk arriving at 100 rad/s), which is not what
//! μ_r says.

use crate::math::Dim;

/// The rolling torque on the first grain and the new spring torque M^k. `spring` is M^k from
/// the last step, `increment` the relative rotation of the first grain against the second over
/// the step (leap-frog: (ω_i − ω_j)(t − δt/2) δt), `spin` their relative angular velocity at t;
/// only the parts of these normal to n roll (the part about n twists, which this law leaves free).
/// `stiffness` k_r, `damping` the dashpot's coefficient, `limit` μ_r R* f_n.
#[inline]
pub fn elastic_plastic<D: Dim>(
    spring: D::AngVector,
    increment: D::AngVector,
    spin: D::AngVector,
    n: D::Vector,
    stiffness: f64,
    damping: f64,
    limit: f64,
) -> (D::AngVector, D::AngVector) {
    // w − n (n·w): the part of an angular vector normal to n (in 2D all of it).
    let rolling = |w: D::AngVector| D::cross(n, D::ang_cross(w, n));
    let rotated = super::turned_into_plane(spring, rolling(spring), |w| D::ang_dot(w, w).sqrt());
    let trial = rotated - rolling(increment) * stiffness;
    let size = D::ang_dot(trial, trial).sqrt();
    if size > limit {
        let capped = if size > 0.0 { trial * (limit / size) } else { trial };
        return (capped, capped);
    }
    let torque = trial - rolling(spin) * damping;
    let total = D::ang_dot(torque, torque).sqrt();
    (if total > limit { torque * (limit / total) } else { torque }, trial)
}

/// The relative rotation of a contact's grains.
#[derive(Clone, Copy, Debug)]
pub struct Spin<D: Dim> {
    /// ω_i − ω_j at t (a wall: ω_i), rad/s: what the dashpot sees.
    pub rate: D::AngVector,
    /// (ω_i − ω_j)(t − δt/2) times the spring's increment time (δt; 0 at a run's first step), rad.
    pub turned: D::AngVector,
    /// I_r, 1/I_r = Σ 1/(I + m r²) over the grains (a wall counts none), kg m².
    pub inertia: f64,
}

/// The rolling torque on the first grain of contact `c` and its new spring torque, for pair
/// parameters `p`, the contact's normal force f_n (N) and the last step's spring torque.
#[inline]
pub fn contact_torque<D: Dim>(
    c: &super::ContactPoint<D>,
    spin: &Spin<D>,
    p: &crate::material::PairParams,
    normal_force: f64,
    spring: D::AngVector,
) -> (D::AngVector, D::AngVector) {
    let (stiffness, lever) = stiffness(p, c.overlap, c.reduced_radius);
    let damping = p.rolling_damping * 2.0 * (spin.inertia * stiffness).sqrt();
    // A bond may pull (f_n + f_a < 0): then nothing resists rolling.
    elastic_plastic::<D>(spring, spin.turned, spin.rate, c.normal, stiffness, damping, lever * (normal_force + p.adhesion).max(0.0))
}

/// (k_r = 2.25 k_n (μ_r R*)², μ_r R*) at overlap ξ_n and reduced radius R*: N m/rad, m.
fn stiffness(p: &crate::material::PairParams, overlap: f64, reduced_radius: f64) -> (f64, f64) {
    let lever = p.rolling_friction * reduced_radius;
    (2.25 * p.stiffness(overlap, reduced_radius).0 * lever * lever, lever)
}

/// The energy the rolling spring holds, |M^k|²/(2 k_r), J.
pub fn energy<D: Dim>(p: &crate::material::PairParams, overlap: f64, reduced_radius: f64, spring: D::AngVector) -> f64 {
    let (stiffness, _) = stiffness(p, overlap, reduced_radius);
    if stiffness > 0.0 { 0.5 * D::ang_dot(spring, spring) / stiffness } else { 0.0 }
}
