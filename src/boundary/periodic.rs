//! The domain box and its periodic axes: wrapping and the minimum image convention.

use crate::math::Dim;
use serde::{Deserialize, Serialize};

/// Axis-aligned box [lo, hi) in m; a periodic axis wraps positions and uses minimum images.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct Domain<D: Dim> {
    pub lo: D::Vector,
    pub hi: D::Vector,
    pub periodic: [bool; 3],
}

impl<D: Dim> Domain<D> {
    pub fn length(&self, axis: usize) -> f64 {
        self.hi[axis] - self.lo[axis]
    }
    /// The shortest periodic image of a separation vector.
    #[inline]
    pub fn minimum_image(&self, mut d: D::Vector) -> D::Vector {
        for a in 0..D::DIM {
            if self.periodic[a] {
                let l = self.length(a);
                d[a] -= l * (d[a] / l).round();
            }
        }
        d
    }
    /// Brings a position back into [lo, hi) along the periodic axes.
    #[inline]
    pub fn wrap(&self, mut x: D::Vector) -> D::Vector {
        for a in 0..D::DIM {
            if self.periodic[a] {
                let l = self.length(a);
                x[a] -= l * ((x[a] - self.lo[a]) / l).floor();
                if x[a] >= self.hi[a] {
                    x[a] = self.lo[a];
                }
            }
        }
        x
    }
    /// Volume (2D: area × 1 m), m³.
    pub fn volume(&self) -> f64 {
        (0..D::DIM).map(|a| self.length(a)).product()
    }
}
