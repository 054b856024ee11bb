//! The stress tensor σ = (1/V) Σ_c f_c ⊗ ℓ_c (compression positive) and the seed's invariants
//! (seed: "Constitutive framework": 2D p = (σ₁+σ₂)/2, q = (σ₁−σ₂)/2, sin φ = q/p; 3D
//! p = (σ₁+σ₂+σ₃)/3, q = (σ₁−σ₃)/3, sin φ = 3q/(2p+q)).

use crate::boundary::{Domain, Wall};
use crate::contacts::ContactState;
use crate::math::Dim;
use crate::state::Particles;

pub type Tensor = [[f64; 3]; 3];

/// σ of the contact network in the volume `volume` (m³; 2D: area × 1 m). A particle pair
/// contributes −f_i ⊗ ℓ with ℓ = x_j − x_i (minimum image, so periodic boundaries are crossed
/// right) and f_i the force on i; each pair sits in both rows, hence the ½. A wall contact
/// contributes −f ⊗ (x_c − x_i), x_c the contact point at mid-overlap.
pub fn stress<D: Dim>(p: &Particles<D>, domain: &Domain<D>, walls: &[Wall<D>], time: f64, c: &ContactState<D>, volume: f64) -> Tensor {
    weighted(p, domain, walls, time, c, volume, |_, _| 1.0)
}

/// σ in the box [lo, hi): each contact's term of [`stress`] weighted by the fraction of its
/// branch segment (centre to centre, or centre to the contact point on a wall) inside the box,
/// over the box's volume. A box that holds every segment gives [`stress`] over its volume; boxes
/// that tile a volume give, weighted by their volumes, that volume's σ.
pub fn region_stress<D: Dim>(p: &Particles<D>, domain: &Domain<D>, walls: &[Wall<D>], time: f64, c: &ContactState<D>, (lo, hi): (D::Vector, D::Vector)) -> Tensor {
    let volume: f64 = (0..D::DIM).map(|a| hi[a] - lo[a]).product();
    weighted(p, domain, walls, time, c, volume, |x, l| inside_fraction::<D>(x, l, lo, hi))
}

/// The fraction of the segment x → x + l inside the box [lo, hi).
fn inside_fraction<D: Dim>(x: D::Vector, l: D::Vector, lo: D::Vector, hi: D::Vector) -> f64 {
    let (mut enter, mut leave) = (0.0f64, 1.0f64);
    for a in 0..D::DIM {
        if l[a] == 0.0 {
            if x[a] < lo[a] || x[a] >= hi[a] {
                return 0.0;
            }
            continue;
        }
        let (t0, t1) = ((lo[a] - x[a]) / l[a], (hi[a] - x[a]) / l[a]);
        enter = enter.max(t0.min(t1));
        leave = leave.min(t0.max(t1));
    }
    (leave - enter).max(0.0)
}

/// [`stress`] with each contact's term weighted by `weight(x_i, branch)`.
fn weighted<D: Dim>(
    p: &Particles<D>,
    domain: &Domain<D>,
    walls: &[Wall<D>],
    time: f64,
    c: &ContactState<D>,
    volume: f64,
    weight: impl Fn(D::Vector, D::Vector) -> f64,
) -> Tensor {
    let mut s = [[0.0; 3]; 3];
    let mut add = |f: [f64; 3], l: [f64; 3], weight: f64| {
        for a in 0..3 {
            for b in 0..3 {
                s[a][b] -= weight * f[a] * l[b] / volume;
            }
        }
    };
    for i in 0..p.len() {
        let x = p.position[i];
        for k in c.list.row(i) {
            let f = c.slot_force[k];
            if f == D::zero() {
                continue;
            }
            let j = c.list.partner[k] as usize;
            let l = domain.minimum_image(p.position[j] - x);
            add(D::to_xyz(f), D::to_xyz(l), 0.5 * weight(x, l));
        }
        let nw = walls.len();
        for (w, wall) in walls.iter().enumerate() {
            let f = c.wall_force[i * nw + w];
            if f == D::zero() {
                continue;
            }
            let overlap = p.radius[i] - wall.distance(x, time);
            let lever = wall.normal * -(p.radius[i] - 0.5 * overlap);
            add(D::to_xyz(f), D::to_xyz(lever), weight(x, lever));
        }
    }
    s
}

/// Eigenvalues of a symmetric tensor in its leading `dim` × `dim` block, largest first.
pub fn principal(t: &Tensor, dim: usize) -> Vec<f64> {
    let mut e = if dim == 2 {
        let (m, d) = (0.5 * (t[0][0] + t[1][1]), 0.5 * (t[0][0] - t[1][1]));
        let r = (d * d + t[0][1] * t[1][0]).max(0.0).sqrt();
        vec![m + r, m - r]
    } else {
        // Trigonometric solution of the characteristic cubic (Smith 1961).
        let q = (t[0][0] + t[1][1] + t[2][2]) / 3.0;
        let p1 = t[0][1] * t[0][1] + t[0][2] * t[0][2] + t[1][2] * t[1][2];
        let p2 = (t[0][0] - q).powi(2) + (t[1][1] - q).powi(2) + (t[2][2] - q).powi(2) + 2.0 * p1;
        if p2 <= 0.0 {
            vec![q; 3]
        } else {
            let pp = (p2 / 6.0).sqrt();
            let mut b = [[0.0; 3]; 3];
            for a in 0..3 {
                for c in 0..3 {
                    b[a][c] = (t[a][c] - if a == c { q } else { 0.0 }) / pp;
                }
            }
            let det = b[0][0] * (b[1][1] * b[2][2] - b[1][2] * b[2][1]) - b[0][1] * (b[1][0] * b[2][2] - b[1][2] * b[2][0])
                + b[0][2] * (b[1][0] * b[2][1] - b[1][1] * b[2][0]);
            let phi = (0.5 * det).clamp(-1.0, 1.0).acos() / 3.0;
            let e1 = q + 2.0 * pp * phi.cos();
            let e3 = q + 2.0 * pp * (phi + 2.0 * std::f64::consts::PI / 3.0).cos();
            vec![e1, 3.0 * q - e1 - e3, e3]
        }
    };
    e.sort_by(|a, b| b.total_cmp(a));
    e
}

/// (p, q, sin φ) of a stress tensor, by the seed's formulas for `dim`.
pub fn invariants(s: &Tensor, dim: usize) -> (f64, f64, f64) {
    let e = principal(s, dim);
    let (p, q, sin_phi) = if dim == 2 {
        let (p, q) = (0.5 * (e[0] + e[1]), 0.5 * (e[0] - e[1]));
        (p, q, q / p)
    } else {
        let (p, q) = ((e[0] + e[1] + e[2]) / 3.0, (e[0] - e[2]) / 3.0);
        (p, q, 3.0 * q / (2.0 * p + q))
    };
    (p, q, if p > 0.0 { sin_phi } else { 0.0 })
}
