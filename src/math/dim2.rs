//! 2D: disks in the xy plane, with a scalar angular velocity about z.

use super::Dim;
use glam::DVec2;

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct D2;

impl Dim for D2 {
    const DIM: usize = 2;
    const ANG_DIM: usize = 1;
    const INERTIA_FACTOR: f64 = 0.5;
    const KISSING_NUMBER: f64 = 6.0;
    type Vector = DVec2;
    type AngVector = f64;

    fn dot(a: DVec2, b: DVec2) -> f64 {
        a.dot(b)
    }
    fn ang_dot(a: f64, b: f64) -> f64 {
        a * b
    }
    fn ang_cross(w: f64, r: DVec2) -> DVec2 {
        DVec2::new(-w * r.y, w * r.x)
    }
    fn cross(r: DVec2, f: DVec2) -> f64 {
        r.perp_dot(f)
    }
    fn volume(radius: f64) -> f64 {
        std::f64::consts::PI * radius * radius
    }
    fn from_slice(v: &[f64]) -> Option<DVec2> {
        (v.len() == 2).then(|| DVec2::new(v[0], v[1]))
    }
    fn ang_from_slice(v: &[f64]) -> Option<f64> {
        (v.len() == 1).then(|| v[0])
    }
    fn to_xyz(v: DVec2) -> [f64; 3] {
        [v.x, v.y, 0.0]
    }
    fn ang_to_xyz(w: f64) -> [f64; 3] {
        [0.0, 0.0, w]
    }
}
