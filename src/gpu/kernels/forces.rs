//! Host side of `shaders/forces.wgsl` (CPU twin: `src/cpu/forces.rs`).

use super::{read, read_write, uniform, KernelSpec};

pub const SPEC: KernelSpec = KernelSpec {
    name: "forces",
    source: concat!(include_str!("../../../shaders/forces.wgsl"), include_str!("../../../shaders/shared/lower_pairs.wgsl")),
    entries: &["forces", "lower_forces"],
    bindings: &[
        uniform("params"),
        read("pos"),
        read("vel"),
        read("omega"),
        read("material"),
        read("pairs"),
        read("row_start"),
        read("partner"),
        read_write("spring"),
        read_write("slot_force"),
        read_write("force"),
        read_write("torque"),
        read("pos_lo"),
        read("vel_half"),
        read("omega_half"),
        read("lower_start"),
        read("lower"),
    ],
};
