//! Host side of `shaders/neighbors.wgsl` (CPU twin: `src/cpu/neighbors.rs`).

use super::{Access::*, KernelSpec};

pub const SPEC: KernelSpec = KernelSpec {
    name: "neighbors",
    source: include_str!("../../../shaders/neighbors.wgsl"),
    entries: &["count_neighbors", "fill_neighbors", "sort_rows", "max_displacement"],
    bindings: &[Uniform, Read, Read, Read, ReadWrite, ReadWrite, ReadWrite, Read, Read, Read, Read, ReadWrite, ReadWrite],
};
