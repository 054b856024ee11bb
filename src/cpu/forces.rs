//! Particle–particle contact forces, one evaluation per listed pair, then the per-particle
//! gather over own and incoming pairs and wall contacts (no atomics, a fixed summation order).

use super::neighbors::ContactList;
use crate::boundary::Domain;
use crate::contact::{contact_force, ContactPoint};
use crate::material::{PairParams, PairTable};
use crate::math::Dim;
use crate::state::Particles;
use rayon::prelude::*;

/// What each listed contact exerts on its first member; zero for a listed pair not touching.
#[derive(Clone, Debug, Default)]
pub struct ContactForces<D: Dim> {
    /// Force on the first member, N.
    pub force: Vec<D::Vector>,
    /// n × f; a member's torque is its radius times this.
    pub moment: Vec<D::AngVector>,
    /// f_n, N.
    pub normal_force: Vec<f64>,
    /// ξ_n, m (0 when not touching).
    pub overlap: Vec<f64>,
}

/// Evaluates every listed contact: `touch(pair)` gives its contact point and parameters, or
/// `None` when it does not touch (zero force, spring reset). Springs in `list` are updated.
pub(crate) fn evaluate<D, F>(list: &mut ContactList<D>, friction: bool, dt: f64, touch: F) -> ContactForces<D>
where
    D: Dim,
    F: Fn([u32; 2]) -> Option<(ContactPoint<D>, PairParams)> + Sync,
{
    let results: Vec<_> = (0..list.pairs.len())
        .into_par_iter()
        .map(|k| match touch(list.pairs[k]) {
            None => (D::zero(), Default::default(), 0.0, 0.0, D::zero()),
            Some((c, params)) => {
                let spring = if friction { list.spring[k] } else { D::zero() };
                let cf = contact_force(&c, &params, spring, friction, dt);
                (cf.force, cf.moment_arm_torque, cf.normal_force, c.overlap, cf.spring)
            }
        })
        .collect();
    let mut out = ContactForces::default();
    for (k, (f, m, fn_, ov, spring)) in results.into_iter().enumerate() {
        out.force.push(f);
        out.moment.push(m);
        out.normal_force.push(fn_);
        out.overlap.push(ov);
        if friction {
            list.spring[k] = spring;
        }
    }
    out
}

/// Evaluates every listed pair (i, j) at the positions and velocity estimates of `p`, updating
/// the tangential springs in `list` (reset to zero when a pair stops touching).
pub fn pair_forces<D: Dim>(
    p: &Particles<D>,
    domain: &Domain<D>,
    table: &PairTable,
    friction: bool,
    dt: f64,
    list: &mut ContactList<D>,
) -> ContactForces<D> {
    evaluate(list, friction, dt, |[i, j]| {
        let (i, j) = (i as usize, j as usize);
        let d = domain.minimum_image(p.position[j] - p.position[i]);
        let dist = D::norm(d);
        let overlap = p.radius[i] + p.radius[j] - dist;
        if overlap <= 0.0 || dist == 0.0 {
            return None;
        }
        let n = d * (1.0 / dist);
        let spin = p.angular_velocity[i] * p.radius[i] + p.angular_velocity[j] * p.radius[j];
        let c = ContactPoint::<D> {
            normal: n,
            overlap,
            relative_velocity: p.velocity[i] - p.velocity[j] + D::ang_cross(spin, n),
            reduced_mass: 1.0 / (p.inv_mass[i] + p.inv_mass[j]),
        };
        Some((c, *table.get(p.material[i], p.material[j])))
    })
}

/// Per particle: F = Σ own pairs − Σ incoming pairs + Σ wall contacts, τ = r (Σ n × f), written
/// to `p.force` and `p.torque` (contact part only; gravity is added by the integrator).
pub fn gather<D: Dim>(
    p: &mut Particles<D>,
    list: &ContactList<D>,
    incoming_start: &[u32],
    incoming: &[u32],
    pair: &ContactForces<D>,
    walls: &ContactList<D>,
    wall: &ContactForces<D>,
) {
    let radius = &p.radius;
    p.force
        .par_iter_mut()
        .zip(p.torque.par_iter_mut())
        .enumerate()
        .for_each(|(i, (force, torque))| {
            let mut f = D::zero();
            let mut m = D::AngVector::default();
            for k in list.row_start[i]..list.row_start[i + 1] {
                f += pair.force[k as usize];
                m += pair.moment[k as usize];
            }
            for &k in &incoming[incoming_start[i] as usize..incoming_start[i + 1] as usize] {
                f -= pair.force[k as usize];
                m += pair.moment[k as usize];
            }
            for k in walls.row_start[i]..walls.row_start[i + 1] {
                f += wall.force[k as usize];
                m += wall.moment[k as usize];
            }
            *force = f;
            *torque = m * radius[i];
        });
}
