//! Host side of `shaders/walls.wgsl` (CPU twin: `src/cpu/walls.rs`).

use super::{Access::*, KernelSpec};

pub const SPEC: KernelSpec = KernelSpec {
    name: "walls",
    source: include_str!("../../../shaders/walls.wgsl"),
    entries: &["walls_main"],
    bindings: &[Uniform, Read, Read, Read, Read, Read, Read, ReadWrite, ReadWrite, ReadWrite, ReadWrite, Read, Read, Read],
};
