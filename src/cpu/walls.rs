//! Particle–wall contact forces: one invocation per particle visits the walls it can reach (the
//! wall as an infinite-mass partner at its imposed velocity) and writes each contact's force and
//! torque on the particle to its slot, which the particle's resultant adds after its pairs
//! ([`crate::cpu::forces::Resultant`]; the GPU twin adds them to the particle's force itself).
//! Its slots are the short list of [`WallSlots`], one per wall in reach.

use super::chunks::{split_slots, CHUNK};
use crate::boundary::{Wall, WallSlots};
use crate::contact::{contact_force, contact_velocity, lever, ContactPoint};
use crate::material::PairTable;
use crate::math::Dim;
use crate::state::Particles;
use rayon::prelude::*;

/// Writes each slot's force on the particle to `wall_force` (also for the force on each wall),
/// its torque to `wall_torque` and f_n to `normal_force`, and updates `spring` (the last two
/// empty when frictionless), each per slot of `slots`; `increment` as in
/// [`crate::cpu::forces::pairs`]. Only the walls in reach are visited; those apart get zeros.
#[allow(clippy::too_many_arguments)]
pub fn walls<D: Dim>(
    p: &Particles<D>,
    walls: &[Wall<D>],
    table: &PairTable,
    friction: bool,
    increment: f64,
    t: f64,
    slots: &WallSlots,
    spring: &mut [D::Vector],
    (wall_force, wall_torque, normal_force): (&mut Vec<D::Vector>, &mut Vec<D::AngVector>, &mut Vec<f64>),
) {
    wall_force.resize(slots.len(), D::zero());
    wall_torque.resize(if friction { slots.len() } else { 0 }, Default::default());
    normal_force.resize(slots.len(), 0.0);
    if walls.is_empty() {
        return;
    }
    let at = &slots.start;
    let springs = split_slots(if friction { spring } else { &mut [] }, at);
    let forces = split_slots(wall_force, at).into_iter().zip(split_slots(wall_torque, at)).zip(split_slots(normal_force, at));
    let (x, r, inv_m, mat) = (&p.position, &p.radius, &p.inv_mass, &p.material);
    let (v, w, vh, wh) = (&p.velocity, &p.angular_velocity, &p.velocity_half, &p.angular_velocity_half);
    let chunks: Vec<_> = forces.zip(springs).collect();
    chunks.into_par_iter().enumerate().for_each(|(c, (((wf, wt), fnw), sp))| {
            let chunk = c * CHUNK..(c * CHUNK + CHUNK).min(p.len());
            let start = &slots.start[chunk.start..=chunk.end];
            let base = start[0] as usize;
            for (l, i) in chunk.enumerate() {
                if start[l] == start[l + 1] {
                    continue;
                }
                for (k, s) in slots.walls(i) {
                    let (wall, s) = (&walls[k], s - base);
                    let overlap = r[i] - wall.distance(x[i], t);
                    if overlap <= 0.0 {
                        wf[s] = D::zero();
                        fnw[s] = 0.0;
                        if friction {
                            sp[s] = D::zero();
                            wt[s] = Default::default();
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
                        wt[s] = cf.moment_arm_torque * a;
                    }
                    wf[s] = cf.force;
                    fnw[s] = cf.normal_force;
                }
            }
        });
}
