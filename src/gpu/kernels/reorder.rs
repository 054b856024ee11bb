//! Host side of `shaders/reorder.wgsl` (CPU twin: `src/cpu/reorder.rs`): the arrays it moves
//! are bound as `source` and `destination` (or `source_u32` and `destination_u32`) per dispatch.

use super::{read, read_write, uniform, KernelSpec};

pub const SPEC: KernelSpec = KernelSpec {
    name: "reorder",
    source: include_str!("../../../shaders/reorder.wgsl"),
    entries: &["gather", "gather_u32", "invert"],
    bindings: &[
        uniform("params"),
        read("cell_particles"),
        read("source"),
        read_write("destination"),
        read("source_u32"),
        read_write("destination_u32"),
    ],
};
