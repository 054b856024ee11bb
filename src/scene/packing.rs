//! Particle placement: regular lattices and random sequential placement without overlap.

use crate::boundary::{Domain, Wall};
use crate::math::Dim;
use crate::neighbor::MAX_LEVELS;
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
/// wall. Hash grids by size level (cells of 2 r_max / 2^k, a sphere in the finest level whose cells
/// hold its diameter) keep each try proportional to the spheres it could touch, however wide the
/// grading.
pub struct Placer<'a, D: Dim> {
    domain: &'a Domain<D>,
    walls: &'a [Wall<D>],
    r_max: f64,
    levels: Vec<HashLevel>,
    pub position: Vec<D::Vector>,
    pub radius: Vec<f64>,
}

/// One level of the placer's hash grids.
struct HashLevel {
    /// Cell width per axis: dividing the length of a periodic axis.
    cell: [f64; 3],
    /// Cells along each periodic axis.
    wrap_cells: [i64; 3],
    /// Largest radius in the level.
    reach: f64,
    grid: HashMap<[i64; 3], Vec<usize>>,
}

impl<'a, D: Dim> Placer<'a, D> {
    /// `existing`: spheres already in the scene, which new ones must not overlap.
    pub fn new(domain: &'a Domain<D>, walls: &'a [Wall<D>], existing: &[(D::Vector, f64)], r_max: f64) -> Self {
        let r_max = existing.iter().map(|e| e.1).fold(r_max, f64::max);
        let mut p = Self { domain, walls, r_max, levels: vec![], position: vec![], radius: vec![] };
        for &(x, r) in existing {
            p.insert(x, r);
        }
        p
    }

    fn level_of(&mut self, r: f64) -> usize {
        let k = if r > 0.0 { ((self.r_max / r).log2().floor().max(0.0) as usize).min(MAX_LEVELS - 1) } else { MAX_LEVELS - 1 };
        while self.levels.len() <= k {
            let width = 2.0 * self.r_max / (1u64 << self.levels.len()) as f64;
            let mut cell = [width; 3];
            let mut wrap_cells = [1i64; 3];
            for a in 0..D::DIM {
                if self.domain.periodic[a] {
                    let n = (self.domain.length(a) / width).floor().max(1.0);
                    cell[a] = self.domain.length(a) / n;
                    wrap_cells[a] = n as i64;
                }
            }
            self.levels.push(HashLevel { cell, wrap_cells, reach: 0.0, grid: HashMap::new() });
        }
        k
    }

    fn cell_index(&self, level: &HashLevel, a: usize, y: f64) -> i64 {
        ((y - self.domain.lo[a]) / level.cell[a]).floor() as i64
    }

    fn insert(&mut self, x: D::Vector, r: f64) {
        let k = self.level_of(r);
        let mut key = [0i64; 3];
        for (a, slot) in key.iter_mut().enumerate().take(D::DIM) {
            *slot = self.cell_index(&self.levels[k], a, x[a]);
            if self.domain.periodic[a] {
                *slot = (*slot).clamp(0, self.levels[k].wrap_cells[a] - 1);
            }
        }
        let level = &mut self.levels[k];
        level.reach = level.reach.max(r);
        level.grid.entry(key).or_default().push(self.position.len());
        self.position.push(x);
        self.radius.push(r);
    }

    fn fits(&self, x: D::Vector, r: f64) -> bool {
        if self.walls.iter().any(|w| w.distance(x, 0.0) < r) {
            return false;
        }
        for level in self.levels.iter().filter(|l| !l.grid.is_empty()) {
            let h = r + level.reach;
            let range = |a: usize| -> Vec<i64> {
                if a >= D::DIM {
                    return vec![0];
                }
                let (lo, hi) = (self.cell_index(level, a, x[a] - h), self.cell_index(level, a, x[a] + h));
                if !self.domain.periodic[a] {
                    return (lo..=hi).collect();
                }
                let n = level.wrap_cells[a];
                if hi - lo + 1 >= n {
                    return (0..n).collect();
                }
                (lo..=hi).map(|k| k.rem_euclid(n)).collect()
            };
            let (rx, ry, rz) = (range(0), range(1), range(2));
            for &z in &rz {
                for &y in &ry {
                    for &xk in &rx {
                        let Some(list) = level.grid.get(&[xk, y, z]) else { continue };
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
