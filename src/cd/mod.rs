//! Contact dynamics (seed: "Nonsmooth motion", "Contact Dynamics Method"; Moreau–Jean): rigid
//! grains, velocity-level Signorini–Coulomb with restitution, solved every time step on the
//! contact network of the half-step configuration r_m = r + (δt/2) U⁻.
//!
//! - [`local`]: one contact's Signorini–Coulomb problem (the seed's g_n, g_t and its three cases);
//! - [`network`]: the eligible contacts of r_m, from the neighbour list and the walls;
//! - [`gauss_seidel`]: the CPU reference solver (nonlinear Gauss–Seidel over contacts);
//! - the Jacobi projection, the GPU's solver, is the kernel pair `shaders/cd_jacobi.wgsl` ↔
//!   `src/cpu/cd_jacobi.rs`.

pub mod gauss_seidel;
pub mod local;
pub mod network;

use serde::{Deserialize, Serialize};

/// The iterative solver of the global Signorini–Coulomb problem.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Solver {
    /// Contacts one after the other, each from the latest velocities (CPU).
    GaussSeidel,
    /// Every contact from the previous iterate's velocities, relaxed, then gathered per particle
    /// (the GPU's; on the CPU its twin).
    Jacobi,
}

/// Acceleration of the Jacobi iteration.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Acceleration {
    /// Plain relaxed Jacobi: f(k+1) = T(f(k)).
    None,
    /// Nesterov's momentum: x(k+1) = T(y(k)), y(k+1) = x(k+1) + β_m (x(k+1) − x(k)) with
    /// β_m = (m − 1)/(m + 2), m the iterations since the last restart; restarted whenever a
    /// convergence check finds the residual grown (O'Donoghue and Candès' adaptive restart). It
    /// keeps Jacobi's fixed points, so it converges to the same forces.
    Nesterov,
}

/// Order of the contacts in a Gauss–Seidel sweep.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Order {
    /// The contact network's order (by particle, then partner).
    Sequential,
    /// A new random permutation every iteration (seeded by step and iteration).
    Shuffled,
}

/// When the iteration stops.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Criterion {
    /// The estimated error of the forces, Σ_α |f_α − f_α*| / Σ_α |f_α| ≤ ε_f (see
    /// [`Convergence`]): it means the same on a deep network, whose iteration contracts slowly,
    /// as on a shallow one.
    Error,
    /// The seed's: |f(k+1) − f(k)| ≤ ε_f |f(k+1)| at every contact. It bounds the change per
    /// iteration, not the error, which on a column of L grains grows about as L² ε_f.
    Change,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CdParams {
    /// ε_f of the [`Criterion`].
    pub tolerance: f64,
    pub criterion: Criterion,
    /// Iterations per step at most; a step that reaches it is counted as capped.
    pub max_iterations: u32,
    pub solver: Solver,
    pub order: Order,
    /// Jacobi relaxation ω for every contact; `None`: ω_α = 1 / max(z_i, z_j) (see
    /// `cpu::cd_jacobi`).
    pub relaxation: Option<f64>,
    /// Jacobi: iterations between two convergence checks.
    pub check_every: u32,
    pub acceleration: Acceleration,
    /// e_t in u_t = (u_t⁺ + e_t u_t⁻)/(1 + e_t); 0: sticking contacts stop sliding.
    pub tangential_restitution: f64,
}

impl Default for CdParams {
    fn default() -> Self {
        Self {
            tolerance: 1e-4,
            criterion: Criterion::Error,
            max_iterations: 100_000,
            solver: Solver::GaussSeidel,
            order: Order::Sequential,
            relaxation: None,
            check_every: 10,
            acceleration: Acceleration::Nesterov,
            tangential_restitution: 0.0,
        }
    }
}

/// How one step's solve went.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Report {
    pub iterations: u32,
    /// Σ_α (|f_α(k+1) − f_α(k)| − resolution_α)₊ / Σ_α |f_α(k+1)| at the last check (0 without
    /// forces): the change per iteration beyond rounding (see [`relative_change`]).
    pub residual: f64,
    /// The estimated error bound Σ_α |f_α − f_α*| / Σ_α |f_α| at the last check (see
    /// [`Convergence`]); infinite before a contraction rate is known or while the residual grows.
    pub error: f64,
    /// The largest |f_α(k+1) − f_α(k)| / |f_α(k+1)| at the last iteration (the seed's criterion).
    pub worst: f64,
    /// The iteration cap was reached before the criterion held.
    pub capped: bool,
}

/// Reports summed over the steps so far, which series.csv turns into per-interval figures.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Totals {
    pub steps: u64,
    pub iterations: u64,
    pub capped: u64,
    /// The last step's report.
    pub last: Report,
}

impl Totals {
    pub fn add(&mut self, r: Report) {
        self.steps += 1;
        self.iterations += r.iterations as u64;
        self.capped += r.capped as u64;
        self.last = r;
    }
}

/// β of [`Acceleration::Nesterov`] for the m-th iteration since a restart (m ≥ 1); 0 without
/// acceleration.
pub fn momentum(acceleration: Acceleration, m: u32) -> f64 {
    match acceleration {
        Acceleration::None => 0.0,
        Acceleration::Nesterov => (m as f64 - 1.0) / (m as f64 + 2.0),
    }
}

/// The skin for a step in which grains may move `reach` (m), more than half the `skin`: four
/// times the reach, said on stderr (both backends call it, so both tell the user).
pub fn raised_skin(reach: f64, skin: f64) -> f64 {
    let raised = 4.0 * reach;
    eprintln!(
        "sable: contact dynamics: grains may move {reach:.3e} m in one step, more than half the neighbour \
         skin {skin:.3e} m; skin raised to {raised:.3e} m (a smaller time.dt keeps it)"
    );
    raised
}

/// The report of a convergence check from stats [Σ(|Δf| − resolution)₊, Σ|f|, loaded contacts,
/// largest relative change] (per particle or per block: they are summed, the last by max), and the floor
/// for the next check (10⁻³ of the mean loaded force); a non-finite sum (divergence) makes the
/// criterion infinite.
pub fn check(stats: &[[f64; 4]], iterations: u32) -> (Report, f64) {
    let t = stats.iter().fold([0.0, 0.0, 0.0, 0.0f64], |a, s| [a[0] + s[0], a[1] + s[1], a[2] + s[2], a[3].max(s[3])]);
    let finite = t[0].is_finite() && t[1].is_finite();
    let worst = if finite { t[3] } else { f64::INFINITY };
    let residual = if !finite { f64::INFINITY } else if t[1] > 0.0 { t[0] / t[1] } else { 0.0 };
    let floor = if t[2] > 0.0 && finite { 1e-3 * t[1] / t[2] } else { 0.0 };
    (Report { iterations, residual, worst, error: f64::INFINITY, capped: false }, floor)
}

/// Whether iteration `k` (from 1) of `params`' solve ends with a convergence check: the first
/// (whose residual, with the next check's, gives a contraction rate), every `check_every`-th and
/// the last.
#[inline]
pub fn checks_at(k: u32, params: &CdParams) -> bool {
    k == 1 || k.is_multiple_of(params.check_every.max(1)) || k == params.max_iterations
}

/// The error estimate of one solve. A linearly convergent iteration whose residual (the change
/// per iteration) r_k contracts by ρ per iteration leaves an error of Σ_{m>k} r_m = r_k ρ/(1 − ρ)
/// (the a-posteriori bound of a contraction). ρ comes from the residuals of the last two checks,
/// (r_k / r_k′)^{1/(k − k′)}, taken as the larger of the last two such rates so that one lucky
/// drop cannot stop the iteration; a growing residual gives no bound. On a column of L grains ρ ≈
/// 1 − c/L², so the bound asks L² times more of the residual than the seed's criterion. With
/// Nesterov's momentum the observed rate ρ is the accelerated one, about 1 − √(1 − ρ_T) for the
/// plain map's ρ_T, and the bound of the map's fixed-point residual, r / (1 − ρ_T) =
/// r / (1 − ρ)², holds whatever produced the iterate.
#[derive(Clone, Copy, Debug, Default)]
pub struct Convergence {
    last: Option<(u32, f64)>,
    rate: f64,
}

impl Convergence {
    /// Fills `report.error` from its residual at its iteration count, and says whether the
    /// solve may stop by `params.criterion`.
    pub fn converged(&mut self, report: &mut Report, params: &CdParams) -> bool {
        let (k, r) = (report.iterations, report.residual);
        let rate = match self.last {
            Some((k0, r0)) if r0 > 0.0 && k > k0 => (r / r0).powf(1.0 / (k - k0) as f64),
            _ => f64::INFINITY,
        };
        let rho = rate.max(self.rate);
        self.rate = rate;
        self.last = Some((k, r));
        report.error = if r == 0.0 {
            0.0
        } else if rho >= 1.0 {
            f64::INFINITY
        } else if params.solver == Solver::Jacobi && params.acceleration == Acceleration::Nesterov {
            // The observed rate is the accelerated one; the map's own is 1 − (1 − ρ)², and its
            // fixed-point residual r bounds the error of any iterate by r / (1 − ρ_T).
            r / ((1.0 - rho) * (1.0 - rho))
        } else {
            r * rho / (1.0 - rho)
        };
        match params.criterion {
            Criterion::Error => report.error <= params.tolerance,
            Criterion::Change => report.worst <= params.tolerance,
        }
    }
}

/// The smallest ε_f that arithmetic of unit roundoff `epsilon` can be asked for: rounding alone
/// moves a force by some ε per operation, so a tolerance below 4 ε (f32: 4.8·10⁻⁷, the GPU; f64:
/// 8.9·10⁻¹⁶) would run every step to the cap.
pub fn least_tolerance(epsilon: f64) -> f64 {
    4.0 * epsilon
}

/// The largest Jacobi relaxation ω that Gershgorin's bound guarantees convergent for grains of
/// `max_contacts` contacts: each contact adds at most 1.21 ω to a grain's row (see
/// `cpu::cd_jacobi`), and the spectrum must stay below 2.
pub fn guaranteed_relaxation(max_contacts: f64) -> f64 {
    2.0 / (1.21 * max_contacts)
}

impl Report {
    /// The solve blew up: a residual that is not finite, or one that at the cap still changes the
    /// forces by more than their size.
    pub fn diverged(&self) -> bool {
        !self.residual.is_finite() || !self.worst.is_finite() || (self.capped && self.residual >= 1.0)
    }
}

/// The seed's convergence test for one contact: |Δf| ≤ ε_f |f|, where forces below `floor`
/// (10⁻³ of the mean force of the loaded contacts) count as `floor`: a contact that carries
/// almost nothing (a rattler's, one opening) is judged by its absolute change, so that it cannot
/// stall the iteration. A change within `resolution`, the least force change the arithmetic
/// resolves at the contact (`network::resolution`), counts as none: in f32 rounding alone can
/// keep a lightly loaded contact cycling by more than ε_f of its force.
/// Where neither the force nor the floor is positive (every contact just opened), a change beyond
/// rounding counts as a whole one (1).
#[inline]
pub fn relative_change(delta: f64, force: f64, floor: f64, resolution: f64) -> f64 {
    let (excess, scale) = ((delta - resolution).max(0.0), force.max(floor));
    if scale > 0.0 {
        excess / scale
    } else if excess > 0.0 {
        1.0
    } else {
        0.0
    }
}
