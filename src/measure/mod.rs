//! Measurements of the seed's constitutive framework, computed on the host from either backend's
//! state: stress ([`stress`]), the contact network ([`network`]) and the packing fraction.

pub mod network;
pub mod stress;

use crate::boundary::{Domain, Wall};
use crate::cpu::ContactState;
use crate::math::Dim;
use crate::state::Particles;

/// What a series row gains from the measurements.
pub struct Measurements {
    pub stress: stress::Tensor,
    pub pressure: f64,
    pub deviator: f64,
    pub sin_phi: f64,
    /// Σ V_i / V over the domain.
    pub packing_fraction: f64,
    pub network: network::Network,
}

pub fn measure<D: Dim>(p: &Particles<D>, domain: &Domain<D>, walls: &[Wall<D>], time: f64, c: &ContactState<D>) -> Measurements {
    let volume = domain.volume();
    let s = stress::stress(p, domain, walls, time, c, volume);
    let (pressure, deviator, sin_phi) = stress::invariants(&s, D::DIM);
    Measurements {
        stress: s,
        pressure,
        deviator,
        sin_phi,
        packing_fraction: p.radius.iter().map(|&r| D::volume(r)).sum::<f64>() / volume,
        network: network::network(p, domain, c, walls.len()),
    }
}
