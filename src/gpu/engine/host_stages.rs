//! The GPU's side of a hybrid run (`src/hybrid.rs`): a stage of the MD step computed on the
//! host, from a readback of this step's state, written back where the GPU's own stage would have
//! left it (in cell order, rounded to f32), so that the next stage, on either side, reads it.

use super::GpuEngine;
use crate::boundary::WallSlots;
use crate::gpu::context::GpuError;
use crate::gpu::state::{ang4, split4, vec4};
use crate::math::Dim;
use crate::neighbor::list::NeighborList;
use crate::state::Particles;
use wgpu::Buffer;

impl<D: Dim> GpuEngine<D> {
    fn write(&self, buffer: &Buffer, values: &[[f32; 4]]) {
        if !values.is_empty() {
            self.ctx.queue.write_buffer(buffer, 0, bytemuck::cast_slice(values));
        }
    }

    /// Per particle in input order, to the storage slots.
    fn write_per_particle(&self, buffer: &Buffer, f: impl Fn(usize) -> [f32; 4], index: &[u32]) {
        self.write(buffer, &index.iter().map(|&i| f(i as usize)).collect::<Vec<_>>());
    }

    /// Stage forces from the host: each particle's force and torque from the pairs of its own
    /// row (for a half list, those of higher index: the walls stage or lower_forces adds the
    /// others from the slots), and per slot of `list` (the full list [`Self::list`] hands out,
    /// in input order) the spring, the force on the row's particle and f_n.
    pub fn write_pairs(&mut self, force: &[D::Vector], torque: &[D::AngVector], list: &NeighborList<D>, slot_force: &[D::Vector], normal_force: &[f64]) -> Result<(), GpuError> {
        let order = self.order()?;
        let friction = self.variant.friction;
        let (own, from) = self.lists[self.current].read_springs::<D>(&self.ctx, &order, self.variant)?;
        if own.row_start != list.row_start || own.partner != list.partner {
            return Err(GpuError::Runtime("a host stage's list is not the GPU's".into()));
        }
        let stored = from.iter().filter(|f| !f.1).count();
        let (mut spring, mut slots) = (vec![[0f32; 4]; stored], vec![[0f32; 4]; stored]);
        for i in 0..order.index.len() {
            for k in list.row(i).filter(|&k| !from[k].1) {
                let s = from[k].0 as usize;
                slots[s] = vec4::<D>(slot_force[k], normal_force[k]);
                if friction {
                    // The w of a spring: its row's particle and its bond (`shaders/forces.wgsl`).
                    let bond = if list.bond.get(k) == Some(&true) { crate::gpu::state::BOND_BIT } else { 0 };
                    spring[s] = vec4::<D>(list.spring[k], 0.0);
                    spring[s][3] = f32::from_bits(order.slot_of[i] | bond);
                }
            }
        }
        if friction {
            self.write(&self.lists[self.current].spring, &spring);
        }
        self.write(self.find(self.current, "slot_force").expect("a slot force buffer"), &slots);
        self.write_per_particle(&self.buf.force, |i| vec4::<D>(force[i], 0.0), &order.index);
        self.write_per_particle(&self.buf.torque, |i| ang4::<D>(torque[i], 0.0), &order.index);
        Ok(())
    }

    /// Stage walls_main from the host: each particle's force and torque with its walls', and per
    /// particle and wall in input order (as [`Self::contact_state`] hands them out) the wall
    /// spring and the force on the particle with f_n.
    pub fn write_walls(&mut self, force: &[D::Vector], torque: &[D::AngVector], spring: &[D::Vector], wall_force: &[D::Vector], normal_force: &[f64]) -> Result<(), GpuError> {
        let order = self.order()?;
        let (n, nw) = (order.index.len(), self.n_walls as usize);
        let layout = self.wall_layout()?;
        let every = WallSlots::every_wall(n, nw);
        if self.variant.friction {
            let dense: Vec<[f32; 4]> = spring.iter().map(|&s| vec4::<D>(s, 0.0)).collect();
            self.write(&self.buf.wall_spring, &layout.carry(&every, &dense, &order.index));
        }
        let dense: Vec<[f32; 4]> = wall_force.iter().zip(normal_force).map(|(&f, &f_n)| vec4::<D>(f, f_n)).collect();
        self.write(&self.buf.wall_force, &layout.carry(&every, &dense, &order.index));
        self.write_per_particle(&self.buf.force, |i| vec4::<D>(force[i], 0.0), &order.index);
        self.write_per_particle(&self.buf.torque, |i| ang4::<D>(torque[i], 0.0), &order.index);
        Ok(())
    }

    /// Stage integrate from the host: the motion `p` has after the step (positions, velocities
    /// and half-step velocities, in input order); then the step ends as integrate ends it, with
    /// the displacement check on the device.
    pub fn write_motion(&mut self, p: &Particles<D>) -> Result<(), GpuError> {
        let order = self.order()?;
        let b = &self.buf;
        let pos: Vec<([f32; 4], [f32; 4])> = order.index.iter().map(|&i| split4::<D>(p.position[i as usize], p.radius[i as usize])).collect();
        self.write(&b.pos, &pos.iter().map(|v| v.0).collect::<Vec<_>>());
        self.write(&b.pos_lo, &pos.iter().map(|v| v.1).collect::<Vec<_>>());
        let half: Vec<([f32; 4], [f32; 4])> = order.index.iter().map(|&i| split4::<D>(p.velocity_half[i as usize], 0.0)).collect();
        self.write(&b.vel_half, &half.iter().map(|v| v.0).collect::<Vec<_>>());
        self.write(&b.vel_half_lo, &half.iter().map(|v| v.1).collect::<Vec<_>>());
        self.write_per_particle(&b.vel, |i| vec4::<D>(p.velocity[i], p.inv_mass[i]), &order.index);
        self.write_per_particle(&b.omega, |i| ang4::<D>(p.angular_velocity[i], p.inv_inertia[i]), &order.index);
        self.write_per_particle(&b.omega_half, |i| ang4::<D>(p.angular_velocity_half[i], 0.0), &order.index);
        let binds = self.binds.as_ref().expect("made by the first rebuild");
        let mut enc = self.encoder();
        enc.clear_buffer(&self.buf.flags, 0, None);
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            self.neighbors.dispatch(&mut pass, "max_displacement", &binds.displacement, self.n, super::WORKGROUP);
        }
        self.submit(enc);
        self.end_step()
    }
}
