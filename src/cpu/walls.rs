//! Particle–wall contact forces, one evaluation per listed (particle, wall) contact; the wall is
//! an infinite-mass partner moving at its imposed velocity.

use super::forces::{evaluate, ContactForces};
use super::neighbors::ContactList;
use crate::boundary::Wall;
use crate::contact::ContactPoint;
use crate::material::PairTable;
use crate::math::Dim;
use crate::state::Particles;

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
    evaluate(list, friction, dt, |[i, w]| {
        let (i, wall) = (i as usize, &walls[w as usize]);
        let overlap = p.radius[i] - wall.distance(p.position[i], t);
        if overlap <= 0.0 {
            return None;
        }
        let n = -wall.normal;
        let c = ContactPoint::<D> {
            normal: n,
            overlap,
            relative_velocity: p.velocity[i] - wall.velocity + D::ang_cross(p.angular_velocity[i] * p.radius[i], n),
            reduced_mass: 1.0 / p.inv_mass[i],
        };
        Some((c, *table.get(p.material[i], wall.material)))
    })
}
