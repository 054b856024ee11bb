//! The contact network: coordination number with and without rattlers (particles with fewer than
//! D + 1 contacts, found in one pass), and the fabric tensor F = ⟨n ⊗ n⟩ over particle contacts
//! with its anisotropy (2D a = 2(F₁ − F₂), 3D a = 5(F₁ − F₃)/2).

use super::stress::{principal, Tensor};
use crate::boundary::Domain;
use crate::contacts::ContactState;
use crate::math::Dim;
use crate::state::Particles;

pub struct Network {
    /// Mean contacts per particle, walls included.
    pub coordination: f64,
    /// The same over non-rattlers.
    pub coordination_non_rattlers: f64,
    pub rattler_fraction: f64,
    pub fabric: Tensor,
    pub fabric_anisotropy: f64,
}

pub fn network<D: Dim>(p: &Particles<D>, domain: &Domain<D>, c: &ContactState<D>, n_walls: usize) -> Network {
    let n = p.len();
    let mut contacts = vec![0usize; n];
    let mut fabric = [[0.0; 3]; 3];
    let mut n_pairs = 0usize;
    for (i, count) in contacts.iter_mut().enumerate() {
        for k in c.list.row(i) {
            if c.slot_force[k] == D::zero() {
                continue;
            }
            *count += 1;
            let j = c.list.partner[k] as usize;
            let d = domain.minimum_image(p.position[j] - p.position[i]);
            let u = D::to_xyz(d * (1.0 / D::norm(d)));
            for a in 0..3 {
                for b in 0..3 {
                    fabric[a][b] += u[a] * u[b];
                }
            }
            n_pairs += 1;
        }
        *count += (0..n_walls).filter(|&w| c.wall_force[i * n_walls + w] != D::zero()).count();
    }
    if n_pairs > 0 {
        for row in fabric.iter_mut() {
            for x in row.iter_mut() {
                *x /= n_pairs as f64;
            }
        }
    }
    let e = principal(&fabric, D::DIM);
    let fabric_anisotropy = if D::DIM == 2 { 2.0 * (e[0] - e[1]) } else { 2.5 * (e[0] - e[2]) };
    let total: usize = contacts.iter().sum();
    let carrying: Vec<usize> = contacts.iter().cloned().filter(|&k| k > D::DIM).collect();
    Network {
        coordination: total as f64 / n as f64,
        coordination_non_rattlers: if carrying.is_empty() { 0.0 } else { carrying.iter().sum::<usize>() as f64 / carrying.len() as f64 },
        rattler_fraction: 1.0 - carrying.len() as f64 / n as f64,
        fabric,
        fabric_anisotropy,
    }
}
