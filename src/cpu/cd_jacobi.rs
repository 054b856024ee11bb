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
//! z counts a grain's near contacts (gap ≤ 5 % of the radii's sum) and walls, at least 1.

use crate::cd::local;
use crate::cd::network::{relative_velocity, resolution, Input};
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
                let c = input.pair(i, list.partner[k] as usize);
                near(c.gap, p.radius[i] + p.radius[c.j as usize])
            });
            let walls = (0..input.walls.len()).filter(|&w| near(input.wall(i, w).gap, p.radius[i]));
            (pairs.count() + walls.count()).max(1) as u32
        })
        .collect()
}

/// Per particle: new slot forces (on the row's particle) and wall slot forces from velocities
/// `v`, `w` and the previous forces y; with momentum β, the relaxed local solutions x go to
/// `previous` and y + … = x + β (x − previous) to `new`. Returns per particle its slots'
/// Σ(|Δf| − resolution)₊,
/// Σ|f|, loaded slots and largest |Δf| / max(|f|, floor), Δf the unrelaxed local correction.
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
    old: (&[D::Vector], &[D::Vector]),
    new: (&mut [D::Vector], &mut [D::Vector]),
    previous: (&mut [D::Vector], &mut [D::Vector]),
) -> Vec<[f64; 4]> {
    let p = input.particles;
    let nw = input.walls.len();
    by_particle(list, nw, new)
        .into_par_iter()
        .zip(by_particle(list, nw, previous))
        .enumerate()
        .map(|(i, ((row, wall_row), (prev_row, prev_wall_row)))| {
            let mut s = [0.0; 4];
            let mut update = |c: &local::Contact<D>, stored: D::Vector, out: &mut D::Vector, prev: &mut D::Vector, zj: u32| {
                let omega = relaxation.unwrap_or(1.0 / z[i].max(zj) as f64);
                let f_old = -stored;
                let u = relative_velocity(c, v, w, &p.radius, input.walls);
                let correction = local::solve(c, u, f_old, input.dt) - f_old;
                let f_new = f_old + correction * omega;
                *out = if momentum > 0.0 { -(f_new + (f_new + *prev) * momentum) } else { -f_new };
                *prev = -f_new;
                // The criterion reads the local correction, not the relaxed step: an
                // under-relaxed iteration moves little without being converged.
                let (df, f) = (D::norm(correction), D::norm(f_new));
                let res = resolution(c, v, w, &p.radius, input.walls, input.dt, f64::EPSILON, D::norm(f_old));
                s = [s[0] + (df - res).max(0.0), s[1] + f, s[2] + if f > 0.0 { 1.0 } else { 0.0 }, s[3].max(relative_change(df, f, floor, res))];
            };
            for (s, k) in list.row(i).enumerate() {
                let j = list.partner[k] as usize;
                update(&input.pair(i, j), old.0[k], &mut row[s], &mut prev_row[s], z[j]);
            }
            for (k, (out, prev)) in wall_row.iter_mut().zip(prev_wall_row.iter_mut()).enumerate() {
                let c = input.wall(i, k);
                if input.wall_eligible(&c) {
                    update(&c, old.1[i * nw + k], out, prev, 1);
                } else {
                    *out = D::zero();
                    *prev = D::zero();
                }
            }
            s
        })
        .collect()
}

/// Per particle: its row of slots and its wall slots.
type Rows<'a, V> = Vec<(&'a mut [V], &'a mut [V])>;

fn by_particle<'a, D: Dim>(list: &NeighborList<D>, walls: usize, slots: (&'a mut [D::Vector], &'a mut [D::Vector])) -> Rows<'a, D::Vector> {
    let rows = crate::cpu::chunks::split_rows(slots.0, &list.row_start);
    let n = rows.len();
    let wall_rows: Vec<&mut [D::Vector]> = if walls == 0 { (0..n).map(|_| &mut [][..]).collect() } else { slots.1.chunks_mut(walls).collect() };
    rows.into_iter().zip(wall_rows).collect()
}

/// The resultant force and torque (r_i n × F) on particle i of its slots' and wall slots' forces.
#[inline]
pub fn resultant<D: Dim>(input: &Input<D>, list: &NeighborList<D>, force: (&[D::Vector], &[D::Vector]), i: usize) -> (D::Vector, D::AngVector) {
    let r = input.particles.radius[i];
    let nw = input.walls.len();
    let mut f = D::zero();
    let mut m = D::AngVector::default();
    for k in list.row(i) {
        f += force.0[k];
        m += D::cross(input.normal(i, list.partner[k] as usize).0, force.0[k]) * r;
    }
    for k in 0..nw {
        let fw = force.1[i * nw + k];
        f += fw;
        m += D::cross(-input.walls[k].normal, fw) * r;
    }
    (f, m)
}

/// Per particle: U = U_free + δt/m Σ (its slots' forces), ω likewise with the torques r_i n × F.
pub fn gather<D: Dim>(
    input: &Input<D>,
    list: &NeighborList<D>,
    free: (&[D::Vector], &[D::AngVector]),
    force: (&[D::Vector], &[D::Vector]),
    v: &mut [D::Vector],
    w: &mut [D::AngVector],
) {
    let p = input.particles;
    let dt = input.dt;
    v.par_iter_mut().zip(w.par_iter_mut()).enumerate().for_each(|(i, (vi, wi))| {
        let (f, m) = resultant(input, list, force, i);
        *vi = free.0[i] + f * (dt * p.inv_mass[i]);
        *wi = if input.rotation { free.1[i] + m * (dt * p.inv_inertia[i]) } else { free.1[i] };
    });
}

/// The Jacobi iteration from the warm start `force` (slots, wall slots; updated in place) with
/// `v`, `w` the free velocities on entry and U⁺ on return; converged on `params.criterion`,
/// checked where [`checks_at`] says with the floor of the previous check (`floor`, carried from
/// step to step), as the GPU does. With momentum, a check that finds the residual grown
/// restarts it, and the step ends on the last x (not the extrapolated y), gathered once more.
#[allow(clippy::too_many_arguments)]
pub fn solve<D: Dim>(
    input: &Input<D>,
    list: &NeighborList<D>,
    force: (&mut Vec<D::Vector>, &mut Vec<D::Vector>),
    v: &mut [D::Vector],
    w: &mut [D::AngVector],
    params: &CdParams,
    floor: &mut f64,
) -> Report {
    let z = coordination(input, list);
    let free = (v.to_vec(), w.to_vec());
    gather(input, list, (&free.0, &free.1), (force.0, force.1), v, w);
    let mut next = (force.0.clone(), force.1.clone());
    let mut previous = (force.0.clone(), force.1.clone());
    let mut report = Report::default();
    let mut convergence = Convergence::default();
    let mut converged = false;
    let (mut restart, mut last_residual) = (0, f64::INFINITY);
    for k in 1..=params.max_iterations {
        let beta = momentum(params.acceleration, k - restart);
        let stats = solve_contacts(
            input,
            list,
            &z,
            params.relaxation,
            *floor,
            beta,
            v,
            w,
            (force.0, force.1),
            (&mut next.0, &mut next.1),
            (&mut previous.0, &mut previous.1),
        );
        std::mem::swap(force.0, &mut next.0);
        std::mem::swap(force.1, &mut next.1);
        gather(input, list, (&free.0, &free.1), (force.0, force.1), v, w);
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
        *force.0 = previous.0;
        *force.1 = previous.1;
        gather(input, list, (&free.0, &free.1), (force.0, force.1), v, w);
    }
    report.capped = !converged;
    report
}
