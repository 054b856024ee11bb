//! What a run carries from step to step besides the particle state: the tangential springs (or,
//! in contact dynamics, the last forces), the rolling springs and the bonds, as a checkpoint
//! keeps them.

use crate::math::Dim;
use crate::neighbor::list::NeighborList;

/// Tangential springs of touching contacts (contact dynamics: their forces, the warm start) and
/// the bonds, as
/// a checkpoint keeps them: particles by input index (i, j), both orders, sorted; and wall slots (i, w),
/// sorted. With Jacobi contact dynamics also the convergence floor of the last check, which the
/// next step's first check reads.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(bound = "")]
pub struct History<D: Dim> {
    pub pairs: Vec<[u32; 2]>,
    pub pair_spring: Vec<D::Vector>,
    /// The rolling springs' torques of `pairs` (empty unless some pair resists rolling).
    pub pair_rolling: Vec<D::AngVector>,
    /// Whether each of `pairs` is bonded (empty unless some pair forms bonds; a bonded pair is
    /// listed whatever its springs).
    pub pair_bond: Vec<bool>,
    pub wall_pairs: Vec<[u32; 2]>,
    pub wall_spring: Vec<D::Vector>,
    pub wall_rolling: Vec<D::AngVector>,
    /// N; 0 outside Jacobi contact dynamics.
    pub cd_floor: f64,
}

impl<D: Dim> History<D> {
    /// The nonzero springs of a neighbour list and of the wall slots (`n_walls` per particle, a
    /// spring and, or none, a rolling spring each).
    pub fn from_parts(list: &NeighborList<D>, wall_spring: &[D::Vector], wall_rolling: &[D::AngVector], n_walls: usize) -> Self {
        let (pairs, pair_spring, pair_rolling, pair_bond) = list.nonzero_springs();
        let (mut wall_pairs, mut springs, mut rolling) = (vec![], vec![], vec![]);
        let zero = D::AngVector::default();
        for (k, &s) in wall_spring.iter().enumerate() {
            let turned = wall_rolling.get(k).copied().unwrap_or(zero);
            if s != D::zero() || turned != zero {
                wall_pairs.push([(k / n_walls) as u32, (k % n_walls) as u32]);
                springs.push(s);
                if !wall_rolling.is_empty() {
                    rolling.push(turned);
                }
            }
        }
        History { pairs, pair_spring, pair_rolling, pair_bond, wall_pairs, wall_spring: springs, wall_rolling: rolling, cd_floor: 0.0 }
    }
}
