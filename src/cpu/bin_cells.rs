//! Cell-list binning by counting sort over the cells of every size level: count per cell,
//! exclusive scan, scatter.

use super::prefix_sum::prefix_sum;
use crate::math::Dim;
use crate::neighbor::Hierarchy;
use rayon::prelude::*;

/// Particles grouped by cell: cell `c` holds `particles[cell_start[c]..cell_start[c + 1]]`, in
/// increasing slot order (the GPU sorts each cell's slice to get the same order).
#[derive(Clone, Debug, Default)]
pub struct CellList {
    pub cell_start: Vec<u32>,
    pub particles: Vec<u32>,
}

pub fn bin_cells<D: Dim>(grid: &Hierarchy<D>, position: &[D::Vector], radius: &[f64]) -> CellList {
    let cell_of: Vec<u32> = position.par_iter().zip(radius.par_iter()).map(|(&x, &r)| grid.cell_of(x, r)).collect();
    let mut count = vec![0u32; grid.n_cells()];
    for &c in &cell_of {
        count[c as usize] += 1;
    }
    let cell_start = prefix_sum(&count);
    let mut cursor = cell_start[..grid.n_cells()].to_vec();
    let mut particles = vec![0u32; position.len()];
    for (i, &c) in cell_of.iter().enumerate() {
        particles[cursor[c as usize] as usize] = i as u32;
        cursor[c as usize] += 1;
    }
    CellList { cell_start, particles }
}
