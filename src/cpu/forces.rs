//! Particle–particle contact forces, each pair evaluated once. The law is odd under exchanging
//! the grains (n, the relative velocity, the force and ξ_t change sign, f_n, the overlap and
//! n × f_t do not, exactly, in IEEE arithmetic), so a pair is evaluated in the row of its lower
//! particle, which writes both of its slots ([`pairs`]), and every particle then sums its own
//! row in row order ([`Resultant`]). That is the sum, in the same order and value for value, that
//! evaluating every slot from its own row gives, as the GPU does (`shaders/forces.wgsl`). The
//! sum skips the slots of grains apart: adding their +0 to a sum that starts at +0 changes no
//! bit (such a sum is never −0).

use super::chunks::{DisjointSlots, CHUNK};
use super::neighbors::{NeighborList, PairSlots};
use crate::boundary::Domain;
use crate::contact::{contact_force, contact_velocity, lever, ContactForce, ContactPoint};
use crate::material::PairTable;
use crate::math::Dim;
use crate::state::Particles;
use rayon::prelude::*;

/// Evaluates the law of each pair in the row of its lower particle i (the slot of partner
/// j > i, in `pair_slots.upper`), from the positions, both velocities and the slot's ξ_t, and
/// writes both of the pair's slots: the force on the row's particle, its torque, f_n and ξ_t
/// (zeros where the grains do not touch). The springs advance by `increment` (s) times the half-step
/// velocities (`Model::spring_increment`). `closing` (m) bounds how far any two grains can have
/// closed since the list's first evaluation (∞ at that evaluation): a pair whose clearance at the
/// build is larger has stayed apart since, its slots hold that evaluation's zeros, and it is
/// skipped with the rest of its row, which is sorted by clearance.
#[allow(clippy::too_many_arguments)]
pub fn pairs<D: Dim>(
    p: &Particles<D>,
    domain: &Domain<D>,
    table: &PairTable,
    friction: bool,
    increment: f64,
    closing: f64,
    list: &mut NeighborList<D>,
    pair_slots: &mut PairSlots,
    (slot_force, slot_torque, normal_force): (&mut Vec<D::Vector>, &mut Vec<D::AngVector>, &mut Vec<f64>),
) {
    let (n, slots) = (p.len(), list.partner.len());
    slot_force.resize(slots, D::zero());
    slot_torque.resize(if friction { slots } else { 0 }, Default::default());
    normal_force.resize(slots, 0.0);
    // Every array cut to its length here, so that one test of an index bounds all its reads.
    let (partner, mirror) = (&list.partner[..slots], &pair_slots.mirror[..slots]);
    assert!(pair_slots.zero.len() == slots && (!friction || list.spring.len() == slots), "slot arrays of the list's length");
    let out = SlotOutputs::<D> {
        slots,
        force: DisjointSlots::new(slot_force),
        torque: DisjointSlots::new(slot_torque),
        normal_force: DisjointSlots::new(normal_force),
        spring: DisjointSlots::new(if friction { &mut list.spring[..] } else { &mut [] }),
        zero: DisjointSlots::new(&mut pair_slots.zero),
        friction,
    };
    let (x, r, inv_m, mat) = (&p.position[..n], &p.radius[..n], &p.inv_mass[..n], &p.material[..n]);
    let (v, w, vh, wh) = (&p.velocity[..n], &p.angular_velocity[..n], &p.velocity_half[..n], &p.angular_velocity_half[..n]);
    let (upper, upper_start, clearance) = (&pair_slots.upper, &pair_slots.upper_start, &pair_slots.clearance);
    (0..n.div_ceil(CHUNK)).into_par_iter().for_each(|c| {
        for i in c * CHUNK..(c * CHUNK + CHUNK).min(n) {
            let row = upper_start[i] as usize..upper_start[i + 1] as usize;
            for (&k, &clearance) in upper[row.clone()].iter().zip(&clearance[row]) {
                if clearance > closing {
                    break;
                }
                let (k, j) = (k as usize, partner[k as usize] as usize);
                let slots = (k, mirror[k] as usize);
                assert!(j < n && slots.1 < out.slots, "a list of the particles' length");
                let d = domain.minimum_image(x[j] - x[i]);
                let (reach, d2) = (r[i] + r[j], D::dot(d, d));
                let dist = if d2 > reach * reach * APART { f64::INFINITY } else { d2.sqrt() };
                let overlap = reach - dist;
                // SAFETY: k and its mirror are below `slots` (k from a row of the list, the mirror
                // tested above); each slot belongs to one pair, and each pair is evaluated once, in
                // the row of its lower particle, which writes its slot k and k's mirror.
                if overlap <= 0.0 || dist == 0.0 {
                    if !unsafe { out.zero.read(k) } {
                        unsafe { out.write(slots, None) };
                    }
                    continue;
                }
                let n = d * (1.0 / dist);
                let (a_i, a_j) = (lever(r[i], overlap), lever(r[j], overlap));
                let relative = |v: &[D::Vector], w: &[D::AngVector]| contact_velocity::<D>((v[i], w[i], a_i), (v[j], w[j], a_j), n);
                let c = ContactPoint::<D> {
                    normal: n,
                    overlap,
                    relative_velocity: relative(v, w),
                    displacement: if friction { relative(vh, wh) * increment } else { D::zero() },
                    reduced_mass: 1.0 / (inv_m[i] + inv_m[j]),
                };
                let spring = if friction { unsafe { out.spring.read(k) } } else { D::zero() };
                let cf = contact_force(&c, table.get(mat[i], mat[j]), spring, friction);
                unsafe { out.write(slots, Some((cf, a_i, a_j))) };
            }
        }
    });
}

/// |d|² > (r_i + r_j)² × this: apart, without the root (the margin covers the roundings of the
/// square and the root, so every pair that the exact test |d| < r_i + r_j could keep is tested).
const APART: f64 = 1.0 + 1e-9;

/// The per-slot outputs of [`pairs`], written by many threads, each slot by one pair; each of
/// `slots` long but the torque and spring when frictionless (empty).
struct SlotOutputs<'a, D: Dim> {
    slots: usize,
    force: DisjointSlots<'a, D::Vector>,
    torque: DisjointSlots<'a, D::AngVector>,
    normal_force: DisjointSlots<'a, f64>,
    spring: DisjointSlots<'a, D::Vector>,
    zero: DisjointSlots<'a, bool>,
    friction: bool,
}

impl<D: Dim> SlotOutputs<'_, D> {
    /// Writes a pair's slots (k, its mirror): the contact `cf` with the two grains' levers, as the
    /// grain of row k sees it and, negated where the law is odd, as its partner does; zeros on
    /// both sides when the grains do not touch, flagged as such.
    ///
    /// # Safety
    /// Both slots are below `slots`, and no other thread reads or writes them meanwhile.
    #[inline(always)]
    unsafe fn write(&self, (k, twin): (usize, usize), cf: Option<(ContactForce<D>, f64, f64)>) {
        let (force, twin_force, normal_force, spring, twin_spring, torque, twin_torque) = match cf {
            Some((cf, a_k, a_twin)) => {
                (cf.force, -cf.force, cf.normal_force, cf.spring, -cf.spring, cf.moment_arm_torque * a_k, cf.moment_arm_torque * a_twin)
            }
            None => (D::zero(), D::zero(), 0.0, D::zero(), D::zero(), Default::default(), Default::default()),
        };
        unsafe {
            self.zero.write(k, cf.is_none());
            self.zero.write(twin, cf.is_none());
            self.force.write(k, force);
            self.force.write(twin, twin_force);
            self.normal_force.write(k, normal_force);
            self.normal_force.write(twin, normal_force);
            if self.friction {
                self.spring.write(k, spring);
                self.spring.write(twin, twin_spring);
                self.torque.write(k, torque);
                self.torque.write(twin, twin_torque);
            }
        }
    }
}

/// Where each particle's contact force and torque come from, once [`pairs`] and the walls
/// stage have written their slots: its row's pair slots in row order (less those flagged `zero`),
/// then its wall slots in wall order, summed from +0. integrate sums them as it goes, and the
/// engine's readers when asked, instead of a pass that stores them per particle.
pub struct Resultant<'a, D: Dim> {
    pub row_start: &'a [u32],
    pub zero: &'a [bool],
    pub slot_force: &'a [D::Vector],
    /// Empty when frictionless.
    pub slot_torque: &'a [D::AngVector],
    pub wall_start: &'a [u32],
    pub wall_force: &'a [D::Vector],
    /// Empty when frictionless.
    pub wall_torque: &'a [D::AngVector],
    pub friction: bool,
}

impl<D: Dim> Resultant<'_, D> {
    /// Particle i's contact force and torque.
    #[inline(always)]
    pub fn of(&self, i: usize) -> (D::Vector, D::AngVector) {
        let (mut f, mut m, friction) = (D::zero(), D::AngVector::default(), self.friction);
        for k in self.row_start[i] as usize..self.row_start[i + 1] as usize {
            if !self.zero[k] {
                f += self.slot_force[k];
                if friction {
                    m += self.slot_torque[k];
                }
            }
        }
        for s in self.wall_start[i] as usize..self.wall_start[i + 1] as usize {
            f += self.wall_force[s];
            if friction {
                m += self.wall_torque[s];
            }
        }
        (f, m)
    }

    /// Every particle's, in storage order.
    pub fn all(&self) -> (Vec<D::Vector>, Vec<D::AngVector>) {
        (0..self.row_start.len() - 1).into_par_iter().map(|i| self.of(i)).unzip()
    }
}
