//! Host side of `shaders/walls.wgsl` (CPU twins: `src/cpu/walls.rs`; `reach` and `carry` in
//! `src/boundary/wall_slots.rs`).

use super::{read, read_write, uniform, KernelSpec};

pub const SPEC: KernelSpec = KernelSpec {
    name: "walls",
    source: concat!(include_str!("../../../shaders/walls.wgsl"), include_str!("../../../shaders/shared/lower_pairs.wgsl")),
    entries: &["walls_main", "reach", "carry"],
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
        read_write("wall_start"),
        read("old_wall_reach"),
        read("old_wall_start"),
        read("cell_particles"),
        read("lower_start"),
        read("lower"),
        read("slot_force"),
        read("spring"),
    ],
};
