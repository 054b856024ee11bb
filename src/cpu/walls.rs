//! Particle–wall contact forces: one invocation per particle visits the walls it can reach (the
//! wall as an infinite-mass partner at its imposed velocity) and writes each contact's force and
//! torque on the particle to its slot, which the particle's resultant adds after its pairs
//! ([`crate::cpu::forces::Resultant`]; the GPU twin adds them to the particle's force itself).
//! Its slots are the short list of [`WallSlots`], one per wall in reach.

use super::chunks::{DisjointSlots, SlotView, CHUNK};
use super::motion::Motion;
use crate::boundary::{Wall, WallSlots};
use crate::contact::rolling::{self, Spin};
use crate::contact::{contact_force, contact_velocity, lever, ContactPoint};
use crate::material::PairTable;
use crate::math::Dim;
use crate::state::Particles;
use rayon::prelude::*;

/// Writes each slot's force on the particle to `wall_force` (also for the force on each wall),
/// its torque to `wall_torque` and f_n to `normal_force`, and updates the springs (tangential
/// and rolling; the torques and springs empty when frictionless, the rolling springs unless
/// some pair resists rolling), each per slot of `slots`; `increment` as in
/// [`crate::cpu::forces::pairs`]. Only the walls in reach are visited; those apart get zeros.
#[allow(clippy::too_many_arguments)]
pub fn walls<D: Dim>(
    p: &mut Particles<D>,
    walls: &[Wall<D>],
    table: &PairTable,
    friction: bool,
    increment: f64,
    t: f64,
    slots: &WallSlots,
    springs: (&mut [D::Vector], &mut [D::AngVector]),
    outputs: (&mut Vec<D::Vector>, &mut Vec<D::AngVector>, &mut Vec<f64>),
) {
    let motion = Motion::of(p);
    let stage = WallStage::new(&motion, walls, table, (friction, increment, t), slots, springs, outputs);
    (0..motion.len.div_ceil(CHUNK)).into_par_iter().for_each(|c| stage.chunk(c));
}

/// [`walls`] as a stage that visits one chunk of particles at a time ([`Self::chunk`]), each
/// chunk writing only its particles' slots.
pub struct WallStage<'a, D: Dim> {
    p: &'a Motion<'a, D>,
    walls: &'a [Wall<D>],
    table: &'a PairTable,
    friction: bool,
    increment: f64,
    t: f64,
    slots: &'a WallSlots,
    spring: DisjointSlots<'a, D::Vector>,
    rolling: DisjointSlots<'a, D::AngVector>,
    rolls: bool,
    force: DisjointSlots<'a, D::Vector>,
    torque: DisjointSlots<'a, D::AngVector>,
    normal_force: DisjointSlots<'a, f64>,
}

impl<'a, D: Dim> WallStage<'a, D> {
    /// The stage writing `outputs` (force, torque and f_n per wall slot, sized here) and the springs;
    /// `(friction, increment, t)` as in [`walls`].
    pub fn new(
        p: &'a Motion<'a, D>,
        walls: &'a [Wall<D>],
        table: &'a PairTable,
        (friction, increment, t): (bool, f64, f64),
        slots: &'a WallSlots,
        (spring, rolling): (&'a mut [D::Vector], &'a mut [D::AngVector]),
        (wall_force, wall_torque, normal_force): (&'a mut Vec<D::Vector>, &'a mut Vec<D::AngVector>, &'a mut Vec<f64>),
    ) -> Self {
        let n = slots.len();
        wall_force.resize(n, D::zero());
        wall_torque.resize(if friction { n } else { 0 }, Default::default());
        normal_force.resize(n, 0.0);
        assert!(slots.start.len() == p.len + 1 && (!friction || spring.len() == n), "wall slots of these particles");
        assert!(rolling.is_empty() || (friction && rolling.len() == n), "a rolling spring per wall slot, or none");
        Self {
            p,
            walls,
            table,
            friction,
            increment,
            t,
            slots,
            spring: DisjointSlots::new(if friction { spring } else { &mut [] }),
            rolls: !rolling.is_empty(),
            rolling: DisjointSlots::new(rolling),
            force: DisjointSlots::new(wall_force),
            torque: DisjointSlots::new(wall_torque),
            normal_force: DisjointSlots::new(normal_force),
        }
    }

    /// The wall contacts of chunk c's particles.
    pub fn chunk(&self, c: usize) {
        let (p, friction, t, slots) = (self.p, self.friction, self.t, self.slots);
        let (r, inv_m, mat) = (p.radius, p.inv_mass, p.material);
        if self.walls.is_empty() {
            return;
        }
        for i in c * CHUNK..(c * CHUNK + CHUNK).min(p.len) {
            if slots.start[i] == slots.start[i + 1] {
                continue;
            }
            // SAFETY: i < len, and nothing moves particle i while its chunk's walls run.
            let x = unsafe { p.position.read(i) };
            assert!(slots.start[i + 1] as usize <= slots.len(), "wall slots in bounds");
            for (k, s) in slots.walls(i) {
                // SAFETY: s is one of particle i's slots (in bounds, tested above), which only
                // this chunk writes.
                let wall = &self.walls[k];
                let overlap = r[i] - wall.distance(x, t);
                if overlap <= 0.0 {
                    unsafe {
                        self.force.write(s, D::zero());
                        self.normal_force.write(s, 0.0);
                        if friction {
                            self.spring.write(s, D::zero());
                            self.torque.write(s, Default::default());
                        }
                        if self.rolls {
                            self.rolling.write(s, Default::default());
                        }
                    }
                    continue;
                }
                let n = -wall.normal;
                let a = lever(r[i], overlap);
                let at_wall = (wall.velocity, D::AngVector::default(), 0.0);
                // SAFETY: as for x.
                let (v, w, vh, wh) = unsafe { (p.velocity.read(i), p.angular_velocity.read(i), p.velocity_half.read(i), p.angular_velocity_half.read(i)) };
                let c = ContactPoint::<D> {
                    normal: n,
                    overlap,
                    relative_velocity: contact_velocity::<D>((v, w, a), at_wall, n),
                    displacement: if friction { contact_velocity::<D>((vh, wh, a), at_wall, n) * self.increment } else { D::zero() },
                    reduced_mass: 1.0 / inv_m[i],
                    reduced_radius: r[i],
                };
                let spring = if friction { unsafe { self.spring.read(s) } } else { D::zero() };
                let pair = self.table.get(mat[i], wall.material);
                let cf = contact_force(&c, pair, spring, friction);
                let mut torque = cf.moment_arm_torque * a;
                if self.rolls {
                    // A wall does not turn, and its inertia is infinite.
                    let spin = Spin::<D> { rate: w, turned: wh * self.increment, inertia: 1.0 / p.inv_inertia[i] + a * a / inv_m[i] };
                    let (moment, turned) = rolling::contact_torque(&c, &spin, pair, cf.normal_force, unsafe { self.rolling.read(s) });
                    torque = torque + moment;
                    unsafe { self.rolling.write(s, turned) };
                }
                unsafe {
                    if friction {
                        self.spring.write(s, cf.spring);
                        self.torque.write(s, torque);
                    }
                    self.force.write(s, cf.force);
                    self.normal_force.write(s, cf.normal_force);
                }
            }
        }
    }

    /// The wall half of each particle's resultant: (slot starts, force, torque per slot).
    ///
    /// # Safety
    /// As for [`crate::cpu::forces::PairStage::slot_sums`]: a particle's are read only once its
    /// chunk has run, and before the stage runs again.
    pub unsafe fn slot_sums(&self) -> (&'a [u32], SlotView<'a, D::Vector>, SlotView<'a, D::AngVector>) {
        (&self.slots.start, self.force.view(), self.torque.view())
    }
}
