//! Gear's predictor-corrector (seed: "Gear's predictor-corrector scheme"), five values per degree
//! of freedom: the accuracy reference of `sable bench --accuracy`, on the CPU path only (no WGSL
//! twin; the GPU runs leap-frog).
//!
//! Scaled derivatives r_k = δt^k/k! d^k r/dt^k, k = 0 … 4 (rotations k = 1 … 4: the angle is not
//! kept). The forces of a step are evaluated at the prediction (r₀ᵖ, r₁ᵖ/δt), which `Particles`
//! holds between steps; then Δ = (δt²/2) a − r₂ᵖ corrects every value, r_k = r_kᵖ + c_k Δ with the
//! seed's c = (19/90, 3/4, 1, 1/2, 1/12) (19/90, not 19/120: the forces depend on velocities),
//! and the Taylor (Pascal) step predicts the next one.

use crate::boundary::Domain;
use crate::math::{Dim, VectorOps};
use crate::state::Particles;
use rayon::prelude::*;

/// c₀ … c₄.
pub const CORRECTOR: [f64; 5] = [19.0 / 90.0, 0.75, 1.0, 0.5, 1.0 / 12.0];

/// r₂, r₃, r₄ per particle (translation and rotation), as predicted for the coming evaluation;
/// empty before the first step.
#[derive(Clone, Debug, Default)]
pub struct GearState<D: Dim> {
    pub translation: Vec<[D::Vector; 3]>,
    pub rotation: Vec<[D::AngVector; 3]>,
}

/// One degree of freedom (a vector of them): corrects (r₁, r₂, r₃, r₄) with the acceleration
/// `a` found at the prediction and predicts the next step; returns (c₀ Δ, r₁ + r₂ + r₃ + r₄
/// corrected, the new r₁ᵖ): the caller adds the first two to r₀ᵖ itself (positions wrap). The first step (no history)
/// starts from r₂ = (δt²/2) a, r₃ = r₄ = 0, uncorrected.
#[inline]
fn step<V: VectorOps>(r1: V, higher: &mut [V; 3], a: V, dt: f64, first: bool) -> (V, V, V) {
    let half_dt2 = 0.5 * dt * dt;
    let [r2, r3, r4] = *higher;
    let (shift, r1, r2, r3, r4) = if first {
        (V::default(), r1, a * half_dt2, V::default(), V::default())
    } else {
        let delta = a * half_dt2 - r2;
        let c = CORRECTOR;
        (delta * c[0], r1 + delta * c[1], r2 + delta * c[2], r3 + delta * c[3], r4 + delta * c[4])
    };
    *higher = [r2 + r3 * 3.0 + r4 * 6.0, r3 + r4 * 4.0, r4];
    let advance = r1 + r2 + r3 + r4;
    (shift, advance, r1 + r2 * 2.0 + r3 * 3.0 + r4 * 4.0)
}

/// The step of every particle after the forces at the prediction: corrected, then predicted to
/// the next step (positions, velocities; the half-step velocities equal them).
pub fn correct_and_predict<D: Dim>(p: &mut Particles<D>, state: &mut GearState<D>, domain: &Domain<D>, gravity: D::Vector, dt: f64, rotation: bool) {
    let n = p.len();
    let first = state.translation.len() != n;
    if first {
        state.translation = vec![[D::zero(); 3]; n];
        state.rotation = vec![[D::AngVector::default(); 3]; n];
    }
    let (force, inv_mass) = (&p.force, &p.inv_mass);
    p.position
        .par_iter_mut()
        .zip(p.velocity.par_iter_mut())
        .zip(state.translation.par_iter_mut())
        .enumerate()
        .for_each(|(i, ((x, v), higher))| {
            let a = force[i] * inv_mass[i] + gravity;
            let (shift, advance, r1) = step(*v * dt, higher, a, dt, first);
            *x = domain.wrap(*x + shift + advance);
            *v = r1 * (1.0 / dt);
        });
    p.velocity_half.clone_from(&p.velocity);
    if rotation {
        let (torque, inv_inertia) = (&p.torque, &p.inv_inertia);
        p.angular_velocity.par_iter_mut().zip(state.rotation.par_iter_mut()).enumerate().for_each(|(i, (w, higher))| {
            let (_, _, r1) = step(*w * dt, higher, torque[i] * inv_inertia[i], dt, first);
            *w = r1 * (1.0 / dt);
        });
        p.angular_velocity_half.clone_from(&p.angular_velocity);
    }
}
