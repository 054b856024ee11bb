//! Particle–wall contact forces: one invocation per particle visits every wall (the wall as an
//! infinite-mass partner at its imposed velocity) and adds to the particle's force and torque.
//! Wall slot (i, w) is `i * n_walls + w`.

use crate::boundary::Wall;
use crate::contact::{contact_force, contact_velocity, lever, ContactPoint};
use crate::material::PairTable;
use crate::math::Dim;
use crate::state::Particles;
use rayon::prelude::*;

/// Adds wall forces to `p.force`, `p.torque`; writes each slot's force on the particle to
/// `wall_force` (for the force on each wall) and f_n to `normal_force`, and updates `spring`
/// (empty when frictionless); `increment` as in [`crate::cpu::forces::forces`].
#[allow(clippy::too_many_arguments)]
pub fn walls<D: Dim>(
    p: &mut Particles<D>,
    walls: &[Wall<D>],
    table: &PairTable,
    friction: bool,
    increment: f64,
    t: f64,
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
    let mut spring_rows: Vec<Option<&mut [D::Vector]>> =
        if friction { spring.chunks_mut(nw).map(Some).collect() } else { (0..p.len()).map(|_| None).collect() };
    let (x, r, inv_m, mat) = (&p.position, &p.radius, &p.inv_mass, &p.material);
    let (v, w, vh, wh) = (&p.velocity, &p.angular_velocity, &p.velocity_half, &p.angular_velocity_half);
    p.force
        .par_iter_mut()
        .zip(p.torque.par_iter_mut())
        .zip(wall_force.par_chunks_mut(nw).zip(normal_force.par_chunks_mut(nw)))
        .zip(spring_rows.par_iter_mut())
        .enumerate()
        .for_each(|(i, (((force, torque), (wf, fnw)), springs))| {
            for (k, wall) in walls.iter().enumerate() {
                let overlap = r[i] - wall.distance(x[i], t);
                if overlap <= 0.0 {
                    wf[k] = D::zero();
                    fnw[k] = 0.0;
                    if let Some(sp) = springs.as_deref_mut() {
                        sp[k] = D::zero();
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
                let spring = springs.as_deref().map_or(D::zero(), |sp| sp[k]);
                let cf = contact_force(&c, table.get(mat[i], wall.material), spring, friction);
                if let Some(sp) = springs.as_deref_mut() {
                    sp[k] = cf.spring;
                }
                wf[k] = cf.force;
                fnw[k] = cf.normal_force;
                *force += cf.force;
                *torque += cf.moment_arm_torque * a;
            }
        });
}
