//! The domain box and its periodic axes: wrapping and the minimum image convention.

pub use super::lees_edwards::LeesEdwards;
use crate::math::Dim;
use serde::{Deserialize, Serialize};

/// Axis-aligned box [lo, hi) in m; a periodic axis wraps positions and uses minimum images.
#[derive(Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct Domain<D: Dim> {
    pub lo: D::Vector,
    pub hi: D::Vector,
    pub periodic: [bool; 3],
    /// Lees–Edwards simple shear of the periodic x and y axes (none: rate 0).
    #[serde(default)]
    pub shear: LeesEdwards,
}

/// As derived, with the shear only where there is one: a checkpoint's record of an unsheared
/// domain reads as before the shear was built.
impl<D: Dim> std::fmt::Debug for Domain<D> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut s = f.debug_struct("Domain");
        s.field("lo", &self.lo).field("hi", &self.hi).field("periodic", &self.periodic);
        if self.shear != LeesEdwards::default() {
            s.field("shear", &self.shear);
        }
        s.finish()
    }
}

impl<D: Dim> Domain<D> {
    pub fn length(&self, axis: usize) -> f64 {
        self.hi[axis] - self.lo[axis]
    }
    /// The shortest periodic image of a separation vector: d − L round(d/L) per periodic axis.
    /// Within half a length, round gives ±0 and the result is d + 0, the same bits without the
    /// rounding call (which costs a library call on baseline x86-64 and spills the caller).
    #[inline]
    pub fn minimum_image(&self, mut d: D::Vector) -> D::Vector {
        if self.shear.offset != 0.0 {
            d = self.shear.nearest_row::<D>(d, self.length(1));
        }
        for a in 0..D::DIM {
            if self.periodic[a] {
                let l = self.length(a);
                let y = d[a] / l;
                d[a] = if y.abs() < 0.5 { d[a] + 0.0 } else { far_image(d[a], l, y) };
            }
        }
        d
    }
    /// Brings a position back into [lo, hi) along the periodic axes: x − L floor((x − lo)/L), and
    /// lo where that rounds up to hi. Inside the box (above lo, so that a −0 is wrapped as before)
    /// floor gives 0 and x stays, without the call.
    #[inline]
    pub fn wrap(&self, mut x: D::Vector) -> D::Vector {
        if self.shear.offset != 0.0 {
            x = self.shear.into_row::<D>(x, self.lo[1], self.hi[1]);
        }
        for a in 0..D::DIM {
            if self.periodic[a] {
                let l = self.length(a);
                let y = (x[a] - self.lo[a]) / l;
                if !(y > 0.0 && y < 1.0) {
                    x[a] = wrap_outside(x[a], l, y);
                }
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

/// [`Domain::minimum_image`] of one component more than half a length L away (y = d/L).
#[cold]
#[inline(never)]
fn far_image(d: f64, l: f64, y: f64) -> f64 {
    d - l * y.round()
}

/// [`Domain::wrap`] of one coordinate x outside the box (y = (x − lo)/L).
#[cold]
#[inline(never)]
fn wrap_outside(x: f64, l: f64, y: f64) -> f64 {
    x - l * y.floor()
}
