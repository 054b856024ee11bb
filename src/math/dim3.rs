//! 3D: spheres, with a vector angular velocity.

use super::Dim;
use glam::DVec3;

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct D3;

impl Dim for D3 {
    const DIM: usize = 3;
    const ANG_DIM: usize = 3;
    const INERTIA_FACTOR: f64 = 0.4;
    const KISSING_NUMBER: f64 = 12.0;
    type Vector = DVec3;
    type AngVector = DVec3;

    fn dot(a: DVec3, b: DVec3) -> f64 {
        a.dot(b)
    }
    fn ang_dot(a: DVec3, b: DVec3) -> f64 {
        a.dot(b)
    }
    fn ang_cross(w: DVec3, r: DVec3) -> DVec3 {
        w.cross(r)
    }
    fn cross(r: DVec3, f: DVec3) -> DVec3 {
        r.cross(f)
    }
    fn volume(radius: f64) -> f64 {
        4.0 / 3.0 * std::f64::consts::PI * radius.powi(3)
    }
    fn from_slice(v: &[f64]) -> Option<DVec3> {
        (v.len() == 3).then(|| DVec3::new(v[0], v[1], v[2]))
    }
    fn ang_from_slice(v: &[f64]) -> Option<DVec3> {
        Self::from_slice(v)
    }
    fn to_xyz(v: DVec3) -> [f64; 3] {
        v.to_array()
    }
    fn ang_to_xyz(w: DVec3) -> [f64; 3] {
        w.to_array()
    }
}
