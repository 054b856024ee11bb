//! Grading curves (seed: "Size polydispersity"): size distributions given by their cumulative
//! volume fraction h(d) or number fraction, discretised into N_c classes of width
//! δd = (d_max − d_min)/N_c with N_p f(d) δd grains each, and the seed's descriptors d_x = h⁻¹(x),
//! C_u = d₆₀/d₁₀, C_c = d₃₀²/(d₁₀ d₆₀) and the span s = (d_max − d_min)/(d_max + d_min).

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::Deserialize;

/// A size distribution, diameters in m.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Grading {
    /// Diameters uniform in number between d_min and d_max.
    UniformDiameter { d_min: f64, d_max: f64 },
    /// h(d) linear between d_min and d_max (the seed's examples).
    UniformVolume { d_min: f64, d_max: f64 },
    /// Number-weighted lognormal: ln d normal with median `median` and deviation `sigma`,
    /// truncated to [d_min, d_max].
    Lognormal { median: f64, sigma: f64, d_min: f64, d_max: f64 },
    /// Fuller-type power law h(d) = (d^n − d_min^n)/(d_max^n − d_min^n) (n = 0.5: Fuller).
    PowerLaw { d_min: f64, d_max: f64, exponent: f64 },
    /// Discrete sizes with their fractions, by number or by volume (normalised on reading).
    Classes { diameters: Vec<f64>, fractions: Vec<f64>, by: Weight },
    /// A table of (d, h) points, h rising from 0 at the first to 1 at the last; linear in between.
    Table { d: Vec<f64>, h: Vec<f64> },
}

#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Weight {
    Number,
    Volume,
}

/// The seed's descriptors of a grading (diameters in m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Descriptors {
    pub d_min: f64,
    pub d_max: f64,
    pub d10: f64,
    pub d30: f64,
    pub d60: f64,
    /// C_u = d₆₀/d₁₀.
    pub uniformity: f64,
    /// C_c = d₃₀²/(d₁₀ d₆₀).
    pub curvature: f64,
    /// s = (d_max − d_min)/(d_max + d_min).
    pub span: f64,
}

impl Descriptors {
    fn new(d_min: f64, d_max: f64, d10: f64, d30: f64, d60: f64) -> Self {
        Self {
            d_min,
            d_max,
            d10,
            d30,
            d60,
            uniformity: d60 / d10,
            curvature: d30 * d30 / (d10 * d60),
            span: (d_max - d_min) / (d_max + d_min),
        }
    }

    /// From any cumulative volume fraction `h` on [d_min, d_max] (increasing, 0 → 1).
    fn from_h(d_min: f64, d_max: f64, h: impl Fn(f64) -> f64) -> Self {
        let inverse = |x: f64| {
            let (mut lo, mut hi) = (d_min, d_max);
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                if h(mid) < x {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            0.5 * (lo + hi)
        };
        Self::new(d_min, d_max, inverse(0.1), inverse(0.3), inverse(0.6))
    }

    /// Of a sample of diameters in dimension `dim` (volume ∝ d^dim): h is the sample's cumulative
    /// volume fraction, linear between the sorted diameters.
    pub fn of_sample(diameters: &[f64], dim: usize) -> Self {
        let mut d = diameters.to_vec();
        d.sort_by(f64::total_cmp);
        let v: Vec<f64> = d.iter().map(|x| x.powi(dim as i32)).collect();
        let total: f64 = v.iter().sum();
        let mut cum = Vec::with_capacity(d.len());
        let mut acc = 0.0;
        for &x in &v {
            acc += x;
            cum.push(acc / total);
        }
        let (d_min, d_max) = (d[0], d[d.len() - 1]);
        if d_max == d_min {
            return Self::from_h(d_min, d_max, |_| 1.0);
        }
        Self::from_h(d_min, d_max, |x| {
            let k = d.partition_point(|&y| y <= x);
            if k == 0 {
                0.0
            } else {
                cum[k - 1]
            }
        })
    }
}

/// One class of a discretised grading.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Class {
    pub d_lo: f64,
    pub d_hi: f64,
    /// Grains the target puts in the class (N_p f(d) δd, before rounding).
    pub target: f64,
    /// Grains generated.
    pub count: usize,
}

/// Number of sub-intervals per class for the numerical integrals.
const QUADRATURE: usize = 64;

impl Grading {
    /// Checks the parameters; the message names the field.
    pub fn validate(&self) -> Result<(), String> {
        let range = |a: f64, b: f64| {
            if a > 0.0 && b >= a && a.is_finite() && b.is_finite() {
                Ok(())
            } else {
                Err(format!("needs 0 < d_min ≤ d_max, got d_min = {a}, d_max = {b}"))
            }
        };
        match self {
            Grading::UniformDiameter { d_min, d_max } | Grading::UniformVolume { d_min, d_max } => range(*d_min, *d_max),
            Grading::Lognormal { median, sigma, d_min, d_max } => {
                range(*d_min, *d_max)?;
                if !(*median > 0.0 && *sigma > 0.0) {
                    return Err(format!("needs median > 0 and sigma > 0, got {median}, {sigma}"));
                }
                Ok(())
            }
            Grading::PowerLaw { d_min, d_max, exponent } => {
                range(*d_min, *d_max)?;
                if *exponent <= 0.0 {
                    return Err(format!("exponent must be > 0, got {exponent}"));
                }
                Ok(())
            }
            Grading::Classes { diameters, fractions, .. } => {
                if diameters.is_empty() || diameters.len() != fractions.len() {
                    return Err("diameters and fractions need the same, nonzero, length".into());
                }
                if diameters.iter().any(|&d| !(d > 0.0 && d.is_finite())) || fractions.iter().any(|&f| !(f >= 0.0)) {
                    return Err("diameters must be > 0 and fractions ≥ 0".into());
                }
                if fractions.iter().sum::<f64>() <= 0.0 {
                    return Err("fractions must not all be zero".into());
                }
                Ok(())
            }
            Grading::Table { d, h } => {
                if d.len() < 2 || d.len() != h.len() {
                    return Err("d and h need the same length, at least 2".into());
                }
                if d[0] <= 0.0 || d.windows(2).any(|w| w[1] <= w[0]) || h.windows(2).any(|w| w[1] < w[0]) {
                    return Err("d must increase from > 0 and h must not decrease".into());
                }
                if h[0] != 0.0 || h[h.len() - 1] != 1.0 {
                    return Err("h must go from 0 to 1".into());
                }
                Ok(())
            }
        }
    }

    /// (d_min, d_max).
    pub fn bounds(&self) -> (f64, f64) {
        match self {
            Grading::UniformDiameter { d_min, d_max }
            | Grading::UniformVolume { d_min, d_max }
            | Grading::Lognormal { d_min, d_max, .. }
            | Grading::PowerLaw { d_min, d_max, .. } => (*d_min, *d_max),
            Grading::Classes { diameters, .. } => (
                diameters.iter().cloned().fold(f64::INFINITY, f64::min),
                diameters.iter().cloned().fold(0.0, f64::max),
            ),
            Grading::Table { d, .. } => (d[0], d[d.len() - 1]),
        }
    }

    /// Unnormalised number density f(d) of a continuous grading, in dimension `dim`.
    fn number_density(&self, d: f64, dim: usize) -> f64 {
        let per_volume = 1.0 / d.powi(dim as i32);
        match self {
            Grading::UniformDiameter { .. } => 1.0,
            // dh/dd constant.
            Grading::UniformVolume { .. } => per_volume,
            Grading::Lognormal { median, sigma, .. } => {
                let z = (d / median).ln() / sigma;
                (-0.5 * z * z).exp() / d
            }
            Grading::PowerLaw { exponent, .. } => d.powf(exponent - 1.0) * per_volume,
            Grading::Table { d: ds, h } => {
                let k = ds.partition_point(|&x| x <= d).clamp(1, ds.len() - 1);
                (h[k] - h[k - 1]) / (ds[k] - ds[k - 1]) * per_volume
            }
            Grading::Classes { .. } => unreachable!("discrete"),
        }
    }

    /// The target's cumulative volume fraction h(d).
    pub fn volume_fraction_below(&self, d: f64, dim: usize) -> f64 {
        match self {
            Grading::Classes { diameters, fractions, by } => {
                let v = |k: usize| match by {
                    Weight::Number => fractions[k] * diameters[k].powi(dim as i32),
                    Weight::Volume => fractions[k],
                };
                let total: f64 = (0..diameters.len()).map(v).sum();
                (0..diameters.len()).filter(|&k| diameters[k] <= d).map(v).sum::<f64>() / total
            }
            _ => {
                let (d_min, d_max) = self.bounds();
                if d_max == d_min {
                    return if d >= d_max { 1.0 } else { 0.0 };
                }
                let vol = |a: f64, b: f64| integrate(|x| self.number_density(x, dim) * x.powi(dim as i32), a, b, 4 * QUADRATURE);
                vol(d_min, d.clamp(d_min, d_max)) / vol(d_min, d_max)
            }
        }
    }

    /// The target's cumulative number fraction F(d) (continuous gradings), for statistical tests.
    pub fn number_fraction_below(&self, d: f64, dim: usize) -> f64 {
        let (d_min, d_max) = self.bounds();
        let n = |a: f64, b: f64| integrate(|x| self.number_density(x, dim), a, b, 4 * QUADRATURE);
        n(d_min, d.clamp(d_min, d_max)) / n(d_min, d_max)
    }

    /// The target's descriptors.
    pub fn descriptors(&self, dim: usize) -> Descriptors {
        let (d_min, d_max) = self.bounds();
        if let Grading::Classes { .. } = self {
            // A step function: d_x is the smallest listed size whose h reaches x.
            let mut sizes = match self {
                Grading::Classes { diameters, .. } => diameters.clone(),
                _ => unreachable!(),
            };
            sizes.sort_by(f64::total_cmp);
            let at = |x: f64| {
                *sizes.iter().find(|&&d| self.volume_fraction_below(d, dim) >= x - 1e-12).unwrap_or(&d_max)
            };
            return Descriptors::new(d_min, d_max, at(0.1), at(0.3), at(0.6));
        }
        Descriptors::from_h(d_min, d_max, |d| self.volume_fraction_below(d, dim))
    }

    /// The seed's discretisation: `n_classes` classes of equal width, N_p f(d) δd grains in each
    /// (rounded by largest remainder, so the total is `n`), diameters drawn from f(d) within a
    /// class.
    /// Discrete gradings use their own sizes as classes. Returns the diameters, largest first, and
    /// the classes.
    pub fn sample(&self, n: usize, n_classes: usize, dim: usize, rng: &mut ChaCha8Rng) -> (Vec<f64>, Vec<Class>) {
        let (d_min, d_max) = self.bounds();
        let (edges, weights): (Vec<(f64, f64)>, Vec<f64>) = match self {
            Grading::Classes { diameters, fractions, by } => diameters
                .iter()
                .zip(fractions)
                .map(|(&d, &f)| ((d, d), if *by == Weight::Volume { f / d.powi(dim as i32) } else { f }))
                .unzip(),
            _ if d_max == d_min => (vec![(d_min, d_max)], vec![1.0]),
            _ => {
                let width = (d_max - d_min) / n_classes as f64;
                (0..n_classes)
                    .map(|k| {
                        let (a, b) = (d_min + k as f64 * width, d_min + (k + 1) as f64 * width);
                        ((a, b), integrate(|x| self.number_density(x, dim), a, b, QUADRATURE))
                    })
                    .unzip()
            }
        };
        let total: f64 = weights.iter().sum();
        let targets: Vec<f64> = weights.iter().map(|w| n as f64 * w / total).collect();
        let counts = largest_remainder(&targets, n);
        let mut diameters = Vec::with_capacity(n);
        for (&(a, b), &c) in edges.iter().zip(&counts) {
            if b > a {
                // Within the class, d is drawn from f(d) by inverting its cumulative integral,
                // tabulated at QUADRATURE points (piecewise linear in between).
                let xs: Vec<f64> = (0..=QUADRATURE).map(|k| a + (b - a) * k as f64 / QUADRATURE as f64).collect();
                let mut cdf = vec![0.0];
                for w in xs.windows(2) {
                    let last = cdf[cdf.len() - 1];
                    cdf.push(last + integrate(|x| self.number_density(x, dim), w[0], w[1], 4));
                }
                let total = cdf[QUADRATURE];
                for _ in 0..c {
                    let u = rng.gen_range(0.0..total);
                    let k = cdf.partition_point(|&y| y <= u).clamp(1, QUADRATURE);
                    let t = (u - cdf[k - 1]) / (cdf[k] - cdf[k - 1]).max(f64::MIN_POSITIVE);
                    diameters.push(xs[k - 1] + t * (xs[k] - xs[k - 1]));
                }
            } else {
                diameters.extend(std::iter::repeat_n(a, c));
            }
        }
        diameters.sort_by(|x, y| y.total_cmp(x));
        let classes = edges
            .iter()
            .zip(targets.iter().zip(&counts))
            .map(|(&(d_lo, d_hi), (&target, &count))| Class { d_lo, d_hi, target, count })
            .collect();
        (diameters, classes)
    }
}

/// Integer counts summing to `n` that follow `targets` (largest remainder rounding).
fn largest_remainder(targets: &[f64], n: usize) -> Vec<usize> {
    let mut counts: Vec<usize> = targets.iter().map(|t| t.floor() as usize).collect();
    let mut order: Vec<usize> = (0..targets.len()).collect();
    order.sort_by(|&a, &b| (targets[b] - targets[b].floor()).total_cmp(&(targets[a] - targets[a].floor())));
    let missing = n.saturating_sub(counts.iter().sum());
    for &k in order.iter().take(missing) {
        counts[k] += 1;
    }
    counts
}

/// Simpson's rule with `steps` (even) sub-intervals.
fn integrate(f: impl Fn(f64) -> f64, a: f64, b: f64, steps: usize) -> f64 {
    if b <= a {
        return 0.0;
    }
    let h = (b - a) / steps as f64;
    let mut s = f(a) + f(b);
    for k in 1..steps {
        s += f(a + k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 };
    }
    s * h / 3.0
}
