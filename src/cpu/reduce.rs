//! Reductions over particles and contacts into the quantities of one `series.csv` row. Partial
//! sums over fixed-size chunks, added in chunk order: the result does not depend on the threads.

use super::forces::ContactForces;
use super::neighbors::ContactList;
use crate::material::PairTable;
use crate::math::Dim;
use crate::state::Particles;
use rayon::prelude::*;

/// Chunk length of the deterministic partial sums.
const CHUNK: usize = 4096;

/// One row of the time series.
#[derive(Clone, Debug, PartialEq)]
pub struct Observation<D: Dim> {
    pub step: u64,
    /// s.
    pub time: f64,
    pub n_particles: usize,
    /// Touching pairs plus touching particle–wall contacts.
    pub n_contacts: usize,
    /// Σ ½ m |U(t)|², J.
    pub ke_trans: f64,
    /// Σ ½ I |ω(t)|², J.
    pub ke_rot: f64,
    /// Σ ½ k_n ξ_n² + ½ κ_t |ξ_t|² over touching contacts, J.
    pub elastic_energy: f64,
    /// Largest ξ_n / (2 min(r_i, r_j)) (walls: ξ_n / 2r).
    pub max_overlap_ratio: f64,
    /// Force the particles exert on each wall, N.
    pub wall_force: Vec<D::Vector>,
}

/// Deterministic chunked sum of `f(i)` over `0..n`.
fn chunked_sum<T, F>(n: usize, f: F) -> T
where
    T: Send + Default + std::ops::Add<Output = T> + Copy,
    F: Fn(usize) -> T + Sync,
{
    let chunks: Vec<T> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| (c * CHUNK..((c + 1) * CHUNK).min(n)).fold(T::default(), |s, i| s + f(i)))
        .collect();
    chunks.into_iter().fold(T::default(), |s, x| s + x)
}

/// Contact sums: (count, elastic energy, max overlap ratio) of one contact list.
fn contact_sums<D: Dim>(
    p: &Particles<D>,
    list: &ContactList<D>,
    out: &ContactForces<D>,
    table: &PairTable,
    partner: impl Fn(u32) -> (u32, f64) + Sync,
) -> (usize, f64, f64) {
    let energy = chunked_sum(list.pairs.len(), |k| {
        let ov = out.overlap[k];
        if ov <= 0.0 {
            return 0.0;
        }
        let [i, j] = list.pairs[k];
        let params = table.get(p.material[i as usize], partner(j).0);
        let spring = if list.spring.is_empty() { 0.0 } else { D::dot(list.spring[k], list.spring[k]) };
        0.5 * params.normal_stiffness * ov * ov + 0.5 * params.tangential_stiffness * spring
    });
    let count = out.overlap.par_iter().filter(|&&o| o > 0.0).count();
    let ratio = (0..list.pairs.len())
        .into_par_iter()
        .map(|k| {
            let [i, j] = list.pairs[k];
            out.overlap[k] / (2.0 * p.radius[i as usize].min(partner(j).1))
        })
        .reduce(|| 0.0, f64::max);
    (count, energy, ratio)
}

#[allow(clippy::too_many_arguments)]
pub fn reduce<D: Dim>(
    p: &Particles<D>,
    gravity: D::Vector,
    lag: f64,
    list: &ContactList<D>,
    pair: &ContactForces<D>,
    walls: &ContactList<D>,
    wall: &ContactForces<D>,
    wall_material: &[u32],
    table: &PairTable,
    step: u64,
    time: f64,
) -> Observation<D> {
    let ke_trans = chunked_sum(p.len(), |i| {
        let v = velocity_at(p, gravity, lag, i);
        0.5 * D::dot(v, v) / p.inv_mass[i]
    });
    let ke_rot = chunked_sum(p.len(), |i| {
        let w = angular_velocity_at(p, lag, i);
        0.5 * D::ang_dot(w, w) / p.inv_inertia[i]
    });
    let (n_pp, e_pp, r_pp) = contact_sums(p, list, pair, table, |j| (p.material[j as usize], p.radius[j as usize]));
    let (n_pw, e_pw, r_pw) = contact_sums(p, walls, wall, table, |w| (wall_material[w as usize], f64::INFINITY));
    let mut wall_force = vec![D::zero(); wall_material.len()];
    for (k, &[_, w]) in walls.pairs.iter().enumerate() {
        wall_force[w as usize] -= wall.force[k];
    }
    Observation {
        step,
        time,
        n_particles: p.len(),
        n_contacts: n_pp + n_pw,
        ke_trans,
        ke_rot,
        elastic_energy: e_pp + e_pw,
        max_overlap_ratio: r_pp.max(r_pw),
        wall_force,
    }
}

/// U(t) of particle i once F(t) is known: U(t − lag) + a(t) lag.
#[inline]
pub fn velocity_at<D: Dim>(p: &Particles<D>, gravity: D::Vector, lag: f64, i: usize) -> D::Vector {
    p.velocity_half[i] + (p.force[i] * p.inv_mass[i] + gravity) * lag
}

/// ω(t) of particle i once the torque at t is known.
#[inline]
pub fn angular_velocity_at<D: Dim>(p: &Particles<D>, lag: f64, i: usize) -> D::AngVector {
    p.angular_velocity_half[i] + p.torque[i] * (p.inv_inertia[i] * lag)
}
