//! Host side of `shaders/neighbors.wgsl` (CPU twin: `src/cpu/neighbors.rs`).

use super::{read, read_write, uniform, KernelSpec};

pub const SPEC: KernelSpec = KernelSpec {
    name: "neighbors",
    source: include_str!("../../../shaders/neighbors.wgsl"),
    entries: &["count_neighbors", "fill_neighbors", "sort_rows", "carry_springs", "count_lower", "fill_lower", "resolve_lower", "max_displacement"],
    bindings: &[
        uniform("params"),
        read("pos"),
        read("cell_start"),
        read("cell_particles"),
        read_write("row_start"),
        read_write("partner"),
        read_write("spring"),
        read("old_row_start"),
        read("old_partner"),
        read("old_spring"),
        read("pos_ref"),
        read_write("flags"),
        read_write("cursor"),
        read("index"),
        read("old_index"),
    ],
};
