//! Particle placement: regular lattices and random sequential placement without overlap.

use crate::boundary::{Domain, Wall};
use crate::math::Dim;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use std::collections::HashMap;

/// Centres of a square (2D) or simple cubic (3D) lattice, x fastest.
pub fn lattice<D: Dim>(origin: D::Vector, counts: &[u32], spacing: f64) -> Vec<D::Vector> {
    let total: usize = counts.iter().map(|&c| c as usize).product();
    (0..total)
        .map(|mut k| {
            let mut x = origin;
            for (a, &c) in counts.iter().enumerate() {
                x[a] += spacing * (k % c as usize) as f64;
                k /= c as usize;
            }
            x
        })
        .collect()
}

/// Radii with diameters uniform in [2 r_min, 2 r_max], largest first (placement succeeds more
/// often that way).
pub fn uniform_radii(rng: &mut ChaCha8Rng, count: usize, r_min: f64, r_max: f64) -> Vec<f64> {
    let mut r: Vec<f64> =
        (0..count).map(|_| if r_max > r_min { rng.gen_range(r_min..=r_max) } else { r_min }).collect();
    r.sort_by(|a, b| b.total_cmp(a));
    r
}

/// Random sequential placement: each new sphere tries up to `max_attempts` uniform positions in
/// the region (shrunk by its radius) and takes the first that overlaps no placed sphere and no
/// wall. A hash grid of cell 2 r_max keeps each try O(1).
pub struct Placer<'a, D: Dim> {
    domain: &'a Domain<D>,
    walls: &'a [Wall<D>],
    /// Cell width per axis: at least 2 r_max, and dividing the length of a periodic axis.
    cell: [f64; 3],
    /// Cells along each periodic axis.
    wrap_cells: [i64; 3],
    grid: HashMap<[i64; 3], Vec<usize>>,
    pub position: Vec<D::Vector>,
    pub radius: Vec<f64>,
}

impl<'a, D: Dim> Placer<'a, D> {
    /// `existing`: spheres already in the scene, which new ones must not overlap.
    pub fn new(domain: &'a Domain<D>, walls: &'a [Wall<D>], existing: &[(D::Vector, f64)], r_max: f64) -> Self {
        let all_max = existing.iter().map(|e| e.1).fold(r_max, f64::max);
        let mut cell = [2.0 * all_max; 3];
        let mut wrap_cells = [1i64; 3];
        for a in 0..D::DIM {
            if domain.periodic[a] {
                let n = (domain.length(a) / cell[a]).floor().max(1.0);
                cell[a] = domain.length(a) / n;
                wrap_cells[a] = n as i64;
            }
        }
        let mut p = Self {
            domain,
            walls,
            cell,
            wrap_cells,
            grid: HashMap::new(),
            position: vec![],
            radius: vec![],
        };
        for &(x, r) in existing {
            p.insert(x, r);
        }
        p
    }

    fn key(&self, x: D::Vector) -> [i64; 3] {
        let mut k = [0i64; 3];
        for (a, slot) in k.iter_mut().enumerate().take(D::DIM) {
            *slot = ((x[a] - self.domain.lo[a]) / self.cell[a]).floor() as i64;
            if self.domain.periodic[a] {
                *slot = (*slot).clamp(0, self.wrap_cells[a] - 1);
            }
        }
        k
    }

    fn insert(&mut self, x: D::Vector, r: f64) {
        let k = self.key(x);
        self.grid.entry(k).or_default().push(self.position.len());
        self.position.push(x);
        self.radius.push(r);
    }

    fn fits(&self, x: D::Vector, r: f64) -> bool {
        if self.walls.iter().any(|w| w.distance(x, 0.0) < r) {
            return false;
        }
        let k = self.key(x);
        let range = |a: usize| -> Vec<i64> {
            if a >= D::DIM {
                return vec![0];
            }
            let n = self.wrap_cells[a];
            let mut v: Vec<i64> = (-1..=1)
                .map(|o| if self.domain.periodic[a] { (k[a] + o).rem_euclid(n) } else { k[a] + o })
                .collect();
            v.sort_unstable();
            v.dedup();
            v
        };
        for z in range(2) {
            for y in range(1) {
                for xk in range(0) {
                    let key = [xk, y, z];
                    if let Some(list) = self.grid.get(&key) {
                        for &j in list {
                            let d = self.domain.minimum_image(self.position[j] - x);
                            let s = self.radius[j] + r;
                            if D::dot(d, d) < s * s {
                                return false;
                            }
                        }
                    }
                }
            }
        }
        true
    }

    /// Places spheres of the given radii in [lo, hi]; returns how many were placed before one
    /// failed `max_attempts` times.
    pub fn place(&mut self, rng: &mut ChaCha8Rng, radii: &[f64], lo: D::Vector, hi: D::Vector, max_attempts: u32) -> usize {
        for (placed, &r) in radii.iter().enumerate() {
            let mut ok = false;
            for _ in 0..max_attempts {
                let mut x = lo;
                for a in 0..D::DIM {
                    let (a0, a1) = if self.domain.periodic[a] { (lo[a], hi[a]) } else { (lo[a] + r, hi[a] - r) };
                    if a1 < a0 {
                        return placed;
                    }
                    x[a] = if a1 > a0 { rng.gen_range(a0..a1) } else { a0 };
                }
                let x = self.domain.wrap(x);
                if self.fits(x, r) {
                    self.insert(x, r);
                    ok = true;
                    break;
                }
            }
            if !ok {
                return placed;
            }
        }
        radii.len()
    }
}
