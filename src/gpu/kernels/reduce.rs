//! Host side of `shaders/reduce.wgsl` (CPU twin: `src/cpu/reduce.rs`).

use super::{read, read_write, uniform, KernelSpec};

pub const SPEC: KernelSpec = KernelSpec {
    name: "reduce",
    source: include_str!("../../../shaders/reduce.wgsl"),
    entries: &["sum_blocks"],
    bindings: &[
        uniform("params"),
        read("pos"),
        read("vel"),
        read("vel_half"),
        read("omega"),
        read("omega_half"),
        read("force"),
        read("torque"),
        read("material"),
        read("pairs"),
        read("row_start"),
        read("partner"),
        read("spring"),
        read("walls"),
        read("wall_spring"),
        read("wall_force"),
        read_write("partials"),
        read("pos_lo"),
        read("index"),
        read("slot_of"),
        read("wall_start"),
        read("wall_reach"),
    ],
};

use super::Kernel;
use crate::gpu::context::{GpuContext, GpuError};
use crate::gpu::state::{self, BLOCK};
use wgpu::{BindGroup, Buffer};

/// Runs the reduction (`columns` per particle, summed per block of 256 on the GPU) and adds the
/// blocks' partial sums in block order in f64; column 4, the largest overlap ratio, is a maximum.
pub fn sums(ctx: &GpuContext, kernel: &Kernel, bind: &BindGroup, partials: &Buffer, n: u32, columns: u32) -> Result<Vec<f64>, GpuError> {
    let blocks = n.div_ceil(BLOCK);
    let mut enc = ctx.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
    {
        let mut pass = enc.begin_compute_pass(&Default::default());
        kernel.dispatch(&mut pass, "sum_blocks", bind, blocks * BLOCK, BLOCK);
    }
    ctx.queue.submit([enc.finish()]);
    let c = columns as usize;
    let bytes = state::read(ctx, partials, 0, (blocks as usize * c * 4) as u64)?;
    let partials: &[f32] = bytemuck::cast_slice(&bytes[..blocks as usize * c * 4]);
    let mut sums = vec![0f64; c];
    for block in partials.chunks(c) {
        for (q, &x) in block.iter().enumerate() {
            if q == 4 {
                sums[q] = sums[q].max(x as f64);
            } else {
                sums[q] += x as f64;
            }
        }
    }
    Ok(sums)
}
