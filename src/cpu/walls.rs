//! Particle–wall contact forces, one evaluation per listed (particle, wall) contact; the wall is
//! an infinite-mass partner moving at its imposed velocity.

use super::forces::{no_contact, ContactForces};
use super::neighbors::ContactList;
use crate::boundary::Wall;
use crate::contact::{contact_force, ContactPoint};
use crate::material::PairTable;
use crate::math::Dim;
use crate::state::Particles;
use rayon::prelude::*;

#[allow(clippy::too_many_arguments)]
pub fn wall_forces<D: Dim>(
    p: &Particles<D>,
    walls: &[Wall<D>],
    table: &PairTable,
    friction: bool,
    dt: f64,
    t: f64,
    list: &mut ContactList<D>,
) -> ContactForces<D> {
    let results: Vec<_> = (0..list.pairs.len())
        .into_par_iter()
        .map(|k| {
            let [i, w] = list.pairs[k];
            let (i, wall) = (i as usize, &walls[w as usize]);
            let overlap = p.radius[i] - wall.distance(p.position[i], t);
            if overlap <= 0.0 {
                return no_contact::<D>();
            }
            let n = -wall.normal;
            let c = ContactPoint::<D> {
                normal: n,
                overlap,
                relative_velocity: p.velocity[i] - wall.velocity
                    + D::ang_cross(p.angular_velocity[i] * p.radius[i], n),
                reduced_mass: 1.0 / p.inv_mass[i],
            };
            let spring = if friction { list.spring[k] } else { D::zero() };
            let cf = contact_force(&c, table.get(p.material[i], wall.material), spring, friction, dt);
            ((cf.force, cf.moment_arm_torque, cf.normal_force, overlap), cf.spring)
        })
        .collect();
    if friction {
        for (s, r) in list.spring.iter_mut().zip(&results) {
            *s = r.1;
        }
    }
    ContactForces::from_parts(results.into_iter().map(|r| r.0).collect())
}
