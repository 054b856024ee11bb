//! Contact dynamics by a Jacobi projection, the GPU's solver (CPU twin of
//! `shaders/cd_jacobi.wgsl`, same loop shape): every iteration, each particle computes the local
//! solution of every contact in its row of the full list, and of its walls, from the previous
//! iterate's velocities (`solve_contacts`), relaxed by ω_α; then each particle gathers the forces
//! of its row into its velocity (`gather`). No atomics: each pair is solved from both sides with
//! mirrored arithmetic, so the two slots hold opposite forces.
//!
//! ω rule: the iteration matrix is I − Ω D⁻¹W (W the Delassus operator, D its diagonal). With
//! Gershgorin's theorem on the particles' rows of M^{-1/2} H Ω D⁻¹ Hᵀ M^{-1/2}, a contact adds at
//! most ω_α (1 + x)/(1 + x²) ≤ 1.21 ω_α to each of its grains' rows (x = √(m_i/m_j)), so
//! ω_α = 1 / max(z_i, z_j) bounds the spectrum by 1.21 < 2: convergent for any network, where one
//! ω near 1 diverges in dense packings (a triangular lattice needs ω < 2/3, fcc ω < 1/2).
//! z counts a grain's near contacts (gap ≤ 5 % of the radii's sum), its bonds and walls, at least 1.

use crate::cd::local;
use crate::cd::network::{relative_spin, relative_velocity, resolution, spin_change, Input};
use crate::cd::{check, checks_at, momentum, relative_change, Acceleration, CdParams, Convergence, Report};
use crate::neighbor::list::NeighborList;
use crate::math::Dim;
use rayon::prelude::*;

/// The gap below which a contact counts in z.
#[inline]
pub fn near(gap: f64, radii: f64) -> bool {
    gap <= 0.05 * radii
}

/// z_i per particle.
pub fn coordination<D: Dim>(input: &Input<D>, list: &NeighborList<D>) -> Vec<u32> {
    let p = input.particles;
    (0..p.len())
        .into_par_iter()
        .map(|i| {
            let pairs = list.row(i).filter(|&k| {
                let c = input.pair(i, list.partner[k] as usize, false);
                list.bond.get(k) == Some(&true) || near(c.gap, p.radius[i] + p.radius[c.j as usize])
            });
            let walls = (0..input.walls.len()).filter(|&w| near(input.wall(i, w).gap, p.radius[i]));
            (pairs.count() + walls.count()).max(1) as u32
        })
        .collect()
}

/// A Jacobi iterate: per slot of the full list and per wall slot (i · n_walls + w), the force on
/// the row's particle and, with rolling resistance (else empty), the rolling torque on it.
#[derive(Clone, Debug, Default)]
pub struct Iterate<D: Dim> {
    pub force: Vec<D::Vector>,
    pub wall_force: Vec<D::Vector>,
    pub torque: Vec<D::AngVector>,
    pub wall_torque: Vec<D::AngVector>,
}

/// One particle's share of an iterate: its row's slots and its wall slots.
struct Row<'a, D: Dim> {
    force: &'a mut [D::Vector],
    wall_force: &'a mut [D::Vector],
    torque: &'a mut [D::AngVector],
    wall_torque: &'a mut [D::AngVector],
}

/// An iterate cut into the particles' rows.
fn rows<'a, D: Dim>(list: &NeighborList<D>, walls: usize, it: &'a mut Iterate<D>) -> Vec<Row<'a, D>> {
    fn cut<'a, T>(data: &'a mut [T], row_start: &[u32]) -> Vec<&'a mut [T]> {
        if data.is_empty() { (1..row_start.len()).map(|_| &mut [][..]).collect() } else { crate::cpu::chunks::split_rows(data, row_start) }
    }
    // Each particle's wall slots, as rows of `walls`.
    let wall_rows: Vec<u32> = (0..list.row_start.len() as u32).map(|i| i * walls as u32).collect();
    let (force, torque) = (cut(&mut it.force, &list.row_start), cut(&mut it.torque, &list.row_start));
    let (wall_force, wall_torque) = (cut(&mut it.wall_force, &wall_rows), cut(&mut it.wall_torque, &wall_rows));
    force.into_iter().zip(torque).zip(wall_force.into_iter().zip(wall_torque)).map(|((force, torque), (wall_force, wall_torque))| Row { force, wall_force, torque, wall_torque }).collect()
}

/// Per particle: the new iterate (forces and rolling torques on the row's particle, of its slots
/// and wall slots) from velocities `v`, `w` and the previous iterate y `old`; with momentum β,
/// the relaxed local solutions x go to `previous` and y + … = x + β (x − previous) to `new`.
/// Returns per particle its slots' Σ(|Δf| − resolution)₊, Σ|f|, loaded slots and largest
/// |Δf| / max(|f|, floor), Δf the unrelaxed local correction (a torque's counting as the force
/// its limit would take, |ΔM|/(μ_r R*), as in Gauss–Seidel).
#[allow(clippy::too_many_arguments)]
pub fn solve_contacts<D: Dim>(
    input: &Input<D>,
    list: &NeighborList<D>,
    z: &[u32],
    relaxation: Option<f64>,
    floor: f64,
    momentum: f64,
    v: &[D::Vector],
    w: &[D::AngVector],
    old: &Iterate<D>,
    new: &mut Iterate<D>,
    previous: &mut Iterate<D>,
) -> Vec<[f64; 4]> {
    let p = input.particles;
    let nw = input.walls.len();
    rows(list, nw, new)
        .into_par_iter()
        .zip(rows(list, nw, previous))
        .enumerate()
        .map(|(i, (out, prev))| {
            let mut s = [0.0; 4];
            // Contact c from its slot's stored force and torque into its slot of `new` and
            // `previous` (torques: none without rolling resistance).
            let mut update = |c: &local::Contact<D>, (stored, stored_m): (D::Vector, D::AngVector), (out, out_m): (&mut D::Vector, Option<&mut D::AngVector>), (prev, prev_m): (&mut D::Vector, Option<&mut D::AngVector>), zj: u32| {
                let omega = relaxation.unwrap_or(1.0 / z[i].max(zj) as f64);
                let f_old = -stored;
                let u = relative_velocity(c, v, w, &p.radius, input.walls);
                let correction = local::solve(c, u, f_old, input.dt) - f_old;
                let f_new = f_old + correction * omega;
                *out = if momentum > 0.0 { -(f_new + (f_new + *prev) * momentum) } else { -f_new };
                *prev = -f_new;
                // The criterion reads the local correction, not the relaxed step: an
                // under-relaxed iteration moves little without being converged.
                let (mut df, mut f) = (D::norm(correction), D::norm(f_new));
                let res = resolution(c, v, w, &p.radius, input.walls, input.dt, f64::EPSILON, D::norm(f_old));
                if let (Some(out_m), Some(prev_m)) = (out_m, prev_m) {
                    if c.rolling > 0.0 {
                        // The contact's own block in Gauss–Seidel's order: the torque from the
                        // spin its local force correction leaves (solved from the same spin, the
                        // two would both cancel it, and oscillate).
                        let spin = relative_spin(c, w) + spin_change(c, correction, input.dt, &p.radius, &p.inv_inertia);
                        let dm = local::solve_rolling(c, spin, stored_m, D::dot(f_old + correction, c.normal), input.dt) - stored_m;
                        let m_new = stored_m + dm * omega;
                        *out_m = if momentum > 0.0 { m_new + (m_new - *prev_m) * momentum } else { m_new };
                        *prev_m = m_new;
                        (df, f) = (df + D::ang_dot(dm, dm).sqrt() / c.rolling, f + D::ang_dot(m_new, m_new).sqrt() / c.rolling);
                    }
                }
                s = [s[0] + (df - res).max(0.0), s[1] + f, s[2] + if f > 0.0 { 1.0 } else { 0.0 }, s[3].max(relative_change(df, f, floor, res))];
            };
            let Row { force, wall_force, torque, wall_torque } = out;
            let Row { force: prev_force, wall_force: prev_wall, torque: prev_torque, wall_torque: prev_wall_torque } = prev;
            let zero = D::AngVector::default();
            for (s, k) in list.row(i).enumerate() {
                let j = list.partner[k] as usize;
                let stored_m = old.torque.get(k).copied().unwrap_or(zero);
                update(&input.pair(i, j, list.bond.get(k) == Some(&true)), (old.force[k], stored_m), (&mut force[s], torque.get_mut(s)), (&mut prev_force[s], prev_torque.get_mut(s)), z[j]);
            }
            for k in 0..nw {
                let c = input.wall(i, k);
                if input.wall_eligible(&c) {
                    let stored_m = old.wall_torque.get(i * nw + k).copied().unwrap_or(zero);
                    update(&c, (old.wall_force[i * nw + k], stored_m), (&mut wall_force[k], wall_torque.get_mut(k)), (&mut prev_wall[k], prev_wall_torque.get_mut(k)), 1);
                } else {
                    (wall_force[k], prev_wall[k]) = (D::zero(), D::zero());
                    if let (Some(m), Some(prev_m)) = (wall_torque.get_mut(k), prev_wall_torque.get_mut(k)) {
                        (*m, *prev_m) = (zero, zero);
                    }
                }
            }
            s
        })
        .collect()
}

/// The resultant force and torque (r_i n × F, and the rolling torques) on particle i of its
/// slots and wall slots.
#[inline]
pub fn resultant<D: Dim>(input: &Input<D>, list: &NeighborList<D>, it: &Iterate<D>, i: usize) -> (D::Vector, D::AngVector) {
    let r = input.particles.radius[i];
    let nw = input.walls.len();
    let mut f = D::zero();
    let mut m = D::AngVector::default();
    for k in list.row(i) {
        f += it.force[k];
        m += D::cross(input.normal(i, list.partner[k] as usize).0, it.force[k]) * r;
    }
    for k in 0..nw {
        let fw = it.wall_force[i * nw + k];
        f += fw;
        m += D::cross(-input.walls[k].normal, fw) * r;
    }
    if !it.torque.is_empty() {
        for k in list.row(i) {
            m += it.torque[k];
        }
    }
    if !it.wall_torque.is_empty() {
        for k in 0..nw {
            m += it.wall_torque[i * nw + k];
        }
    }
    (f, m)
}

/// Per particle: U = U_free + δt/m Σ (its slots' forces), ω likewise with the torques r_i n × F
/// and the rolling torques.
pub fn gather<D: Dim>(
    input: &Input<D>,
    list: &NeighborList<D>,
    free: (&[D::Vector], &[D::AngVector]),
    it: &Iterate<D>,
    v: &mut [D::Vector],
    w: &mut [D::AngVector],
) {
    let p = input.particles;
    let dt = input.dt;
    v.par_iter_mut().zip(w.par_iter_mut()).enumerate().for_each(|(i, (vi, wi))| {
        let (f, m) = resultant(input, list, it, i);
        *vi = free.0[i] + f * (dt * p.inv_mass[i]);
        *wi = if input.rotation { free.1[i] + m * (dt * p.inv_inertia[i]) } else { free.1[i] };
    });
}

/// The Jacobi iteration from the warm start `it` (updated in place) with `v`, `w` the free
/// velocities on entry and U⁺ on return; converged on `params.criterion`, checked where
/// [`checks_at`] says with the floor of the previous check (`floor`, carried from step to step),
/// as the GPU does. With momentum, a check that finds the residual grown restarts it, and the
/// step ends on the last x (not the extrapolated y), gathered once more.
pub fn solve<D: Dim>(input: &Input<D>, list: &NeighborList<D>, it: &mut Iterate<D>, v: &mut [D::Vector], w: &mut [D::AngVector], params: &CdParams, floor: &mut f64) -> Report {
    let z = coordination(input, list);
    let free = (v.to_vec(), w.to_vec());
    gather(input, list, (&free.0, &free.1), it, v, w);
    let mut next = it.clone();
    let mut previous = it.clone();
    let mut report = Report::default();
    let mut convergence = Convergence::default();
    let mut converged = false;
    let (mut restart, mut last_residual) = (0, f64::INFINITY);
    for k in 1..=params.max_iterations {
        let beta = momentum(params.acceleration, k - restart);
        let stats = solve_contacts(input, list, &z, params.relaxation, *floor, beta, v, w, it, &mut next, &mut previous);
        std::mem::swap(it, &mut next);
        gather(input, list, (&free.0, &free.1), it, v, w);
        if checks_at(k, params) {
            (report, *floor) = check(&input.order.export(&stats), k);
            converged = convergence.converged(&mut report, params);
            if converged || report.worst.is_infinite() {
                break;
            }
            if report.residual > last_residual {
                restart = k;
            }
            last_residual = report.residual;
        }
    }
    if params.acceleration != Acceleration::None {
        *it = previous;
        gather(input, list, (&free.0, &free.1), it, v, w);
    }
    report.capped = !converged;
    report
}
