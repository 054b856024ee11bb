//! Host side of `shaders/prefix_sum.wgsl` (CPU twin: `src/cpu/prefix_sum.rs`).

use super::{Access::*, KernelSpec};

pub const SPEC: KernelSpec = KernelSpec {
    name: "prefix_sum",
    source: include_str!("../../../shaders/prefix_sum.wgsl"),
    entries: &["scan_blocks", "add_offsets"],
    bindings: &[Uniform, Uniform, ReadWrite, ReadWrite],
};
