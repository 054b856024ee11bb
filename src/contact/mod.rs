//! Stateless contact laws, composed from sub-models as in LAMMPS GRANULAR: a normal law
//! ([`normal`]) and a tangential law ([`tangential`]). The GPU kernels use the same arithmetic.

pub mod normal;
pub mod tangential;

use crate::material::PairParams;
use crate::math::Dim;

/// The geometry and kinematics of one contact, seen from its first grain.
#[derive(Clone, Copy, Debug)]
pub struct ContactPoint<D: Dim> {
    /// Unit normal from the first grain towards its partner.
    pub normal: D::Vector,
    /// ξ_n = −δ_n > 0, m.
    pub overlap: f64,
    /// Velocity of the first grain relative to the partner at the contact point, m/s.
    pub relative_velocity: D::Vector,
    /// Reduced mass m_i m_j / (m_i + m_j) (m_i for a wall), kg.
    pub reduced_mass: f64,
}

/// What one contact exerts on its first grain.
#[derive(Clone, Copy, Debug)]
pub struct ContactForce<D: Dim> {
    /// Total force on the first grain, N.
    pub force: D::Vector,
    /// n × f: multiplied by a grain's lever (its radius) this is that grain's torque.
    pub moment_arm_torque: D::AngVector,
    /// Normal force f_n ≥ 0, N.
    pub normal_force: f64,
    /// Updated tangential spring ξ_t.
    pub spring: D::Vector,
}

/// Normal plus (when μ > 0) tangential force of a contact; `spring` is ξ_t from the last step.
#[inline]
pub fn contact_force<D: Dim>(
    c: &ContactPoint<D>,
    p: &PairParams,
    spring: D::Vector,
    friction: bool,
    dt: f64,
) -> ContactForce<D> {
    let n = c.normal;
    let overlap_rate = D::dot(c.relative_velocity, n);
    let gamma_n = p.normal_damping(c.reduced_mass);
    let f_n = normal::linear_spring_dashpot(p.normal_stiffness, gamma_n, c.overlap, overlap_rate);
    let normal_part = n * (-f_n);
    if !friction || p.friction == 0.0 {
        return ContactForce {
            force: normal_part,
            moment_arm_torque: Default::default(),
            normal_force: f_n,
            spring: D::zero(),
        };
    }
    let u_t = c.relative_velocity - n * overlap_rate;
    let (f_t, spring) = tangential::coulomb_spring::<D>(
        spring,
        u_t,
        n,
        p.tangential_stiffness,
        p.tangential_damping_ratio * gamma_n,
        p.friction,
        f_n,
        dt,
    );
    ContactForce { force: normal_part + f_t, moment_arm_torque: D::cross(n, f_t), normal_force: f_n, spring }
}
