//! Particle–particle contact forces: one invocation per particle sums the contacts of its row of
//! the full neighbour list (no atomics, a fixed order), updating the row's springs.

use super::neighbors::NeighborList;
use crate::boundary::Domain;
use crate::contact::{contact_force, contact_velocity, lever, ContactPoint};
use crate::material::PairTable;
use crate::math::Dim;
use crate::state::Particles;
use rayon::prelude::*;

/// Splits `data` into the rows of a CSR layout.
pub(crate) fn split_rows<'a, T>(mut data: &'a mut [T], row_start: &[u32]) -> Vec<&'a mut [T]> {
    let mut rows = Vec::with_capacity(row_start.len().saturating_sub(1));
    for w in row_start.windows(2) {
        let (row, rest) = data.split_at_mut((w[1] - w[0]) as usize);
        rows.push(row);
        data = rest;
    }
    rows
}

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
    let fn_rows: Vec<(&mut [D::Vector], &mut [f64])> =
        split_rows(slot_force, &list.row_start).into_iter().zip(split_rows(normal_force, &list.row_start)).collect();
    let mut spring_rows: Vec<Option<&mut [D::Vector]>> = if friction {
        split_rows(&mut list.spring, &list.row_start).into_iter().map(Some).collect()
    } else {
        (0..p.len()).map(|_| None).collect()
    };
    let (partner, row_start) = (&list.partner, &list.row_start);
    let (x, r, inv_m, mat) = (&p.position, &p.radius, &p.inv_mass, &p.material);
    let (v, w, vh, wh) = (&p.velocity, &p.angular_velocity, &p.velocity_half, &p.angular_velocity_half);
    p.force
        .par_iter_mut()
        .zip(p.torque.par_iter_mut())
        .zip(fn_rows.into_par_iter().zip(spring_rows.par_iter_mut()))
        .enumerate()
        .for_each(|(i, ((force, torque), ((f_row, fn_row), springs)))| {
            let mut f = D::zero();
            let mut m = D::AngVector::default();
            for (s, &j) in partner[row_start[i] as usize..row_start[i + 1] as usize].iter().enumerate() {
                let j = j as usize;
                let d = domain.minimum_image(x[j] - x[i]);
                let dist = D::norm(d);
                let overlap = r[i] + r[j] - dist;
                if overlap <= 0.0 || dist == 0.0 {
                    f_row[s] = D::zero();
                    fn_row[s] = 0.0;
                    if let Some(sp) = springs.as_deref_mut() {
                        sp[s] = D::zero();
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
                let spring = springs.as_deref().map_or(D::zero(), |sp| sp[s]);
                let cf = contact_force(&c, table.get(mat[i], mat[j]), spring, friction);
                if let Some(sp) = springs.as_deref_mut() {
                    sp[s] = cf.spring;
                }
                f_row[s] = cf.force;
                fn_row[s] = cf.normal_force;
                f += cf.force;
                m += cf.moment_arm_torque * a_i;
            }
            *force = f;
            *torque = m;
        });
}
