//! Helpers shared by the test binaries: small models built without a scene file.
#![allow(dead_code)]

use sable::boundary::{Domain, Wall};
use sable::material::{Material, NormalDamping, PairTable, RestitutionMapping};
use sable::math::Dim;
use sable::model::Model;

/// Glass-like material: ρ = 2500 kg/m³, κ_t = 2/7 k_n.
pub fn material(normal_stiffness: f64, restitution: f64, friction: f64, mapping: RestitutionMapping) -> Material {
    Material {
        name: "m".into(),
        density: 2500.0,
        normal_stiffness,
        tangential_stiffness: 2.0 / 7.0 * normal_stiffness,
        friction,
        damping: NormalDamping::Restitution { restitution, mapping },
        tangential_damping_ratio: 0.0,
    }
}

/// An undamped material (γ_n = 0).
pub fn elastic(normal_stiffness: f64) -> Material {
    Material { damping: NormalDamping::Coefficient(0.0), ..material(normal_stiffness, 1.0, 0.0, RestitutionMapping::Seed) }
}

/// A vector with the given leading components (the rest zero).
pub fn vec_of<D: Dim>(c: &[f64]) -> D::Vector {
    let mut v = D::zero();
    for (a, &x) in c.iter().enumerate().take(D::DIM) {
        v[a] = x;
    }
    v
}

/// A cube [lo, hi]^D.
pub fn cube<D: Dim>(lo: f64, hi: f64, periodic: bool) -> Domain<D> {
    let mut p = [false; 3];
    for flag in p.iter_mut().take(D::DIM) {
        *flag = periodic;
    }
    Domain { lo: vec_of::<D>(&[lo; 3]), hi: vec_of::<D>(&[hi; 3]), periodic: p }
}

/// A floor wall at height 0 of the last axis (gravity's axis).
pub fn floor<D: Dim>() -> Wall<D> {
    let mut n = D::zero();
    n[D::DIM - 1] = 1.0;
    Wall { point: D::zero(), normal: n, velocity: D::zero(), material: 0 }
}

pub fn model<D: Dim>(m: &Material, domain: Domain<D>, walls: Vec<Wall<D>>, gravity: D::Vector, dt: f64, skin: f64) -> Model<D> {
    let pairs = PairTable::new(std::slice::from_ref(m)).unwrap();
    let friction = pairs.has_friction();
    Model { domain, walls, gravity, pairs, dt, skin, friction }
}

/// Gravity of 9.81 m/s² along −(last axis).
pub fn gravity<D: Dim>() -> D::Vector {
    let mut g = D::zero();
    g[D::DIM - 1] = -9.81;
    g
}
