//! What a run carries from step to step besides the particle state: the tangential springs (or,
//! in contact dynamics, the last forces), as a checkpoint keeps them.

use crate::math::Dim;
use crate::neighbor::list::NeighborList;

/// Tangential springs of touching contacts (contact dynamics: their forces, the warm start), as
/// a checkpoint keeps them: particles by input index (i, j), both orders, sorted; and wall slots (i, w),
/// sorted. With Jacobi contact dynamics also the convergence floor of the last check, which the
/// next step's first check reads.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(bound = "")]
pub struct History<D: Dim> {
    pub pairs: Vec<[u32; 2]>,
    pub pair_spring: Vec<D::Vector>,
    pub wall_pairs: Vec<[u32; 2]>,
    pub wall_spring: Vec<D::Vector>,
    /// N; 0 outside Jacobi contact dynamics.
    pub cd_floor: f64,
}

impl<D: Dim> History<D> {
    /// The nonzero springs of a neighbour list and of the wall slots (`n_walls` per particle).
    pub fn from_parts(list: &NeighborList<D>, wall_spring: &[D::Vector], n_walls: usize) -> Self {
        let (pairs, pair_spring) = list.nonzero_springs();
        let (mut wall_pairs, mut springs) = (vec![], vec![]);
        for (k, &s) in wall_spring.iter().enumerate() {
            if s != D::zero() {
                wall_pairs.push([(k / n_walls) as u32, (k % n_walls) as u32]);
                springs.push(s);
            }
        }
        History { pairs, pair_spring, wall_pairs, wall_spring: springs, cd_floor: 0.0 }
    }
}
