//! Particle–wall contact forces: one invocation per particle visits the walls it can reach (the
//! wall as an infinite-mass partner at its imposed velocity) and adds to the particle's force and
//! torque. Wall slot (i, w) is `i * n_walls + w`; a slot of a wall out of reach stays zero.

use super::chunks::CHUNK;
use crate::boundary::Wall;
use crate::contact::{contact_force, contact_velocity, lever, ContactPoint};
use crate::material::PairTable;
use crate::math::Dim;
use crate::state::Particles;
use rayon::prelude::*;

/// The walls each particle can touch before the next list build, as bits (wall w is bit w): those
/// within r + skin of it now. The rebuild criterion keeps a particle and a wall plane from
/// closing more than skin/2 between builds, so a wall out of reach stays apart. Empty (every
/// wall in reach) where there are more walls than bits.
pub fn reach<D: Dim>(p: &Particles<D>, walls: &[Wall<D>], t: f64, skin: f64) -> Vec<u32> {
    if walls.len() > 32 {
        return vec![];
    }
    p.position
        .par_iter()
        .zip(p.radius.par_iter())
        .map(|(&x, &r)| walls.iter().enumerate().filter(|(_, w)| w.distance(x, t) < r + skin).fold(0, |m, (k, _)| m | 1 << k))
        .collect()
}

/// Adds wall forces to `p.force`, `p.torque`; writes each slot's force on the particle to
/// `wall_force` (for the force on each wall) and f_n to `normal_force`, and updates `spring`
/// (empty when frictionless); `increment` as in [`crate::cpu::forces::forces`]. Only the walls
/// of `reach` ([`reach`]; empty: all) are visited: the slots of the others are zero already.
#[allow(clippy::too_many_arguments)]
pub fn walls<D: Dim>(
    p: &mut Particles<D>,
    walls: &[Wall<D>],
    table: &PairTable,
    friction: bool,
    increment: f64,
    t: f64,
    reach: &[u32],
    spring: &mut [D::Vector],
    wall_force: &mut Vec<D::Vector>,
    normal_force: &mut Vec<f64>,
) {
    let nw = walls.len();
    if nw == 0 {
        return;
    }
    wall_force.resize(p.len() * nw, D::zero());
    normal_force.resize(p.len() * nw, 0.0);
    let springs: Vec<&mut [D::Vector]> =
        if friction { spring.chunks_mut(CHUNK * nw).collect() } else { (0..p.len().div_ceil(CHUNK)).map(|_| &mut [][..]).collect() };
    let (x, r, inv_m, mat) = (&p.position, &p.radius, &p.inv_mass, &p.material);
    let (v, w, vh, wh) = (&p.velocity, &p.angular_velocity, &p.velocity_half, &p.angular_velocity_half);
    p.force
        .par_chunks_mut(CHUNK)
        .zip(p.torque.par_chunks_mut(CHUNK))
        .zip(wall_force.par_chunks_mut(CHUNK * nw).zip(normal_force.par_chunks_mut(CHUNK * nw)))
        .zip(springs)
        .enumerate()
        .for_each(|(c, (((force, torque), (wf, fnw)), sp))| {
            for (l, (force, torque)) in force.iter_mut().zip(torque.iter_mut()).enumerate() {
                let i = c * CHUNK + l;
                for (k, wall) in walls.iter().enumerate().filter(|(k, _)| reach.is_empty() || reach[i] >> k & 1 == 1) {
                    let s = l * nw + k;
                    let overlap = r[i] - wall.distance(x[i], t);
                    if overlap <= 0.0 {
                        wf[s] = D::zero();
                        fnw[s] = 0.0;
                        if friction {
                            sp[s] = D::zero();
                        }
                        continue;
                    }
                    let n = -wall.normal;
                    let a = lever(r[i], overlap);
                    let at_wall = (wall.velocity, D::AngVector::default(), 0.0);
                    let c = ContactPoint::<D> {
                        normal: n,
                        overlap,
                        relative_velocity: contact_velocity::<D>((v[i], w[i], a), at_wall, n),
                        displacement: if friction { contact_velocity::<D>((vh[i], wh[i], a), at_wall, n) * increment } else { D::zero() },
                        reduced_mass: 1.0 / inv_m[i],
                    };
                    let spring = if friction { sp[s] } else { D::zero() };
                    let cf = contact_force(&c, table.get(mat[i], wall.material), spring, friction);
                    if friction {
                        sp[s] = cf.spring;
                    }
                    wf[s] = cf.force;
                    fnw[s] = cf.normal_force;
                    *force += cf.force;
                    *torque += cf.moment_arm_torque * a;
                }
            }
        });
}
