//! Verlet list with a skin: a full CSR list (each pair in both rows), with the tangential springs
//! carried over from the previous list.

use super::bin_cells::CellList;
use super::prefix_sum::prefix_sum;
use crate::boundary::Domain;
use crate::math::Dim;
use crate::neighbor::Hierarchy;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU32, Ordering::Relaxed};

/// Row `i` lists the partners `partner[row_start[i]..row_start[i + 1]]` of particle `i` (every
/// j ≠ i closer than r_i + r_j + skin), in increasing order. `spring[k]` is ξ_t of slot k as seen
/// from the row's particle (empty when no pair has friction); the slots (i, j) and (j, i) hold
/// opposite springs, which the force law keeps exactly opposite.
#[derive(Clone, Debug, PartialEq)]
pub struct NeighborList<D: Dim> {
    pub row_start: Vec<u32>,
    pub partner: Vec<u32>,
    pub spring: Vec<D::Vector>,
}

impl<D: Dim> NeighborList<D> {
    pub fn empty(n_particles: usize) -> Self {
        Self { row_start: vec![0; n_particles + 1], partner: vec![], spring: vec![] }
    }
    pub fn row(&self, i: usize) -> std::ops::Range<usize> {
        self.row_start[i] as usize..self.row_start[i + 1] as usize
    }
    /// ξ_t of slot (i, j), zero when absent. Slots are particle ids as long as particles are never
    /// reordered, so this matches contacts by id.
    pub fn spring_of(&self, i: u32, j: u32) -> D::Vector {
        if self.spring.is_empty() || i as usize + 1 >= self.row_start.len() {
            return D::zero();
        }
        let row = self.row(i as usize);
        match self.partner[row.clone()].binary_search(&j) {
            Ok(k) => self.spring[row.start + k],
            Err(_) => D::zero(),
        }
    }
    /// The slots with a nonzero spring as (i, j) pairs sorted by i then j, with their springs:
    /// what a checkpoint stores.
    pub fn nonzero_springs(&self) -> (Vec<[u32; 2]>, Vec<D::Vector>) {
        let mut pairs = vec![];
        let mut springs = vec![];
        for i in 0..self.row_start.len().saturating_sub(1) {
            for k in self.row(i) {
                if !self.spring.is_empty() && self.spring[k] != D::zero() {
                    pairs.push([i as u32, self.partner[k]]);
                    springs.push(self.spring[k]);
                }
            }
        }
        (pairs, springs)
    }
    /// A list holding exactly `pairs` (sorted by i then j) with their springs.
    pub fn from_sorted_pairs(n_particles: usize, pairs: &[[u32; 2]], spring: Vec<D::Vector>) -> Self {
        let mut counts = vec![0u32; n_particles];
        for p in pairs {
            counts[p[0] as usize] += 1;
        }
        Self { row_start: prefix_sum(&counts), partner: pairs.iter().map(|p| p[1]).collect(), spring }
    }
}

/// Builds the list: each particle finds the partners in its candidate cells (own and finer
/// levels, higher indices only in its own) within r_i + r_j + skin, minimum image on periodic
/// axes, so each pair is found once; the pairs are counted into both rows, scanned, scattered
/// through atomic cursors and each row sorted (the GPU's algorithm); springs taken from `old` by
/// matching pairs.
#[allow(clippy::too_many_arguments)]
pub fn neighbors<D: Dim>(
    grid: &Hierarchy<D>,
    cells: &CellList,
    domain: &Domain<D>,
    position: &[D::Vector],
    radius: &[f64],
    old: &NeighborList<D>,
    friction: bool,
) -> NeighborList<D> {
    let n = position.len();
    let half: Vec<Vec<u32>> = (0..n)
        .into_par_iter()
        .map(|i| {
            let mut row = Vec::new();
            let (xi, ri) = (position[i], radius[i]);
            grid.for_each_candidate_cell(xi, ri, |c, own| {
                let (a, b) = (cells.cell_start[c as usize], cells.cell_start[c as usize + 1]);
                for &j in &cells.particles[a as usize..b as usize] {
                    if own && j as usize <= i {
                        continue;
                    }
                    let d = domain.minimum_image(position[j as usize] - xi);
                    let cut = ri + radius[j as usize] + grid.skin;
                    if D::dot(d, d) < cut * cut {
                        row.push(j);
                    }
                }
            });
            row
        })
        .collect();
    let count: Vec<AtomicU32> = half.iter().map(|r| AtomicU32::new(r.len() as u32)).collect();
    half.par_iter().flatten().for_each(|&j| {
        count[j as usize].fetch_add(1, Relaxed);
    });
    let row_start = prefix_sum(&count.into_iter().map(AtomicU32::into_inner).collect::<Vec<_>>());
    let cursor: Vec<AtomicU32> = row_start[..n].iter().map(|&s| AtomicU32::new(s)).collect();
    let slots: Vec<AtomicU32> = (0..row_start[n]).map(|_| AtomicU32::new(0)).collect();
    half.par_iter().enumerate().for_each(|(i, row)| {
        for &j in row {
            slots[cursor[i].fetch_add(1, Relaxed) as usize].store(j, Relaxed);
            slots[cursor[j as usize].fetch_add(1, Relaxed) as usize].store(i as u32, Relaxed);
        }
    });
    let mut partner: Vec<u32> = slots.into_iter().map(AtomicU32::into_inner).collect();
    let mut rows = Vec::with_capacity(n);
    let mut rest = &mut partner[..];
    for i in 0..n {
        let (row, tail) = rest.split_at_mut((row_start[i + 1] - row_start[i]) as usize);
        rows.push(row);
        rest = tail;
    }
    rows.into_par_iter().for_each(|row| row.sort_unstable());
    let spring = if friction {
        (0..n)
            .into_par_iter()
            .flat_map_iter(|i| {
                let r = row_start[i] as usize..row_start[i + 1] as usize;
                partner[r].iter().map(move |&j| old.spring_of(i as u32, j))
            })
            .collect()
    } else {
        vec![]
    };
    NeighborList { row_start, partner, spring }
}

/// Largest displacement (m) of a particle since `reference`, minimum image on periodic axes:
/// the list is rebuilt once this plus the walls' own displacement exceeds half the skin.
pub fn max_displacement<D: Dim>(domain: &Domain<D>, position: &[D::Vector], reference: &[D::Vector]) -> f64 {
    position
        .par_iter()
        .zip(reference.par_iter())
        .map(|(&x, &x0)| D::norm(domain.minimum_image(x - x0)))
        // NaN wins (f64::max would drop it): a position that is not finite must show.
        .reduce(|| 0.0, |a, b| if a.is_nan() || b.is_nan() { f64::NAN } else { a.max(b) })
}
