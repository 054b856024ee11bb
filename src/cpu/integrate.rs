//! Leap-frog integration of translation and rotation (seed: "Leap-frog (Verlet) scheme").
//! In f64 here; the GPU twin (`shaders/integrate.wgsl`) carries r and U(t + δt/2) as compensated
//! f32 sums, which f64 does not need.

use super::chunks::CHUNK;
use super::forces::Resultant;
use crate::boundary::Domain;
use crate::math::Dim;
use super::neighbors::largest;
use crate::state::Particles;
use rayon::prelude::*;

/// A chunk's ω(t + δt/2) and ω(t) (empty without rotation).
type Spins<'a, D> = (&'a mut [<D as Dim>::AngVector], &'a mut [<D as Dim>::AngVector]);

/// One step per particle, from its contact force F(t) and torque, summed as it goes from the
/// slots that `resultant` names:
/// U(t + δt/2) = U(t − δt/2) + a(t) δt (a half kick δt/2 at the first step, `lag` = 0),
/// r(t + δt) = r(t) + U(t + δt/2) δt, and the estimate U(t + δt) = U(t + δt/2) + a(t) δt/2 that
/// the next force evaluation uses. Rotations only when `rotation` (something can spin them).
/// Returns the largest displacement from `reference`, the positions at the list build (0 when
/// there are none yet), as [`super::neighbors::max_displacement`] would find it after the step.
#[allow(clippy::too_many_arguments)]
pub fn integrate<D: Dim>(
    p: &mut Particles<D>,
    resultant: &Resultant<D>,
    domain: &Domain<D>,
    gravity: D::Vector,
    dt: f64,
    lag: f64,
    rotation: bool,
    reference: &[D::Vector],
) -> f64 {
    let step = (gravity, dt, lag, rotation);
    if domain.periodic[..D::DIM].contains(&true) {
        advance::<D, true>(p, resultant, domain, step, reference)
    } else {
        advance::<D, false>(p, resultant, domain, step, reference)
    }
}

/// [`integrate`], compiled for a domain with a periodic axis (`PERIODIC`: positions wrap and
/// displacements take the minimum image) or without one (the same arithmetic, less the tests).
fn advance<D: Dim, const PERIODIC: bool>(
    p: &mut Particles<D>,
    resultant: &Resultant<D>,
    domain: &Domain<D>,
    (gravity, dt, lag, rotation): (D::Vector, f64, f64, bool),
    reference: &[D::Vector],
) -> f64 {
    let (kick, half) = (0.5 * dt + lag, 0.5 * dt);
    let (inv_mass, inv_inertia) = (&p.inv_mass, &p.inv_inertia);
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
            let chunk = c * CHUNK..c * CHUNK + x.len();
            let (inv_mass, inv_inertia) = (&inv_mass[chunk.clone()], &inv_inertia[chunk.clone()]);
            let (vh, v) = (&mut vh[..x.len()], &mut v[..x.len()]);
            let reference = reference.get(chunk.clone());
            let mut moved = 0.0;
            for (l, i) in chunk.enumerate() {
                let (force, torque) = resultant.of(i);
                let a = force * inv_mass[l] + gravity;
                vh[l] += a * kick;
                let moved_to = x[l] + vh[l] * dt;
                x[l] = if PERIODIC { domain.wrap(moved_to) } else { moved_to };
                v[l] = vh[l] + a * half;
                if let Some(x0) = reference {
                    let d = if PERIODIC { domain.minimum_image(x[l] - x0[l]) } else { x[l] - x0[l] };
                    moved = largest(moved, D::dot(d, d));
                }
                if rotation {
                    let alpha = torque * inv_inertia[l];
                    wh[l] += alpha * kick;
                    w[l] = wh[l] + alpha * half;
                }
            }
            moved
        })
        .reduce(|| 0.0, largest)
        .sqrt()
}
