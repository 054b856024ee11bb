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

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CdParams {
    /// ε_f: an iteration converges when |f(k+1) − f(k)| ≤ ε_f |f(k+1)| at every contact.
    pub tolerance: f64,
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
            max_iterations: 1000,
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
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Report {
    pub iterations: u32,
    /// Σ_α |f_α(k+1) − f_α(k)| / Σ_α |f_α(k+1)| at the last iteration (0 without forces).
    pub residual: f64,
    /// The largest |f_α(k+1) − f_α(k)| / |f_α(k+1)| at the last iteration (the seed's criterion).
    pub worst: f64,
    /// The iteration cap was reached before the criterion held.
    pub capped: bool,
}

/// Reports summed over the steps so far, which series.csv turns into per-interval figures.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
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

/// The report of a convergence check from stats [Σ|Δf|, Σ|f|, loaded contacts, largest
/// relative change] (per particle or per block: they are summed, the last by max), and the floor
/// for the next check (10⁻³ of the mean loaded force); a non-finite sum (divergence) makes the
/// criterion infinite.
pub fn check(stats: &[[f64; 4]], iterations: u32) -> (Report, f64) {
    let t = stats.iter().fold([0.0, 0.0, 0.0, 0.0f64], |a, s| [a[0] + s[0], a[1] + s[1], a[2] + s[2], a[3].max(s[3])]);
    let finite = t[0].is_finite() && t[1].is_finite();
    let worst = if finite { t[3] } else { f64::INFINITY };
    let residual = if !finite { f64::INFINITY } else if t[1] > 0.0 { t[0] / t[1] } else { 0.0 };
    let floor = if t[2] > 0.0 && finite { 1e-3 * t[1] / t[2] } else { 0.0 };
    (Report { iterations, residual, worst, capped: false }, floor)
}

/// The seed's convergence test for one contact: |Δf| ≤ ε_f |f|, where forces below `floor`
/// (10⁻³ of the mean force of the loaded contacts) count as `floor`: a contact that carries
/// almost nothing (a rattler's, one opening) is judged by its absolute change, so that it cannot
/// stall the iteration. A change within `resolution`, the least force change the arithmetic
/// resolves at the contact (`network::resolution`), counts as none: in f32 rounding alone can
/// keep a lightly loaded contact cycling by more than ε_f of its force.
#[inline]
pub fn relative_change(delta: f64, force: f64, floor: f64, resolution: f64) -> f64 {
    (delta - resolution).max(0.0) / force.max(floor).max(f64::MIN_POSITIVE)
}
