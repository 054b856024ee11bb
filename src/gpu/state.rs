//! The GPU's state as named buffers, each field named as the WGSL variable that binds it (the
//! kernels' bind groups are made by these names): the particles, the scene's tables, the cell
//! grid, the two neighbour lists; with the upload from host state, the readbacks and the memory
//! estimate.

use super::context::{GpuContext, GpuError};
use super::kernels::Variant;
use super::layout;
use crate::boundary::WallSlots;
use crate::history::History;
use crate::math::Dim;
use crate::model::Model;
use crate::neighbor::list::NeighborList;
use crate::order::Order;
use crate::state::Particles;
use wgpu::util::DeviceExt;
use wgpu::{Buffer, BufferUsages};

pub const STORAGE: BufferUsages = BufferUsages::STORAGE.union(BufferUsages::COPY_SRC).union(BufferUsages::COPY_DST);
/// Elements per block of the scan and of the reduction. keep in sync with BLOCK in shaders/
pub const BLOCK: u32 = 256;

/// A struct of buffers whose field names are the WGSL names that bind them, and the lookup by name.
macro_rules! named_buffers {
    ($(#[$m:meta])* pub struct $name:ident { $($(#[$fm:meta])* $field:ident,)* }) => {
        $(#[$m])*
        pub struct $name {
            $($(#[$fm])* pub $field: Buffer,)*
        }
        impl $name {
            /// Bytes allocated.
            pub fn bytes(&self) -> u64 {
                0 $(+ self.$field.size())*
            }
            /// The buffer bound as `name` in the WGSL.
            pub fn get(&self, name: &str) -> Option<&Buffer> {
                match name {
                    $(stringify!($field) => Some(&self.$field),)*
                    _ => None,
                }
            }
        }
    };
}
pub(crate) use named_buffers;

named_buffers! {
    /// Per particle (vec4 of f32 unless said), the scene's tables and the step's scratch.
    pub struct Buffers {
        /// Step parameters (uniform).
        params,
        /// xyz, radius; with `pos_lo`, what xyz could not hold: a compensated sum.
        pos,
        pos_lo,
        /// U(t) estimate, 1/m.
        vel,
        /// U(t + δt/2), compensated like the positions.
        vel_half,
        vel_half_lo,
        /// ω(t) estimate, 1/I.
        omega,
        omega_half,
        force,
        torque,
        /// u32 per particle.
        material,
        /// The pair table (`layout::PairParams`).
        pairs,
        /// `layout::Wall` per wall (one at least).
        walls,
        /// Positions at the last list build.
        pos_ref,
        /// u32 per particle: its cell; per cell: count, start (n_cells + 1); particles by cell.
        cell_of,
        cell_count,
        cell_start,
        cell_particles,
        /// Two u32 per particle during a rebuild: its row's count, then fill cursor.
        cursor,
        /// u32 per particle: the input index of each slot, now and before the last move into
        /// cell order; the slot of each input index (`src/order.rs`).
        index,
        old_index,
        slot_of,
        /// Per wall slot (`src/boundary/wall_slots.rs`): ξ_t, and the force on the particle with
        /// f_n (scratch for the springs' move at a list build).
        wall_spring,
        wall_force,
        /// u32 per particle: the walls it can reach until the next list build (bit w), now and
        /// at the last build (by the slots then); n + 1: the rows of its wall slots, likewise.
        wall_reach,
        old_wall_reach,
        wall_start,
        old_wall_start,
        /// Per slot of the current list: the force on the row's particle (xyz) and f_n (w); with
        /// springs, in the idle list's spring buffer instead (16 bytes here).
        slot_force,
        /// The rebuild check's largest displacement (f32 bits) and CD's flags.
        flags,
        /// Per block of 256 particles, the reduction's column sums (f32).
        partials,
    }
}

named_buffers! {
    /// One neighbour list in CSR form (the current one, or the one it was rebuilt from, bound
    /// as `old_*`).
    pub struct List {
        /// u32, n + 1.
        row_start,
        /// u32 per slot.
        partner,
        /// Per slot: ξ_t (MD) or the contact force (CD's warm start), then with rolling
        /// resistance the rolling spring M^k (`Variant::history_vectors`); 16 bytes when unused.
        spring,
    }
}

/// Whether the GPU keeps `model`'s neighbour list as a half list (each pair in the row of its
/// lower input index: MD) or full (contact dynamics, whose Jacobi sweep solves each contact from
/// both rows).
pub fn half_list<D: Dim>(model: &Model<D>) -> bool {
    model.cd().is_none()
}

/// Per slot (or wall slot): a vector (ξ_t or the force), the force on the row's particle, f_n.
pub type SlotReadback<D> = (Vec<<D as Dim>::Vector>, Vec<<D as Dim>::Vector>, Vec<f64>);
/// A list with its springs, and per slot the force on the row's particle and f_n.
pub type ListReadback<D> = (NeighborList<D>, Vec<<D as Dim>::Vector>, Vec<f64>);
/// A list with its springs, and per slot the stored slot it comes from and whether it is that
/// slot's mirror.
pub type SpringReadback<D> = (NeighborList<D>, Vec<(u32, bool)>);
/// The force and torque on every particle.
pub type Forces<D> = (Vec<<D as Dim>::Vector>, Vec<<D as Dim>::AngVector>);

pub fn vec4<D: Dim>(v: D::Vector, w: f64) -> [f32; 4] {
    let x = D::to_xyz(v);
    [x[0] as f32, x[1] as f32, x[2] as f32, w as f32]
}
pub fn ang4<D: Dim>(v: D::AngVector, w: f64) -> [f32; 4] {
    let x = D::ang_to_xyz(v);
    [x[0] as f32, x[1] as f32, x[2] as f32, w as f32]
}
pub fn from4<D: Dim>(v: &[f32; 4]) -> D::Vector {
    let mut r = D::zero();
    for a in 0..D::DIM {
        r[a] = v[a] as f64;
    }
    r
}
/// A vector as a compensated f32 pair (hi, lo), hi + lo = v to some 2⁻⁴⁸ (`Compensated` in
/// `shaders/shared/common.wgsl`).
pub fn split4<D: Dim>(v: D::Vector, w: f64) -> ([f32; 4], [f32; 4]) {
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
pub fn storage_buffer(device: &wgpu::Device, label: &str, bytes: u64) -> Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: bytes.max(16).next_multiple_of(16),
        usage: STORAGE,
        mapped_at_creation: false,
    })
}

/// A buffer holding `contents` (zero-padded to 16 bytes at least).
pub fn init_buffer(device: &wgpu::Device, label: &str, contents: &[u8], usage: BufferUsages) -> Buffer {
    let mut padded = contents.to_vec();
    padded.resize(contents.len().max(16).next_multiple_of(4), 0);
    device.create_buffer_init(&wgpu::util::BufferInitDescriptor { label: Some(label), contents: &padded, usage })
}

/// A zeroed storage buffer of `bytes` (at least those of `contents`) that starts with `contents`.
pub fn with_room(ctx: &GpuContext, label: &str, bytes: u64, contents: &[u8]) -> Buffer {
    let buf = storage_buffer(&ctx.device, label, bytes.max(contents.len() as u64));
    if !contents.is_empty() {
        ctx.queue.write_buffer(&buf, 0, contents);
    }
    buf
}

/// The walls each particle can reach as the shaders hold them: every wall as all its bits (none
/// with more than 32 walls, where `wall_slot_of` reads no bits).
pub fn gpu_reach(walls: &WallSlots, n: usize, n_walls: usize) -> Vec<u32> {
    if walls.reach.is_empty() {
        return vec![if n_walls <= 32 { ((1u64 << n_walls) - 1) as u32 } else { 0 }; n];
    }
    walls.reach.clone()
}

/// The walls as the shaders read them (at least one element: a binding is never empty).
pub fn gpu_walls<D: Dim>(walls: &[crate::boundary::Wall<D>]) -> Vec<layout::Wall> {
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

/// Columns of the reduction: kinetic (2), elastic energy, contacts, largest overlap ratio, then
/// three per wall. keep in sync with shaders/reduce.wgsl
pub fn columns(n_walls: usize) -> u32 {
    5 + 3 * n_walls as u32
}

/// Slots a list gets room for when it needs `slots`: an eighth more, so that a packing that
/// densifies does not regrow it at every rebuild; a multiple of 4, so that the partners' buffer
/// holds exactly that many.
pub fn capacity_for(slots: u64) -> u64 {
    (slots + slots / 8 + 64).next_multiple_of(4)
}

/// Bytes of a spring buffer of `capacity` slots (16 when the variant keeps no springs).
pub fn spring_bytes(variant: Variant, capacity: u64) -> u64 {
    if variant.friction { capacity * 16 * variant.history_vectors() } else { 16 }
}

/// The bit of a spring's w that marks a bonded slot (`BOND_BIT` in shaders/shared/common.wgsl;
/// the rest of w is the row's particle).
pub const BOND_BIT: u32 = 0x8000_0000;

/// The history vectors of slots with springs `spring`, rolling springs `rolling` and bonds
/// `bond` (empty: zero, none) as the GPU holds them: ξ_t (w: [`BOND_BIT`] where bonded), then
/// with `rolls` M^k.
pub fn history_vectors<D: Dim>(spring: &[D::Vector], rolling: &[D::AngVector], bond: &[bool], rolls: bool) -> Vec<[f32; 4]> {
    let mut out = Vec::with_capacity(spring.len() * if rolls { 2 } else { 1 });
    for (k, &s) in spring.iter().enumerate() {
        let bonded = bond.get(k) == Some(&true);
        let mut h = vec4::<D>(s, 0.0);
        h[3] = f32::from_bits(if bonded { BOND_BIT } else { 0 });
        out.push(h);
        if rolls {
            out.push(ang4::<D>(rolling.get(k).copied().unwrap_or_default(), 0.0));
        }
    }
    out
}

/// [`history_vectors`] read back: (ξ_t, M^k, bond) per slot (M^k empty unless `rolls`, the
/// bonds unless `bonds`).
pub fn split_history<D: Dim>(raw: &[[f32; 4]], rolls: bool, bonds: bool) -> (Vec<D::Vector>, Vec<D::AngVector>, Vec<bool>) {
    let stride = if rolls { 2 } else { 1 };
    let spring = raw.iter().step_by(stride).map(from4::<D>).collect();
    let rolling = if rolls { raw.iter().skip(1).step_by(2).map(ang_from4::<D>).collect() } else { vec![] };
    let bond = if bonds { raw.iter().step_by(stride).map(|h| h[3].to_bits() & BOND_BIT != 0).collect() } else { vec![] };
    (spring, rolling, bond)
}

/// GPU bytes a scene of `n` particles on `n_cells` cells whose list needs `slots` slots and
/// whose walls `wall_slots` ([`WallSlots::len`]) takes: (total, largest single buffer), the
/// buffers of [`Buffers::upload`] and its lists once both have been built for `slots`. Contact dynamics adds its Jacobi buffers (the velocities before
/// and without the impulses, the relaxation weights, the statistics, the next iterate per slot
/// and wall slot, and with momentum the previous one too).
pub fn memory_estimate<D: Dim>(model: &Model<D>, n: usize, n_cells: usize, slots: usize, wall_slots: usize) -> (u64, u64) {
    let (n, nw, cells) = (n as u64, model.walls.len() as u64, n_cells as u64);
    let capacity = capacity_for(slots as u64);
    let wall_capacity = capacity_for(wall_slots as u64);
    let spring = if model.keeps_history() { 16 * Variant::of(model).history_vectors() } else { 0 };
    let blocks = n.div_ceil(BLOCK as u64);
    // Ten vec4 (pos, pos_lo, vel, vel_half, vel_half_lo, omega, omega_half, force, torque,
    // pos_ref), twelve u32 (material, cell_of, cell_particles, two cursors, index, old_index,
    // slot_of, the walls in reach and their slots' rows, now and at the last build).
    let per_particle = 10 * 16 + 12 * 4;
    // The wall slots: force (with rolling resistance, room for the carry's springs), and
    // spring (16 bytes when none).
    let walls = 2 * 4 + wall_capacity * spring.max(16) + if spring > 0 { wall_capacity * spring } else { 16 };
    // Two lists (row_start, partner, spring) and one slot force, the current list's: with
    // springs, in the idle list's spring buffer; a half list holds each pair once, and its lower
    // rows live in the idle list's rows and partners.
    let capacity = if half_list(model) { capacity_for(slots as u64 / 2) } else { capacity };
    let slot_force = if spring > 0 { 0 } else { capacity * 16 };
    let lists = 2 * ((n + 1) * 4 + capacity * (4 + spring)) + slot_force;
    let mut total = n * per_particle + walls + lists + (2 * cells + 1) * 4 + blocks * columns(model.walls.len()) as u64 * 4;
    if let Some(cd) = model.cd() {
        let iterates = if cd.acceleration == crate::cd::Acceleration::None { 1 } else { 2 };
        total += n * (4 * 16 + 4 + 16 + iterates * nw * 16) + iterates * capacity * 16 + blocks * 16;
    }
    let largest = [n * 16, wall_capacity * 16, capacity * 16].into_iter().max().unwrap_or(0);
    (total, largest)
}

impl List {
    /// A list holding `list` (its springs as given, when the scene keeps them) in room for its
    /// slots.
    fn upload<D: Dim>(ctx: &GpuContext, list: &NeighborList<D>, variant: Variant) -> Self {
        // At least 4, so that the partners' 16 bytes at least are all slots the springs have.
        let capacity = (list.partner.len() as u64).max(1).next_multiple_of(4);
        let dev = &ctx.device;
        let with = |label: &str, bytes: u64, contents: &[u8]| with_room(ctx, label, bytes, contents);
        let spring = history_vectors::<D>(&list.spring, &list.rolling, &list.bond, variant.rolling);
        List {
            row_start: init_buffer(dev, "row_start", bytemuck::cast_slice(&list.row_start), STORAGE),
            partner: with("partner", capacity * 4, bytemuck::cast_slice(&list.partner)),
            spring: with("spring", spring_bytes(variant, capacity), bytemuck::cast_slice(&spring)),
        }
    }

    /// Slots this list has room for (a multiple of 4, so that the partners' buffer holds exactly
    /// that many).
    pub fn capacity(&self) -> u64 {
        self.partner.size() / 4
    }

    /// Room for [`capacity_for`] `slots` (its contents are lost: it is about to be filled).
    pub fn grow(&mut self, device: &wgpu::Device, slots: u64, variant: Variant) {
        let capacity = capacity_for(slots);
        self.partner = storage_buffer(device, "partner", capacity * 4);
        if variant.friction {
            self.spring = storage_buffer(device, "spring", spring_bytes(variant, capacity));
        }
    }

    /// The list with its springs in input order (a half list made full), and where each slot is
    /// stored.
    pub fn read_springs<D: Dim>(&self, ctx: &GpuContext, order: &Order, variant: Variant) -> Result<SpringReadback<D>, GpuError> {
        let n = order.index.len();
        let row_start = read_u32(ctx, &self.row_start, n + 1)?;
        let slots = row_start[n] as usize;
        let partner = read_u32(ctx, &self.partner, slots)?;
        let (spring, rolling, bond) = if variant.friction {
            split_history::<D>(&read_f32x4(ctx, &self.spring, slots * variant.history_vectors() as usize)?, variant.rolling, variant.bonds)
        } else {
            (vec![], vec![], vec![])
        };
        let (list, moved) = order.export_list(&NeighborList { row_start, partner, spring, rolling, bond });
        if !variant.half {
            return Ok((list, moved.into_iter().map(|k| (k, false)).collect()));
        }
        let (full, from) = NeighborList::from_half(&list);
        Ok((full, from.into_iter().map(|(k, mirror)| (moved[k as usize], mirror)).collect()))
    }

    /// The list with its springs, and per slot the force on the row's particle and f_n (from
    /// `slot_force`, written by the last force evaluation), in input order.
    pub fn read<D: Dim>(&self, ctx: &GpuContext, slot_force: &Buffer, order: &Order, variant: Variant) -> Result<ListReadback<D>, GpuError> {
        let (list, from) = self.read_springs(ctx, order, variant)?;
        let stride = variant.history_vectors() as usize;
        let stored = read_f32x4(ctx, slot_force, from.iter().map(|&(k, _)| k as usize + 1).max().unwrap_or(0) * stride)?;
        let at = |k: u32| &stored[k as usize * stride];
        let force = from.iter().map(|&(k, mirror)| if mirror { -from4::<D>(at(k)) } else { from4::<D>(at(k)) }).collect();
        let normal_force = from.iter().map(|&(k, _)| at(k)[3] as f64).collect();
        Ok((list, force, normal_force))
    }
}

impl Buffers {
    /// The state of `p` (springs from `history`) on the device, and the two lists: an empty one,
    /// which the first rebuild sizes, and the history's, which it reads as old.
    /// `walls` are the wall slots to start with (as both now and old).
    pub fn upload<D: Dim>(ctx: &GpuContext, model: &Model<D>, p: &Particles<D>, history: &History<D>, n_cells: u64, walls: &WallSlots) -> (Self, [List; 2]) {
        let (n, nw) = (p.len(), model.walls.len());
        let variant = Variant::of(model);
        let (friction, stride) = (variant.friction, variant.history_vectors() as usize);
        let dev = &ctx.device;
        let init = |label: &str, contents: &[u8]| init_buffer(dev, label, contents, STORAGE);
        let zeros = |label: &str, bytes: u64| storage_buffer(dev, label, bytes);
        let (pos, pos_lo): (Vec<[f32; 4]>, Vec<[f32; 4]>) = (0..n).map(|i| split4::<D>(p.position[i], p.radius[i])).unzip();
        let vel: Vec<[f32; 4]> = (0..n).map(|i| vec4::<D>(p.velocity[i], p.inv_mass[i])).collect();
        let (vel_half, vel_half_lo): (Vec<[f32; 4]>, Vec<[f32; 4]>) = (0..n).map(|i| split4::<D>(p.velocity_half[i], 0.0)).unzip();
        let omega: Vec<[f32; 4]> = (0..n).map(|i| ang4::<D>(p.angular_velocity[i], p.inv_inertia[i])).collect();
        let omega_half: Vec<[f32; 4]> = (0..n).map(|i| ang4::<D>(p.angular_velocity_half[i], 0.0)).collect();
        let force: Vec<[f32; 4]> = (0..n).map(|i| vec4::<D>(p.force[i], 0.0)).collect();
        let torque: Vec<[f32; 4]> = (0..n).map(|i| ang4::<D>(p.torque[i], 0.0)).collect();
        let pairs: Vec<layout::PairParams> = model.pairs.entries.iter().map(layout::PairParams::from).collect();
        // Each wall slot's history vectors, as one element of the carry.
        let mut dense = vec![[[0f32; 4]; 2]; if friction { n * nw } else { 0 }];
        if friction {
            let rolling = |k: usize| history.wall_rolling.get(k).copied().unwrap_or_default();
            for (k, (&[i, w], &s)) in history.wall_pairs.iter().zip(&history.wall_spring).enumerate() {
                dense[i as usize * nw + w as usize] = [vec4::<D>(s, 0.0), ang4::<D>(rolling(k), 0.0)];
            }
        }
        // Stored in input order until the first list build.
        let identity: Vec<u32> = (0..n as u32).collect();
        let wall_spring: Vec<[f32; 4]> = walls.carry(&WallSlots::every_wall(n, nw), &dense, &identity).iter().flat_map(|h| h[..stride].to_vec()).collect();
        let wall_capacity = capacity_for(walls.len() as u64);
        let reach = gpu_reach(walls, n, nw);
        let columns = columns(nw) as u64;
        let blocks = (n as u32).div_ceil(BLOCK) as u64;
        // The history's pairs (input order until the first build), only those of the lower index's
        // row for a half list.
        let kept: Vec<usize> = (0..history.pairs.len()).filter(|&k| !half_list(model) || history.pairs[k][0] < history.pairs[k][1]).collect();
        let kept_pairs: Vec<[u32; 2]> = kept.iter().map(|&k| history.pairs[k]).collect();
        let spring = if history.pair_spring.is_empty() { vec![] } else { kept.iter().map(|&k| history.pair_spring[k]).collect() };
        let rolling = if history.pair_rolling.is_empty() { vec![] } else { kept.iter().map(|&k| history.pair_rolling[k]).collect() };
        let bond = if history.pair_bond.is_empty() { vec![] } else { kept.iter().map(|&k| history.pair_bond[k]).collect() };
        let old = NeighborList::<D>::from_sorted_pairs(n, &kept_pairs, spring, rolling, bond);
        let lists = [List::upload(ctx, &NeighborList::<D>::empty(n), variant), List::upload(ctx, &old, variant)];
        let buffers = Buffers {
            params: init_buffer(dev, "params", bytemuck::cast_slice(&[layout::Params::default()]), BufferUsages::UNIFORM | BufferUsages::COPY_DST),
            pos: init("pos", bytemuck::cast_slice(&pos)),
            pos_lo: init("pos_lo", bytemuck::cast_slice(&pos_lo)),
            vel: init("vel", bytemuck::cast_slice(&vel)),
            vel_half: init("vel_half", bytemuck::cast_slice(&vel_half)),
            vel_half_lo: init("vel_half_lo", bytemuck::cast_slice(&vel_half_lo)),
            omega: init("omega", bytemuck::cast_slice(&omega)),
            omega_half: init("omega_half", bytemuck::cast_slice(&omega_half)),
            force: init("force", bytemuck::cast_slice(&force)),
            torque: init("torque", bytemuck::cast_slice(&torque)),
            material: init("material", bytemuck::cast_slice(&p.material)),
            pairs: init("pairs", bytemuck::cast_slice(&pairs)),
            walls: init("walls", bytemuck::cast_slice(&gpu_walls(&model.walls))),
            pos_ref: zeros("pos_ref", n as u64 * 16),
            cell_of: zeros("cell_of", n as u64 * 4),
            cell_count: zeros("cell_count", n_cells * 4),
            cell_start: zeros("cell_start", (n_cells + 1) * 4),
            cell_particles: zeros("cell_particles", n as u64 * 4),
            cursor: zeros("cursor", n as u64 * 8),
            index: init("index", bytemuck::cast_slice(&identity)),
            old_index: init("old_index", bytemuck::cast_slice(&identity)),
            slot_of: init("slot_of", bytemuck::cast_slice(&identity)),
            wall_spring: with_room(ctx, "wall_spring", spring_bytes(variant, wall_capacity), bytemuck::cast_slice(&wall_spring)),
            wall_force: zeros("wall_force", wall_capacity * 16 * stride as u64),
            wall_reach: init("wall_reach", bytemuck::cast_slice(&reach)),
            old_wall_reach: init("old_wall_reach", bytemuck::cast_slice(&reach)),
            wall_start: init("wall_start", bytemuck::cast_slice(&walls.start)),
            old_wall_start: init("old_wall_start", bytemuck::cast_slice(&walls.start)),
            slot_force: zeros("slot_force", 16),
            flags: zeros("flags", 16),
            partials: zeros("partials", blocks * columns * 4),
        };
        (buffers, lists)
    }

    /// Where each particle is stored.
    pub fn order(&self, ctx: &GpuContext, n: usize) -> Result<Order, GpuError> {
        Ok(Order::from_index(read_u32(ctx, &self.index, n)?))
    }

    /// The particle state in input order (f32 on the GPU, positions and U(t+δt/2) as
    /// compensated pairs, widened to f64) over the static data of `statics` (input order).
    pub fn particles<D: Dim>(&self, ctx: &GpuContext, statics: &Particles<D>) -> Result<Particles<D>, GpuError> {
        let n = statics.len();
        let order = self.order(ctx, n)?;
        let mut p = statics.clone();
        let read = |b: &Buffer| -> Result<Vec<[f32; 4]>, GpuError> { Ok(order.export(&read_f32x4(ctx, b, n)?)) };
        let (pos, pos_lo, vel) = (read(&self.pos)?, read(&self.pos_lo)?, read(&self.vel)?);
        let (vel_half, vel_half_lo) = (read(&self.vel_half)?, read(&self.vel_half_lo)?);
        let (omega, omega_half) = (read(&self.omega)?, read(&self.omega_half)?);
        let (force, torque) = (read(&self.force)?, read(&self.torque)?);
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

    /// The force and torque on each of the `n` particles, in input order.
    pub fn forces<D: Dim>(&self, ctx: &GpuContext, n: usize) -> Result<Forces<D>, GpuError> {
        let order = self.order(ctx, n)?;
        let (force, torque) = (read_f32x4(ctx, &self.force, n)?, read_f32x4(ctx, &self.torque, n)?);
        Ok((order.export(&force).iter().map(from4::<D>).collect(), order.export(&torque).iter().map(ang_from4::<D>).collect()))
    }

    /// The wall slots the device holds (`every_wall`: contact dynamics, or more walls than bits).
    pub fn wall_layout(&self, ctx: &GpuContext, n: usize, n_walls: usize, every_wall: bool) -> Result<WallSlots, GpuError> {
        Ok(if every_wall { WallSlots::every_wall(n, n_walls) } else { WallSlots::from_reach(read_u32(ctx, &self.wall_reach, n)?, n_walls) })
    }

    /// Per particle and wall in input order (zero out of reach): (ξ_t, force on the particle, f_n)
    /// and the rolling springs (empty unless the variant rolls).
    pub fn wall_slots<D: Dim>(&self, ctx: &GpuContext, order: &Order, layout: &WallSlots, n_walls: usize, variant: Variant) -> Result<(SlotReadback<D>, Vec<D::AngVector>), GpuError> {
        let slots = layout.len();
        // A slot's one or two vectors (the rest zero), per particle and wall.
        let read = |b: &Buffer, stride: usize| -> Result<Vec<[[f32; 4]; 2]>, GpuError> {
            let raw = if slots > 0 { read_f32x4(ctx, b, slots * stride)? } else { vec![] };
            let per_slot: Vec<[[f32; 4]; 2]> = raw.chunks_exact(stride).map(|h| [h[0], h.get(1).copied().unwrap_or_default()]).collect();
            Ok(order.export_rows(&layout.dense(&per_slot), n_walls))
        };
        let (spring, rolling) = if variant.friction {
            let h = read(&self.wall_spring, variant.history_vectors() as usize)?;
            (h.iter().map(|v| from4::<D>(&v[0])).collect(), if variant.rolling { h.iter().map(|v| ang_from4::<D>(&v[1])).collect() } else { vec![] })
        } else {
            (vec![], vec![])
        };
        let wf: Vec<[f32; 4]> = read(&self.wall_force, 1)?.iter().map(|v| v[0]).collect();
        Ok(((spring, wf.iter().map(from4::<D>).collect(), wf.iter().map(|v| v[3] as f64).collect()), rolling))
    }
}

impl From<&crate::material::PairParams> for layout::PairParams {
    fn from(q: &crate::material::PairParams) -> Self {
        layout::PairParams {
            normal_stiffness: q.normal_stiffness as f32,
            tangential_stiffness: q.tangential_stiffness as f32,
            friction: q.friction as f32,
            damping_ratio: q.damping_ratio as f32,
            damping_coefficient: q.damping_coefficient as f32,
            tangential_damping_ratio: q.tangential_damping_ratio as f32,
            restitution: q.restitution.unwrap_or(0.0) as f32,
            adhesion: q.adhesion as f32,
            rolling_friction: q.rolling_friction as f32,
            rolling_damping: q.rolling_damping as f32,
            bond_tensile_strength: q.bond_tensile_strength as f32,
            bond_shear_strength: q.bond_shear_strength as f32,
        }
    }
}

/// Copies `size` bytes of `buffer` from `offset` back to the host (waits for the GPU).
pub fn read(ctx: &GpuContext, buffer: &Buffer, offset: u64, size: u64) -> Result<Vec<u8>, GpuError> {
    let size = size.next_multiple_of(4).max(4);
    let staging = ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("staging"),
        size,
        usage: BufferUsages::MAP_READ | BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    read_via(ctx, &staging, buffer, offset, size)
}

/// [`read`] through a given staging buffer of at least `size` bytes.
pub fn read_via(ctx: &GpuContext, staging: &Buffer, buffer: &Buffer, offset: u64, size: u64) -> Result<Vec<u8>, GpuError> {
    let mut enc = ctx.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
    enc.copy_buffer_to_buffer(buffer, offset, staging, 0, size);
    ctx.queue.submit([enc.finish()]);
    let (tx, rx) = std::sync::mpsc::channel();
    staging.map_async(wgpu::MapMode::Read, ..size, move |r| {
        let _ = tx.send(r);
    });
    ctx.device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| GpuError::Runtime(e.to_string()))?;
    ctx.check()?;
    rx.recv().map_err(|e| GpuError::Runtime(e.to_string()))?.map_err(|e| GpuError::Runtime(e.to_string()))?;
    let data = staging.get_mapped_range(..size).map_err(|e| GpuError::Runtime(format!("{e:?}")))?.to_vec();
    staging.unmap();
    Ok(data)
}

pub fn read_f32x4(ctx: &GpuContext, buffer: &Buffer, count: usize) -> Result<Vec<[f32; 4]>, GpuError> {
    let bytes = read(ctx, buffer, 0, count as u64 * 16)?;
    Ok(bytemuck::cast_slice(&bytes[..count * 16]).to_vec())
}

/// The u32 at `index` of `buffer`.
pub fn read_u32_at(ctx: &GpuContext, buffer: &Buffer, index: u64) -> Result<u32, GpuError> {
    let bytes = read(ctx, buffer, index * 4, 4)?;
    Ok(u32::from_le_bytes(bytes[..4].try_into().expect("4 bytes")))
}

pub fn read_u32(ctx: &GpuContext, buffer: &Buffer, count: usize) -> Result<Vec<u32>, GpuError> {
    let bytes = read(ctx, buffer, 0, count as u64 * 4)?;
    Ok(bytemuck::cast_slice(&bytes[..count * 4]).to_vec())
}
