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
/// for damping ratio ζ < 1, ω₀ = √(k/m).
///
/// With ξ(t) = (v₀/ω_d) e^{−ζω₀t} sin ω_d t, the force vanishes while ξ > 0, at ω_d t* = θ with
/// tan θ = −2ζω₀ω_d/(ω₀² − 2ζ²ω₀²); the grains then leave at the velocity they have at t*:
/// e = e^{−ζω₀t*} (−cos θ + ζω₀/ω_d sin θ). This is higher than the seed's e = e^{−ζπ/√(1−ζ²)}
/// (by 0.002 at e = 0.9, 0.018 at 0.7, 0.050 at 0.5, 0.125 at 0.2), and the contact is shorter
/// than π/ω_d.
pub fn clamped_restitution(damping_ratio: f64) -> (f64, f64) {
    let z = damping_ratio;
    let wd = (1.0 - z * z).sqrt();
    let theta = PI - (2.0 * z * wd).atan2(1.0 - 2.0 * z * z);
    let t = theta / wd;
    ((-z * t).exp() * (-theta.cos() + z / wd * theta.sin()), t)
}

/// Largest damping ratio the underdamped law is used up to; clamped, it gives e = 0.136.
pub const MAX_DAMPING_RATIO: f64 = 0.999;

/// Inverts [`clamped_restitution`] by bisection: the ζ whose clamped collision gives `restitution`.
/// `None` when the restitution is below what an underdamped clamped contact can give.
pub fn damping_ratio_clamped(restitution: f64) -> Option<f64> {
    if restitution >= 1.0 {
        return Some(0.0);
    }
    if clamped_restitution(MAX_DAMPING_RATIO).0 > restitution {
        return None;
    }
    let (mut lo, mut hi) = (0.0, MAX_DAMPING_RATIO);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if clamped_restitution(mid).0 > restitution {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(0.5 * (lo + hi))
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
                RestitutionMapping::Clamped => damping_ratio_clamped(e).ok_or_else(|| {
                    format!(
                        "restitution {e} between '{}' and '{}' is below {:.3}, the least the clamped \
                         law reaches underdamped; use restitution_mapping = \"seed\"",
                        a.name,
                        b.name,
                        clamped_restitution(MAX_DAMPING_RATIO).0
                    )
                })?,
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
            let z = damping_ratio_clamped(e).unwrap();
            assert!((clamped_restitution(z).0 - e).abs() < 1e-12);
        }
    }
}
