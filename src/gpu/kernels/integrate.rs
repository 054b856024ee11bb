//! Host side of `shaders/integrate.wgsl` (CPU twin: `src/cpu/integrate.rs`).

use super::{Access::*, KernelSpec};

pub const SPEC: KernelSpec = KernelSpec {
    name: "integrate",
    source: include_str!("../../../shaders/integrate.wgsl"),
    entries: &["integrate"],
    bindings: &[Uniform, Read, Read, ReadWrite, ReadWrite, ReadWrite, ReadWrite, ReadWrite, ReadWrite, ReadWrite],
};
