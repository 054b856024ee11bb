//! Particle–particle contact forces, one evaluation per listed pair, then the per-particle
//! gather over own and incoming pairs and wall contacts (no atomics, a fixed summation order).

use super::neighbors::ContactList;
use crate::boundary::Domain;
use crate::contact::{contact_force, ContactPoint};
use crate::material::PairTable;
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

impl<D: Dim> ContactForces<D> {
    pub(crate) fn from_parts(parts: Vec<(D::Vector, D::AngVector, f64, f64)>) -> Self {
        let mut out = Self::default();
        for (f, m, fn_, ov) in parts {
            out.force.push(f);
            out.moment.push(m);
            out.normal_force.push(fn_);
            out.overlap.push(ov);
        }
        out
    }
}

/// The zero result of a listed contact that does not touch.
pub(crate) fn no_contact<D: Dim>() -> ((D::Vector, D::AngVector, f64, f64), D::Vector) {
    ((D::zero(), Default::default(), 0.0, 0.0), D::zero())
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
    let results: Vec<_> = (0..list.pairs.len())
        .into_par_iter()
        .map(|k| {
            let [i, j] = list.pairs[k];
            let (i, j) = (i as usize, j as usize);
            let d = domain.minimum_image(p.position[j] - p.position[i]);
            let dist = D::norm(d);
            let overlap = p.radius[i] + p.radius[j] - dist;
            if overlap <= 0.0 || dist == 0.0 {
                return no_contact::<D>();
            }
            let n = d * (1.0 / dist);
            let spin = p.angular_velocity[i] * p.radius[i] + p.angular_velocity[j] * p.radius[j];
            let c = ContactPoint::<D> {
                normal: n,
                overlap,
                relative_velocity: p.velocity[i] - p.velocity[j] + D::ang_cross(spin, n),
                reduced_mass: 1.0 / (p.inv_mass[i] + p.inv_mass[j]),
            };
            let spring = if friction { list.spring[k] } else { D::zero() };
            let cf = contact_force(&c, table.get(p.material[i], p.material[j]), spring, friction, dt);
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
