//! Rolling resistance (seed, "Extensions": a torque against the relative rotation of the grains),
//! as the elastic–plastic spring-dashpot of Ai, Chen, Rotter and Ooi (2011, their model C): a
//! rolling spring of stiffness k_r = 2.25 k_n μ_r² R*² (k_n at the contact, R* its reduced radius)
//! whose torque M^k grows against the relative rotation of the grains and is capped at
//! μ_r R* f_n (the grains roll over each other at that torque), and a dashpot
//! −η_r 2√(I_r k_r) ω_r while the spring holds (none once it slides), with I_r the reduced
//! moment of inertia of the grains about the contact point, 1/I_r = Σ 1/(I + m r²). The spring's
//! torque M^k is the contact's rolling history.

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
    let length = D::ang_dot(spring, spring).sqrt();
    let projected = rolling(spring);
    let projected_length = D::ang_dot(projected, projected).sqrt();
    let rotated = if projected_length > 0.0 { projected * (length / projected_length) } else { projected };
    let trial = rotated - rolling(increment) * stiffness;
    let size = D::ang_dot(trial, trial).sqrt();
    if size > limit {
        let capped = if size > 0.0 { trial * (limit / size) } else { trial };
        return (capped, capped);
    }
    (trial - rolling(spin) * damping, trial)
}
