//! Storage order and input order. Both engines keep their particles in cell order, sorted again
//! at every list build (`reorder` after `bin_cells`), so that a particle's partners lie near it in
//! memory. What they hand out (snapshots, lists, springs, contacts, checkpoints) is in input
//! order, the order the particles came in; and every sum whose order matters runs in input order
//! too: a row of the list is sorted by its partners' input index, the reductions walk the
//! particles by input index, Gauss–Seidel sweeps its contacts in it. Storage order is then
//! invisible in the results: a run is the same bit for bit whenever its lists are built, and so
//! is a run resumed from a checkpoint.

use crate::math::Dim;
use crate::neighbor::list::NeighborList;
use rayon::prelude::*;

/// `out[k] = src[map[k]]`.
pub fn gather<T: Copy + Send + Sync>(map: &[u32], src: &[T]) -> Vec<T> {
    map.par_iter().map(|&m| src[m as usize]).collect()
}

/// Rows of `width` (the wall slots, `width` = the number of walls): row k of the result is row
/// `map[k]` of `src`.
pub fn gather_rows<T: Copy + Send + Sync>(map: &[u32], src: &[T], width: usize) -> Vec<T> {
    if width == 0 || src.is_empty() {
        return src.to_vec();
    }
    map.par_iter().flat_map_iter(|&m| src[m as usize * width..(m as usize + 1) * width].iter().copied()).collect()
}

/// The inverse permutation: `slot_of[index[k]] = k`.
pub fn invert(index: &[u32]) -> Vec<u32> {
    let mut slot_of = vec![0u32; index.len()];
    for (k, &x) in index.iter().enumerate() {
        slot_of[x as usize] = k as u32;
    }
    slot_of
}

/// Where each particle is stored.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Order {
    /// Per slot: the input index of the particle stored there.
    pub index: Vec<u32>,
    /// Per input index: the slot the particle is stored in.
    pub slot_of: Vec<u32>,
}

impl Order {
    /// Particles stored in input order.
    pub fn identity(n: usize) -> Self {
        let index: Vec<u32> = (0..n as u32).collect();
        Self { slot_of: index.clone(), index }
    }

    pub fn from_index(index: Vec<u32>) -> Self {
        Self { slot_of: invert(&index), index }
    }

    /// The order after the particles moved: slot k now holds what slot `map[k]` held.
    pub fn reordered(&self, map: &[u32]) -> Self {
        Self::from_index(gather(map, &self.index))
    }

    /// A per-particle array in input order.
    pub fn export<T: Copy + Send + Sync>(&self, v: &[T]) -> Vec<T> {
        gather(&self.slot_of, v)
    }

    /// Per-particle rows of `width` (the wall slots) in input order.
    pub fn export_rows<T: Copy + Send + Sync>(&self, v: &[T], width: usize) -> Vec<T> {
        gather_rows(&self.slot_of, v, width)
    }

    /// The list in input order (row k: the particle of input index k, partners as input
    /// indices, still ascending), and per exported slot the stored slot it came from, through
    /// which the per-slot arrays follow ([`gather`]).
    pub fn export_list<D: Dim>(&self, list: &NeighborList<D>) -> (NeighborList<D>, Vec<u32>) {
        let n = self.index.len();
        let mut row_start = Vec::with_capacity(n + 1);
        let mut slots = Vec::with_capacity(list.partner.len());
        row_start.push(0);
        for &s in &self.slot_of {
            slots.extend(list.row(s as usize).map(|k| k as u32));
            row_start.push(slots.len() as u32);
        }
        let partner = slots.iter().map(|&k| self.index[list.partner[k as usize] as usize]).collect();
        let spring = if list.spring.is_empty() { vec![] } else { gather(&slots, &list.spring) };
        let rolling = if list.rolling.is_empty() { vec![] } else { gather(&slots, &list.rolling) };
        let bond = if list.bond.is_empty() { vec![] } else { gather(&slots, &list.bond) };
        (NeighborList { row_start, partner, spring, rolling, bond }, slots)
    }
}
