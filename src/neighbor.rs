//! Grid geometry shared by both backends: the cell of a position and the cells to search.

use crate::boundary::Domain;
use crate::math::Dim;

/// A uniform cell grid over the domain whose cells are at least `cutoff` wide, so every pair closer
/// than the cutoff lies in the same or adjacent cells. Positions outside a non-periodic domain are
/// clamped to the border cells, which keeps that property.
#[derive(Clone, Copy, Debug)]
pub struct Grid<D: Dim> {
    pub lo: D::Vector,
    pub cell_size: [f64; 3],
    pub dims: [u32; 3],
    pub periodic: [bool; 3],
}

impl<D: Dim> Grid<D> {
    /// `cutoff`: the largest interaction distance (largest diameter plus the skin), m. Cells grow
    /// past the cutoff where needed to keep their number within 4 N (+ 4096), so memory follows
    /// the particles, not the box.
    pub fn new(domain: &Domain<D>, cutoff: f64, n_particles: usize) -> Self {
        let max_cells = 4.0 * n_particles as f64 + 4096.0;
        let mut size = cutoff;
        loop {
            let mut dims = [1u32; 3];
            let mut cell_size = [1.0; 3];
            for a in 0..D::DIM {
                let l = domain.length(a);
                let n = (l / size).floor().max(1.0) as u32;
                dims[a] = n;
                cell_size[a] = l / n as f64;
            }
            let grid = Self { lo: domain.lo, cell_size, dims, periodic: domain.periodic };
            if grid.n_cells() as f64 <= max_cells {
                return grid;
            }
            size *= 1.25;
        }
    }
    pub fn n_cells(&self) -> usize {
        self.dims.iter().map(|&d| d as usize).product()
    }
    /// Cell coordinates of a position.
    #[inline]
    pub fn cell_coords(&self, x: D::Vector) -> [u32; 3] {
        let mut c = [0u32; 3];
        for a in 0..D::DIM {
            let f = ((x[a] - self.lo[a]) / self.cell_size[a]).floor();
            c[a] = f.clamp(0.0, (self.dims[a] - 1) as f64) as u32;
        }
        c
    }
    #[inline]
    pub fn linear(&self, c: [u32; 3]) -> u32 {
        c[0] + self.dims[0] * (c[1] + self.dims[1] * c[2])
    }
    #[inline]
    pub fn cell_of(&self, x: D::Vector) -> u32 {
        self.linear(self.cell_coords(x))
    }
    /// Calls `visit` once for each distinct cell of the 3^D stencil around `c` (wrapping along
    /// periodic axes, clipped along the others; an axis of at most 3 cells visits all its cells).
    #[inline]
    pub fn for_each_stencil_cell(&self, c: [u32; 3], mut visit: impl FnMut(u32)) {
        let mut ranges = [[0u32; 3]; 3];
        let mut lens = [1usize; 3];
        for a in 0..3 {
            let n = self.dims[a];
            if n <= 3 {
                for k in 0..n {
                    ranges[a][k as usize] = k;
                }
                lens[a] = n as usize;
            } else {
                let mut len = 0;
                for off in [-1i64, 0, 1] {
                    let mut k = c[a] as i64 + off;
                    if self.periodic[a] {
                        k = k.rem_euclid(n as i64);
                    } else if k < 0 || k >= n as i64 {
                        continue;
                    }
                    ranges[a][len] = k as u32;
                    len += 1;
                }
                lens[a] = len;
            }
        }
        for z in &ranges[2][..lens[2]] {
            for y in &ranges[1][..lens[1]] {
                for x in &ranges[0][..lens[0]] {
                    visit(self.linear([*x, *y, *z]));
                }
            }
        }
    }
}
