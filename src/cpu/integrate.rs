//! Leap-frog integration of translation and rotation (seed: "Leap-frog (Verlet) scheme").
//! In f64 here; the GPU twin (`shaders/integrate.wgsl`) carries r and U(t + δt/2) as compensated
//! f32 sums, which f64 does not need. The CPU writes the new state into a second set of arrays
//! ([`Kinematics`]), swapped in after the step, so that the forces of later chunks can still read
//! the state the step started from while earlier chunks move on ([`super::sweep`]).

use super::chunks::{DisjointSlots, CHUNK};
use super::forces::Resultant;
use super::neighbors::largest;
use crate::boundary::Domain;
use crate::math::Dim;
use crate::state::Particles;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};

/// The state integrate writes: r, U(t + δt/2) and the estimate U(t + δt), and with rotation
/// ω(t + δt/2) and ω(t + δt).
#[derive(Default)]
pub struct Kinematics<D: Dim> {
    pub position: Vec<D::Vector>,
    pub velocity_half: Vec<D::Vector>,
    pub velocity: Vec<D::Vector>,
    pub angular_velocity_half: Vec<D::AngVector>,
    pub angular_velocity: Vec<D::AngVector>,
}

impl<D: Dim> Kinematics<D> {
    /// Swaps what a step wrote into `p` (the old state stays here, to be overwritten).
    pub fn swap_into(&mut self, p: &mut Particles<D>, rotation: bool) {
        std::mem::swap(&mut self.position, &mut p.position);
        std::mem::swap(&mut self.velocity_half, &mut p.velocity_half);
        std::mem::swap(&mut self.velocity, &mut p.velocity);
        if rotation {
            std::mem::swap(&mut self.angular_velocity_half, &mut p.angular_velocity_half);
            std::mem::swap(&mut self.angular_velocity, &mut p.angular_velocity);
        }
    }
}

/// One step per particle, from its contact force F(t) and torque, summed as it goes from the
/// slots that `resultant` names:
/// U(t + δt/2) = U(t − δt/2) + a(t) δt (a half kick δt/2 at the first step, `lag` = 0),
/// r(t + δt) = r(t) + U(t + δt/2) δt, and the estimate U(t + δt) = U(t + δt/2) + a(t) δt/2 that
/// the next force evaluation uses. Rotations only when `rotation` (something can spin them).
/// Returns the largest displacement from `reference`, the positions at the list build (0 when
/// there are none yet), as [`super::neighbors::max_displacement`] would find it after the step.
#[allow(clippy::too_many_arguments)]
pub fn integrate<D: Dim>(
    p: &mut Particles<D>,
    next: &mut Kinematics<D>,
    resultant: &Resultant<D>,
    domain: &Domain<D>,
    (gravity, dt, lag, rotation): (D::Vector, f64, f64, bool),
    reference: &[D::Vector],
) -> f64 {
    let moved = {
        let stage = IntegrateStage::new(p, next, *resultant, domain, (gravity, dt, lag, rotation), reference);
        (0..stage.chunks()).into_par_iter().for_each(|c| stage.chunk(c));
        stage.moved()
    };
    next.swap_into(p, rotation);
    moved
}

/// [`integrate`] as a stage that advances one chunk of particles at a time ([`Self::chunk`]),
/// reading the state the step started from and writing the chunk's part of [`Kinematics`].
pub struct IntegrateStage<'a, D: Dim> {
    p: &'a Particles<D>,
    resultant: Resultant<'a, D>,
    domain: &'a Domain<D>,
    step: (D::Vector, f64, f64, bool),
    reference: &'a [D::Vector],
    position: DisjointSlots<'a, D::Vector>,
    velocity_half: DisjointSlots<'a, D::Vector>,
    velocity: DisjointSlots<'a, D::Vector>,
    angular_velocity_half: DisjointSlots<'a, D::AngVector>,
    angular_velocity: DisjointSlots<'a, D::AngVector>,
    /// Per chunk, the bits of its largest squared displacement.
    moved: Vec<AtomicU64>,
}

impl<'a, D: Dim> IntegrateStage<'a, D> {
    /// `(gravity, dt, lag, rotation)` and the rest as in [`integrate`]; sizes `next`.
    pub fn new(
        p: &'a Particles<D>,
        next: &'a mut Kinematics<D>,
        resultant: Resultant<'a, D>,
        domain: &'a Domain<D>,
        step: (D::Vector, f64, f64, bool),
        reference: &'a [D::Vector],
    ) -> Self {
        let n = p.len();
        let spins = if step.3 { n } else { 0 };
        next.position.resize(n, D::zero());
        next.velocity_half.resize(n, D::zero());
        next.velocity.resize(n, D::zero());
        next.angular_velocity_half.resize(spins, Default::default());
        next.angular_velocity.resize(spins, Default::default());
        assert!(resultant.pairs.row_start.len() == n + 1 && resultant.wall_start.len() == n + 1, "a resultant of these particles");
        Self {
            p,
            resultant,
            domain,
            step,
            reference,
            position: DisjointSlots::new(&mut next.position),
            velocity_half: DisjointSlots::new(&mut next.velocity_half),
            velocity: DisjointSlots::new(&mut next.velocity),
            angular_velocity_half: DisjointSlots::new(&mut next.angular_velocity_half),
            angular_velocity: DisjointSlots::new(&mut next.angular_velocity),
            moved: (0..n.div_ceil(CHUNK)).map(|_| AtomicU64::new(0)).collect(),
        }
    }

    pub fn chunks(&self) -> usize {
        self.moved.len()
    }

    /// Advances chunk c's particles.
    pub fn chunk(&self, c: usize) {
        let periodic = self.domain.periodic[..D::DIM].contains(&true);
        let moved = if periodic { self.advance::<true>(c) } else { self.advance::<false>(c) };
        self.moved[c].store(moved.to_bits(), Ordering::Relaxed);
    }

    /// The largest displacement of the chunks advanced, m.
    pub fn moved(&self) -> f64 {
        self.moved.iter().map(|m| f64::from_bits(m.load(Ordering::Relaxed))).fold(0.0, largest).sqrt()
    }

    /// [`Self::chunk`], compiled for a domain with a periodic axis (`PERIODIC`: positions wrap and
    /// displacements take the minimum image) or without one (the same arithmetic, less the tests);
    /// returns the chunk's largest squared displacement.
    #[inline(always)]
    fn advance<const PERIODIC: bool>(&self, c: usize) -> f64 {
        let (p, domain, (gravity, dt, lag, rotation)) = (self.p, self.domain, self.step);
        let (kick, half) = (0.5 * dt + lag, 0.5 * dt);
        let chunk = c * CHUNK..(c * CHUNK + CHUNK).min(p.len());
        let (x, vh, inv_mass) = (&p.position[chunk.clone()], &p.velocity_half[chunk.clone()], &p.inv_mass[chunk.clone()]);
        let (wh, inv_inertia) = (&p.angular_velocity_half, &p.inv_inertia);
        let reference = self.reference.get(chunk.clone());
        let mut moved = 0.0;
        for (l, i) in chunk.enumerate() {
            let (force, torque) = self.resultant.of(i);
            let a = force * inv_mass[l] + gravity;
            let vh_new = vh[l] + a * kick;
            let moved_to = x[l] + vh_new * dt;
            let x_new = if PERIODIC { domain.wrap(moved_to) } else { moved_to };
            if let Some(x0) = reference {
                let d = if PERIODIC { domain.minimum_image(x_new - x0[l]) } else { x_new - x0[l] };
                moved = largest(moved, D::dot(d, d));
            }
            // SAFETY: particle i's entries of the new state are this chunk's alone (and in
            // bounds: sized to the particles).
            unsafe {
                self.position.write(i, x_new);
                self.velocity_half.write(i, vh_new);
                self.velocity.write(i, vh_new + a * half);
            }
            if rotation {
                let alpha = torque * inv_inertia[i];
                let wh_new = wh[i] + alpha * kick;
                // SAFETY: as above.
                unsafe {
                    self.angular_velocity_half.write(i, wh_new);
                    self.angular_velocity.write(i, wh_new + alpha * half);
                }
            }
        }
        moved
    }
}
