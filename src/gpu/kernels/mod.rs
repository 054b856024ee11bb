//! Host side of the WGSL kernels: one file per `shaders/<name>.wgsl`, each a [`KernelSpec`] (its
//! source, entry points and bindings by name in `@binding` order, checked against naga's reflection
//! of the WGSL in `tests/shaders.rs`). A [`Kernel`] is a spec compiled for one [`Variant`] of the
//! scene; its bind groups are made by name from the engine's named buffers.

pub mod bin_cells;
pub mod cd_jacobi;
pub mod forces;
pub mod integrate;
pub mod neighbors;
pub mod prefix_sum;
pub mod reduce;
pub mod reorder;
pub mod walls;

use super::context::GpuContext;
use wgpu::{BindGroup, BindGroupLayout, Buffer, ComputePass, ComputePipeline};

/// Per-element kernels' workgroup size. keep in sync with WORKGROUP in shaders/shared/common.wgsl
pub const WORKGROUP: u32 = 64;

/// How a binding is used.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Access {
    Uniform,
    Read,
    ReadWrite,
}

/// One `@binding`: the WGSL variable's name and how it is used.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Binding {
    pub name: &'static str,
    pub access: Access,
}

pub const fn uniform(name: &'static str) -> Binding {
    Binding { name, access: Access::Uniform }
}
pub const fn read(name: &'static str) -> Binding {
    Binding { name, access: Access::Read }
}
pub const fn read_write(name: &'static str) -> Binding {
    Binding { name, access: Access::ReadWrite }
}

pub struct KernelSpec {
    pub name: &'static str,
    pub source: &'static str,
    pub entries: &'static [&'static str],
    /// Binding k is `@binding(k)`; binding 0 is always the step parameters.
    pub bindings: &'static [Binding],
}

/// Every kernel, for the shader tests.
pub const ALL: &[&KernelSpec] = &[
    &bin_cells::SPEC,
    &prefix_sum::SPEC,
    &reorder::SPEC,
    &neighbors::SPEC,
    &forces::SPEC,
    &walls::SPEC,
    &integrate::SPEC,
    &reduce::SPEC,
    &cd_jacobi::SPEC,
];

/// What the scene needs: the kernels are specialised by override constants.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Variant {
    pub friction: bool,
    pub dim: u32,
    /// Hertz's normal law and Mindlin's tangential stiffness (else linear springs).
    pub hertz_mindlin: bool,
    /// Some pair has adhesion.
    pub adhesion: bool,
    /// MD's half neighbour list (each pair in one row), else the full list contact dynamics
    /// keeps.
    pub half: bool,
    /// Some pair resists rolling (with friction): a rolling spring (MD) or torque (CD) per slot
    /// after ξ_t or the force.
    pub rolling: bool,
    /// Some pair forms bonds (with friction): a bit of each spring, or in CD of each slot's
    /// force (`BOND_BIT`).
    pub bonds: bool,
}

impl Variant {
    /// Every variant there is, for the shader tests: the 32 without rolling resistance or
    /// bonds, the 16 with rolling resistance (which needs friction), then the 16 with bonds (which
    /// need friction; in MD linear springs).
    pub const ALL: [Variant; 64] = {
        let none = Variant { friction: false, dim: 2, hertz_mindlin: false, adhesion: false, half: false, rolling: false, bonds: false };
        let mut all = [none; 64];
        let mut k = 0;
        while k < 48 {
            let rolling = k >= 32;
            all[k] = Variant {
                friction: k & 1 == 1 || rolling,
                dim: 2 + (k >> 1 & 1) as u32,
                hertz_mindlin: k & 4 != 0,
                adhesion: k & 8 != 0,
                half: k & 16 != 0,
                rolling,
                bonds: false,
            };
            k += 1;
        }
        while k < 64 {
            all[k] = Variant { friction: true, dim: 2 + (k & 1) as u32, adhesion: k & 2 != 0, rolling: k & 4 != 0, half: k & 8 != 0, bonds: true, ..none };
            k += 1;
        }
        all
    };
    /// The variant `model` needs: a per-slot vector where it keeps one (the spring in MD, the
    /// contact force for CD's warm start), its dimension and its laws.
    pub fn of<D: crate::math::Dim>(model: &crate::model::Model<D>) -> Self {
        let hertz_mindlin = model.pairs.laws().0 == crate::contact::normal::NormalLaw::Hertz;
        let adhesion = model.pairs.has_adhesion();
        let (rolling, bonds) = (model.pairs.has_rolling(), model.pairs.has_bonds());
        Variant { friction: model.keeps_history(), dim: D::DIM as u32, hertz_mindlin, adhesion, half: crate::gpu::state::half_list(model), rolling, bonds }
    }
    /// Vectors of history per slot: ξ_t (or CD's force), then with rolling resistance the
    /// rolling spring (`history_slot` in shaders/shared/common.wgsl).
    pub fn history_vectors(&self) -> u64 {
        if self.rolling { 2 } else { 1 }
    }
    pub fn constants(&self) -> [(&'static str, f64); 8] {
        let flag = |b: bool| if b { 1.0 } else { 0.0 };
        [
            ("FRICTION", flag(self.friction)),
            ("DIM", self.dim as f64),
            ("HERTZ", flag(self.hertz_mindlin)),
            ("MINDLIN", flag(self.hertz_mindlin)),
            ("ADHESION", flag(self.adhesion)),
            ("HALF", flag(self.half)),
            ("ROLLING", flag(self.rolling)),
            ("BONDS", flag(self.bonds)),
        ]
    }
}

/// The WGSL module of a kernel: the shared prelude, then the kernel's source.
pub fn module_source(spec: &KernelSpec) -> String {
    format!("{}\n{}", include_str!("../../../shaders/shared/common.wgsl"), spec.source)
}

pub struct Kernel {
    layout: BindGroupLayout,
    pipelines: Vec<(&'static str, ComputePipeline)>,
    spec: &'static [Binding],
    name: &'static str,
    profiler: Option<std::sync::Arc<crate::gpu::profiler::Profiler>>,
}

/// Workgroups for `invocations` at `size` per group, as (x, y) within the 65 535 limit per axis.
pub fn groups(invocations: u32, size: u32) -> (u32, u32) {
    let g = invocations.div_ceil(size).max(1);
    let x = g.min(65_535);
    (x, g.div_ceil(x))
}

impl Kernel {
    pub fn new(ctx: &GpuContext, spec: &KernelSpec, variant: Variant) -> Self {
        let entries: Vec<wgpu::BindGroupLayoutEntry> = spec
            .bindings
            .iter()
            .enumerate()
            .map(|(b, binding)| wgpu::BindGroupLayoutEntry {
                binding: b as u32,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: wgpu::BindingType::Buffer {
                    ty: match binding.access {
                        Access::Uniform => wgpu::BufferBindingType::Uniform,
                        Access::Read => wgpu::BufferBindingType::Storage { read_only: true },
                        Access::ReadWrite => wgpu::BufferBindingType::Storage { read_only: false },
                    },
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            })
            .collect();
        let layout = ctx.device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some(spec.name),
            entries: &entries,
        });
        let pipeline_layout = ctx.device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some(spec.name),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let module = ctx.device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(spec.name),
            source: wgpu::ShaderSource::Wgsl(module_source(spec).into()),
        });
        let constants = variant.constants();
        let pipelines = spec
            .entries
            .iter()
            .map(|&entry| {
                let p = ctx.device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some(entry),
                    layout: Some(&pipeline_layout),
                    module: &module,
                    entry_point: Some(entry),
                    compilation_options: wgpu::PipelineCompilationOptions {
                        constants: &constants,
                        zero_initialize_workgroup_memory: false,
                    },
                    cache: None,
                });
                (entry, p)
            })
            .collect();
        Self { layout, pipelines, spec: spec.bindings, name: spec.name, profiler: ctx.profiler.clone() }
    }

    /// A bind group of the buffers `find` gives for each binding's name (every name must resolve:
    /// a name no buffer answers is a bug of the engine, not of the scene).
    pub fn bind<'a>(&self, ctx: &GpuContext, find: impl Fn(&str) -> Option<&'a Buffer>) -> BindGroup {
        let entries: Vec<wgpu::BindGroupEntry> = self
            .spec
            .iter()
            .enumerate()
            .map(|(b, binding)| {
                let buffer = find(binding.name).unwrap_or_else(|| panic!("{}: no buffer named {}", self.name, binding.name));
                wgpu::BindGroupEntry { binding: b as u32, resource: buffer.as_entire_binding() }
            })
            .collect();
        ctx.device.create_bind_group(&wgpu::BindGroupDescriptor { label: None, layout: &self.layout, entries: &entries })
    }

    /// Runs `entry` over `invocations` (workgroup `size`: 64 for per-element kernels, 256 for
    /// per-block ones).
    pub fn dispatch(&self, pass: &mut ComputePass, entry: &str, bind: &BindGroup, invocations: u32, size: u32) {
        let pipeline = &self.pipelines.iter().find(|p| p.0 == entry).expect("entry point of this kernel").1;
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, bind, &[]);
        let (x, y) = groups(invocations, size);
        match &self.profiler {
            Some(p) => p.time(pass, || format!("{}/{entry}", self.name), |pass| pass.dispatch_workgroups(x, y, 1)),
            None => pass.dispatch_workgroups(x, y, 1),
        }
    }
}
