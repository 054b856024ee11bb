//! Verlet lists with a skin: the particle half list and the particle–wall list, both CSR, with
//! the tangential springs carried over from the previous lists.

use super::bin_cells::CellList;
use super::prefix_sum::prefix_sum;
use crate::boundary::{Domain, Wall};
use crate::math::Dim;
use crate::neighbor::Grid;
use rayon::prelude::*;

/// A CSR contact list: row `i` holds the contacts `row_start[i]..row_start[i + 1]` whose first
/// member is particle `i`, sorted by the second member (a particle slot > i, or a wall index).
/// `spring` holds ξ_t per contact (empty when no pair has friction).
#[derive(Clone, Debug, PartialEq)]
pub struct ContactList<D: Dim> {
    pub row_start: Vec<u32>,
    pub pairs: Vec<[u32; 2]>,
    pub spring: Vec<D::Vector>,
}

impl<D: Dim> ContactList<D> {
    pub fn empty(n_particles: usize) -> Self {
        Self { row_start: vec![0; n_particles + 1], pairs: vec![], spring: vec![] }
    }
    /// Builds the list from per-particle rows of partners (already sorted), with springs taken
    /// from `old` where the same contact was listed there.
    fn from_rows(rows: Vec<Vec<u32>>, old: &ContactList<D>, friction: bool) -> Self {
        let counts: Vec<u32> = rows.iter().map(|r| r.len() as u32).collect();
        let row_start = prefix_sum(&counts);
        let pairs: Vec<[u32; 2]> = rows
            .into_iter()
            .enumerate()
            .flat_map(|(i, r)| r.into_iter().map(move |j| [i as u32, j]))
            .collect();
        let spring = if friction {
            pairs.par_iter().map(|&[i, j]| old.spring_of(i, j)).collect()
        } else {
            vec![]
        };
        Self { row_start, pairs, spring }
    }
    /// ξ_t of contact (i, j) in this list, zero when absent. Slots are particle ids as long as
    /// particles are never reordered, so this matches contacts by id.
    pub fn spring_of(&self, i: u32, j: u32) -> D::Vector {
        if self.spring.is_empty() || i as usize + 1 >= self.row_start.len() {
            return D::zero();
        }
        let (a, b) = (self.row_start[i as usize] as usize, self.row_start[i as usize + 1] as usize);
        match self.pairs[a..b].binary_search_by_key(&j, |p| p[1]) {
            Ok(k) => self.spring[a + k],
            Err(_) => D::zero(),
        }
    }
    /// The contacts whose spring is worth keeping (nonzero), as a compact list: what a checkpoint
    /// stores.
    pub fn compact(&self, n_particles: usize) -> Self {
        let keep: Vec<usize> =
            (0..self.spring.len()).filter(|&k| self.spring[k] != D::zero()).collect();
        let mut counts = vec![0u32; n_particles];
        for &k in &keep {
            counts[self.pairs[k][0] as usize] += 1;
        }
        Self {
            row_start: prefix_sum(&counts),
            pairs: keep.iter().map(|&k| self.pairs[k]).collect(),
            spring: keep.iter().map(|&k| self.spring[k]).collect(),
        }
    }
    /// Rebuilds `row_start` from `pairs` (sorted by first member): how a checkpoint is read back.
    pub fn from_sorted_pairs(n_particles: usize, pairs: Vec<[u32; 2]>, spring: Vec<D::Vector>) -> Self {
        let mut counts = vec![0u32; n_particles];
        for p in &pairs {
            counts[p[0] as usize] += 1;
        }
        Self { row_start: prefix_sum(&counts), pairs, spring }
    }
}

/// For each particle j, the contacts where j is the second member, in increasing order: the
/// incoming index that lets the force gather run per particle without atomics.
pub fn incoming_index<D: Dim>(list: &ContactList<D>, n_particles: usize) -> (Vec<u32>, Vec<u32>) {
    let mut counts = vec![0u32; n_particles];
    for p in &list.pairs {
        counts[p[1] as usize] += 1;
    }
    let start = prefix_sum(&counts);
    let mut cursor = start[..n_particles].to_vec();
    let mut incoming = vec![0u32; list.pairs.len()];
    for (k, p) in list.pairs.iter().enumerate() {
        let j = p[1] as usize;
        incoming[cursor[j] as usize] = k as u32;
        cursor[j] += 1;
    }
    (start, incoming)
}

/// Half list of particle pairs (i < j) closer than r_i + r_j + skin, minimum image on periodic
/// axes, found through the cell list.
#[allow(clippy::too_many_arguments)]
pub fn neighbors<D: Dim>(
    grid: &Grid<D>,
    cells: &CellList,
    domain: &Domain<D>,
    position: &[D::Vector],
    radius: &[f64],
    skin: f64,
    old: &ContactList<D>,
    friction: bool,
) -> ContactList<D> {
    let rows: Vec<Vec<u32>> = (0..position.len())
        .into_par_iter()
        .map(|i| {
            let mut row = Vec::new();
            let (xi, ri) = (position[i], radius[i]);
            grid.for_each_stencil_cell(grid.cell_coords(xi), |c| {
                let (a, b) = (cells.cell_start[c as usize], cells.cell_start[c as usize + 1]);
                for &j in &cells.particles[a as usize..b as usize] {
                    if j as usize <= i {
                        continue;
                    }
                    let d = domain.minimum_image(position[j as usize] - xi);
                    let cut = ri + radius[j as usize] + skin;
                    if D::dot(d, d) < cut * cut {
                        row.push(j);
                    }
                }
            });
            row.sort_unstable();
            row
        })
        .collect();
    ContactList::from_rows(rows, old, friction)
}

/// Particle–wall contacts closer than r + skin to the wall plane at time t.
pub fn wall_neighbors<D: Dim>(
    walls: &[Wall<D>],
    position: &[D::Vector],
    radius: &[f64],
    skin: f64,
    t: f64,
    old: &ContactList<D>,
    friction: bool,
) -> ContactList<D> {
    let rows: Vec<Vec<u32>> = (0..position.len())
        .into_par_iter()
        .map(|i| {
            (0..walls.len() as u32)
                .filter(|&w| walls[w as usize].distance(position[i], t) < radius[i] + skin)
                .collect()
        })
        .collect();
    ContactList::from_rows(rows, old, friction)
}

/// Largest displacement (m) of a particle since `reference`, minimum image on periodic axes:
/// the list is rebuilt once this plus the walls' own displacement exceeds half the skin.
pub fn max_displacement<D: Dim>(domain: &Domain<D>, position: &[D::Vector], reference: &[D::Vector]) -> f64 {
    position
        .par_iter()
        .zip(reference.par_iter())
        .map(|(&x, &x0)| D::norm(domain.minimum_image(x - x0)))
        .reduce(|| 0.0, f64::max)
}
