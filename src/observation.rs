//! The quantities of one `series.csv` row, as either backend's reduction gives them.

use crate::math::Dim;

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
    /// Σ ½ k_n ξ_n² + ½ κ_t |ξ_t|² over touching contacts, J (0 in contact dynamics: rigid).
    pub elastic_energy: f64,
    /// Largest ξ_n / (2 min(r_i, r_j)) (walls: ξ_n / 2r).
    pub max_overlap_ratio: f64,
    /// Force the particles exert on each wall, N.
    pub wall_force: Vec<D::Vector>,
    /// Contact dynamics: the solves so far.
    pub cd: Option<crate::cd::Totals>,
}
