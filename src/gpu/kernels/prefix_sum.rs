//! Host side of `shaders/prefix_sum.wgsl` (CPU twin: `src/cpu/prefix_sum.rs`).

use super::{read_write, uniform, KernelSpec};

pub const SPEC: KernelSpec = KernelSpec {
    name: "prefix_sum",
    source: include_str!("../../../shaders/prefix_sum.wgsl"),
    entries: &["scan_blocks", "add_offsets"],
    bindings: &[
        uniform("params"),
        uniform("info"),
        read_write("data"),
        read_write("sums"),
    ],
};

use super::Kernel;
use crate::gpu::context::GpuContext;
use crate::gpu::layout::ScanInfo;
use crate::gpu::state::{init_buffer, storage_buffer, BLOCK};
use wgpu::{BindGroup, Buffer, BufferUsages, ComputePass};

/// An exclusive scan in place over the first `len` u32 of one buffer: per level, the block sums
/// of the level below, until one block holds them all.
pub struct Scan {
    levels: Vec<(u32, BindGroup)>,
}

impl Scan {
    pub fn new(ctx: &GpuContext, kernel: &Kernel, params: &Buffer, data: &Buffer, len: u32) -> Self {
        let mut levels = vec![];
        let (mut len, mut data) = (len, data.clone());
        loop {
            let blocks = len.div_ceil(BLOCK);
            let sums = storage_buffer(&ctx.device, "scan sums", blocks as u64 * 4);
            let info = init_buffer(&ctx.device, "scan info", bytemuck::bytes_of(&ScanInfo { len, pad: [0; 3] }), BufferUsages::UNIFORM);
            let bind = kernel.bind(ctx, |name| match name {
                "params" => Some(params),
                "info" => Some(&info),
                "data" => Some(&data),
                "sums" => Some(&sums),
                _ => None,
            });
            levels.push((len, bind));
            if blocks <= 1 {
                break;
            }
            len = blocks;
            data = sums;
        }
        Scan { levels }
    }

    /// Records the scan: block scans up the levels, then each level's offsets added back down.
    pub fn record(&self, kernel: &Kernel, pass: &mut ComputePass) {
        for (len, bind) in &self.levels {
            kernel.dispatch(pass, "scan_blocks", bind, len.div_ceil(BLOCK) * BLOCK, BLOCK);
        }
        for (len, bind) in self.levels.iter().rev().skip(1) {
            kernel.dispatch(pass, "add_offsets", bind, len.div_ceil(BLOCK) * BLOCK, BLOCK);
        }
    }
}
