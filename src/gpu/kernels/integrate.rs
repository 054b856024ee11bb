//! Host side of `shaders/integrate.wgsl` (CPU twin: `src/cpu/integrate.rs`).

use super::{read, read_write, uniform, KernelSpec};

pub const SPEC: KernelSpec = KernelSpec {
    name: "integrate",
    source: include_str!("../../../shaders/integrate.wgsl"),
    entries: &["integrate"],
    bindings: &[
        uniform("params"),
        read("force"),
        read("torque"),
        read_write("pos"),
        read_write("vel"),
        read_write("vel_half"),
        read_write("omega"),
        read_write("omega_half"),
        read_write("pos_lo"),
        read_write("vel_half_lo"),
        read("pos_ref"),
        read_write("flags"),
    ],
};
