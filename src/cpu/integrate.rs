//! Leap-frog integration of translation and rotation (seed: "Leap-frog (Verlet) scheme").
//! In f64 here; the GPU twin (`shaders/integrate.wgsl`) carries r and U(t + δt/2) as compensated
//! f32 sums, which f64 does not need.

use super::chunks::CHUNK;
use crate::boundary::Domain;
use crate::math::Dim;
use super::neighbors::{largest, squared_distance};
use crate::state::Particles;
use rayon::prelude::*;

/// A chunk's ω(t + δt/2) and ω(t) (empty without rotation).
type Spins<'a, D> = (&'a mut [<D as Dim>::AngVector], &'a mut [<D as Dim>::AngVector]);

/// One step per particle, from the gathered force F(t) and torque:
/// U(t + δt/2) = U(t − δt/2) + a(t) δt (a half kick δt/2 at the first step, `lag` = 0),
/// r(t + δt) = r(t) + U(t + δt/2) δt, and the estimate U(t + δt) = U(t + δt/2) + a(t) δt/2 that
/// the next force evaluation uses. Rotations only when `rotation` (something can spin them).
/// Returns the largest displacement from `reference`, the positions at the list build (0 when
/// there are none yet), as [`super::neighbors::max_displacement`] would find it after the step.
pub fn integrate<D: Dim>(
    p: &mut Particles<D>,
    domain: &Domain<D>,
    gravity: D::Vector,
    dt: f64,
    lag: f64,
    rotation: bool,
    reference: &[D::Vector],
) -> f64 {
    let kick = 0.5 * dt + lag;
    let (force, inv_mass, torque, inv_inertia) = (&p.force, &p.inv_mass, &p.torque, &p.inv_inertia);
    let spins: Vec<Spins<D>> = if rotation {
        p.angular_velocity_half.chunks_mut(CHUNK).zip(p.angular_velocity.chunks_mut(CHUNK)).collect()
    } else {
        (0..p.position.len().div_ceil(CHUNK)).map(|_| (&mut [][..], &mut [][..])).collect()
    };
    p.position
        .par_chunks_mut(CHUNK)
        .zip(p.velocity_half.par_chunks_mut(CHUNK))
        .zip(p.velocity.par_chunks_mut(CHUNK))
        .zip(spins)
        .enumerate()
        .map(|(c, (((x, vh), v), (wh, w)))| {
            let first = c * CHUNK;
            let (force, inv_mass) = (&force[first..first + x.len()], &inv_mass[first..first + x.len()]);
            for (((x, vh), v), (&f, &inv_m)) in x.iter_mut().zip(vh.iter_mut()).zip(v.iter_mut()).zip(force.iter().zip(inv_mass)) {
                let a = f * inv_m + gravity;
                *vh += a * kick;
                *x = domain.wrap(*x + *vh * dt);
                *v = *vh + a * (0.5 * dt);
            }
            for (l, (wh, w)) in wh.iter_mut().zip(w.iter_mut()).enumerate() {
                let alpha = torque[first + l] * inv_inertia[first + l];
                *wh += alpha * kick;
                *w = *wh + alpha * (0.5 * dt);
            }
            let reference = reference.get(first..first + x.len()).unwrap_or_default();
            x.iter().zip(reference).map(|(&x, &x0)| squared_distance(domain, x, x0)).fold(0.0, largest)
        })
        .reduce(|| 0.0, largest)
        .sqrt()
}
