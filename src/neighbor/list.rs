//! The neighbour list both backends build and read: a full CSR list (each pair in both rows) with
//! the tangential springs of its slots and, where grains resist rolling, their rolling springs,
//! and where they bond, which slots are bonded.

use crate::math::Dim;

/// Row `i` lists the partners `partner[row_start[i]..row_start[i + 1]]` of particle `i` (every
/// j ≠ i closer than r_i + r_j + skin), in increasing input index (`src/order.rs`: in the
/// engines' cell order the partners are slots, sorted by their input index; as handed out both
/// are input indices). `spring[k]` is ξ_t of slot k as seen
/// from the row's particle (empty when no pair has friction); the slots (i, j) and (j, i) hold
/// opposite springs, which the force law keeps exactly opposite. `rolling[k]` likewise holds the
/// rolling spring's torque M^k (empty unless some pair resists rolling), and `bond[k]` whether
/// the pair is bonded, the same in both of its slots (empty unless some pair forms bonds).
#[derive(Clone, Debug, PartialEq)]
pub struct NeighborList<D: Dim> {
    pub row_start: Vec<u32>,
    pub partner: Vec<u32>,
    pub spring: Vec<D::Vector>,
    pub rolling: Vec<D::AngVector>,
    pub bond: Vec<bool>,
}

impl<D: Dim> NeighborList<D> {
    pub fn empty(n_particles: usize) -> Self {
        Self { row_start: vec![0; n_particles + 1], partner: vec![], spring: vec![], rolling: vec![], bond: vec![] }
    }
    pub fn row(&self, i: usize) -> std::ops::Range<usize> {
        self.row_start[i] as usize..self.row_start[i + 1] as usize
    }
    /// The slots with a nonzero spring (tangential or rolling) or a bond as (i, j) pairs sorted
    /// by i then j, with their springs and bonds: what a checkpoint stores.
    pub fn nonzero_springs(&self) -> (Vec<[u32; 2]>, Vec<D::Vector>, Vec<D::AngVector>, Vec<bool>) {
        let (mut pairs, mut springs, mut rolling, mut bond) = (vec![], vec![], vec![], vec![]);
        let zero = D::AngVector::default();
        for i in 0..self.row_start.len().saturating_sub(1) {
            for k in self.row(i) {
                let spring = self.spring.get(k).copied().unwrap_or(D::zero());
                let turned = self.rolling.get(k).copied().unwrap_or(zero);
                let bonded = self.bond.get(k).copied().unwrap_or(false);
                if spring != D::zero() || turned != zero || bonded {
                    pairs.push([i as u32, self.partner[k]]);
                    springs.push(spring);
                    if !self.rolling.is_empty() {
                        rolling.push(turned);
                    }
                    if !self.bond.is_empty() {
                        bond.push(bonded);
                    }
                }
            }
        }
        (pairs, springs, rolling, bond)
    }
    /// The full list of a half one (each pair in the row of its lower index only, as the GPU keeps
    /// it in MD): each pair in both rows, rows still ascending, the springs (tangential and
    /// rolling) of the higher index's row opposite, its bonds the same; and per slot the half list's slot it comes from and whether it is that
    /// slot's mirror (a per-slot vector follows as `v` or `-v`).
    pub fn from_half(half: &Self) -> (Self, Vec<(u32, bool)>) {
        let n = half.row_start.len().saturating_sub(1);
        let mut count = vec![0u32; n];
        for i in 0..n {
            count[i] += half.row(i).len() as u32;
            for k in half.row(i) {
                count[half.partner[k] as usize] += 1;
            }
        }
        let mut row_start = Vec::with_capacity(n + 1);
        row_start.push(0u32);
        for c in &count {
            row_start.push(row_start.last().unwrap() + c);
        }
        // The lower partners first (they are the rows before this one), then the row's own.
        let mut fill: Vec<u32> = row_start[..n].to_vec();
        let mut from = vec![(0u32, false); half.partner.len() * 2];
        let mut partner = vec![0u32; half.partner.len() * 2];
        for i in 0..n {
            for k in half.row(i) {
                let j = half.partner[k] as usize;
                (partner[fill[j] as usize], from[fill[j] as usize]) = (i as u32, (k as u32, true));
                fill[j] += 1;
            }
            for k in half.row(i) {
                (partner[fill[i] as usize], from[fill[i] as usize]) = (half.partner[k], (k as u32, false));
                fill[i] += 1;
            }
        }
        let spring = if half.spring.is_empty() { vec![] } else { from.iter().map(|&(k, m)| if m { -half.spring[k as usize] } else { half.spring[k as usize] }).collect() };
        let rolling = if half.rolling.is_empty() { vec![] } else { from.iter().map(|&(k, m)| if m { -half.rolling[k as usize] } else { half.rolling[k as usize] }).collect() };
        let bond = if half.bond.is_empty() { vec![] } else { from.iter().map(|&(k, _)| half.bond[k as usize]).collect() };
        (Self { row_start, partner, spring, rolling, bond }, from)
    }
    /// A list holding exactly `pairs` (sorted by i then j) with their springs (and rolling
    /// springs and bonds, or none).
    pub fn from_sorted_pairs(n_particles: usize, pairs: &[[u32; 2]], spring: Vec<D::Vector>, rolling: Vec<D::AngVector>, bond: Vec<bool>) -> Self {
        let mut counts = vec![0u32; n_particles];
        for p in pairs {
            counts[p[0] as usize] += 1;
        }
        let row_start = std::iter::once(0).chain(counts.iter().scan(0, |sum, &c| {
            *sum += c;
            Some(*sum)
        }));
        Self { row_start: row_start.collect(), partner: pairs.iter().map(|p| p[1]).collect(), spring, rolling, bond }
    }
}


#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::D3;

    /// A half list made full is the full list of the same pairs: rows ascending, each pair in
    /// both rows, the mirror's spring opposite, and each slot traced to its half slot.
    #[test]
    fn a_half_list_made_full_is_the_full_list() {
        let n = 40u32;
        // Pairs (i, j), i < j, from a fixed rule, with a spring that names them.
        let pairs: Vec<[u32; 2]> = (0..n).flat_map(|i| (i + 1..n).filter(move |j| (i * 7 + j * 3) % 5 == 0).map(move |j| [i, j])).collect();
        let spring = |[i, j]: [u32; 2]| glam::DVec3::new(i as f64, j as f64, 1.0);
        let half = NeighborList::<D3>::from_sorted_pairs(n as usize, &pairs, pairs.iter().map(|&p| spring(p)).collect(), vec![], vec![]);
        let mut both: Vec<[u32; 2]> = pairs.iter().flat_map(|&[i, j]| [[i, j], [j, i]]).collect();
        both.sort();
        let springs = both.iter().map(|&[i, j]| if i < j { spring([i, j]) } else { -spring([j, i]) }).collect();
        let full = NeighborList::<D3>::from_sorted_pairs(n as usize, &both, springs, vec![], vec![]);
        let (made, from) = NeighborList::from_half(&half);
        assert_eq!(made, full);
        for i in 0..n as usize {
            for k in made.row(i) {
                let (h, mirror) = from[k];
                let [a, b] = pairs[h as usize];
                assert_eq!((mirror, if mirror { [b, a] } else { [a, b] }), (made.partner[k] < i as u32, [i as u32, made.partner[k]]));
            }
        }
    }
}
