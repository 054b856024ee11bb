//! Host mirrors of the WGSL structs (`#[repr(C)]`, checked against naga's layout in
//! tests/shaders.rs). keep in sync with shaders/shared/common.wgsl

use crate::neighbor::MAX_LEVELS;
use bytemuck::{Pod, Zeroable};

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct Params {
    pub lo: [f32; 4],
    pub length: [f32; 4],
    pub gravity: [f32; 4],
    pub periodic: [u32; 4],
    pub n: u32,
    pub n_walls: u32,
    pub n_materials: u32,
    pub n_columns: u32,
    pub dt: f32,
    pub lag: f32,
    pub time: f32,
    pub skin: f32,
    pub n_levels: u32,
    pub n_cells: u32,
    /// 1.0, given at run time so that a shader compiler cannot fold a compensated sum away.
    pub one: f32,
    /// s: the springs grow by the half-step contact velocity times this (`Model::spring_increment`).
    pub increment: f32,
    pub levels: [Level; MAX_LEVELS],
}

/// One size level of the cell hierarchy (see `neighbor::Level`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct Level {
    /// Cell edges, m; w: the level's largest radius, m.
    pub cell_size: [f32; 4],
    /// Cells per axis; w: index of the level's first cell.
    pub dims: [u32; 4],
    /// x: upper radius bound, m.
    pub bound: [f32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct Wall {
    pub point: [f32; 4],
    pub normal: [f32; 4],
    pub velocity: [f32; 4],
    pub material: u32,
    pub pad: [u32; 3],
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct PairParams {
    pub normal_stiffness: f32,
    pub tangential_stiffness: f32,
    pub friction: f32,
    pub damping_ratio: f32,
    pub damping_coefficient: f32,
    pub tangential_damping_ratio: f32,
    /// e_n, for contact dynamics.
    pub restitution: f32,
    pub pad: f32,
}

/// Contact dynamics settings of the Jacobi kernel. keep in sync with shaders/cd_jacobi.wgsl
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct CdInfo {
    /// ω for every contact; ≤ 0: the rule ω_α = 1/max(z_i, z_j).
    pub relaxation: f32,
    /// Forces below this count as it in the convergence criterion, N.
    pub floor: f32,
    pub tangential_restitution: f32,
    /// 0: plain Jacobi, 1: Nesterov's momentum (`cd::Acceleration`).
    pub acceleration: u32,
}

/// Uniform of one prefix-sum level. keep in sync with shaders/prefix_sum.wgsl
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct ScanInfo {
    pub len: u32,
    pub pad: [u32; 3],
}
