//! Particle state as a structure of arrays: the layout the GPU buffers will mirror.

use crate::math::Dim;
use serde::{Deserialize, Serialize};

/// N particles. Index `i` is the particle's slot; `id` is its stable identity, which output
/// reports. Engines keep particles in cell order (see `src/order.rs`) and hand them out in the
/// order they came in.
///
/// Leap-frog keeps two velocities: `velocity_half`, U(t − lag) (lag = δt/2 once running, 0 at the
/// first step, where it holds the initial velocity), and `velocity`, the seed's estimate
/// U(t) = U(t − δt/2) + a(t − δt) δt/2 that the force laws use.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct Particles<D: Dim> {
    pub id: Vec<u32>,
    /// m.
    pub position: Vec<D::Vector>,
    /// m/s.
    pub velocity: Vec<D::Vector>,
    pub velocity_half: Vec<D::Vector>,
    /// rad/s.
    pub angular_velocity: Vec<D::AngVector>,
    pub angular_velocity_half: Vec<D::AngVector>,
    /// m.
    pub radius: Vec<f64>,
    /// 1/kg.
    pub inv_mass: Vec<f64>,
    /// 1/(kg m²).
    pub inv_inertia: Vec<f64>,
    /// Index into the scene's materials.
    pub material: Vec<u32>,
    /// Resultant contact force of the last evaluation (gravity excluded), N.
    pub force: Vec<D::Vector>,
    /// Resultant contact torque of the last evaluation, N m.
    pub torque: Vec<D::AngVector>,
}

impl<D: Dim> Default for Particles<D> {
    fn default() -> Self {
        Self {
            id: vec![],
            position: vec![],
            velocity: vec![],
            velocity_half: vec![],
            angular_velocity: vec![],
            angular_velocity_half: vec![],
            radius: vec![],
            inv_mass: vec![],
            inv_inertia: vec![],
            material: vec![],
            force: vec![],
            torque: vec![],
        }
    }
}

impl<D: Dim> Particles<D> {
    pub fn len(&self) -> usize {
        self.position.len()
    }
    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }
    /// Appends a particle of uniform density (kg/m³); its id is its slot.
    pub fn push(
        &mut self,
        position: D::Vector,
        radius: f64,
        density: f64,
        velocity: D::Vector,
        angular_velocity: D::AngVector,
        material: u32,
    ) {
        let mass = density * D::volume(radius);
        self.id.push(self.len() as u32);
        self.position.push(position);
        self.velocity.push(velocity);
        self.velocity_half.push(velocity);
        self.angular_velocity.push(angular_velocity);
        self.angular_velocity_half.push(angular_velocity);
        self.radius.push(radius);
        self.inv_mass.push(1.0 / mass);
        self.inv_inertia.push(1.0 / (D::INERTIA_FACTOR * mass * radius * radius));
        self.material.push(material);
        self.force.push(D::zero());
        self.torque.push(Default::default());
    }
    /// The particles `map` names, in its order: particle k of the result is particle `map[k]`
    /// of these (a reordering when `map` is a permutation, a selection when it is not).
    pub fn gather(&self, map: &[u32]) -> Self {
        use crate::order::gather;
        Self {
            id: gather(map, &self.id),
            position: gather(map, &self.position),
            velocity: gather(map, &self.velocity),
            velocity_half: gather(map, &self.velocity_half),
            angular_velocity: gather(map, &self.angular_velocity),
            angular_velocity_half: gather(map, &self.angular_velocity_half),
            radius: gather(map, &self.radius),
            inv_mass: gather(map, &self.inv_mass),
            inv_inertia: gather(map, &self.inv_inertia),
            material: gather(map, &self.material),
            force: gather(map, &self.force),
            torque: gather(map, &self.torque),
        }
    }
    pub fn mass(&self, i: usize) -> f64 {
        1.0 / self.inv_mass[i]
    }
    /// Bytes of particle state per particle (f64 on the CPU).
    pub fn bytes_per_particle() -> usize {
        let v = D::DIM * 8;
        let w = D::ANG_DIM * 8;
        4 + 4 + 3 * 8 + 4 * v + 3 * w
    }
}
