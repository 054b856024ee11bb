//! Host side of `shaders/reduce.wgsl` (CPU twin: `src/cpu/reduce.rs`).

use super::{Access::*, KernelSpec};

pub const SPEC: KernelSpec = KernelSpec {
    name: "reduce",
    source: include_str!("../../../shaders/reduce.wgsl"),
    entries: &["per_particle", "sum_blocks"],
    bindings: &[Uniform, Read, Read, Read, Read, Read, Read, Read, Read, Read, Read, Read, Read, Read, Read, Read, ReadWrite, ReadWrite, Read],
};
