//! Host side of `shaders/bin_cells.wgsl` (CPU twin: `src/cpu/bin_cells.rs`).

use super::{Access::*, KernelSpec};

pub const SPEC: KernelSpec = KernelSpec {
    name: "bin_cells",
    source: include_str!("../../../shaders/bin_cells.wgsl"),
    entries: &["count", "scatter", "sort_cells"],
    bindings: &[Uniform, Read, ReadWrite, ReadWrite, Read, ReadWrite],
};
