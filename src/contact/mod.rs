//! Stateless contact laws, composed from sub-models as in LAMMPS GRANULAR: a normal law
//! ([`normal`]: linear or Hertz), a tangential law ([`tangential`]: a Coulomb spring, linear or
//! Mindlin), [`adhesion`], [`rolling`] resistance and cohesive [`bond`]s. The GPU kernels use the same arithmetic (`contact_force` in
//! `shaders/shared/common.wgsl`), each sub-model chosen by an override constant.
//!
//! The contact point is the overlap's midpoint, x_i + (r_i − ξ_n/2) n: the point where the
//! stress tensor's centre-to-centre branch vector ℓ = (a_i + a_j) n is split between the grains
//! (and, for walls, its end). Torques and contact-point velocities take their levers a = r − ξ_n/2
//! from it ([`lever`]), so the two grains' torques refer to one point and a contact conserves
//! angular momentum exactly.

pub mod adhesion;
pub mod bond;
pub mod normal;
pub mod rolling;
pub mod tangential;

use crate::material::PairParams;
use crate::math::Dim;

/// The distance a = r − ξ_n/2 from a grain's centre (radius r) to the contact point of a contact
/// of overlap ξ_n, m.
#[inline]
pub fn lever(radius: f64, overlap: f64) -> f64 {
    radius - 0.5 * overlap
}

/// The velocity of grain i's material point at the contact point relative to grain j's:
/// U_i − U_j + (a_i ω_i + a_j ω_j) × n, n from i to j, a the [`lever`]s (a wall: U_j its velocity,
/// ω_j = 0).
#[inline]
pub fn contact_velocity<D: Dim>(
    (v_i, w_i, a_i): (D::Vector, D::AngVector, f64),
    (v_j, w_j, a_j): (D::Vector, D::AngVector, f64),
    n: D::Vector,
) -> D::Vector {
    v_i - v_j + D::ang_cross(w_i * a_i + w_j * a_j, n)
}

/// The geometry and kinematics of one contact, seen from its first grain.
#[derive(Clone, Copy, Debug)]
pub struct ContactPoint<D: Dim> {
    /// Unit normal from the first grain towards its partner.
    pub normal: D::Vector,
    /// ξ_n = −δ_n > 0, m.
    pub overlap: f64,
    /// Velocity of the first grain relative to the partner at the contact point, U(t), m/s: what
    /// the dashpots see.
    pub relative_velocity: D::Vector,
    /// How far the first grain's contact point moved relative to the partner's over the last
    /// step, from the velocities that moved the positions (leap-frog: U(t − δt/2) δt), m: the
    /// tangential spring's increment.
    pub displacement: D::Vector,
    /// Reduced mass m_i m_j / (m_i + m_j) (m_i for a wall), kg.
    pub reduced_mass: f64,
    /// Reduced radius R* = r_i r_j / (r_i + r_j) (r_i for a wall), m: Hertz's and Mindlin's
    /// contact radius is √(R* ξ_n).
    pub reduced_radius: f64,
}

/// A contact's spring `spring` turned into the current tangent plane, where `projected` is its
/// part in that plane: that part stretched back to the spring's length (`norm`), so a contact that
/// turns keeps its stored spring. The tangential and the rolling springs both turn this way.
#[inline(always)]
pub fn turned_into_plane<V: crate::math::VectorOps>(spring: V, projected: V, norm: impl Fn(V) -> f64) -> V {
    let (length, projected_length) = (norm(spring), norm(projected));
    if projected_length > 0.0 { projected * (length / projected_length) } else { projected }
}

/// R* = r_i r_j / (r_i + r_j), m.
#[inline]
pub fn reduced_radius(r_i: f64, r_j: f64) -> f64 {
    r_i * r_j / (r_i + r_j)
}

/// What one contact exerts on its first grain.
#[derive(Clone, Copy, Debug)]
pub struct ContactForce<D: Dim> {
    /// Total force on the first grain, N.
    pub force: D::Vector,
    /// n × f: multiplied by a grain's [`lever`] this is that grain's torque.
    pub moment_arm_torque: D::AngVector,
    /// Normal force f_n, N: ≥ 0, or down to −f_a with adhesion.
    pub normal_force: f64,
    /// Updated tangential spring ξ_t.
    pub spring: D::Vector,
}

/// Normal plus (when μ > 0) tangential force of a contact; `spring` is ξ_t from the last step.
#[inline(always)]
pub fn contact_force<D: Dim>(c: &ContactPoint<D>, p: &PairParams, spring: D::Vector, friction: bool) -> ContactForce<D> {
    let n = c.normal;
    let overlap_rate = D::dot(c.relative_velocity, n);
    let (k_n, k_t) = p.stiffness(c.overlap, c.reduced_radius);
    let gamma_n = p.normal_damping(c.reduced_mass, k_n);
    let repulsion = normal::linear_spring_dashpot(k_n, gamma_n, c.overlap, overlap_rate);
    let f_n = adhesion::normal_force(repulsion, p.adhesion);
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
    let increment = c.displacement - n * D::dot(c.displacement, n);
    let (f_t, spring) = tangential::coulomb_spring::<D>(
        spring,
        increment,
        u_t,
        n,
        k_t,
        p.tangential_damping_ratio * gamma_n,
        p.friction,
        repulsion,
    );
    ContactForce { force: normal_part + f_t, moment_arm_torque: D::cross(n, f_t), normal_force: f_n, spring }
}
