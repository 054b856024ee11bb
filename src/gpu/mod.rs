//! The GPU path: particle state in wgpu buffers, every stage of the step a WGSL kernel
//! (`shaders/`), each with its CPU twin in `src/cpu/`.

pub mod context;
pub mod kernels;
pub mod layout;
pub mod profiler;
mod engine;

pub use engine::{initial_slots, memory_estimate, GpuEngine};

/// The GPU holds positions in f32: at the domain's farthest point from the origin they resolve
/// ε·|x| (m, ε = 2⁻²³). A grain whose step is a few of these moves in quantised hops, and an
/// overlap is known to that much (`tests/physics.rs::collision_far_from_the_origin`: 0.85 % of
/// e_n lost 100 diameters out, 6 % at 10³, no collision at 10⁴).
pub fn position_resolution<D: crate::math::Dim>(domain: &crate::boundary::Domain<D>) -> f64 {
    let far = (0..D::DIM).map(|a| domain.lo[a].abs().max(domain.hi[a].abs()).powi(2)).sum::<f64>().sqrt();
    f32::EPSILON as f64 * far
}
