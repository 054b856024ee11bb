//! Leap-frog integration of translation and rotation (seed: "Leap-frog (Verlet) scheme").
//! In f64 here; the GPU twin (`shaders/integrate.wgsl`) carries r and U(t + δt/2) as compensated
//! f32 sums, which f64 does not need.

use crate::boundary::Domain;
use crate::math::Dim;
use crate::state::Particles;
use rayon::prelude::*;

/// One step per particle, from the gathered force F(t) and torque:
/// U(t + δt/2) = U(t − δt/2) + a(t) δt (a half kick δt/2 at the first step, `lag` = 0),
/// r(t + δt) = r(t) + U(t + δt/2) δt, and the estimate U(t + δt) = U(t + δt/2) + a(t) δt/2 that
/// the next force evaluation uses. Rotations only when `rotation` (something can spin them).
pub fn integrate<D: Dim>(
    p: &mut Particles<D>,
    domain: &Domain<D>,
    gravity: D::Vector,
    dt: f64,
    lag: f64,
    rotation: bool,
) {
    let kick = 0.5 * dt + lag;
    let (force, inv_mass) = (&p.force, &p.inv_mass);
    p.position
        .par_iter_mut()
        .zip(p.velocity_half.par_iter_mut())
        .zip(p.velocity.par_iter_mut())
        .enumerate()
        .for_each(|(i, ((x, vh), v))| {
            let a = force[i] * inv_mass[i] + gravity;
            *vh += a * kick;
            *x = domain.wrap(*x + *vh * dt);
            *v = *vh + a * (0.5 * dt);
        });
    if !rotation {
        return;
    }
    let (torque, inv_inertia) = (&p.torque, &p.inv_inertia);
    p.angular_velocity_half
        .par_iter_mut()
        .zip(p.angular_velocity.par_iter_mut())
        .enumerate()
        .for_each(|(i, (wh, w))| {
            let alpha = torque[i] * inv_inertia[i];
            *wh += alpha * kick;
            *w = *wh + alpha * (0.5 * dt);
        });
}
