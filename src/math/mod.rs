//! Dimension abstraction: one generic code base for 2D disks and 3D spheres (rapier's vocabulary).
//!
//! What differs between the two is written twice, in [`dim2`] and [`dim3`]; everything else is
//! generic over `D: Dim`.

mod dim2;
mod dim3;

pub use dim2::D2;
pub use dim3::D3;

use serde::{de::DeserializeOwned, Serialize};
use std::fmt::Debug;
use std::ops::{Add, AddAssign, Index, IndexMut, Mul, Neg, Sub, SubAssign};

/// Arithmetic shared by translational and angular vectors.
pub trait VectorOps:
    Copy
    + Debug
    + Default
    + PartialEq
    + Send
    + Sync
    + Serialize
    + DeserializeOwned
    + Add<Output = Self>
    + Sub<Output = Self>
    + Neg<Output = Self>
    + Mul<f64, Output = Self>
    + AddAssign
    + SubAssign
    + 'static
{
}
impl<T> VectorOps for T where
    T: Copy
        + Debug
        + Default
        + PartialEq
        + Send
        + Sync
        + Serialize
        + DeserializeOwned
        + Add<Output = T>
        + Sub<Output = T>
        + Neg<Output = T>
        + Mul<f64, Output = T>
        + AddAssign
        + SubAssign
        + 'static
{
}

/// A spatial dimension: 2 (disks, 3 degrees of freedom) or 3 (spheres, 6).
pub trait Dim: Copy + Debug + Default + PartialEq + Send + Sync + 'static {
    /// Number of translational degrees of freedom.
    const DIM: usize;
    /// Number of rotational degrees of freedom (1 in 2D, 3 in 3D).
    const ANG_DIM: usize;
    /// Position, velocity, force.
    type Vector: VectorOps + Index<usize, Output = f64> + IndexMut<usize>;
    /// Angular velocity, torque: a scalar in 2D, a vector in 3D.
    type AngVector: VectorOps;

    fn dot(a: Self::Vector, b: Self::Vector) -> f64;
    fn ang_dot(a: Self::AngVector, b: Self::AngVector) -> f64;
    /// ω × r: the velocity of a point at lever r on a body spinning at ω.
    fn ang_cross(w: Self::AngVector, r: Self::Vector) -> Self::Vector;
    /// r × f: the moment of a force f applied at lever r.
    fn cross(r: Self::Vector, f: Self::Vector) -> Self::AngVector;
    /// Volume of a particle of radius r (2D: area of a disk of unit thickness, m² × 1 m).
    fn volume(radius: f64) -> f64;
    /// I / (m r²): 1/2 for a disk, 2/5 for a sphere.
    const INERTIA_FACTOR: f64;
    /// The most equal grains that can touch one (the kissing number): 6 disks, 12 spheres.
    const KISSING_NUMBER: f64;
    /// Builds a vector from `DIM` components; `None` if the slice has another length.
    fn from_slice(v: &[f64]) -> Option<Self::Vector>;
    /// Builds an angular vector from `ANG_DIM` components.
    fn ang_from_slice(v: &[f64]) -> Option<Self::AngVector>;
    /// Pads to x, y, z (z = 0 in 2D), for output.
    fn to_xyz(v: Self::Vector) -> [f64; 3];
    /// Pads to wx, wy, wz (wx = wy = 0 in 2D), for output.
    fn ang_to_xyz(w: Self::AngVector) -> [f64; 3];

    fn zero() -> Self::Vector {
        Self::Vector::default()
    }
    fn norm(v: Self::Vector) -> f64 {
        Self::dot(v, v).sqrt()
    }
}
