//! The neighbour list both backends build and read: a full CSR list (each pair in both rows) with
//! the tangential springs of its slots and, where grains resist rolling, their rolling springs.

use crate::math::Dim;

/// Row `i` lists the partners `partner[row_start[i]..row_start[i + 1]]` of particle `i` (every
/// j ≠ i closer than r_i + r_j + skin), in increasing input index (`src/order.rs`: in the
/// engines' cell order the partners are slots, sorted by their input index; as handed out both
/// are input indices). `spring[k]` is ξ_t of slot k as seen
/// from the row's particle (empty when no pair has friction); the slots (i, j) and (j, i) hold
/// opposite springs, which the force law keeps exactly opposite. `rolling[k]` likewise holds the
/// rolling spring's torque M^k (empty unless some pair resists rolling).
#[derive(Clone, Debug, PartialEq)]
pub struct NeighborList<D: Dim> {
    pub row_start: Vec<u32>,
    pub partner: Vec<u32>,
    pub spring: Vec<D::Vector>,
    pub rolling: Vec<D::AngVector>,
}

impl<D: Dim> NeighborList<D> {
    pub fn empty(n_particles: usize) -> Self {
        Self { row_start: vec![0; n_particles + 1], partner: vec![], spring: vec![], rolling: vec![] }
    }
    pub fn row(&self, i: usize) -> std::ops::Range<usize> {
        self.row_start[i] as usize..self.row_start[i + 1] as usize
    }
    /// The slots with a nonzero spring (tangential or rolling) as (i, j) pairs sorted by i then
    /// j, with their springs: what a checkpoint stores.
    pub fn nonzero_springs(&self) -> (Vec<[u32; 2]>, Vec<D::Vector>, Vec<D::AngVector>) {
        let (mut pairs, mut springs, mut rolling) = (vec![], vec![], vec![]);
        let zero = D::AngVector::default();
        for i in 0..self.row_start.len().saturating_sub(1) {
            for k in self.row(i) {
                let spring = self.spring.get(k).copied().unwrap_or(D::zero());
                let turned = self.rolling.get(k).copied().unwrap_or(zero);
                if spring != D::zero() || turned != zero {
                    pairs.push([i as u32, self.partner[k]]);
                    springs.push(spring);
                    if !self.rolling.is_empty() {
                        rolling.push(turned);
                    }
                }
            }
        }
        (pairs, springs, rolling)
    }
    /// A list holding exactly `pairs` (sorted by i then j) with their springs (and rolling
    /// springs, or none).
    pub fn from_sorted_pairs(n_particles: usize, pairs: &[[u32; 2]], spring: Vec<D::Vector>, rolling: Vec<D::AngVector>) -> Self {
        let mut counts = vec![0u32; n_particles];
        for p in pairs {
            counts[p[0] as usize] += 1;
        }
        let row_start = std::iter::once(0).chain(counts.iter().scan(0, |sum, &c| {
            *sum += c;
            Some(*sum)
        }));
        Self { row_start: row_start.collect(), partner: pairs.iter().map(|p| p[1]).collect(), spring, rolling }
    }
}

