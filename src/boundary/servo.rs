//! Servo-controlled walls: the box the walls enclose, the normal stress on a wall, and the
//! velocity update that drives it to an imposed stress.

use super::{Domain, Wall};
use crate::math::Dim;

/// Edge lengths (m) of the box: along an axis with two opposing axis-aligned walls, their
/// separation at time t; else the domain's length.
pub fn box_extent<D: Dim>(domain: &Domain<D>, walls: &[Wall<D>], t: f64) -> [f64; 3] {
    let mut e = [1.0; 3];
    for (a, len) in e.iter_mut().enumerate().take(D::DIM) {
        *len = domain.length(a);
        let along = |sign: f64| walls.iter().find(|w| (w.normal[a] - sign).abs() < 1e-12);
        if let (Some(low), Some(high)) = (along(1.0), along(-1.0)) {
            *len = high.point_at(t)[a] - low.point_at(t)[a];
        }
    }
    e
}

/// The largest rate (1/s) at which a pair of opposing walls closes (or opens) the box.
pub fn strain_rate<D: Dim>(domain: &Domain<D>, walls: &[Wall<D>], t: f64) -> f64 {
    let extent = box_extent(domain, walls, t);
    (0..D::DIM)
        .filter_map(|a| {
            let along = |sign: f64| walls.iter().find(|w| (w.normal[a] - sign).abs() < 1e-12);
            let (low, high) = (along(1.0)?, along(-1.0)?);
            Some(((high.velocity[a] - low.velocity[a]) / extent[a]).abs())
        })
        .fold(0.0, f64::max)
}

/// Volume of that box (2D: area × 1 m), m³.
pub fn box_volume<D: Dim>(domain: &Domain<D>, walls: &[Wall<D>], t: f64) -> f64 {
    box_extent(domain, walls, t)[..D::DIM].iter().product()
}

/// Normal stress (Pa, compression positive) on an axis-aligned wall: the particles' force on it
/// along its outward normal over the box's cross-section.
pub fn wall_stress<D: Dim>(wall: &Wall<D>, force_on_wall: D::Vector, extent: &[f64; 3]) -> f64 {
    let axis = (0..D::DIM).max_by(|&a, &b| wall.normal[a].abs().total_cmp(&wall.normal[b].abs())).unwrap_or(0);
    let area: f64 = (0..D::DIM).filter(|&a| a != axis).map(|a| extent[a]).product();
    -D::dot(force_on_wall, wall.normal) / area
}

/// The servo's parameters. Near its target a wall moves by the stress-proportional rule: it sees
/// about one contact per d^(D−1) of its area, each of stiffness k_n, so moving it by δ changes
/// its stress by about δ k_n / d^(D−1) (the wall stiffness); each update moves it by g times what
/// would close the stress error, over one interval τ: v = g (σ* − σ_w) d^(D−1) / (k_n τ), capped
/// at v_max. That speed scales with σ*, so while the packing is loose (fewer than one contact per
/// grain: no wall stiffness yet, whatever σ*) and the wall below σ*/2, the wall closes at least at
/// the approach speed v_a (at most v_max): a grain struck at v_a overlaps by v_a / ω₀,
/// ω₀ = √(k_n/m), so by default v_a = 0.002 d ω₀ of the heaviest grain keeps impacts at 0.2 % of
/// d (faster approaches agitate the gas, which then anneals into a denser packing).
/// A jammed packing has several contacts a grain, so the proportional rule takes over before the
/// wall stiffness appears and the approach cannot overshoot.
#[derive(Clone, Debug, PartialEq)]
pub struct Servo {
    /// σ*, Pa.
    pub stress: f64,
    pub walls: Vec<usize>,
    /// m/s.
    pub max_speed: f64,
    pub gain: f64,
    /// Steps between updates.
    pub interval: u64,
    /// λ ∈ [0, 1): each update adds λ times the wall's last speed to the proportional one, a
    /// leaky integral that lets a wall follow a packing that keeps dilating (a triaxial test's
    /// lateral walls) with an error 1 − λ times the proportional rule's; 0 for the proportional
    /// rule alone.
    pub memory: f64,
    pub tolerance: f64,
    /// k_n / d^(D−1), Pa/m.
    pub wall_stiffness: f64,
    /// τ = interval · δt, s.
    pub period: f64,
    /// v_a, m/s.
    pub approach_speed: f64,
}

impl Servo {
    /// The walls with the velocities [`Self::update`] gives them at observation `o` (walls
    /// included in its contacts per grain), and the largest relative stress error.
    pub fn turn<D: Dim>(&self, domain: &Domain<D>, walls: &[Wall<D>], o: &crate::observation::Observation<D>) -> (Vec<Wall<D>>, f64) {
        let mut walls = walls.to_vec();
        let contacts_per_grain = 2.0 * o.n_contacts as f64 / o.n_particles.max(1) as f64;
        let error = self.update(domain, &mut walls, &o.wall_force, contacts_per_grain, o.time);
        (walls, error)
    }

    /// New wall velocities from the forces on the walls at time t and the contacts per grain
    /// (`contacts_per_grain`, walls included); each moved wall keeps its position at t. Returns the
    /// largest relative stress error.
    pub fn update<D: Dim>(&self, domain: &Domain<D>, walls: &mut [Wall<D>], force_on_walls: &[D::Vector], contacts_per_grain: f64, t: f64) -> f64 {
        let extent = box_extent(domain, walls, t);
        let mut worst = 0.0f64;
        for &w in &self.walls {
            let stress = wall_stress(&walls[w], force_on_walls[w], &extent);
            let error = (self.stress - stress) / self.stress;
            worst = worst.max(error.abs());
            let proportional = self.gain * error * self.stress / (self.wall_stiffness * self.period);
            let driven = proportional + if self.memory > 0.0 { self.memory * D::dot(walls[w].velocity, walls[w].normal) } else { 0.0 };
            let loose = contacts_per_grain < 1.0 && stress < 0.5 * self.stress;
            let speed = if loose { driven.max(self.approach_speed) } else { driven };
            let speed = speed.clamp(-self.max_speed, self.max_speed);
            let here = walls[w].point_at(t);
            walls[w].velocity = walls[w].normal * speed;
            walls[w].point = here - walls[w].velocity * t;
        }
        worst
    }

}
