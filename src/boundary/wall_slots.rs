//! Wall contact slots, a short list: particle i's are `start[i]..start[i + 1]`, one per wall in
//! its reach, in ascending wall order. A wall is in reach when it is within r + skin of the
//! particle at a list build (bit w of `reach[i]`); the rebuild criterion keeps a particle and a
//! wall plane from closing more than skin/2 between builds, so a wall out of reach stays apart and
//! needs no slot. With every wall in reach (contact dynamics, which keeps near contacts for its
//! iterates, or more walls than bits), `reach` is empty and slot (i, w) is i · W + w.
//! keep in sync with `wall_slot_of` in shaders/shared/common.wgsl

use super::Wall;
use crate::math::Dim;
use rayon::prelude::*;

#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct WallSlots {
    /// Per particle: the walls in reach as bits (wall w is bit w); empty: every wall.
    pub reach: Vec<u32>,
    /// n + 1 row starts.
    pub start: Vec<u32>,
    n_walls: usize,
}

/// The walls each particle can reach before the next list build, as bits: those within r + skin
/// of it now. Empty (every wall) where there are more walls than bits.
pub fn reach<D: Dim>(position: &[D::Vector], radius: &[f64], walls: &[Wall<D>], t: f64, skin: f64) -> Vec<u32> {
    if walls.len() > 32 {
        return vec![];
    }
    position
        .par_iter()
        .zip(radius.par_iter())
        .map(|(&x, &r)| walls.iter().enumerate().filter(|(_, w)| w.distance(x, t) < r + skin).fold(0, |m, (k, _)| m | 1 << k))
        .collect()
}

impl WallSlots {
    /// Every wall of `n_walls` in reach of each of `n` particles: the dense layout.
    pub fn every_wall(n: usize, n_walls: usize) -> Self {
        Self { reach: vec![], start: (0..=n as u32).map(|i| i * n_walls as u32).collect(), n_walls }
    }

    /// The slots of the walls in `reach` (per particle, as bits).
    pub fn from_reach(reach: Vec<u32>, n_walls: usize) -> Self {
        let mut start = Vec::with_capacity(reach.len() + 1);
        start.push(0u32);
        let mut total = 0u32;
        for &bits in &reach {
            total += bits.count_ones();
            start.push(total);
        }
        Self { reach, start, n_walls }
    }

    /// Slots in all.
    pub fn len(&self) -> usize {
        self.start.last().map_or(0, |&s| s as usize)
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Wall w's slot of particle i, if w is in its reach.
    #[inline]
    pub fn slot(&self, i: usize, w: usize) -> Option<usize> {
        let start = self.start[i] as usize;
        if self.reach.is_empty() {
            return Some(start + w);
        }
        let bits = self.reach[i];
        (bits >> w & 1 == 1).then(|| start + (bits & ((1u32 << w) - 1)).count_ones() as usize)
    }

    /// Particle i's walls in reach with their slots, in wall order.
    pub fn walls(&self, i: usize) -> impl Iterator<Item = (usize, usize)> + '_ {
        let (start, end) = (self.start[i] as usize, self.start[i + 1] as usize);
        let (every, mut bits) = (self.reach.is_empty(), self.reach.get(i).copied().unwrap_or(0));
        (start..end).map(move |s| {
            if every {
                return (s - start, s);
            }
            let w = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            (w, s)
        })
    }

    /// Per slot of `self`, the value of `old`'s slot for the same wall and the particle that
    /// was in storage slot `map[k]` before the move that put it in slot k (zero where it had none).
    pub fn carry<T: Copy + Default + Send + Sync>(&self, old: &WallSlots, old_values: &[T], map: &[u32]) -> Vec<T> {
        let mut out = vec![T::default(); self.len()];
        if old_values.is_empty() {
            return out;
        }
        for (k, &m) in map.iter().enumerate() {
            for (w, s) in self.walls(k) {
                if let Some(o) = old.slot(m as usize, w) {
                    out[s] = old_values[o];
                }
            }
        }
        out
    }

    /// `values` per slot as W values per particle (zero out of reach): slot (i, w) at i · W + w.
    pub fn dense<T: Copy + Default>(&self, values: &[T]) -> Vec<T> {
        let n = self.start.len().saturating_sub(1);
        let mut out = vec![T::default(); n * self.n_walls];
        if values.is_empty() {
            return out;
        }
        for i in 0..n {
            for (w, s) in self.walls(i) {
                out[i * self.n_walls + w] = values[s];
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slots_follow_the_bits() {
        let ws = WallSlots::from_reach(vec![0b101, 0, 0b010], 3);
        assert_eq!(ws.start, vec![0, 2, 2, 3]);
        assert_eq!(ws.walls(0).collect::<Vec<_>>(), vec![(0, 0), (2, 1)]);
        assert_eq!(ws.slot(1, 0), None);
        assert_eq!(ws.slot(2, 1), Some(2));
        assert_eq!(ws.dense(&[1, 2, 3]), vec![1, 0, 2, 0, 0, 0, 0, 3, 0]);
        let every = WallSlots::every_wall(3, 3);
        assert_eq!(every.slot(2, 1), Some(7));
        // Particles swapped (slot 0 takes old slot 2): each value follows its particle and wall.
        let moved = WallSlots::from_reach(vec![0b011, 0b101, 0], 3);
        assert_eq!(moved.carry(&ws, &[1, 2, 3], &[2, 0, 1]), vec![0, 3, 1, 2]);
        assert_eq!(moved.carry(&every, &every.dense(&[9; 9]), &[2, 0, 1]), vec![9; 4]);
    }
}
