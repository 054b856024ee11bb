//! Stage reorder (CPU twin of `shaders/reorder.wgsl`), after bin_cells at a list build: every
//! per-particle array is gathered through the binning's `cell_particles`, so that slot k takes
//! the particle of old slot `map[k]`; the input index travels with it (`src/order.rs`).

use crate::math::Dim;
use crate::order::Order;
use crate::state::Particles;

/// Moves the particles and the order; returns the input index per slot before the move, by
/// which the list build matches the springs (the wall slots follow through `map` in
/// [`crate::boundary::WallSlots::carry`]).
pub fn reorder<D: Dim>(map: &[u32], particles: &mut Particles<D>, order: &mut Order) -> Vec<u32> {
    *particles = particles.gather(map);
    let moved = order.reordered(map);
    std::mem::replace(order, moved).index
}
