//! The smooth-DEM step on the GPU: particle state in wgpu buffers (f32, `vec4` per particle), the
//! kernels of `shaders/` dispatched in the order of [`crate::cpu::CpuEngine`]. The only readback
//! in the step loop is the 4-byte largest displacement that decides a neighbour-list rebuild
//! (and, on a rebuild, the 4-byte size of the new list).

mod contact_dynamics;

use super::context::{GpuContext, GpuError};
use super::kernels::{self, Kernel, Variant};
use super::layout;
use crate::cpu::neighbors::NeighborList;
use crate::cpu::{Contact, ContactState, History, Observation};
use crate::math::Dim;
use crate::model::Model;
use crate::neighbor::Hierarchy;
use crate::state::Particles;
use wgpu::util::DeviceExt;
use wgpu::{BindGroup, Buffer, BufferUsages};

const STORAGE: BufferUsages = BufferUsages::STORAGE.union(BufferUsages::COPY_SRC).union(BufferUsages::COPY_DST);
/// Elements per block of the scan and of the reduction.
const BLOCK: u32 = 256;
/// Per-element kernels' workgroup size. keep in sync with WORKGROUP in shaders/shared/common.wgsl
const WORKGROUP: u32 = 64;

fn vec4<D: Dim>(v: D::Vector, w: f64) -> [f32; 4] {
    let x = D::to_xyz(v);
    [x[0] as f32, x[1] as f32, x[2] as f32, w as f32]
}
fn ang4<D: Dim>(v: D::AngVector, w: f64) -> [f32; 4] {
    let x = D::ang_to_xyz(v);
    [x[0] as f32, x[1] as f32, x[2] as f32, w as f32]
}
fn from4<D: Dim>(v: &[f32; 4]) -> D::Vector {
    let mut r = D::zero();
    for a in 0..D::DIM {
        r[a] = v[a] as f64;
    }
    r
}
/// A vector as a compensated f32 pair (hi, lo), hi + lo = v to some 2⁻⁴⁸ (`Compensated` in
/// `shaders/shared/common.wgsl`).
fn split4<D: Dim>(v: D::Vector, w: f64) -> ([f32; 4], [f32; 4]) {
    let hi = vec4::<D>(v, w);
    let x = D::to_xyz(v);
    (hi, [(x[0] - hi[0] as f64) as f32, (x[1] - hi[1] as f64) as f32, (x[2] - hi[2] as f64) as f32, 0.0])
}
/// hi + lo, widened.
fn widen4<D: Dim>(hi: &[f32; 4], lo: &[f32; 4]) -> D::Vector {
    from4::<D>(hi) + from4::<D>(lo)
}
fn ang_from4<D: Dim>(v: &[f32; 4]) -> D::AngVector {
    let s: Vec<f64> = if D::ANG_DIM == 1 { vec![v[2] as f64] } else { v[..3].iter().map(|&x| x as f64).collect() };
    D::ang_from_slice(&s).expect("ANG_DIM components")
}

/// A zeroed storage buffer of at least `bytes` (16 at least, rounded up to a multiple of 16).
fn storage_buffer(device: &wgpu::Device, label: &str, bytes: u64) -> Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: bytes.max(16).next_multiple_of(16),
        usage: STORAGE,
        mapped_at_creation: false,
    })
}

/// The walls as the shaders read them (at least one element: a binding is never empty).
fn gpu_walls<D: Dim>(walls: &[crate::boundary::Wall<D>]) -> Vec<layout::Wall> {
    let mut out: Vec<layout::Wall> = walls
        .iter()
        .map(|w| layout::Wall {
            point: vec4::<D>(w.point, 0.0),
            normal: vec4::<D>(w.normal, 0.0),
            velocity: vec4::<D>(w.velocity, 0.0),
            material: w.material,
            pad: [0; 3],
        })
        .collect();
    if out.is_empty() {
        out.push(layout::Wall::default());
    }
    out
}

/// GPU bytes a scene of `n` particles and `slots` list slots needs: (total, largest single
/// buffer). Contact dynamics adds its Jacobi buffers (the velocities before and without the
/// impulses, the relaxation weights, the statistics, the next iterate per slot and wall slot,
/// and with momentum the previous one too).
pub fn memory_estimate<D: Dim>(model: &Model<D>, n: usize, slots: usize) -> (u64, u64) {
    let (n, slots, nw) = (n as u64, slots as u64, model.walls.len() as u64);
    let spring = if model.keeps_history() { 16 } else { 0 };
    let columns = 5 + 3 * nw;
    let mut per_particle = 10 * 16 + 4 * 5 + 2 * 4 + 4 * columns + nw * (16 + spring);
    // Two lists (the new and the old), each with partner, slot force and the spring.
    let mut per_slot = 2 * (4 + 16 + spring);
    let mut blocks = 0;
    if let Some(cd) = model.cd() {
        let iterates = if cd.acceleration == crate::cd::Acceleration::None { 1 } else { 2 };
        per_particle += 4 * 16 + 4 + 16 + iterates * nw * 16;
        per_slot += iterates * 16;
        blocks = n.div_ceil(BLOCK as u64) * 16;
    }
    let largest = [n * 16, n * 4 * columns, n * nw * 16, slots * 16.max(spring)].into_iter().max().unwrap_or(0);
    (n * per_particle + slots * per_slot + blocks, largest)
}

/// List slots allocated before the first build: room for 12 (2D) or 24 (3D) partners per
/// particle; a list that needs more grows.
pub fn initial_slots<D: Dim>(n: usize) -> usize {
    n * if D::DIM == 2 { 12 } else { 24 }
}

/// One of the two neighbour lists (the current one and the one it was rebuilt from).
struct List {
    row_start: Buffer,
    partner: Buffer,
    spring: Buffer,
    /// Per slot: the force on the row's particle (xyz) and f_n (w).
    slot_force: Buffer,
    capacity: u64,
}

/// The bind groups the per-step kernels use.
struct StepBinds {
    forces: BindGroup,
    walls: BindGroup,
    integrate: BindGroup,
    displacement: BindGroup,
}

/// One prefix sum over a fixed buffer: its levels' uniforms, block-sum buffers and bind groups.
struct Scan {
    levels: Vec<(u32, BindGroup)>,
}

pub struct GpuEngine<D: Dim> {
    ctx: GpuContext,
    pub model: Model<D>,
    /// Static per-particle data, kept in f64 on the host for snapshots.
    statics: Particles<D>,
    pub step: u64,
    pub rebuilds: u64,
    n: u32,
    n_walls: u32,
    columns: u32,
    grid: Hierarchy<D>,
    variant: Variant,
    bin: Kernel,
    scan: Kernel,
    neighbors: Kernel,
    forces: Kernel,
    walls: Kernel,
    integrate: Kernel,
    reduce: Kernel,
    params: Buffer,
    /// Positions (xyz, radius) and what they could not hold (`pos_lo`): a compensated sum.
    pos: Buffer,
    pos_lo: Buffer,
    vel: Buffer,
    /// U(t+δt/2), compensated like the positions.
    vel_half: Buffer,
    vel_half_lo: Buffer,
    omega: Buffer,
    omega_half: Buffer,
    force: Buffer,
    torque: Buffer,
    material: Buffer,
    pairs: Buffer,
    wall_buf: Buffer,
    pos_ref: Buffer,
    cell_of: Buffer,
    cell_count: Buffer,
    cell_start: Buffer,
    cell_particles: Buffer,
    /// Two per particle during a rebuild: its row's count, then fill cursor; the pairs its own
    /// search found.
    row_cursor: Buffer,
    wall_spring: Buffer,
    wall_force: Buffer,
    flags: Buffer,
    /// Where the 4-byte displacement comes back each step (kept, not made per step).
    flags_staging: Buffer,
    scratch: Buffer,
    partials: Buffer,
    lists: [List; 2],
    current: usize,
    cell_scan: Scan,
    row_scans: [Scan; 2],
    /// Bind groups of the per-step kernels for the current list (made again on each rebuild).
    binds: Option<StepBinds>,
    /// Set when the last displacement check asks for a rebuild (and before the first build).
    need_rebuild: bool,
    /// The largest displacement since the build at the last check, m (not finite once a
    /// position is not).
    pub(crate) displacement: f64,
    time_at_build: f64,
    /// Contact dynamics: its kernel, buffers and solve totals (none for MD).
    cd: Option<contact_dynamics::CdState>,
}

impl<D: Dim> GpuEngine<D> {
    pub fn new(model: Model<D>, particles: Particles<D>) -> Result<Self, GpuError> {
        Self::with_history(model, particles, 0, &History::default())
    }

    /// An engine at step `step` with the given particles and tangential springs, on the adapter
    /// `SABLE_ADAPTER` picks.
    pub fn with_history(model: Model<D>, p: Particles<D>, step: u64, history: &History<D>) -> Result<Self, GpuError> {
        Self::supports(&model)?;
        Self::on(GpuContext::new()?, model, p, step, history)
    }

    /// What the GPU path cannot run, refused before any adapter is asked.
    fn supports(model: &Model<D>) -> Result<(), GpuError> {
        if model.integrator == crate::model::Integrator::Gear {
            return Err(GpuError::Unsupported("time.integrator = \"gear\" (the CPU runs it: --backend cpu)".into()));
        }
        Ok(())
    }

    /// The same on a given device.
    pub fn on(ctx: GpuContext, model: Model<D>, p: Particles<D>, step: u64, history: &History<D>) -> Result<Self, GpuError> {
        Self::supports(&model)?;
        let n = p.len();
        let nw = model.walls.len();
        // A per-slot vector is kept: the spring (MD) or the contact force (CD's warm start).
        let friction = model.keeps_history();
        let variant = Variant { friction, dim: D::DIM as u32 };
        let grid = Hierarchy::<D>::new(&model.domain, &p.radius, model.skin);
        let columns = 5 + 3 * nw as u32;
        let initial_slots = initial_slots::<D>(n);
        let (_, largest) = memory_estimate(&model, n, initial_slots);
        let limit = ctx.limits.max_storage_buffer_binding_size as u64;
        if largest > limit {
            return Err(GpuError::TooLarge { what: "largest particle buffer".into(), n, needed: largest, limit });
        }
        let dev = &ctx.device;
        let init = |label: &str, contents: &[u8], usage: BufferUsages| {
            let padded;
            let contents = if contents.len() < 16 {
                padded = [contents, &[0u8; 16][..16 - contents.len()]].concat();
                &padded[..]
            } else {
                contents
            };
            dev.create_buffer_init(&wgpu::util::BufferInitDescriptor { label: Some(label), contents, usage })
        };
        let zeros = |label: &str, bytes: u64| storage_buffer(dev, label, bytes);
        let (pos, pos_lo): (Vec<[f32; 4]>, Vec<[f32; 4]>) = (0..n).map(|i| split4::<D>(p.position[i], p.radius[i])).unzip();
        let vel: Vec<[f32; 4]> = (0..n).map(|i| vec4::<D>(p.velocity[i], p.inv_mass[i])).collect();
        let (vel_half, vel_half_lo): (Vec<[f32; 4]>, Vec<[f32; 4]>) = (0..n).map(|i| split4::<D>(p.velocity_half[i], 0.0)).unzip();
        let omega: Vec<[f32; 4]> = (0..n).map(|i| ang4::<D>(p.angular_velocity[i], p.inv_inertia[i])).collect();
        let omega_half: Vec<[f32; 4]> = (0..n).map(|i| ang4::<D>(p.angular_velocity_half[i], 0.0)).collect();
        let force: Vec<[f32; 4]> = (0..n).map(|i| vec4::<D>(p.force[i], 0.0)).collect();
        let torque: Vec<[f32; 4]> = (0..n).map(|i| ang4::<D>(p.torque[i], 0.0)).collect();
        let pairs: Vec<layout::PairParams> = model
            .pairs
            .entries
            .iter()
            .map(|q| layout::PairParams {
                normal_stiffness: q.normal_stiffness as f32,
                tangential_stiffness: q.tangential_stiffness as f32,
                friction: q.friction as f32,
                damping_ratio: q.damping_ratio as f32,
                damping_coefficient: q.damping_coefficient as f32,
                tangential_damping_ratio: q.tangential_damping_ratio as f32,
                restitution: q.restitution.unwrap_or(0.0) as f32,
                pad: 0.0,
            })
            .collect();
        let walls = gpu_walls(&model.walls);
        let mut wall_spring = vec![[0f32; 4]; if friction { n * nw } else { 0 }];
        for (&[i, w], &s) in history.wall_pairs.iter().zip(&history.wall_spring) {
            if friction {
                wall_spring[i as usize * nw + w as usize] = vec4::<D>(s, 0.0);
            }
        }
        let old = NeighborList::<D>::from_sorted_pairs(n, &history.pairs, history.pair_spring.clone());
        let old_spring: Vec<[f32; 4]> = old.spring.iter().map(|&s| vec4::<D>(s, 0.0)).collect();
        let list_from = |row_start: &[u32], partner: &[u32], spring: &[[f32; 4]], capacity: u64| List {
            row_start: init("row_start", bytemuck::cast_slice(row_start), STORAGE),
            partner: {
                let buf = zeros("partner", capacity * 4);
                ctx.queue.write_buffer(&buf, 0, bytemuck::cast_slice(partner));
                buf
            },
            spring: {
                let buf = zeros("spring", if friction { capacity * 16 } else { 16 });
                if friction && !spring.is_empty() {
                    ctx.queue.write_buffer(&buf, 0, bytemuck::cast_slice(spring));
                }
                buf
            },
            slot_force: zeros("slot_force", capacity * 16),
            capacity,
        };
        // The history enters as the "old" list of the first rebuild.
        let lists = [
            list_from(&vec![0u32; n + 1], &[], &[], initial_slots as u64),
            list_from(&old.row_start, &old.partner, &old_spring, (old.partner.len() as u64).max(1)),
        ];
        let bin = Kernel::new(&ctx, &kernels::bin_cells::SPEC, variant);
        let scan = Kernel::new(&ctx, &kernels::prefix_sum::SPEC, variant);
        let n_cells = grid.n_cells() as u64;
        let blocks = (n as u32).div_ceil(BLOCK) as u64;
        let e = Self {
            model,
            step,
            rebuilds: 0,
            n: n as u32,
            n_walls: nw as u32,
            columns,
            grid,
            variant,
            neighbors: Kernel::new(&ctx, &kernels::neighbors::SPEC, variant),
            forces: Kernel::new(&ctx, &kernels::forces::SPEC, variant),
            walls: Kernel::new(&ctx, &kernels::walls::SPEC, variant),
            integrate: Kernel::new(&ctx, &kernels::integrate::SPEC, variant),
            reduce: Kernel::new(&ctx, &kernels::reduce::SPEC, variant),
            params: init("params", bytemuck::cast_slice(&[layout::Params::default()]), BufferUsages::UNIFORM | BufferUsages::COPY_DST),
            pos: init("pos", bytemuck::cast_slice(&pos), STORAGE),
            pos_lo: init("pos_lo", bytemuck::cast_slice(&pos_lo), STORAGE),
            vel: init("vel", bytemuck::cast_slice(&vel), STORAGE),
            vel_half: init("vel_half", bytemuck::cast_slice(&vel_half), STORAGE),
            vel_half_lo: init("vel_half_lo", bytemuck::cast_slice(&vel_half_lo), STORAGE),
            omega: init("omega", bytemuck::cast_slice(&omega), STORAGE),
            omega_half: init("omega_half", bytemuck::cast_slice(&omega_half), STORAGE),
            force: init("force", bytemuck::cast_slice(&force), STORAGE),
            torque: init("torque", bytemuck::cast_slice(&torque), STORAGE),
            material: init("material", bytemuck::cast_slice(&p.material), STORAGE),
            pairs: init("pairs", bytemuck::cast_slice(&pairs), STORAGE),
            wall_buf: init("walls", bytemuck::cast_slice(&walls), STORAGE),
            pos_ref: zeros("pos_ref", n as u64 * 16),
            cell_of: zeros("cell_of", n as u64 * 4),
            cell_count: zeros("cell_count", n_cells * 4),
            cell_start: zeros("cell_start", (n_cells + 1) * 4),
            cell_particles: zeros("cell_particles", n as u64 * 4),
            row_cursor: zeros("row_cursor", n as u64 * 8),
            wall_spring: if friction { init("wall_spring", bytemuck::cast_slice(&wall_spring), STORAGE) } else { zeros("wall_spring", 16) },
            wall_force: zeros("wall_force", (n * nw) as u64 * 16),
            flags: zeros("flags", 16),
            flags_staging: dev.create_buffer(&wgpu::BufferDescriptor {
                label: Some("flags staging"),
                size: 16,
                usage: BufferUsages::MAP_READ | BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
            scratch: zeros("scratch", n as u64 * columns as u64 * 4),
            partials: zeros("partials", blocks * columns as u64 * 4),
            lists,
            current: 0,
            cell_scan: Scan { levels: vec![] },
            row_scans: [Scan { levels: vec![] }, Scan { levels: vec![] }],
            binds: None,
            need_rebuild: true,
            displacement: 0.0,
            time_at_build: 0.0,
            cd: None,
            statics: p,
            bin,
            scan,
            ctx,
        };
        let mut e = e;
        e.cell_scan = e.make_scan(&e.cell_start, n_cells as u32 + 1);
        e.row_scans = [e.make_scan(&e.lists[0].row_start, n as u32 + 1), e.make_scan(&e.lists[1].row_start, n as u32 + 1)];
        // The history list (slot 1) is "old" for the first rebuild, which writes slot 0.
        e.current = 1;
        if let Some(mut params) = e.model.cd().cloned() {
            // A tolerance f32 cannot reach would run every step to the cap: clamped, and said.
            let least = crate::cd::least_tolerance(f32::EPSILON as f64);
            if params.tolerance < least {
                eprintln!(
                    "sable: cd.tolerance = {:e} is below {least:.1e}, the least the GPU's f32 arithmetic resolves: the GPU \
                     solves to {least:.1e} (--backend cpu runs the tolerance as given)",
                    params.tolerance
                );
                params.tolerance = least;
            }
            e.cd = Some(contact_dynamics::CdState::new(&e, params, history.cd_floor));
        }
        Ok(e)
    }

    pub fn backend(&self) -> String {
        format!("gpu ({})", self.ctx.describe())
    }

    pub fn time(&self) -> f64 {
        self.model.time(self.step)
    }

    fn make_scan(&self, data: &Buffer, len: u32) -> Scan {
        let mut levels = vec![];
        let mut len = len;
        let mut target = data.clone();
        loop {
            let blocks = len.div_ceil(BLOCK);
            let sums = self.ctx.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("scan sums"),
                size: (blocks as u64 * 4).max(16),
                usage: STORAGE,
                mapped_at_creation: false,
            });
            let info = self.ctx.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("scan info"),
                contents: bytemuck::cast_slice(&[layout::ScanInfo { len, pad: [0; 3] }]),
                usage: BufferUsages::UNIFORM,
            });
            let bind = self.scan.bind(&self.ctx, &[&self.params, &info, &target, &sums]);
            levels.push((len, bind));
            if blocks <= 1 {
                break;
            }
            len = blocks;
            target = sums;
        }
        Scan { levels }
    }

    fn run_scan(&self, pass: &mut wgpu::ComputePass, scan: &Scan) {
        for (len, bind) in &scan.levels {
            self.scan.dispatch(pass, "scan_blocks", bind, len.div_ceil(BLOCK) * BLOCK, BLOCK);
        }
        for (len, bind) in scan.levels.iter().rev().skip(1) {
            self.scan.dispatch(pass, "add_offsets", bind, len.div_ceil(BLOCK) * BLOCK, BLOCK);
        }
    }

    fn write_params(&self) {
        let m = &self.model;
        let d = &m.domain;
        let mut p = layout::Params {
            lo: vec4::<D>(d.lo, 0.0),
            gravity: vec4::<D>(m.gravity, 0.0),
            n: self.n,
            n_walls: self.n_walls,
            n_materials: m.pairs.n_materials as u32,
            n_columns: self.columns,
            dt: m.dt as f32,
            lag: m.velocity_lag(self.step) as f32,
            time: self.time() as f32,
            skin: m.skin as f32,
            one: 1.0,
            increment: m.spring_increment(self.step) as f32,
            ..Default::default()
        };
        for a in 0..3 {
            p.length[a] = if a < D::DIM { d.length(a) as f32 } else { 1.0 };
            p.periodic[a] = d.periodic[a] as u32;
        }
        p.n_levels = self.grid.levels.len() as u32;
        p.n_cells = self.grid.n_cells() as u32;
        for (slot, level) in p.levels.iter_mut().zip(&self.grid.levels) {
            for a in 0..3 {
                slot.cell_size[a] = level.grid.cell_size[a] as f32;
                slot.dims[a] = level.grid.dims[a];
            }
            slot.cell_size[3] = level.reach as f32;
            slot.dims[3] = level.first_cell;
            slot.bound[0] = level.bound;
        }
        self.ctx.queue.write_buffer(&self.params, 0, bytemuck::cast_slice(&[p]));
    }

    fn submit(&self, encoder: wgpu::CommandEncoder) {
        self.ctx.queue.submit([encoder.finish()]);
    }

    fn encoder(&self) -> wgpu::CommandEncoder {
        self.ctx.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None })
    }

    /// Copies `size` bytes of `buffer` from `offset` back to the host (waits for the GPU).
    fn read(&self, buffer: &Buffer, offset: u64, size: u64) -> Result<Vec<u8>, GpuError> {
        let size = size.next_multiple_of(4).max(4);
        let staging = self.ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("staging"),
            size,
            usage: BufferUsages::MAP_READ | BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        self.read_via(&staging, buffer, offset, size)
    }

    /// [`Self::read`] through a given staging buffer of at least `size` bytes.
    fn read_via(&self, staging: &Buffer, buffer: &Buffer, offset: u64, size: u64) -> Result<Vec<u8>, GpuError> {
        let mut enc = self.encoder();
        enc.copy_buffer_to_buffer(buffer, offset, &staging, 0, size);
        self.submit(enc);
        let (tx, rx) = std::sync::mpsc::channel();
        staging.map_async(wgpu::MapMode::Read, ..size, move |r| {
            let _ = tx.send(r);
        });
        self.ctx.device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| GpuError::Runtime(e.to_string()))?;
        self.ctx.check()?;
        rx.recv()
            .map_err(|e| GpuError::Runtime(e.to_string()))?
            .map_err(|e| GpuError::Runtime(e.to_string()))?;
        let data = staging.get_mapped_range(..size).map_err(|e| GpuError::Runtime(format!("{e:?}")))?.to_vec();
        staging.unmap();
        Ok(data)
    }

    fn read_f32x4(&self, buffer: &Buffer, count: usize) -> Result<Vec<[f32; 4]>, GpuError> {
        let bytes = self.read(buffer, 0, count as u64 * 16)?;
        Ok(bytemuck::cast_slice(&bytes[..count * 16]).to_vec())
    }

    fn read_u32(&self, buffer: &Buffer, count: usize) -> Result<Vec<u32>, GpuError> {
        let bytes = self.read(buffer, 0, count as u64 * 4)?;
        Ok(bytemuck::cast_slice(&bytes[..count * 4]).to_vec())
    }

    /// Grows list `k` to hold `slots` (its contents are lost: it is about to be filled).
    fn grow(&mut self, k: usize, slots: u64) {
        let capacity = slots + slots / 2 + 64;
        let make = |label: &str, bytes: u64| storage_buffer(&self.ctx.device, label, bytes);
        let l = &mut self.lists[k];
        l.partner = make("partner", capacity * 4);
        l.slot_force = make("slot_force", capacity * 16);
        if self.variant.friction {
            l.spring = make("spring", capacity * 16);
        }
        l.capacity = capacity;
    }

    /// Bins the particles, builds the new list into the other slot, carrying springs over.
    fn rebuild(&mut self) -> Result<(), GpuError> {
        let (new, old) = (1 - self.current, self.current);
        let n = self.n;
        let bind_bin = self.bin.bind(
            &self.ctx,
            &[&self.params, &self.pos, &self.cell_of, &self.cell_count, &self.cell_start, &self.cell_particles],
        );
        let bind_neighbors = self.neighbors_bind(new, old);
        let mut enc = self.encoder();
        enc.copy_buffer_to_buffer(&self.pos, 0, &self.pos_ref, 0, n as u64 * 16);
        enc.clear_buffer(&self.cell_count, 0, None);
        enc.clear_buffer(&self.cell_start, 0, None);
        enc.clear_buffer(&self.lists[new].row_start, 0, None);
        enc.clear_buffer(&self.row_cursor, 0, None);
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            self.bin.dispatch(&mut pass, "count", &bind_bin, n, WORKGROUP);
        }
        let n_cells = self.grid.n_cells() as u64;
        enc.copy_buffer_to_buffer(&self.cell_count, 0, &self.cell_start, 0, n_cells * 4);
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            self.run_scan(&mut pass, &self.cell_scan);
        }
        enc.clear_buffer(&self.cell_count, 0, None);
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            self.bin.dispatch(&mut pass, "scatter", &bind_bin, n, WORKGROUP);
            self.bin.dispatch(&mut pass, "sort_cells", &bind_bin, n_cells as u32, WORKGROUP);
            self.neighbors.dispatch(&mut pass, "count_neighbors", &bind_neighbors, n, WORKGROUP);
        }
        enc.copy_buffer_to_buffer(&self.row_cursor, 0, &self.lists[new].row_start, 0, n as u64 * 4);
        enc.clear_buffer(&self.row_cursor, 0, Some(n as u64 * 4));
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            self.run_scan(&mut pass, &self.row_scans[new]);
        }
        self.submit(enc);
        let total = self.read_u32_at(&self.lists[new].row_start, n as u64)? as u64;
        if total > self.lists[new].capacity {
            let limit = self.ctx.limits.max_storage_buffer_binding_size as u64;
            let bytes = total * if self.variant.friction { 16 } else { 4 };
            if bytes > limit {
                return Err(GpuError::TooLarge {
                    what: format!("neighbour list of {total} slots"),
                    n: n as usize,
                    needed: bytes,
                    limit,
                });
            }
            self.grow(new, total);
        }
        let bind_neighbors = self.neighbors_bind(new, old);
        let mut enc = self.encoder();
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            self.neighbors.dispatch(&mut pass, "fill_neighbors", &bind_neighbors, n, WORKGROUP);
            self.neighbors.dispatch(&mut pass, "sort_rows", &bind_neighbors, n, WORKGROUP);
        }
        self.submit(enc);
        self.current = new;
        self.binds = Some(self.step_binds());
        self.time_at_build = self.time();
        self.rebuilds += 1;
        Ok(())
    }

    fn read_u32_at(&self, buffer: &Buffer, index: u64) -> Result<u32, GpuError> {
        let bytes = self.read(buffer, index * 4, 4)?;
        Ok(u32::from_le_bytes(bytes[..4].try_into().expect("4 bytes")))
    }

    fn neighbors_bind(&self, new: usize, old: usize) -> BindGroup {
        let (l, o) = (&self.lists[new], &self.lists[old]);
        self.neighbors.bind(
            &self.ctx,
            &[
                &self.params,
                &self.pos,
                &self.cell_start,
                &self.cell_particles,
                &l.row_start,
                &l.partner,
                &l.spring,
                &o.row_start,
                &o.partner,
                &o.spring,
                &self.pos_ref,
                &self.flags,
                &self.row_cursor,
            ],
        )
    }

    /// Contact forces at the current step: list (if due), particle pairs, walls.
    pub fn compute_forces(&mut self) -> Result<(), GpuError> {
        if self.cd.is_some() {
            return self.contact_dynamics();
        }
        self.write_params();
        if self.need_rebuild {
            self.rebuild()?;
            self.need_rebuild = false;
        }
        let binds = self.binds.as_ref().expect("made by the first rebuild");
        let mut enc = self.encoder();
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            self.forces.dispatch(&mut pass, "forces", &binds.forces, self.n, WORKGROUP);
            if self.n_walls > 0 {
                self.walls.dispatch(&mut pass, "walls_main", &binds.walls, self.n, WORKGROUP);
            }
        }
        self.submit(enc);
        Ok(())
    }

    fn step_binds(&self) -> StepBinds {
        let l = &self.lists[self.current];
        StepBinds {
            forces: self.forces.bind(
                &self.ctx,
                &[
                    &self.params,
                    &self.pos,
                    &self.vel,
                    &self.omega,
                    &self.material,
                    &self.pairs,
                    &l.row_start,
                    &l.partner,
                    &l.spring,
                    &l.slot_force,
                    &self.force,
                    &self.torque,
                    &self.pos_lo,
                    &self.vel_half,
                    &self.omega_half,
                ],
            ),
            walls: self.walls.bind(
                &self.ctx,
                &[
                    &self.params,
                    &self.pos,
                    &self.vel,
                    &self.omega,
                    &self.material,
                    &self.pairs,
                    &self.wall_buf,
                    &self.wall_spring,
                    &self.wall_force,
                    &self.force,
                    &self.torque,
                    &self.pos_lo,
                    &self.vel_half,
                    &self.omega_half,
                ],
            ),
            integrate: self.integrate.bind(
                &self.ctx,
                &[
                    &self.params,
                    &self.force,
                    &self.torque,
                    &self.pos,
                    &self.vel,
                    &self.vel_half,
                    &self.omega,
                    &self.omega_half,
                    &self.pos_lo,
                    &self.vel_half_lo,
                ],
            ),
            displacement: self.neighbors_bind(self.current, 1 - self.current),
        }
    }

    /// Advances one step, then reads back the largest displacement to decide the next rebuild.
    pub fn integrate(&mut self) -> Result<(), GpuError> {
        if self.cd.is_some() {
            self.cd_end();
            return Ok(());
        }
        let binds = self.binds.as_ref().expect("made by the first rebuild");
        let mut enc = self.encoder();
        enc.clear_buffer(&self.flags, 0, None);
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            self.integrate.dispatch(&mut pass, "integrate", &binds.integrate, self.n, WORKGROUP);
            self.neighbors.dispatch(&mut pass, "max_displacement", &binds.displacement, self.n, WORKGROUP);
        }
        self.submit(enc);
        self.step += 1;
        let bytes = self.read_via(&self.flags_staging, &self.flags, 0, 4)?;
        let moved = f32::from_bits(u32::from_le_bytes(bytes[..4].try_into().expect("4 bytes"))) as f64;
        self.displacement = moved;
        self.need_rebuild = moved + self.model.wall_displacement(self.time() - self.time_at_build) > 0.5 * self.model.skin;
        Ok(())
    }

    /// New wall positions and velocities (same walls, same order), from the next step on.
    pub fn set_walls(&mut self, walls: Vec<crate::boundary::Wall<D>>) {
        self.ctx.queue.write_buffer(&self.wall_buf, 0, bytemuck::cast_slice(&gpu_walls(&walls)));
        self.model.walls = walls;
        self.need_rebuild = true;
    }

    /// A new neighbour skin (m): the cell grid is sized again (its buffers grow if it needs more
    /// cells) and the next step rebuilds the list.
    pub fn set_skin(&mut self, skin: f64) {
        self.model.skin = skin;
        self.grid = Hierarchy::new(&self.model.domain, &self.statics.radius, skin);
        let n_cells = self.grid.n_cells() as u64;
        if (n_cells + 1) * 4 > self.cell_start.size() {
            let make = |label: &str, bytes: u64| storage_buffer(&self.ctx.device, label, bytes);
            self.cell_count = make("cell_count", n_cells * 4);
            self.cell_start = make("cell_start", (n_cells + 1) * 4);
            self.cell_scan = self.make_scan(&self.cell_start, n_cells as u32 + 1);
        }
        self.write_params();
        self.need_rebuild = true;
    }

    /// Makes the next [`Self::compute_forces`] rebuild the list (for benchmarks and tests).
    pub fn request_rebuild(&mut self) {
        self.need_rebuild = true;
    }

    /// Rebuilds the list now and waits for it (for benchmarks).
    pub fn rebuild_list(&mut self) -> Result<(), GpuError> {
        self.write_params();
        self.rebuild()?;
        self.sync()
    }

    /// Waits for the queue with a 4-byte readback: what the rebuild decision costs per step.
    pub fn sync(&self) -> Result<(), GpuError> {
        self.read_via(&self.flags_staging, &self.flags, 0, 4).map(|_| ())
    }

    pub fn step(&mut self) -> Result<(), GpuError> {
        self.compute_forces()?;
        self.integrate()
    }

    /// The series quantities at the current step (after [`Self::compute_forces`]).
    pub fn observe(&mut self) -> Result<Observation<D>, GpuError> {
        let l = &self.lists[self.current];
        let bind = self.reduce.bind(
            &self.ctx,
            &[
                &self.params,
                &self.pos,
                &self.vel,
                &self.vel_half,
                &self.omega,
                &self.omega_half,
                &self.force,
                &self.torque,
                &self.material,
                &self.pairs,
                &l.row_start,
                &l.partner,
                &l.spring,
                &self.wall_buf,
                &self.wall_spring,
                &self.wall_force,
                &self.scratch,
                &self.partials,
                &self.pos_lo,
            ],
        );
        let blocks = self.n.div_ceil(BLOCK);
        let mut enc = self.encoder();
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            self.reduce.dispatch(&mut pass, "per_particle", &bind, self.n, WORKGROUP);
            self.reduce.dispatch(&mut pass, "sum_blocks", &bind, blocks * BLOCK, BLOCK);
        }
        self.submit(enc);
        let c = self.columns as usize;
        let bytes = self.read(&self.partials, 0, (blocks as usize * c * 4) as u64)?;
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
        let wall_force = (0..self.n_walls as usize)
            .map(|w| {
                let mut f = D::zero();
                for a in 0..D::DIM {
                    f[a] = sums[5 + 3 * w + a];
                }
                f
            })
            .collect();
        Ok(Observation {
            step: self.step,
            time: self.time(),
            n_particles: self.n as usize,
            n_contacts: sums[3].round() as usize,
            ke_trans: sums[0],
            ke_rot: sums[1],
            elastic_energy: sums[2],
            max_overlap_ratio: sums[4],
            wall_force,
            cd: None,
        })
        .and_then(|o| match &self.cd {
            // Rigid contacts: touching means carrying a force; they store no energy.
            Some(cd) => Ok(Observation { n_contacts: self.contacts()?.len(), elastic_energy: 0.0, cd: Some(cd.totals), ..o }),
            None => Ok(o),
        })
    }

    /// The particle state (f32 on the GPU, positions and U(t+δt/2) as compensated pairs, widened to
    /// f64), with the forces of the last evaluation.
    pub fn snapshot(&self) -> Result<Particles<D>, GpuError> {
        let n = self.n as usize;
        let mut p = self.statics.clone();
        let pos = self.read_f32x4(&self.pos, n)?;
        let pos_lo = self.read_f32x4(&self.pos_lo, n)?;
        let vel = self.read_f32x4(&self.vel, n)?;
        let vel_half = self.read_f32x4(&self.vel_half, n)?;
        let vel_half_lo = self.read_f32x4(&self.vel_half_lo, n)?;
        let omega = self.read_f32x4(&self.omega, n)?;
        let omega_half = self.read_f32x4(&self.omega_half, n)?;
        let force = self.read_f32x4(&self.force, n)?;
        let torque = self.read_f32x4(&self.torque, n)?;
        for i in 0..n {
            p.position[i] = widen4::<D>(&pos[i], &pos_lo[i]);
            p.velocity[i] = from4::<D>(&vel[i]);
            p.velocity_half[i] = widen4::<D>(&vel_half[i], &vel_half_lo[i]);
            p.angular_velocity[i] = ang_from4::<D>(&omega[i]);
            p.angular_velocity_half[i] = ang_from4::<D>(&omega_half[i]);
            p.force[i] = from4::<D>(&force[i]);
            p.torque[i] = ang_from4::<D>(&torque[i]);
        }
        Ok(p)
    }

    /// The current neighbour list with its springs, and per slot the force and f_n.
    pub fn list(&self) -> Result<(NeighborList<D>, Vec<D::Vector>, Vec<f64>), GpuError> {
        let n = self.n as usize;
        let l = &self.lists[self.current];
        let row_start = self.read_u32(&l.row_start, n + 1)?;
        let slots = row_start[n] as usize;
        let partner = self.read_u32(&l.partner, slots)?;
        let spring = if self.variant.friction {
            self.read_f32x4(&l.spring, slots)?.iter().map(from4::<D>).collect()
        } else {
            vec![]
        };
        let forces = self.read_f32x4(&l.slot_force, slots)?;
        let normal_force = forces.iter().map(|v| v[3] as f64).collect();
        Ok((NeighborList { row_start, partner, spring }, forces.iter().map(from4::<D>).collect(), normal_force))
    }

    /// Per wall slot: (ξ_t, force on the particle, f_n).
    fn wall_slots(&self) -> Result<(Vec<D::Vector>, Vec<D::Vector>, Vec<f64>), GpuError> {
        let slots = (self.n * self.n_walls) as usize;
        let spring = if self.variant.friction && slots > 0 {
            self.read_f32x4(&self.wall_spring, slots)?.iter().map(from4::<D>).collect()
        } else {
            vec![]
        };
        let wf = if slots > 0 { self.read_f32x4(&self.wall_force, slots)? } else { vec![] };
        Ok((spring, wf.iter().map(from4::<D>).collect(), wf.iter().map(|v| v[3] as f64).collect()))
    }

    pub fn profiler(&self) -> Option<&crate::gpu::profiler::Profiler> {
        self.ctx.profiler.as_deref()
    }

    pub fn context(&self) -> &GpuContext {
        &self.ctx
    }

    pub fn history(&self) -> Result<History<D>, GpuError> {
        let (list, _, _) = self.list()?;
        let (wall_spring, _, _) = self.wall_slots()?;
        let cd_floor = self.cd.as_ref().map_or(0.0, |cd| cd.floor);
        Ok(History { cd_floor, ..History::from_parts(&list, &wall_spring, self.n_walls as usize) })
    }

    /// The list with the force of every slot and wall slot, for measurements.
    pub fn contact_state(&self) -> Result<ContactState<D>, GpuError> {
        let (list, slot_force, _) = self.list()?;
        let (_, wall_force, _) = self.wall_slots()?;
        Ok(ContactState { list, slot_force, wall_force })
    }

    pub fn contacts(&self) -> Result<Vec<Contact>, GpuError> {
        let (list, _, normal_force) = self.list()?;
        let (_, _, wall_normal) = self.wall_slots()?;
        Ok(crate::cpu::contacts(&self.statics.id, &list, &normal_force, &wall_normal, self.n_walls as usize))
    }
}
