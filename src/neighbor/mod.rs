//! Grid geometry shared by both backends: a hierarchy of cell grids, one per size level, the cell
//! of a particle and the cells to search (Ogarko & Luding's hierarchical grid: the cost follows the
//! number of neighbours, not (d_max/d_min)^D).

pub mod list;

use crate::boundary::Domain;
use crate::math::Dim;

/// Most size levels; radii beyond r_min · 2^MAX_LEVELS share the last one.
/// keep in sync with shaders/shared/common.wgsl (MAX_LEVELS)
pub const MAX_LEVELS: usize = 12;

/// Search half-widths are widened by this factor so that the f32 cell ranges of the GPU never
/// miss a partner its distance test accepts.
const REACH_MARGIN: f64 = 1.001;

/// A uniform cell grid over the domain whose cells are at least `cutoff` wide. Positions outside a
/// non-periodic domain are clamped to the border cells.
#[derive(Clone, Copy, Debug)]
pub struct Grid<D: Dim> {
    pub lo: D::Vector,
    pub cell_size: [f64; 3],
    pub dims: [u32; 3],
    pub periodic: [bool; 3],
}

impl<D: Dim> Grid<D> {
    /// `cutoff`: the largest interaction distance within the level (its largest diameter plus the
    /// skin), m; 0 gives one cell per axis. Cells grow past the cutoff where needed to keep their number within 4 N (+ 4096),
    /// so memory follows the particles, not the box.
    pub fn new(domain: &Domain<D>, cutoff: f64, n_particles: usize) -> Self {
        let max_cells = 4.0 * n_particles as f64 + 4096.0;
        let whole = (0..D::DIM).map(|a| domain.length(a)).fold(0.0, f64::max);
        let mut size = if cutoff > 0.0 { cutoff } else { whole };
        loop {
            let mut dims = [1u32; 3];
            let mut cell_size = [1.0; 3];
            // Counted in f64: a tiny cutoff in a large box must not overflow the product.
            let mut cells = 1.0;
            for a in 0..D::DIM {
                let l = domain.length(a);
                let n = (l / size).floor().max(1.0);
                cells *= n;
                dims[a] = n as u32;
                cell_size[a] = l / n;
            }
            if cells <= max_cells {
                return Self { lo: domain.lo, cell_size, dims, periodic: domain.periodic };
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
    /// The cells along axis `a` that hold positions within `h` of `x`: (first, count), the first
    /// possibly negative or past the end on a periodic axis (wrap it); a periodic axis the range
    /// covers entirely gives each cell once.
    #[inline]
    pub fn axis_range(&self, a: usize, x: f64, h: f64) -> (i64, i64) {
        if a >= D::DIM {
            return (0, 1);
        }
        let n = self.dims[a] as i64;
        let cell = |y: f64| (((y - self.lo[a]) / self.cell_size[a]).floor().clamp(-2.0 * n as f64, 2.0 * n as f64)) as i64;
        let (lo, hi) = (cell(x - h), cell(x + h));
        if self.periodic[a] {
            if hi - lo + 1 >= n { (0, n) } else { (lo, hi - lo + 1) }
        } else {
            let (lo, hi) = (lo.max(0), hi.min(n - 1));
            (lo, (hi - lo + 1).max(0))
        }
    }
    /// Calls `visit(first, count)` for the runs of consecutive cells (in the linear order) that
    /// together hold each distinct cell with positions within `h` of `x` (per axis) once: a run
    /// per row of cells along the first axis, two where the row wraps around a periodic axis.
    /// With a Lees–Edwards `shift` δ ≠ 0 (m), a row reached across the y boundary is searched
    /// about x ∓ δ, where its images lie ([`crate::boundary::LeesEdwards`]); where the rows
    /// reached cover the whole y axis, whole rows are searched.
    #[inline]
    pub fn for_each_run_within(&self, x: D::Vector, h: f64, shift: f64, mut visit: impl FnMut(u32, u32)) {
        let mut r: [(i64, i64); 3] = std::array::from_fn(|a| self.axis_range(a, if a < D::DIM { x[a] } else { 0.0 }, h));
        let (n_x, n_y) = (self.dims[0] as i64, self.dims[1] as i64);
        let sheared = shift != 0.0 && r[1].1 < n_y;
        if shift != 0.0 && !sheared {
            r[0] = (0, n_x);
        }
        // A run of `count` cells along x from `first` (wrapped once), in row `row`.
        let mut runs = |row: u32, (first, count): (i64, i64)| {
            let (first, count) = (first.rem_euclid(n_x) as u32, count as u32);
            let before_end = self.dims[0] - first;
            if count <= before_end {
                visit(row + first, count);
            } else {
                visit(row + first, before_end);
                visit(row, count - before_end);
            }
        };
        // Each axis's first cell wrapped once; the next ones step on and wrap by a comparison
        // (a range holds each cell of its axis at most once).
        let first: [u32; 3] = std::array::from_fn(|a| r[a].0.rem_euclid(self.dims[a] as i64) as u32);
        let step = |a: usize, k: u32| if k + 1 == self.dims[a] { 0 } else { k + 1 };
        let mut z = first[2];
        for _ in 0..r[2].1 {
            let mut y = first[1];
            for raw in r[1].0..r[1].0 + r[1].1 {
                let row = self.linear([0, y, z]);
                let across = raw.div_euclid(n_y);
                if sheared && across != 0 {
                    runs(row, self.axis_range(0, x[0] - across as f64 * shift, h));
                } else {
                    runs(row, r[0]);
                }
                y = step(1, y);
            }
            z = step(2, z);
        }
    }
}

/// One size level: the grains whose radius (as f32) is at most `bound` and above the previous
/// level's bound, binned in a grid sized to their largest diameter.
#[derive(Clone, Copy, Debug)]
pub struct Level<D: Dim> {
    pub grid: Grid<D>,
    /// Upper radius bound, compared in f32 so that both backends assign the same level, m.
    pub bound: f32,
    /// Largest radius in the level, m.
    pub reach: f64,
    /// Index of the level's first cell in the concatenated cell array.
    pub first_cell: u32,
}

/// The levels of a packing: radii from r_min to 2 r_min in level 0, to 4 r_min in level 1, …
/// (empty levels dropped). A grain searches its own and the finer levels, the cells within
/// r_i + R_ℓ + skin, so each pair is found once and the cells visited follow the neighbours.
#[derive(Clone, Debug)]
pub struct Hierarchy<D: Dim> {
    pub levels: Vec<Level<D>>,
    pub skin: f64,
}

impl<D: Dim> Hierarchy<D> {
    pub fn new(domain: &Domain<D>, radius: &[f64], skin: f64) -> Self {
        Self::with_max_levels(domain, radius, skin, MAX_LEVELS)
    }
    /// At most `max_levels` levels (1: a uniform grid sized to the largest grain, for comparison).
    pub fn with_max_levels(domain: &Domain<D>, radius: &[f64], skin: f64, max_levels: usize) -> Self {
        let top = max_levels.clamp(1, MAX_LEVELS) - 1;
        let r_min = radius.iter().cloned().fold(f64::INFINITY, f64::min);
        let raw_level = |r: f64| -> usize {
            if !(r_min > 0.0) || r <= 2.0 * r_min {
                return 0;
            }
            ((r / r_min).log2().ceil() as usize - 1).min(top)
        };
        let mut count = [0usize; MAX_LEVELS];
        let mut reach = [0.0f64; MAX_LEVELS];
        let mut bound = [0.0f32; MAX_LEVELS];
        for &r in radius {
            let l = raw_level(r);
            count[l] += 1;
            reach[l] = reach[l].max(r);
            bound[l] = bound[l].max(r as f32);
        }
        let mut levels = vec![];
        for l in (0..MAX_LEVELS).filter(|&l| count[l] > 0) {
            let grid = Grid::new(domain, 2.0 * reach[l] + skin, count[l]);
            levels.push(Level { grid, bound: bound[l], reach: reach[l], first_cell: 0 });
        }
        if levels.is_empty() {
            levels.push(Level { grid: Grid::new(domain, 0.0, 0), bound: 0.0, reach: 0.0, first_cell: 0 });
        }
        levels.last_mut().unwrap().bound = f32::INFINITY;
        // The reach is taken again from the final assignment (by f32 bound), which may move a
        // grain at a bound's rounding edge to the level below its raw one.
        let mut first = 0u32;
        for level in &mut levels {
            level.first_cell = first;
            level.reach = 0.0;
            first += level.grid.n_cells() as u32;
        }
        let mut h = Self { levels, skin };
        for &r in radius {
            let l = h.level_index(r);
            h.levels[l].reach = h.levels[l].reach.max(r);
        }
        h
    }
    pub fn n_cells(&self) -> usize {
        self.levels.iter().map(|l| l.grid.n_cells()).sum()
    }
    /// The level of a grain of radius `r`: the first whose bound (f32) is not below r (as f32).
    #[inline]
    pub fn level_index(&self, r: f64) -> usize {
        let r = r as f32;
        self.levels.iter().position(|l| r <= l.bound).unwrap_or(self.levels.len() - 1)
    }
    /// Index of the cell of a grain in the concatenated cell array.
    #[inline]
    pub fn cell_of(&self, x: D::Vector, r: f64) -> u32 {
        let level = &self.levels[self.level_index(r)];
        level.first_cell + level.grid.cell_of(x)
    }
    /// Calls `visit(first, count, own)` with runs of consecutive cells (concatenated indices) that
    /// hold, once each, every cell of the grain's own and finer levels that may hold a partner of
    /// a grain of radius `r` at `x`: per level, the cells within (r + R_ℓ + skin) of x; `own`
    /// marks the grain's own level; `shift` the domain's Lees–Edwards offset. A pair of different levels is
    /// found from the coarser grain and a pair in one level from both (keep the higher index):
    /// each pair once, and a small grain never walks the cells of the coarse levels.
    #[inline]
    pub fn for_each_candidate_run(&self, x: D::Vector, r: f64, shift: f64, mut visit: impl FnMut(u32, u32, bool)) {
        let own = self.level_index(r);
        for (l, level) in self.levels[..=own].iter().enumerate() {
            let h = (r + level.reach + self.skin) * REACH_MARGIN;
            level.grid.for_each_run_within(x, h, shift, |first, count| visit(level.first_cell + first, count, l == own));
        }
    }
}
