//! One contact's Signorini–Coulomb problem at the velocity level (seed: "Single contact problem").
//!
//! Contact α joins grain i to grain (or wall) j; n points from i to j. Its relative velocity is that
//! of j's contact point minus i's, u = U_j − ω_j × r_j n − U_i − ω_i × r_i n (so u_n = u·n > 0
//! separates), and f is the force on j (−f on i). For disks and spheres the contact vectors are
//! c_i = r_i n and c_j = −r_j n, so the seed's W_nt vanishes and the inverse reduced inertia is
//! W_nn = 1/m_i + 1/m_j, W_tt = W_nn + r_i²/I_i + r_j²/I_j (a wall: 1/m_j = 0, no rotation),
//! isotropic in the tangent plane.

use crate::math::Dim;

#[derive(Clone, Copy, Debug)]
pub struct Contact<D: Dim> {
    pub i: u32,
    /// Partner particle, or wall index when `wall`.
    pub j: u32,
    pub wall: bool,
    pub normal: D::Vector,
    /// Gap at r_m (negative: overlap), m.
    pub gap: f64,
    /// W_nn, W_tt, 1/kg.
    pub w_n: f64,
    pub w_t: f64,
    pub friction: f64,
    /// f_a, N, of a touching contact (g ≤ 0; 0 when open): the shift of Signorini's condition,
    /// f_n ≥ −f_a (`contact::adhesion`).
    pub adhesion: f64,
    /// The normal condition u_n⁺ ≥ s_n, m/s (see [`targets`]).
    pub target_n: f64,
    /// u_t⁺ of a sticking contact, −e_t u_t⁻, m/s.
    pub target_t: D::Vector,
    /// The rolling torque's limit per newton of f_n + f_a, μ_r R* (0: no rolling resistance), m.
    pub rolling: f64,
    /// W_r = 1/I_i + 1/I_j (a wall: 1/I_i), the spin a unit angular impulse gives, 1/(kg m²).
    pub w_r: f64,
    /// A bond's shear strength F_t, N, which caps the tangential force instead of μ (f_n + f_a)
    /// (0: not bonded). A bonded contact's `adhesion` is the bond's tensile strength F_n and its
    /// targets freeze it, u⁺ = 0 (`contact::bond`).
    pub shear_limit: f64,
}

/// The targets of a contact from its gap g at r_m and its relative velocity u⁻ at the start of
/// the step, with u = (u⁺ + e u⁻)/(1 + e) as in the seed:
/// - touching (g ≤ 0): u_n = 0 once active, i.e. u_n⁺ ≥ −e_n u_n⁻ when approaching, u_n⁺ ≥ 0 else;
/// - open (g > 0) and the free motion closes it within the half step (g + u_n⁻ δt/2 ≤ 0): a
///   collision, u_n⁺ ≥ −e_n u_n⁻;
/// - open otherwise: u_n⁺ ≥ −2g/δt, which the end of the step reaches without overlap
///   (r = r_m + (δt/2) U⁺), so δ_n ≤ 0 ⇒ u_n⁺ ≥ 0 holds (the viability condition).
///
/// Returns (s_n, target of u_t⁺).
#[inline]
pub fn targets<D: Dim>(gap: f64, u_before: D::Vector, normal: D::Vector, e_n: f64, e_t: f64, dt: f64) -> (f64, D::Vector) {
    let un = D::dot(u_before, normal);
    let ut = u_before - normal * un;
    let colliding = if gap <= 0.0 { true } else { gap + un * 0.5 * dt <= 0.0 };
    let s_n = if !colliding {
        -2.0 * gap / dt
    } else if un < 0.0 {
        -e_n * un
    } else {
        0.0
    };
    (s_n, ut * (-e_t))
}

/// The local solution for contact `c` whose current relative velocity is `u` while it carries
/// force `f_old`: with b = u − δt W f_old the velocity without it, the force axis intersections
/// g_n = (s_n − b_n)/(δt W_nn), g_t = (u_t* − b_t)/(δt W_tt) and the seed's three cases:
/// g_n ≤ 0 breaking (f = 0); |g_t| ≤ μ g_n rolling (sticking: f_t = g_t); else sliding,
/// f_t = μ f_n g_t/|g_t| (the projection onto the Coulomb cone, exact as W_tt is isotropic).
/// With adhesion the cases are shifted by f_a: g_n ≤ −f_a breaks with f_n = −f_a, and the cone's
/// limit is μ (g_n + f_a). A bond shifts them by its F_n, and caps f_t at its F_t.
#[inline]
pub fn solve<D: Dim>(c: &Contact<D>, u: D::Vector, f_old: D::Vector, dt: f64) -> D::Vector {
    let n = c.normal;
    let (g_n, g_t) = axis_intersections(c, u, f_old, dt);
    if g_n <= -c.adhesion {
        return if c.adhesion > 0.0 { n * (-c.adhesion) } else { D::zero() };
    }
    if c.friction == 0.0 {
        return n * g_n;
    }
    let limit = if c.shear_limit > 0.0 { c.shear_limit } else { c.friction * (g_n + c.adhesion) };
    let size = D::norm(g_t);
    let f_t = if size <= limit { g_t } else { g_t * (limit / size) };
    n * g_n + f_t
}

/// Whether bonded contact `c`, at velocity `u` while it carries `f_old`, holds: the force that
/// keeps it frozen, (g_n, g_t) of [`solve`], lies within the bond's strengths, g_n > −F_n and
/// |g_t| ≤ F_t. Checked once a step's solve has converged: a bond whose frozen contact needs more
/// than it carries has reached its strength, and breaks.
#[inline]
pub fn bond_holds<D: Dim>(c: &Contact<D>, u: D::Vector, f_old: D::Vector, dt: f64) -> bool {
    let (g_n, g_t) = axis_intersections(c, u, f_old, dt);
    g_n > -c.adhesion && D::norm(g_t) <= c.shear_limit
}

/// The force axis intersections (g_n, g_t) of [`solve`]: the force that brings contact `c`,
/// at velocity `u` while it carries `f_old`, to its targets.
#[inline(always)]
fn axis_intersections<D: Dim>(c: &Contact<D>, u: D::Vector, f_old: D::Vector, dt: f64) -> (f64, D::Vector) {
    let n = c.normal;
    let fn_old = D::dot(f_old, n);
    let ft_old = f_old - n * fn_old;
    let u_n = D::dot(u, n);
    let u_t = u - n * u_n;
    let b_n = u_n - dt * c.w_n * fn_old;
    let b_t = u_t - ft_old * (dt * c.w_t);
    ((c.target_n - b_n) / (dt * c.w_n), (c.target_t - b_t) * (1.0 / (dt * c.w_t)))
}

/// The rolling friction law (seed, "Rolling friction law") at contact `c`: the torque M on i (−M
/// on j) against the spin ω_r = ω_i − ω_j, whose rolling part (normal to n; the twist about n is
/// left free) is zero while |M| < μ_r R* (f_n + f_a), and M = −μ_r R* (f_n + f_a) ω_r/|ω_r| while
/// the grains roll over each other. `spin` is ω_r now, while the contact carries `m_old`; with
/// b = ω_r − δt W_r M_old the spin without it, M* = −b/(δt W_r) (its rolling part) stops the
/// rolling, projected onto the disk |M| ≤ μ_r R* (f_n + f_a) (exact, as W_r is isotropic).
#[inline]
pub fn solve_rolling<D: Dim>(c: &Contact<D>, spin: D::AngVector, m_old: D::AngVector, normal_force: f64, dt: f64) -> D::AngVector {
    let rolling = |w: D::AngVector| D::cross(c.normal, D::ang_cross(w, c.normal));
    let limit = c.rolling * (normal_force + c.adhesion).max(0.0);
    let trial = rolling(spin - m_old * (dt * c.w_r)) * (-1.0 / (dt * c.w_r));
    let size = D::ang_dot(trial, trial).sqrt();
    if size <= limit { trial } else { trial * (limit / size) }
}
