//! Host side of `shaders/bin_cells.wgsl` (CPU twin: `src/cpu/bin_cells.rs`).

use super::{read, read_write, uniform, KernelSpec};

pub const SPEC: KernelSpec = KernelSpec {
    name: "bin_cells",
    source: include_str!("../../../shaders/bin_cells.wgsl"),
    entries: &["count", "scatter", "sort_cells"],
    bindings: &[
        uniform("params"),
        read("pos"),
        read_write("cell_of"),
        read_write("cell_count"),
        read("cell_start"),
        read_write("cell_particles"),
    ],
};
