//! The contact network of the half-step configuration r_m (seed: "A typical scheme", step 2):
//! every listed pair (the list holds all pairs within r_i + r_j + skin, and [`local::targets`]
//! keeps open ones inactive unless the step would close them) and every wall within the skin
//! (or within reach of the grain's normal speed in one step).

use super::local::{self, Contact};
use crate::boundary::{Domain, Wall};
use crate::neighbor::list::NeighborList;
use crate::material::PairTable;
use crate::math::Dim;
use crate::order::Order;
use crate::state::Particles;

/// What the network is built from: the grains at r_m with their velocities U⁻ at the start of
/// the step, the boundaries at the half-step time.
pub struct Input<'a, D: Dim> {
    pub particles: &'a Particles<D>,
    /// Where each particle is stored: sums and sweeps go in input order (`src/order.rs`).
    pub order: &'a Order,
    pub domain: &'a Domain<D>,
    pub walls: &'a [Wall<D>],
    /// t + δt/2, s.
    pub time: f64,
    pub table: &'a PairTable,
    pub dt: f64,
    pub skin: f64,
    pub tangential_restitution: f64,
    /// Rotations are integrated (some pair has friction).
    pub rotation: bool,
}

/// The least force change the arithmetic resolves at contact `c` carrying `force` (N): the
/// velocities it reads are rounded to `epsilon` (the unit roundoff: f64 on the CPU, f32 on the
/// GPU) of the grains' speeds, summed and differenced some four times over, and δt W_nn turns a
/// velocity into a force; the force itself, and the resultants summed into the velocities, are
/// rounded to ε of the forces: 4 ε ((|U_i| + r_i|ω_i| + |U_j| + r_j|ω_j|) / (δt W_nn) + 2 |f|). In
/// f32 a force change below it is rounding, not iteration (grains at 0.07 m/s, δt = 10⁻⁵ s: some
/// 5·10⁻⁵ N, 3·10⁻⁸ m/s).
#[allow(clippy::too_many_arguments)]
pub fn resolution<D: Dim>(
    c: &Contact<D>,
    v: &[D::Vector],
    w: &[D::AngVector],
    radius: &[f64],
    walls: &[Wall<D>],
    dt: f64,
    epsilon: f64,
    force: f64,
) -> f64 {
    let i = c.i as usize;
    let speed_i = D::norm(v[i]) + D::ang_dot(w[i], w[i]).sqrt() * radius[i];
    let speed_j = if c.wall {
        D::norm(walls[c.j as usize].velocity)
    } else {
        let j = c.j as usize;
        D::norm(v[j]) + D::ang_dot(w[j], w[j]).sqrt() * radius[j]
    };
    epsilon * (4.0 * (speed_i + speed_j) / (dt * c.w_n) + force)
}

/// u = (j's contact point velocity) − (i's), from velocities `v`, `w`.
#[inline]
pub fn relative_velocity<D: Dim>(
    c: &Contact<D>,
    v: &[D::Vector],
    w: &[D::AngVector],
    radius: &[f64],
    walls: &[Wall<D>],
) -> D::Vector {
    let i = c.i as usize;
    let spin_i = w[i] * radius[i];
    if c.wall {
        walls[c.j as usize].velocity - v[i] - D::ang_cross(spin_i, c.normal)
    } else {
        let j = c.j as usize;
        v[j] - v[i] - D::ang_cross(spin_i + w[j] * radius[j], c.normal)
    }
}

/// Adds the impulse δt Δf (Δf on j, −Δf on i) to the velocities.
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn apply<D: Dim>(
    c: &Contact<D>,
    df: D::Vector,
    dt: f64,
    p_inv: (&[f64], &[f64], &[f64]),
    rotation: bool,
    v: &mut [D::Vector],
    w: &mut [D::AngVector],
) {
    let (radius, inv_mass, inv_inertia) = p_inv;
    let i = c.i as usize;
    v[i] -= df * (dt * inv_mass[i]);
    let moment = D::cross(c.normal, df);
    if rotation {
        w[i] -= moment * (dt * radius[i] * inv_inertia[i]);
    }
    if !c.wall {
        let j = c.j as usize;
        v[j] += df * (dt * inv_mass[j]);
        if rotation {
            w[j] -= moment * (dt * radius[j] * inv_inertia[j]);
        }
    }
}

/// ω_r = ω_i − ω_j of contact `c` (a wall: ω_i), from angular velocities `w`.
#[inline]
pub fn relative_spin<D: Dim>(c: &Contact<D>, w: &[D::AngVector]) -> D::AngVector {
    if c.wall { w[c.i as usize] } else { w[c.i as usize] - w[c.j as usize] }
}

/// The change of ω_r = ω_i − ω_j that the impulse δt Δf of contact `c` (Δf on j, −Δf on i) makes:
/// −δt (n × Δf) (r_i/I_i − r_j/I_j) (a wall: r_i/I_i alone), as [`apply`] would.
#[inline]
pub fn spin_change<D: Dim>(c: &Contact<D>, df: D::Vector, dt: f64, radius: &[f64], inv_inertia: &[f64]) -> D::AngVector {
    let i = c.i as usize;
    let lever = if c.wall { radius[i] * inv_inertia[i] } else { radius[i] * inv_inertia[i] - radius[c.j as usize] * inv_inertia[c.j as usize] };
    D::cross(c.normal, df) * (-(dt * lever))
}

/// Adds the angular impulse δt ΔM (ΔM on i, −ΔM on j) to the angular velocities.
#[inline]
pub fn apply_torque<D: Dim>(c: &Contact<D>, dm: D::AngVector, dt: f64, inv_inertia: &[f64], w: &mut [D::AngVector]) {
    let i = c.i as usize;
    w[i] += dm * (dt * inv_inertia[i]);
    if !c.wall {
        let j = c.j as usize;
        w[j] -= dm * (dt * inv_inertia[j]);
    }
}

impl<D: Dim> Input<'_, D> {
    /// The unit normal from i to j (minimum image) and the distance of their centres.
    #[inline]
    pub fn normal(&self, i: usize, j: usize) -> (D::Vector, f64) {
        let p = self.particles;
        let d = self.domain.minimum_image(p.position[j] - p.position[i]);
        let dist = D::norm(d);
        (if dist > 0.0 { d * (1.0 / dist) } else { D::zero() }, dist)
    }

    /// The contact of particles i and j (n from i to j, minimum image), `bonded` or not.
    #[inline]
    pub fn pair(&self, i: usize, j: usize, bonded: bool) -> Contact<D> {
        let p = self.particles;
        let (normal, dist) = self.normal(i, j);
        let pp = self.table.get(p.material[i], p.material[j]);
        let rot = |k: usize| if self.rotation { p.radius[k] * p.radius[k] * p.inv_inertia[k] } else { 0.0 };
        let w_n = p.inv_mass[i] + p.inv_mass[j];
        let mut c = Contact {
            i: i as u32,
            j: j as u32,
            wall: false,
            normal,
            gap: dist - p.radius[i] - p.radius[j],
            w_n,
            w_t: w_n + (rot(i) + rot(j)),
            friction: if self.rotation { pp.friction } else { 0.0 },
            adhesion: 0.0,
            target_n: 0.0,
            target_t: D::zero(),
            rolling: if self.rotation { pp.rolling_friction * crate::contact::reduced_radius(p.radius[i], p.radius[j]) } else { 0.0 },
            w_r: p.inv_inertia[i] + p.inv_inertia[j],
            shear_limit: 0.0,
        };
        if bonded {
            // Frozen until its force reaches its strengths.
            (c.adhesion, c.shear_limit) = (pp.bond_tensile_strength, pp.bond_shear_strength);
            return c;
        }
        self.set_targets(&mut c, pp.restitution.unwrap_or(0.0));
        c.adhesion = if c.gap <= 0.0 { pp.adhesion } else { 0.0 };
        c
    }

    /// The contact of particle i with wall `k` (n from the grain into the wall).
    #[inline]
    pub fn wall(&self, i: usize, k: usize) -> Contact<D> {
        let p = self.particles;
        let wall = &self.walls[k];
        let pw = self.table.get(p.material[i], wall.material);
        let rot = if self.rotation { p.radius[i] * p.radius[i] * p.inv_inertia[i] } else { 0.0 };
        let mut c = Contact {
            i: i as u32,
            j: k as u32,
            wall: true,
            normal: -wall.normal,
            gap: wall.distance(p.position[i], self.time) - p.radius[i],
            w_n: p.inv_mass[i],
            w_t: p.inv_mass[i] + rot,
            friction: if self.rotation { pw.friction } else { 0.0 },
            adhesion: 0.0,
            target_n: 0.0,
            target_t: D::zero(),
            rolling: if self.rotation { pw.rolling_friction * p.radius[i] } else { 0.0 },
            w_r: p.inv_inertia[i],
            shear_limit: 0.0,
        };
        self.set_targets(&mut c, pw.restitution.unwrap_or(0.0));
        c.adhesion = if c.gap <= 0.0 { pw.adhesion } else { 0.0 };
        c
    }

    fn set_targets(&self, c: &mut Contact<D>, e_n: f64) {
        let p = self.particles;
        let u = relative_velocity(c, &p.velocity, &p.angular_velocity, &p.radius, self.walls);
        (c.target_n, c.target_t) = local::targets::<D>(c.gap, u, c.normal, e_n, self.tangential_restitution, self.dt);
    }

    /// Whether wall contact `c` belongs to the network: within the skin, or within what the
    /// grain's approach speed covers in one step.
    #[inline]
    pub fn wall_eligible(&self, c: &Contact<D>) -> bool {
        c.gap <= self.skin || c.gap <= -c.target_n * self.dt
    }
}

/// The network for Gauss–Seidel: each listed pair once (from the lower input index, in input
/// order), then each eligible wall contact; with the list slot (pair) or wall slot
/// (i · n_walls + w) of each.
pub fn build<D: Dim>(input: &Input<D>, list: &NeighborList<D>) -> (Vec<Contact<D>>, Vec<usize>) {
    let nw = input.walls.len();
    let index = &input.order.index;
    let (mut contacts, mut slots) = (vec![], vec![]);
    for &i in &input.order.slot_of {
        let i = i as usize;
        for k in list.row(i) {
            let j = list.partner[k] as usize;
            if index[j] > index[i] {
                contacts.push(input.pair(i, j, list.bond.get(k) == Some(&true)));
                slots.push(k);
            }
        }
    }
    for &i in &input.order.slot_of {
        let i = i as usize;
        for w in 0..nw {
            let c = input.wall(i, w);
            if input.wall_eligible(&c) {
                contacts.push(c);
                slots.push(i * nw + w);
            }
        }
    }
    (contacts, slots)
}

/// Bonds every pair of bonding materials that touches: at r_m (g ≤ 0), or pressed by the last
/// step's force `force[k]` on slot k's row particle (a rigid contact at rest sits at a gap of the
/// solver's residual); in both of its slots (`Model::bonds_at`: once, at the scene's bond step).
pub fn form_bonds<D: Dim>(input: &Input<D>, list: &mut NeighborList<D>, force: &[D::Vector]) {
    let p = input.particles;
    for i in 0..p.len() {
        for k in list.row(i) {
            let j = list.partner[k] as usize;
            let c = input.pair(i, j, false);
            if crate::contact::bond::bonds(input.table.get(p.material[i], p.material[j])) && (c.gap <= 0.0 || D::dot(force[k], c.normal) < 0.0) {
                list.bond[k] = true;
            }
        }
    }
}

/// Breaks, in both slots (`mirror`), each bond that no longer holds ([`local::bond_holds`]) at
/// the velocities `v`, `w` a step's solve left, with `force[k]` on slot k's row particle.
pub fn break_bonds<D: Dim>(input: &Input<D>, list: &mut NeighborList<D>, mirror: &[u32], force: &[D::Vector], (v, w): (&[D::Vector], &[D::AngVector])) {
    let p = input.particles;
    for i in 0..p.len() {
        for k in list.row(i) {
            let j = list.partner[k] as usize;
            if j > i && list.bond[k] {
                let c = input.pair(i, j, true);
                if !local::bond_holds(&c, relative_velocity(&c, v, w, &p.radius, input.walls), -force[k], input.dt) {
                    (list.bond[k], list.bond[mirror[k] as usize]) = (false, false);
                }
            }
        }
    }
}
