//! The particles as the MD stages share them within one step: the motion (r, U and ω at both
//! times of leap-frog) as slot arrays that integrate overwrites particle by particle while the
//! pairs and walls of other chunks read theirs ([`super::sweep`]), and the rest read-only.
//!
//! Overwriting in place is safe because a pair is evaluated in the row of its lower particle: once
//! every chunk up to chunk c has its pairs, the pairs still to run are those of later rows, and
//! they read particles above c's only. So no stage reads a particle after integrate has moved it.

use super::chunks::DisjointSlots;
use crate::math::Dim;
use crate::state::Particles;

/// One step's shared view of the particles: the motion writable slot by slot, the rest read-only.
pub struct Motion<'a, D: Dim> {
    pub len: usize,
    pub position: DisjointSlots<'a, D::Vector>,
    pub velocity: DisjointSlots<'a, D::Vector>,
    pub velocity_half: DisjointSlots<'a, D::Vector>,
    pub angular_velocity: DisjointSlots<'a, D::AngVector>,
    pub angular_velocity_half: DisjointSlots<'a, D::AngVector>,
    pub radius: &'a [f64],
    pub inv_mass: &'a [f64],
    pub inv_inertia: &'a [f64],
    pub material: &'a [u32],
}

impl<'a, D: Dim> Motion<'a, D> {
    /// Every array is checked to be one per particle, so that an index below `len` bounds all.
    pub fn of(p: &'a mut Particles<D>) -> Self {
        let len = p.len();
        let lengths = [p.velocity.len(), p.velocity_half.len(), p.angular_velocity.len(), p.angular_velocity_half.len()];
        let fixed = [p.radius.len(), p.inv_mass.len(), p.inv_inertia.len(), p.material.len()];
        assert!(lengths.iter().chain(&fixed).all(|&l| l == len), "one entry per particle in every array");
        Self {
            len,
            position: DisjointSlots::new(&mut p.position),
            velocity: DisjointSlots::new(&mut p.velocity),
            velocity_half: DisjointSlots::new(&mut p.velocity_half),
            angular_velocity: DisjointSlots::new(&mut p.angular_velocity),
            angular_velocity_half: DisjointSlots::new(&mut p.angular_velocity_half),
            radius: &p.radius,
            inv_mass: &p.inv_mass,
            inv_inertia: &p.inv_inertia,
            material: &p.material,
        }
    }
}
