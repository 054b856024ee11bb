//! Contact parameters: materials, their pairwise mixing, damping from restitution, contact time and
//! the stable time step (seed: "Linear dashpot model", "the nonlinear Hertz law", "time step").

use crate::contact::normal::{self, NormalLaw};
use crate::contact::tangential::TangentialLaw;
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
/// The stiffnesses at a contact are the coefficients times the laws' factors (1, or √(R* ξ_n) for
/// Hertz and Mindlin); γ_n depends on the pair's reduced mass and that stiffness k:
/// γ_n = γ₀ + 2 ζ √(k m_eff).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PairParams {
    pub normal_law: NormalLaw,
    pub tangential_law: TangentialLaw,
    /// k_n, N/m (linear), or K = 4/3 E*, Pa (Hertz).
    pub normal_stiffness: f64,
    /// κ_t, N/m (linear), or K_t = 8 G*, Pa (Mindlin).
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
    /// f_a, the constant pull of a touching contact, N ([`crate::contact::adhesion`]).
    pub adhesion: f64,
    /// μ_r, the rolling friction ([`crate::contact::rolling`]); 0: no rolling resistance.
    pub rolling_friction: f64,
    /// η_r, the rolling dashpot's ratio to its critical damping.
    pub rolling_damping: f64,
    /// F_n and F_t, the pull and the shear force a bond carries, N ([`crate::contact::bond`]);
    /// 0: the pair forms no bonds.
    pub bond_tensile_strength: f64,
    pub bond_shear_strength: f64,
}

impl PairParams {
    /// The normal and tangential stiffnesses (k, κ_t) at overlap ξ_n for reduced radius R* (m),
    /// N/m.
    #[inline(always)]
    pub fn stiffness(&self, overlap: f64, reduced_radius: f64) -> (f64, f64) {
        (
            self.normal_stiffness * self.normal_law.stiffness_factor(overlap, reduced_radius),
            self.tangential_stiffness * self.tangential_law.stiffness_factor(overlap, reduced_radius),
        )
    }
    /// γ_n for a pair of reduced mass `m_eff` (kg) at normal stiffness k (N/m).
    #[inline(always)]
    pub fn normal_damping(&self, m_eff: f64, stiffness: f64) -> f64 {
        self.damping_coefficient + 2.0 * self.damping_ratio * (stiffness * m_eff).sqrt()
    }
    /// The elastic energy of a contact at overlap ξ_n with spring |ξ_t|² = `spring2`, J.
    pub fn elastic_energy(&self, overlap: f64, reduced_radius: f64, spring2: f64) -> f64 {
        let (k_n, k_t) = self.stiffness(overlap, reduced_radius);
        self.normal_law.energy(k_n, overlap) + 0.5 * k_t * spring2
    }
    /// Binary collision of the clamped law for reduced mass `m_eff` (kg), reduced radius R* (m)
    /// and impact speed v (m/s): (restitution, contact time in s, largest overlap in m). The linear
    /// law's do not depend on the speed (the overlap scales with it); Hertz's contact time falls
    /// as v^{−1/5}.
    pub fn binary_collision(&self, m_eff: f64, reduced_radius: f64, speed: f64) -> (f64, f64, f64) {
        match self.normal_law {
            NormalLaw::Linear => {
                let omega0 = (self.normal_stiffness / m_eff).sqrt();
                let zeta = self.normal_damping(m_eff, self.normal_stiffness) / (2.0 * (self.normal_stiffness * m_eff).sqrt());
                let (e, t) = clamped_restitution(zeta);
                // Undamped, the largest overlap is v/ω₀; damping only lowers it.
                (e, t / omega0, speed / omega0)
            }
            NormalLaw::Hertz => {
                let k_h = self.normal_stiffness * reduced_radius.sqrt();
                let length = (m_eff * speed * speed / k_h).powf(0.4);
                let (e, t, x) = normal::hertz_collision(self.damping_ratio);
                (e, t * length / speed, x * length)
            }
        }
    }
    /// The tangent normal stiffness ∂f_n/∂ξ_n of a static contact carrying `force` (N) at reduced
    /// radius R* (m), N/m: k_n (linear); 3/2 K √(R* ξ) at ξ = (f/(K √R*))^{2/3} (Hertz).
    pub fn stiffness_under(&self, force: f64, reduced_radius: f64) -> f64 {
        let overlap = match self.normal_law {
            NormalLaw::Linear => force / self.normal_stiffness,
            NormalLaw::Hertz => (force / (self.normal_stiffness * reduced_radius.sqrt())).powf(2.0 / 3.0),
        };
        self.normal_law.tangent_stiffness(self.stiffness(overlap, reduced_radius).0)
    }
    /// The tangent stiffnesses (∂f_n/∂ξ_n, κ_t) at the largest overlap of a collision at speed v
    /// ([`Self::binary_collision`]), which bound the stable time step, N/m.
    pub fn stiffness_at_impact(&self, m_eff: f64, reduced_radius: f64, speed: f64) -> (f64, f64) {
        let overlap = self.binary_collision(m_eff, reduced_radius, speed).2;
        let (k_n, k_t) = self.stiffness(overlap, reduced_radius);
        (self.normal_law.tangent_stiffness(k_n), k_t)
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
    falling_root(|z| clamped_restitution(z).0, restitution, 1.0 + 1.0 / restitution.sqrt(), 200)
}

/// The ζ in [0, `hi`] where the falling `e(ζ)` equals `restitution`, by `iterations` bisections.
pub fn falling_root(e: impl Fn(f64) -> f64, restitution: f64, hi: f64, iterations: u32) -> f64 {
    let (mut lo, mut hi) = (0.0, hi);
    for _ in 0..iterations {
        let mid = 0.5 * (lo + hi);
        if e(mid) > restitution {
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
    pub elasticity: Elasticity,
    pub friction: f64,
    pub damping: NormalDamping,
    pub tangential_damping_ratio: f64,
    /// f_a, N: the pull of a touching contact (0: none).
    pub adhesion: f64,
    /// μ_r (0: none) and η_r of the rolling resistance.
    pub rolling_friction: f64,
    pub rolling_damping: f64,
    /// F_n and F_t of its bonds, N (0: it forms none).
    pub bond_tensile_strength: f64,
    pub bond_shear_strength: f64,
}

/// A material's elastic constants, which choose its laws.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Elasticity {
    /// Linear springs: k_n and κ_t, N/m.
    Springs { normal_stiffness: f64, tangential_stiffness: f64 },
    /// Hertz's normal law and Mindlin's tangential stiffness from Young's modulus E (Pa) and
    /// Poisson's ratio ν.
    Moduli { youngs_modulus: f64, poisson_ratio: f64 },
}

/// The normal dashpot, given either way the seed allows.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum NormalDamping {
    Restitution { restitution: f64, mapping: RestitutionMapping },
    Coefficient(f64),
}

/// Mixing of two materials into pair parameters: linear stiffnesses in series (2k₁k₂/(k₁+k₂), so
/// equal materials keep k); for Hertz–Mindlin the effective moduli 1/E* = (1 − ν₁²)/E₁ + (1 −
/// ν₂²)/E₂ and 1/G* = (2 − ν₁)/G₁ + (2 − ν₂)/G₂ with G = E/(2(1 + ν)); geometric means of μ and
/// e_n, the arithmetic mean of γ₀ and γ_t/γ_n; f_a, μ_r and the bond strengths by geometric mean
/// (none with a material without), η_r by arithmetic mean.
pub fn mix(a: &Material, b: &Material) -> Result<PairParams, String> {
    let series = |x: f64, y: f64| if x + y > 0.0 { 2.0 * x * y / (x + y) } else { 0.0 };
    let (normal_law, tangential_law, normal_stiffness, tangential_stiffness) = match (a.elasticity, b.elasticity) {
        (Elasticity::Springs { normal_stiffness: ka, tangential_stiffness: ta }, Elasticity::Springs { normal_stiffness: kb, tangential_stiffness: tb }) => {
            (NormalLaw::Linear, TangentialLaw::Linear, series(ka, kb), series(ta, tb))
        }
        (Elasticity::Moduli { youngs_modulus: ea, poisson_ratio: na }, Elasticity::Moduli { youngs_modulus: eb, poisson_ratio: nb }) => {
            let e_star = 1.0 / ((1.0 - na * na) / ea + (1.0 - nb * nb) / eb);
            let shear = |e: f64, nu: f64| e / (2.0 * (1.0 + nu));
            let g_star = 1.0 / ((2.0 - na) / shear(ea, na) + (2.0 - nb) / shear(eb, nb));
            (NormalLaw::Hertz, TangentialLaw::Mindlin, 4.0 / 3.0 * e_star, 8.0 * g_star)
        }
        _ => {
            return Err(format!(
                "materials '{}' and '{}' must both give normal_stiffness (linear springs) or both youngs_modulus (Hertz–Mindlin)",
                a.name, b.name
            ))
        }
    };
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
            let z = match (normal_law, ma) {
                (NormalLaw::Hertz, _) => normal::hertz_damping_ratio(e),
                (NormalLaw::Linear, RestitutionMapping::Seed) => damping_ratio_seed(e),
                (NormalLaw::Linear, RestitutionMapping::Clamped) => damping_ratio_clamped(e),
            };
            (z, 0.0, Some(e))
        }
        (NormalDamping::Coefficient(_), NormalDamping::Coefficient(_)) if normal_law == NormalLaw::Hertz => {
            return Err(format!(
                "materials '{}' and '{}' follow Hertz's law, whose dashpot is given by restitution, not normal_damping",
                a.name, b.name
            ))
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
        normal_law,
        tangential_law,
        normal_stiffness,
        tangential_stiffness,
        friction: (a.friction * b.friction).sqrt(),
        damping_ratio,
        damping_coefficient,
        tangential_damping_ratio: 0.5 * (a.tangential_damping_ratio + b.tangential_damping_ratio),
        restitution,
        adhesion: (a.adhesion * b.adhesion).sqrt(),
        rolling_friction: (a.rolling_friction * b.rolling_friction).sqrt(),
        rolling_damping: 0.5 * (a.rolling_damping + b.rolling_damping),
        bond_tensile_strength: (a.bond_tensile_strength * b.bond_tensile_strength).sqrt(),
        bond_shear_strength: (a.bond_shear_strength * b.bond_shear_strength).sqrt(),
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
    /// The normal and tangential laws, which every pair shares ([`mix`] refuses materials whose
    /// laws differ).
    pub fn laws(&self) -> (NormalLaw, TangentialLaw) {
        self.entries.first().map_or(Default::default(), |p| (p.normal_law, p.tangential_law))
    }
    /// True when some pair adheres.
    pub fn has_adhesion(&self) -> bool {
        self.entries.iter().any(|p| p.adhesion > 0.0)
    }
    /// True when some pair resists rolling: only then is rolling history kept.
    pub fn has_rolling(&self) -> bool {
        self.entries.iter().any(|p| p.rolling_friction > 0.0)
    }
    /// True when some pair forms bonds: only then is bond history kept.
    pub fn has_bonds(&self) -> bool {
        self.entries.iter().any(crate::contact::bond::bonds)
    }
    /// True when some pair has friction: only then is tangential history kept.
    pub fn has_friction(&self) -> bool {
        self.entries.iter().any(|p| p.friction > 0.0)
    }
}

/// Leap-frog stability limit δt < 2/ω_max, with ω_max² ≤ 2 z_max k / m_min (Gershgorin's bound on
/// the contact network's stiffness matrix; the seed's chain, z = 2, gives its 2ω₀). z_max is the
/// kissing number (6 disks, 12 spheres); the tangential spring counts with its rolling lever,
/// k_t (1 + m r²/I). `stiffness` is (k_n, κ_t): for Hertz–Mindlin, the tangent stiffnesses at the
/// impact the scene expects ([`PairParams::stiffness_at_impact`]).
pub fn stability_limit((k_n, k_t): (f64, f64), m_min: f64, max_contacts: f64, inertia_factor: f64) -> f64 {
    let k = k_n.max(k_t * (1.0 + 1.0 / inertia_factor));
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
