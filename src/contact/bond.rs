//! Cohesion (seed, "Extensions": "freezing of relative degrees of freedom"): a bond glues two
//! grains that touch when it forms, until it breaks, for good. A bonded contact is the linear
//! spring-dashpot without its unilateral parts: the normal force f_n = k_n ξ_n + γ_n ξ̇_n (− f_a)
//! may pull (f_n < 0, the grains apart: ξ_n < 0), and the tangential spring is not truncated by
//! Coulomb's limit. The bond breaks at the first evaluation where its springs' pull −k_n ξ_n
//! exceeds its tensile strength F_n or their shear κ_t |ξ_t| its shear strength F_t (forces, N:
//! the elastic bond breaks, as in Potyondy and Cundall's bonded-particle model, whatever the
//! dashpots add; a bond breaks at a stretch of F_n/k_n); that evaluation's force is then the
//! ordinary contact law's, from the same spring (so it slides where Coulomb says). In
//! contact dynamics a bond freezes the contact's relative motion (`cd::local`) until its force
//! passes the same strengths.

use super::{adhesion, tangential, ContactForce, ContactPoint};
use crate::material::PairParams;
use crate::math::Dim;

/// The contact force of a bonded contact of pair parameters `p` and last spring ξ_t, or `None`
/// where its force passes the bond's strengths (the bond breaks).
#[inline(always)]
pub fn bonded_force<D: Dim>(c: &ContactPoint<D>, p: &PairParams, spring: D::Vector) -> Option<ContactForce<D>> {
    let n = c.normal;
    let rate = D::dot(c.relative_velocity, n);
    let (k_n, k_t) = p.stiffness(c.overlap, c.reduced_radius);
    let gamma_n = p.normal_damping(c.reduced_mass, k_n);
    let f_n = adhesion::normal_force(k_n * c.overlap + gamma_n * rate, p.adhesion);
    let u_t = c.relative_velocity - n * rate;
    let increment = c.displacement - n * D::dot(c.displacement, n);
    let (f_t, spring) = tangential::coulomb_spring::<D>(spring, increment, u_t, n, k_t, p.tangential_damping_ratio * gamma_n, 1.0, f64::INFINITY);
    holds(p, -k_n * c.overlap, k_t * D::norm(spring)).then(|| ContactForce { force: n * (-f_n) + f_t, moment_arm_torque: D::cross(n, f_t), normal_force: f_n, spring })
}

/// Whether a bond of pair parameters `p` holds its springs' pull −k_n ξ_n and shear κ_t |ξ_t|
/// (N): pull ≤ F_n and shear ≤ F_t.
#[inline(always)]
pub fn holds(p: &PairParams, pull: f64, shear: f64) -> bool {
    pull <= p.bond_tensile_strength && shear <= p.bond_shear_strength
}

/// Whether a pair of parameters `p` forms bonds (both strengths positive).
#[inline(always)]
pub fn bonds(p: &PairParams) -> bool {
    p.bond_tensile_strength > 0.0 && p.bond_shear_strength > 0.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::{mix, Elasticity, Material, NormalDamping};
    use crate::math::D2;
    use glam::DVec2;

    /// k_n = 10⁴ N/m, κ_t = 5·10³ N/m, no dashpots; a bond of F_n = 1 N and F_t = 0.5 N.
    fn pair() -> PairParams {
        let m = Material {
            name: "glued".into(),
            density: 2500.0,
            elasticity: Elasticity::Springs { normal_stiffness: 1e4, tangential_stiffness: 5e3 },
            friction: 0.5,
            damping: NormalDamping::Coefficient(0.0),
            tangential_damping_ratio: 0.0,
            adhesion: 0.0,
            rolling_friction: 0.0,
            rolling_damping: 0.0,
            bond_tensile_strength: 1.0,
            bond_shear_strength: 0.5,
        };
        mix(&m, &m).unwrap()
    }

    /// A contact along x at overlap ξ_n (negative: apart), at rest.
    fn at(overlap: f64) -> ContactPoint<D2> {
        ContactPoint { normal: DVec2::X, overlap, relative_velocity: DVec2::ZERO, displacement: DVec2::ZERO, reduced_mass: 1e-3, reduced_radius: 5e-4 }
    }

    /// Apart by F_n/k_n less a little it pulls with k_n ξ_n; a little more and it breaks; a
    /// spring past F_t/κ_t breaks it in shear, and below it the spring is not truncated at μ f_n.
    #[test]
    fn a_bond_pulls_until_its_strengths() {
        let p = pair();
        let f = bonded_force(&at(-0.99e-4), &p, DVec2::ZERO).expect("holds");
        assert!((f.normal_force + 0.99).abs() < 1e-12 && (f.force.x - 0.99).abs() < 1e-12, "{f:?}");
        assert!(bonded_force(&at(-1.01e-4), &p, DVec2::ZERO).is_none());
        // Pressed by 1 N, a spring of 0.9 F_t/κ_t is above μ f_n = 0.5 N · 0.5 yet holds.
        let spring = DVec2::new(0.0, 0.9 * 0.5 / 5e3);
        let f = bonded_force(&at(1e-4), &p, spring).expect("holds");
        assert!((f.force.y + 0.45).abs() < 1e-12 && f.spring == spring, "{f:?}");
        assert!(bonded_force(&at(1e-4), &p, spring * (1.02 / 0.9)).is_none());
    }
}
