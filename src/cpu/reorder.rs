//! Stage reorder (CPU twin of `shaders/reorder.wgsl`), after bin_cells at a list build: every
//! per-particle array is gathered through the binning's `cell_particles`, so that slot k takes
//! the particle of old slot `map[k]`; the input index travels with it (`src/order.rs`).

use crate::math::Dim;
use crate::order::{gather_rows, Order};
use crate::state::Particles;

/// Moves the particles, their wall slots (`n_walls` per particle) and the order; returns the
/// input index per slot before the move, by which the list build matches the springs.
pub fn reorder<D: Dim>(map: &[u32], particles: &mut Particles<D>, wall_slots: &mut Vec<D::Vector>, n_walls: usize, order: &mut Order) -> Vec<u32> {
    *particles = particles.gather(map);
    *wall_slots = gather_rows(map, wall_slots, n_walls);
    let moved = order.reordered(map);
    std::mem::replace(order, moved).index
}
