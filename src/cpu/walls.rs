//! Particle–wall contact forces: one invocation per particle visits the walls it can reach (the
//! wall as an infinite-mass partner at its imposed velocity) and adds to the particle's force and
//! torque. Its slots are the short list of [`WallSlots`], one per wall in reach.

use super::chunks::{split_slots, CHUNK};
use crate::boundary::{Wall, WallSlots};
use crate::contact::{contact_force, contact_velocity, lever, ContactPoint};
use crate::material::PairTable;
use crate::math::Dim;
use crate::state::Particles;
use rayon::prelude::*;

/// Adds wall forces to `p.force`, `p.torque`; writes each slot's force on the particle to
/// `wall_force` (for the force on each wall) and f_n to `normal_force`, and updates `spring`
/// (empty when frictionless), each per slot of `slots`; `increment` as in
/// [`crate::cpu::forces::pairs`]. Only the walls in reach are visited.
#[allow(clippy::too_many_arguments)]
pub fn walls<D: Dim>(
    p: &mut Particles<D>,
    walls: &[Wall<D>],
    table: &PairTable,
    friction: bool,
    increment: f64,
    t: f64,
    slots: &WallSlots,
    spring: &mut [D::Vector],
    wall_force: &mut Vec<D::Vector>,
    normal_force: &mut Vec<f64>,
) {
    if walls.is_empty() {
        return;
    }
    wall_force.resize(slots.len(), D::zero());
    normal_force.resize(slots.len(), 0.0);
    let springs = split_slots(if friction { spring } else { &mut [] }, &slots.start);
    let forces: Vec<_> = split_slots(wall_force, &slots.start).into_iter().zip(split_slots(normal_force, &slots.start)).collect();
    let (x, r, inv_m, mat) = (&p.position, &p.radius, &p.inv_mass, &p.material);
    let (v, w, vh, wh) = (&p.velocity, &p.angular_velocity, &p.velocity_half, &p.angular_velocity_half);
    p.force
        .par_chunks_mut(CHUNK)
        .zip(p.torque.par_chunks_mut(CHUNK))
        .zip(forces.into_par_iter().zip(springs))
        .enumerate()
        .for_each(|(c, ((force, torque), ((wf, fnw), sp)))| {
            let start = &slots.start[c * CHUNK..=c * CHUNK + force.len()];
            let base = start[0] as usize;
            for (l, (force, torque)) in force.iter_mut().zip(torque.iter_mut()).enumerate() {
                if start[l] == start[l + 1] {
                    continue;
                }
                let i = c * CHUNK + l;
                for (k, s) in slots.walls(i) {
                    let (wall, s) = (&walls[k], s - base);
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
