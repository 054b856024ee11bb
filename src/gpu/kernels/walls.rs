//! Host side of `shaders/walls.wgsl` (CPU twin: `src/cpu/walls.rs`).

use super::{read, read_write, uniform, KernelSpec};

pub const SPEC: KernelSpec = KernelSpec {
    name: "walls",
    source: include_str!("../../../shaders/walls.wgsl"),
    entries: &["walls_main", "reach"],
    bindings: &[
        uniform("params"),
        read("pos"),
        read("vel"),
        read("omega"),
        read("material"),
        read("pairs"),
        read("walls"),
        read_write("wall_spring"),
        read_write("wall_force"),
        read_write("force"),
        read_write("torque"),
        read("pos_lo"),
        read("vel_half"),
        read("omega_half"),
        read_write("wall_reach"),
    ],
};
