//! Host side of `shaders/cd_jacobi.wgsl` (CPU twin: `src/cpu/cd_jacobi.rs`).

use super::{Access::*, KernelSpec};

pub const SPEC: KernelSpec = KernelSpec {
    name: "cd_jacobi",
    source: include_str!("../../../shaders/cd_jacobi.wgsl"),
    entries: &["begin", "coordination", "solve_contacts", "gather", "reduce_stats", "finish", "end"],
    bindings: &[
        Uniform, Uniform, ReadWrite, ReadWrite, ReadWrite, ReadWrite, ReadWrite, ReadWrite, ReadWrite, Read, Read, Read, Read, Read,
        ReadWrite, Read, ReadWrite, Read, ReadWrite, ReadWrite, ReadWrite, ReadWrite, ReadWrite, ReadWrite, ReadWrite, ReadWrite,
        ReadWrite, ReadWrite, ReadWrite, ReadWrite, ReadWrite, ReadWrite,
    ],
};
