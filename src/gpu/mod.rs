//! The GPU path: particle state in wgpu buffers, every stage of the step a WGSL kernel
//! (`shaders/`), each with its CPU twin in `src/cpu/`.

pub mod context;
pub mod kernels;
pub mod layout;
pub mod profiler;
mod engine;

pub use engine::{initial_slots, memory_estimate, GpuEngine};
