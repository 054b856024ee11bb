//! Particle–particle contact forces: one invocation per particle sums the contacts of its row of
//! the full neighbour list (no atomics, a fixed order), updating the row's springs.

use super::chunks::{split_slots, CHUNK};
use super::neighbors::NeighborList;
use crate::boundary::Domain;
use crate::contact::{contact_force, contact_velocity, lever, ContactPoint};
use crate::material::PairTable;
use crate::math::Dim;
use crate::state::Particles;
use rayon::prelude::*;

/// Writes the contact force and torque on every particle to `p.force` and `p.torque`, and per
/// slot the force on the row's particle and f_n; springs of pairs that stop touching are reset.
/// `increment` (s) times the half-step velocities is the springs' increment
/// (`Model::spring_increment`).
pub fn forces<D: Dim>(
    p: &mut Particles<D>,
    domain: &Domain<D>,
    table: &PairTable,
    friction: bool,
    increment: f64,
    list: &mut NeighborList<D>,
    slot_force: &mut Vec<D::Vector>,
    normal_force: &mut Vec<f64>,
) {
    normal_force.resize(list.partner.len(), 0.0);
    slot_force.resize(list.partner.len(), D::zero());
    let row_start = &list.row_start;
    let slots: Vec<_> = split_slots(slot_force, row_start).into_iter().zip(split_slots(normal_force, row_start)).collect();
    let springs = split_slots(if friction { &mut list.spring[..] } else { &mut [] }, row_start);
    let partner = &list.partner;
    let (x, r, inv_m, mat) = (&p.position, &p.radius, &p.inv_mass, &p.material);
    let (v, w, vh, wh) = (&p.velocity, &p.angular_velocity, &p.velocity_half, &p.angular_velocity_half);
    p.force
        .par_chunks_mut(CHUNK)
        .zip(p.torque.par_chunks_mut(CHUNK))
        .zip(slots.into_par_iter().zip(springs))
        .enumerate()
        .for_each(|(c, ((force, torque), ((f_slot, fn_slot), spring_slot)))| {
            let first = c * CHUNK;
            let base = row_start[first] as usize;
            for (l, (force, torque)) in force.iter_mut().zip(torque.iter_mut()).enumerate() {
                let i = first + l;
                let mut f = D::zero();
                let mut m = D::AngVector::default();
                let row = row_start[i] as usize..row_start[i + 1] as usize;
                for (k, &j) in row.clone().zip(&partner[row]) {
                    let (j, s) = (j as usize, k - base);
                    let d = domain.minimum_image(x[j] - x[i]);
                    let dist = D::norm(d);
                    let overlap = r[i] + r[j] - dist;
                    if overlap <= 0.0 || dist == 0.0 {
                        f_slot[s] = D::zero();
                        fn_slot[s] = 0.0;
                        if friction {
                            spring_slot[s] = D::zero();
                        }
                        continue;
                    }
                    let n = d * (1.0 / dist);
                    let (a_i, a_j) = (lever(r[i], overlap), lever(r[j], overlap));
                    let relative = |v: &[D::Vector], w: &[D::AngVector]| contact_velocity::<D>((v[i], w[i], a_i), (v[j], w[j], a_j), n);
                    let c = ContactPoint::<D> {
                        normal: n,
                        overlap,
                        relative_velocity: relative(v, w),
                        displacement: if friction { relative(vh, wh) * increment } else { D::zero() },
                        reduced_mass: 1.0 / (inv_m[i] + inv_m[j]),
                    };
                    let spring = if friction { spring_slot[s] } else { D::zero() };
                    let cf = contact_force(&c, table.get(mat[i], mat[j]), spring, friction);
                    if friction {
                        spring_slot[s] = cf.spring;
                    }
                    f_slot[s] = cf.force;
                    fn_slot[s] = cf.normal_force;
                    f += cf.force;
                    m += cf.moment_arm_torque * a_i;
                }
                *force = f;
                *torque = m;
            }
        });
}
