//! Contact parameters: materials, their pairwise mixing, damping from restitution, contact time and
//! the stable time step (seed: "Linear dashpot model", "time step").

use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// How a requested restitution coefficient e_n becomes a damping ratio ζ = γ_n / (2 √(k_n m)).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum RestitutionMapping {
    /// The seed's formula e_n = exp(−π γ/(2m) / √(k/m − (γ/2m)²)), exact for the unclamped law.
    /// With the max(0, ·) clamp the measured e_n comes out higher (see [`clamped_restitution`]).
    #[default]
    Seed,
    /// Inverts the clamped law, so the measured restitution equals the requested one.
    Clamped,
}

/// Parameters of one contact pair (particle–particle or particle–wall), after mixing.
/// γ_n depends on the pair's reduced mass: γ_n = γ₀ + 2 ζ √(k_n m_eff).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PairParams {
    /// k_n, N/m.
    pub normal_stiffness: f64,
    /// κ_t, N/m.
    pub tangential_stiffness: f64,
    /// Coulomb friction coefficient μ.
    pub friction: f64,
    /// ζ, dimensionless (from a restitution coefficient).
    pub damping_ratio: f64,
    /// γ₀, N s/m (a damping coefficient given directly).
    pub damping_coefficient: f64,
    /// γ_t / γ_n.
    pub tangential_damping_ratio: f64,
    /// e_n as given (the geometric mean of the materials'), for contact dynamics; none when the
    /// materials give a damping coefficient.
    pub restitution: Option<f64>,
}

impl PairParams {
    /// γ_n for a pair of reduced mass `m_eff` (kg).
    pub fn normal_damping(&self, m_eff: f64) -> f64 {
        self.damping_coefficient + 2.0 * self.damping_ratio * (self.normal_stiffness * m_eff).sqrt()
    }
    /// ζ for a pair of reduced mass `m_eff`, counting both damping terms.
    pub fn total_damping_ratio(&self, m_eff: f64) -> f64 {
        self.normal_damping(m_eff) / (2.0 * (self.normal_stiffness * m_eff).sqrt())
    }
    /// Binary collision of the clamped law for reduced mass `m_eff`: (restitution, contact time in s).
    pub fn binary_collision(&self, m_eff: f64) -> (f64, f64) {
        let omega0 = (self.normal_stiffness / m_eff).sqrt();
        let (e, t) = clamped_restitution(self.total_damping_ratio(m_eff));
        (e, t / omega0)
    }
}

/// The seed's inversion of e_n(γ_n): ζ = −ln e / √(π² + ln² e).
pub fn damping_ratio_seed(restitution: f64) -> f64 {
    let l = restitution.ln();
    -l / (PI * PI + l * l).sqrt()
}

/// Restitution e_n and contact time t_c·ω₀ of a binary collision under f_n = max(0, k ξ + γ ξ̇),
/// for damping ratio ζ ≥ 0, ω₀ = √(k/m). The force vanishes while ξ > 0, where ξ̈ = 0 (the
/// approach is fastest), and the grains leave at the velocity they have then, at t*:
///
/// - underdamped, ξ(t) = (v₀/ω_d) e^{−ζω₀t} sin ω_d t: ω_d t* = θ with tan θ = −2ζω₀ω_d/(ω₀² −
///   2ζ²ω₀²), e = e^{−ζω₀t*} (−cos θ + ζω₀/ω_d sin θ). This is higher than the seed's
///   e = e^{−ζπ/√(1−ζ²)} (by 0.002 at e = 0.9, 0.018 at 0.7, 0.050 at 0.5, 0.125 at 0.2), and the
///   contact is shorter than π/ω_d;
/// - critically damped (ζ = 1): ω₀t* = 2, e = e⁻² = 0.1353;
/// - overdamped, ξ ∝ e^{λ₁t} − e^{λ₂t}, λ = ω₀(−ζ ± s), s = √(ζ² − 1): ω₀t* = ln((ζ+s)/(ζ−s))/s,
///   e = (ζ−s)/(ζ+s) e^{−(ζ−s)ω₀t*}, falling as 1/(4ζ²) for large ζ.
pub fn clamped_restitution(damping_ratio: f64) -> (f64, f64) {
    let z = damping_ratio;
    if z < 1.0 {
        let wd = (1.0 - z * z).sqrt();
        let theta = PI - (2.0 * z * wd).atan2(1.0 - 2.0 * z * z);
        let t = theta / wd;
        return ((-z * t).exp() * (-theta.cos() + z / wd * theta.sin()), t);
    }
    if z == 1.0 {
        return ((-2.0f64).exp(), 2.0);
    }
    let s = (z * z - 1.0).sqrt();
    // ζ − s = 1/(ζ + s), without the cancellation of large ζ.
    let (slow, fast) = (1.0 / (z + s), z + s);
    let t = (fast / slow).ln() / s;
    (slow / fast * (-slow * t).exp(), t)
}

/// Inverts [`clamped_restitution`] by bisection: the ζ whose clamped collision gives `restitution`
/// (∈ (0, 1]; e falls monotonically with ζ, past ζ = 1 on the overdamped branch).
pub fn damping_ratio_clamped(restitution: f64) -> f64 {
    if restitution >= 1.0 {
        return 0.0;
    }
    // e(ζ) < 1/(ζ + s)² < 1/ζ² past ζ = 1 bounds the bracket: e(ζ_hi) < e.
    let (mut lo, mut hi) = (0.0, 1.0 + 1.0 / restitution.sqrt());
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if clamped_restitution(mid).0 > restitution {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// A material as a scene gives it, in SI units.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Material {
    pub name: String,
    /// kg/m³ (2D disks have unit thickness, so their mass is ρ π r² · 1 m).
    pub density: f64,
    pub normal_stiffness: f64,
    pub tangential_stiffness: f64,
    pub friction: f64,
    pub damping: NormalDamping,
    pub tangential_damping_ratio: f64,
}

/// The normal dashpot, given either way the seed allows.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum NormalDamping {
    Restitution { restitution: f64, mapping: RestitutionMapping },
    Coefficient(f64),
}

/// Mixing of two materials into pair parameters: stiffnesses in series (2k₁k₂/(k₁+k₂), so equal
/// materials keep k), geometric means of μ and e_n, the arithmetic mean of γ₀ and γ_t/γ_n.
pub fn mix(a: &Material, b: &Material) -> Result<PairParams, String> {
    let series = |x: f64, y: f64| if x + y > 0.0 { 2.0 * x * y / (x + y) } else { 0.0 };
    let (damping_ratio, damping_coefficient, restitution) = match (a.damping, b.damping) {
        (
            NormalDamping::Restitution { restitution: ea, mapping: ma },
            NormalDamping::Restitution { restitution: eb, mapping: mb },
        ) => {
            if ma != mb {
                return Err(format!(
                    "materials '{}' and '{}' use different restitution_mapping",
                    a.name, b.name
                ));
            }
            let e = (ea * eb).sqrt();
            let z = match ma {
                RestitutionMapping::Seed => damping_ratio_seed(e),
                RestitutionMapping::Clamped => damping_ratio_clamped(e),
            };
            (z, 0.0, Some(e))
        }
        (NormalDamping::Coefficient(ga), NormalDamping::Coefficient(gb)) => (0.0, 0.5 * (ga + gb), None),
        _ => {
            return Err(format!(
                "materials '{}' and '{}' must both give restitution or both give normal_damping",
                a.name, b.name
            ))
        }
    };
    Ok(PairParams {
        normal_stiffness: series(a.normal_stiffness, b.normal_stiffness),
        tangential_stiffness: series(a.tangential_stiffness, b.tangential_stiffness),
        friction: (a.friction * b.friction).sqrt(),
        damping_ratio,
        damping_coefficient,
        tangential_damping_ratio: 0.5 * (a.tangential_damping_ratio + b.tangential_damping_ratio),
        restitution,
    })
}

/// Pair parameters of every material pair, row-major `n × n`, plus the contact count bound used
/// by the stability limit. Index with [`PairTable::get`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PairTable {
    pub n_materials: usize,
    pub entries: Vec<PairParams>,
}

impl PairTable {
    pub fn new(materials: &[Material]) -> Result<Self, String> {
        let n = materials.len();
        let mut entries = Vec::with_capacity(n * n);
        for a in materials {
            for b in materials {
                entries.push(mix(a, b)?);
            }
        }
        Ok(Self { n_materials: n, entries })
    }
    #[inline]
    pub fn get(&self, a: u32, b: u32) -> &PairParams {
        &self.entries[a as usize * self.n_materials + b as usize]
    }
    /// True when some pair has friction: only then is tangential history kept.
    pub fn has_friction(&self) -> bool {
        self.entries.iter().any(|p| p.friction > 0.0)
    }
}

/// Leap-frog stability limit δt < 2/ω_max, with ω_max² ≤ 2 z_max k / m_min (Gershgorin's bound on
/// the contact network's stiffness matrix; the seed's chain, z = 2, gives its 2ω₀). z_max is the
/// kissing number (6 disks, 12 spheres); the tangential spring counts with its rolling lever,
/// k_t (1 + m r²/I).
pub fn stability_limit(pair: &PairParams, m_min: f64, max_contacts: f64, inertia_factor: f64) -> f64 {
    let k = pair
        .normal_stiffness
        .max(pair.tangential_stiffness * (1.0 + 1.0 / inertia_factor));
    2.0 / (2.0 * max_contacts * k / m_min).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seed_mapping_inverts_the_unclamped_formula() {
        for e in [0.1, 0.5, 0.9, 0.99] {
            let z: f64 = damping_ratio_seed(e);
            let back = (-PI * z / (1.0 - z * z).sqrt()).exp();
            assert!((back - e).abs() < 1e-12);
        }
    }

    #[test]
    fn clamped_restitution_is_higher_and_inverts() {
        assert_eq!(clamped_restitution(0.0).0, 1.0);
        for e in [0.2, 0.5, 0.9] {
            let (ec, _) = clamped_restitution(damping_ratio_seed(e));
            assert!(ec > e, "clamp must raise e: {ec} vs {e}");
            let z = damping_ratio_clamped(e);
            assert!((clamped_restitution(z).0 - e).abs() < 1e-12);
        }
    }

    /// Below e⁻² = 0.135 (critical damping) the clamped law is overdamped: the inversion lands on
    /// ζ > 1, e(ζ) is continuous at ζ = 1 and falls monotonically, and the closed form agrees
    /// with the collision integrated numerically (RK4, 10⁵ steps of the clamped law).
    #[test]
    fn clamped_restitution_reaches_the_overdamped_branch() {
        let (below, above) = (clamped_restitution(1.0 - 1e-9), clamped_restitution(1.0 + 1e-9));
        assert!((below.0 - above.0).abs() < 1e-6 && (below.1 - above.1).abs() < 1e-4, "{below:?} {above:?}");
        let mut last = 1.0;
        for z in [0.5, 0.9, 1.0, 1.1, 2.0, 5.0, 20.0, 100.0] {
            let (e, t) = clamped_restitution(z);
            assert!(e < last && e > 0.0, "ζ = {z}: e = {e}");
            last = e;
            let (e_num, t_num) = integrated_collision(z);
            assert!((e - e_num).abs() < 1e-6 * e.max(1e-3) && (t - t_num).abs() < 1e-3 * t, "ζ = {z}: ({e}, {t}) vs ({e_num}, {t_num})");
        }
        for e in [0.13, 0.1, 0.05, 0.01, 1e-3] {
            let z = damping_ratio_clamped(e);
            assert!(z > 1.0, "e = {e} is overdamped: ζ = {z}");
            assert!((clamped_restitution(z).0 - e).abs() < 1e-12 * e.max(1.0), "e = {e}: {}", clamped_restitution(z).0);
        }
    }

    /// (e, ω₀t*) of ξ̈ = −max(0, ξ + 2ζξ̇) from ξ = 0, ξ̇ = 1 (ω₀ = 1), by RK4 until the force is 0.
    fn integrated_collision(z: f64) -> (f64, f64) {
        let f = |x: f64, v: f64| -(x + 2.0 * z * v).max(0.0);
        let (mut x, mut v, mut t) = (0.0f64, 1.0f64, 0.0f64);
        let h = 1e-5;
        loop {
            let (k1x, k1v) = (v, f(x, v));
            let (k2x, k2v) = (v + 0.5 * h * k1v, f(x + 0.5 * h * k1x, v + 0.5 * h * k1v));
            let (k3x, k3v) = (v + 0.5 * h * k2v, f(x + 0.5 * h * k2x, v + 0.5 * h * k2v));
            let (k4x, k4v) = (v + h * k3v, f(x + h * k3x, v + h * k3v));
            let (nx, nv) = (x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x), v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v));
            if t > 0.0 && nx + 2.0 * z * nv <= 0.0 {
                // The force's zero within the step, by linear interpolation.
                let (g0, g1) = (x + 2.0 * z * v, nx + 2.0 * z * nv);
                let s = g0 / (g0 - g1);
                return (-(v + s * (nv - v)), t + s * h);
            }
            (x, v, t) = (nx, nv, t + h);
        }
    }
}
