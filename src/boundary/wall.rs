//! Plane walls: a point, an inward unit normal, an imposed velocity (m/s) and a material.
//! A wall is an infinite-mass contact partner under the particles' contact law.

use crate::math::Dim;
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct Wall<D: Dim> {
    /// A point of the plane at t = 0, m.
    pub point: D::Vector,
    /// Unit normal pointing into the domain.
    pub normal: D::Vector,
    /// Imposed velocity, m/s.
    pub velocity: D::Vector,
    pub material: u32,
}

impl<D: Dim> Wall<D> {
    /// The plane's point at time t (s).
    #[inline]
    pub fn point_at(&self, t: f64) -> D::Vector {
        self.point + self.velocity * t
    }
    /// Signed distance (m) of a position from the plane at time t, positive inside.
    #[inline]
    pub fn distance(&self, x: D::Vector, t: f64) -> f64 {
        D::dot(x - self.point_at(t), self.normal)
    }
}
