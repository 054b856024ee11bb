//! Host side of `shaders/forces.wgsl` (CPU twin: `src/cpu/forces.rs`).

use super::{Access::*, KernelSpec};

pub const SPEC: KernelSpec = KernelSpec {
    name: "forces",
    source: include_str!("../../../shaders/forces.wgsl"),
    entries: &["forces"],
    bindings: &[Uniform, Read, Read, Read, Read, Read, Read, Read, ReadWrite, ReadWrite, ReadWrite, ReadWrite, Read, Read, Read],
};
