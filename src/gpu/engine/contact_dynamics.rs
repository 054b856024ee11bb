//! The contact dynamics step on the GPU: `shaders/cd_jacobi.wgsl` driven as
//! `src/cpu/cd_jacobi.rs` drives its CPU twin. The slot forces of the list (its
//! `spring` buffer, carried across rebuilds by pair) are the warm start; a second buffer of the
//! same size takes every other iterate (and, with momentum, a third the relaxed solutions x).
//! With bonds, each slot's force keeps its bond bit in every iterate; bonds form on the list's
//! forces before the solve and break on them after it.
//! Per convergence check, one block sum per 256 particles comes back.

use super::GpuEngine;
use crate::cd::{checks_at, Acceleration, CdParams, Convergence, Report, Totals};
use crate::gpu::context::GpuError;
use crate::gpu::kernels::{self, Kernel, Variant, WORKGROUP};
use crate::gpu::layout;
use crate::gpu::state::{self, named_buffers, storage_buffer, BLOCK};
use crate::math::Dim;
use wgpu::{BindGroup, Buffer};

named_buffers! {
    /// The Jacobi solve's own buffers, per particle unless said.
    pub struct CdBuffers {
        /// The solve's settings, `layout::CdInfo` (uniform).
        cd,
        /// U⁻ and ω⁻, the velocities before the impulses; U_free and ω_free, without them.
        vel_minus,
        omega_minus,
        vel_free,
        omega_free,
        /// Contacts per particle (u32), for the relaxation ω_α = 1/max(z_i, z_j).
        z,
        /// Per particle, the convergence statistics; per block of 256, their sums.
        stats,
        partials,
        /// The other iterate of the slot and wall slot forces (and rolling torques,
        /// `Variant::history_vectors`).
        slot_next,
        wall_next,
        /// With momentum: the relaxed solutions x of the last iteration (slots, wall slots);
        /// else 16 bytes, never read.
        previous,
        wall_previous,
    }
}

pub(super) struct CdState {
    kernel: Kernel,
    params: CdParams,
    buf: CdBuffers,
    /// Slots `slot_next` and `previous` have room for.
    capacity: u64,
    /// The convergence floor of the last check, N.
    pub(super) floor: f64,
    pub(super) totals: Totals,
}

impl CdState {
    pub(super) fn new<D: Dim>(e: &GpuEngine<D>, params: CdParams, floor: f64) -> Self {
        let n = e.n as u64;
        let zeros = |label: &str, bytes: u64| storage_buffer(&e.ctx.device, label, bytes);
        let variant = Variant { friction: e.model.friction, ..Variant::of(&e.model) };
        // A slot's vectors: the force, and with rolling resistance the rolling torque.
        let stride = variant.history_vectors();
        let wall_slots = n * e.n_walls as u64 * 16 * stride;
        let buf = CdBuffers {
            cd: e.ctx.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("cd info"),
                size: 16,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
            vel_minus: zeros("vel_minus", n * 16),
            omega_minus: zeros("omega_minus", n * 16),
            vel_free: zeros("vel_free", n * 16),
            omega_free: zeros("omega_free", n * 16),
            z: zeros("z", n * 4),
            stats: zeros("cd stats", n * 16),
            partials: zeros("cd partials", (n as u32).div_ceil(BLOCK) as u64 * 16),
            slot_next: zeros("slot_next", 16),
            wall_next: zeros("wall_next", wall_slots),
            previous: zeros("cd previous", 16),
            wall_previous: zeros(
                "cd wall previous",
                if params.acceleration == Acceleration::None { 16 } else { wall_slots },
            ),
        };
        Self {
            kernel: Kernel::new(&e.ctx, &kernels::cd_jacobi::SPEC, variant),
            buf,
            capacity: 0,
            floor,
            totals: Totals::default(),
            params,
        }
    }
}

impl CdState {
    pub(super) fn bytes(&self) -> u64 {
        self.buf.bytes()
    }

    /// The per-particle buffers the step has filled before its list build, which the move into
    /// cell order carries.
    pub(super) fn carried(&self) -> Vec<&Buffer> {
        let b = &self.buf;
        vec![&b.vel_minus, &b.omega_minus, &b.vel_free, &b.omega_free]
    }
}

impl<D: Dim> GpuEngine<D> {
    /// Bind group with forces read from (`list spring`, wall spring) and written to the other
    /// iterate, or (`reversed`) the other way round.
    fn cd_bind(&self, reversed: bool) -> BindGroup {
        let cd = self.cd.as_ref().expect("a CD engine");
        let l = &self.lists[self.current];
        let (a, b) = ((&l.spring, &self.buf.wall_spring), (&cd.buf.slot_next, &cd.buf.wall_next));
        let ((f_in, w_in), (f_out, w_out)) = if reversed { (b, a) } else { (a, b) };
        cd.kernel.bind(&self.ctx, |name| match name {
            "force_in" => Some(f_in),
            "force_out" => Some(f_out),
            "wall_in" => Some(w_in),
            "wall_out" => Some(w_out),
            _ => cd.buf.get(name).or_else(|| self.find(self.current, name)),
        })
    }

    /// The seed's steps 1–3 (r_m, the network there, the impulses and U⁺); positions stay at r_m
    /// until [`Self::cd_end`].
    pub(super) fn contact_dynamics(&mut self) -> Result<(), GpuError> {
        self.write_params();
        let (params, floor) = {
            let cd = self.cd.as_ref().expect("a CD engine");
            (cd.params.clone(), cd.floor)
        };
        let info = layout::CdInfo {
            relaxation: params.relaxation.unwrap_or(0.0) as f32,
            floor: floor as f32,
            tangential_restitution: params.tangential_restitution as f32,
            acceleration: (params.acceleration == Acceleration::Nesterov) as u32,
        };
        self.ctx.queue.write_buffer(&self.cd.as_ref().expect("a CD engine").buf.cd, 0, bytemuck::cast_slice(&[info]));
        self.ensure_cd_capacity();
        // r_m, U⁻, U_free; then the displacement since the build and the largest |U⁻|.
        let first = self.binds.is_none();
        let mut enc = self.encoder();
        enc.clear_buffer(&self.buf.flags, 0, None);
        {
            let bind = self.cd_bind(false);
            let mut pass = enc.begin_compute_pass(&Default::default());
            self.cd_kernel().dispatch(&mut pass, "begin", &bind, self.n, WORKGROUP);
            if let Some(binds) = &self.binds {
                self.neighbors.dispatch(&mut pass, "max_displacement", &binds.displacement, self.n, WORKGROUP);
            }
        }
        self.submit(enc);
        let bytes = state::read_via(&self.ctx, &self.flags_staging, &self.buf.flags, 0, 8)?;
        let word = |k: usize| f32::from_bits(u32::from_le_bytes(bytes[4 * k..4 * k + 4].try_into().expect("4 bytes"))) as f64;
        let (moved, v_max) = (word(0), word(1));
        self.displacement = moved;
        let dt = self.model.dt;
        let lookahead = 0.5 * dt * (2.0 * v_max + D::norm(self.model.gravity) * dt);
        if 2.0 * lookahead > 0.5 * self.model.skin {
            let skin = crate::cd::raised_skin(2.0 * lookahead, self.model.skin);
            self.set_skin(skin);
        }
        let wall = self.model.wall_displacement(&self.wall_offsets_at_build, self.time());
        if first || self.need_rebuild || moved + wall + lookahead > 0.5 * self.model.skin {
            self.rebuild()?;
            self.need_rebuild = false;
            self.ensure_cd_capacity();
        }
        let binds = [self.cd_bind(false), self.cd_bind(true)];
        let kernel = self.cd_kernel();
        let mut enc = self.encoder();
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            if self.model.bonds_at(self.step) {
                // On the list's forces, the "out" side of the reversed group.
                kernel.dispatch(&mut pass, "form_bonds", &binds[1], self.n, WORKGROUP);
            }
            kernel.dispatch(&mut pass, "coordination", &binds[0], self.n, WORKGROUP);
            // U from the warm start (the list's forces are the "out" side of the reversed group).
            kernel.dispatch(&mut pass, "gather", &binds[1], self.n, WORKGROUP);
        }
        self.submit(enc);
        let blocks = self.n.div_ceil(BLOCK);
        let mut report = Report::default();
        let mut floor_now = floor;
        let mut k = 0u32;
        let mut last_residual = f64::INFINITY;
        let mut convergence = Convergence::default();
        let mut converged = false;
        while k < params.max_iterations {
            // Up to the next iteration that checks.
            let burst = (k + 1..=params.max_iterations).find(|&m| checks_at(m, &params)).expect("the last checks") - k;
            let mut enc = self.encoder();
            {
                let mut pass = enc.begin_compute_pass(&Default::default());
                for _ in 0..burst {
                    let b = &binds[(k % 2) as usize];
                    kernel.dispatch(&mut pass, "solve_contacts", b, self.n, WORKGROUP);
                    kernel.dispatch(&mut pass, "gather", b, self.n, WORKGROUP);
                    k += 1;
                }
                kernel.dispatch(&mut pass, "reduce_stats", &binds[0], blocks * BLOCK, BLOCK);
            }
            self.submit(enc);
            let partials = state::read_f32x4(&self.ctx, &self.cd.as_ref().expect("a CD engine").buf.partials, blocks as usize)?;
            let stats: Vec<[f64; 4]> = partials.iter().map(|p| p.map(|x| x as f64)).collect();
            let (r, next_floor) = crate::cd::check(&stats, k);
            report = r;
            floor_now = next_floor;
            let info = layout::CdInfo { floor: next_floor as f32, ..info };
            self.ctx.queue.write_buffer(&self.cd.as_ref().expect("a CD engine").buf.cd, 0, bytemuck::cast_slice(&[info]));
            converged = convergence.converged(&mut report, &params);
            if converged || report.worst.is_infinite() {
                break;
            }
            if report.residual > last_residual {
                // Restart the momentum: the next iteration is the first since the restart.
                self.ctx.queue.write_buffer(&self.buf.flags, 8, bytemuck::bytes_of(&1u32));
            }
            last_residual = report.residual;
        }
        report.capped = !converged;
        // The last iterate is the "out" side of the group of its iteration.
        let last = ((k + 1) % 2) as usize;
        let mut enc = self.encoder();
        let cd = self.cd.as_ref().expect("a CD engine");
        let l = &self.lists[self.current];
        let stride = self.variant.history_vectors();
        let wall_slots = self.n as u64 * self.n_walls as u64 * stride;
        let accelerated = params.acceleration != Acceleration::None;
        if accelerated {
            // The step ends on the last x, not the extrapolated y: into the last iterate's
            // buffers, then gathered once more.
            let (slots, walls) = if last == 0 { (&cd.buf.slot_next, &cd.buf.wall_next) } else { (&l.spring, &self.buf.wall_spring) };
            enc.copy_buffer_to_buffer(&cd.buf.previous, 0, slots, 0, l.capacity() * 16 * stride);
            if wall_slots > 0 {
                enc.copy_buffer_to_buffer(&cd.buf.wall_previous, 0, walls, 0, wall_slots * 16);
            }
        }
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            if accelerated {
                kernel.dispatch(&mut pass, "gather", &binds[last], self.n, WORKGROUP);
            }
            kernel.dispatch(&mut pass, "finish", &binds[last], self.n, WORKGROUP);
        }
        if last == 0 {
            // Both iterates hold the list's capacity: copied whole, no readback of its length.
            enc.copy_buffer_to_buffer(&cd.buf.slot_next, 0, &l.spring, 0, l.capacity() * 16 * stride);
            if wall_slots > 0 {
                enc.copy_buffer_to_buffer(&cd.buf.wall_next, 0, &self.buf.wall_spring, 0, wall_slots * 16);
            }
        }
        if self.variant.bonds {
            let mut pass = enc.begin_compute_pass(&Default::default());
            kernel.dispatch(&mut pass, "break_bonds", &binds[1], self.n, WORKGROUP);
        }
        self.submit(enc);
        let cd = self.cd.as_mut().expect("a CD engine");
        cd.floor = floor_now;
        cd.totals.add(report);
        Ok(())
    }

    /// How the last step's solve went (none for MD).
    pub fn cd_report(&self) -> Option<Report> {
        self.cd.as_ref().map(|cd| cd.totals.last)
    }

    /// r = r_m + (δt/2) U⁺.
    pub(super) fn cd_end(&mut self) {
        let bind = self.cd_bind(false);
        let mut enc = self.encoder();
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            self.cd_kernel().dispatch(&mut pass, "end", &bind, self.n, WORKGROUP);
        }
        self.submit(enc);
        self.step += 1;
    }

    fn cd_kernel(&self) -> &Kernel {
        &self.cd.as_ref().expect("a CD engine").kernel
    }

    /// The second iterate holds as many slots as the current list.
    fn ensure_cd_capacity(&mut self) {
        let capacity = self.lists[self.current].capacity();
        let bytes = capacity * 16 * self.variant.history_vectors();
        let cd = self.cd.as_mut().expect("a CD engine");
        if cd.capacity < capacity {
            cd.buf.slot_next = storage_buffer(&self.ctx.device, "slot_next", bytes);
            if cd.params.acceleration != Acceleration::None {
                cd.buf.previous = storage_buffer(&self.ctx.device, "cd previous", bytes);
            }
            cd.capacity = capacity;
        }
    }
}
