//! Nonlinear Gauss–Seidel over contacts (seed: "Multicontact problem"): each contact in turn gets
//! its local solution from the velocities its predecessors in the sweep left, and the impulse
//! change goes into the velocities at once; sweeps repeat until the criterion holds (by default
//! the error bound of [`super::Convergence`], checked every sweep), or the cap. With rolling
//! resistance each contact's rolling torque is solved after its force, from the spins the force
//! left (a block of the sweep of its own).

use super::local::{self, Contact};
use super::network::{apply, apply_torque, relative_spin, relative_velocity, resolution};
use super::{check, relative_change, CdParams, Convergence, Order, Report};
use crate::boundary::Wall;
use crate::math::Dim;
use rand::seq::SliceRandom;
use rand::SeedableRng;

/// Solves for the forces `f` (on j, one per contact; given: the warm start) and the rolling
/// torques `m` (on i, one per contact, likewise; empty without rolling resistance) with `v`, `w`
/// holding the free velocities U⁻ + δt g on entry and U⁺ on return; `inv` is the grains'
/// (radius, 1/m, 1/I).
#[allow(clippy::too_many_arguments)]
pub fn solve<D: Dim>(
    contacts: &[Contact<D>],
    (f, m): (&mut [D::Vector], &mut [D::AngVector]),
    inv: (&[f64], &[f64], &[f64]),
    v: &mut [D::Vector],
    w: &mut [D::AngVector],
    walls: &[Wall<D>],
    dt: f64,
    rotation: bool,
    params: &CdParams,
    step: u64,
) -> Report {
    let rolls = !m.is_empty();
    for (a, c) in contacts.iter().enumerate() {
        apply(c, f[a], dt, inv, rotation, v, w);
        if rolls {
            apply_torque(c, m[a], dt, inv.2, w);
        }
    }
    let mut order: Vec<usize> = (0..contacts.len()).collect();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(step);
    let mut change = vec![(0.0, 0.0, 0.0); contacts.len()];
    let mut report = Report::default();
    let mut convergence = Convergence::default();
    let mut converged = false;
    for k in 1..=params.max_iterations {
        if params.order == Order::Shuffled {
            order.shuffle(&mut rng);
        }
        for &a in &order {
            let c = &contacts[a];
            let u = relative_velocity(c, v, w, inv.0, walls);
            let new = local::solve(c, u, f[a], dt);
            let df = new - f[a];
            apply(c, df, dt, inv, rotation, v, w);
            f[a] = new;
            // A torque counts as the force its limit would take, |M|/(μ_r R*).
            let (mut d, mut size) = (D::norm(df), D::norm(new));
            if rolls && c.rolling > 0.0 {
                let turned = local::solve_rolling(c, relative_spin(c, w), m[a], D::dot(new, c.normal), dt);
                let dm = turned - m[a];
                apply_torque(c, dm, dt, inv.2, w);
                m[a] = turned;
                (d, size) = (d + D::ang_dot(dm, dm).sqrt() / c.rolling, size + D::ang_dot(turned, turned).sqrt() / c.rolling);
            }
            change[a] = (d, size, resolution(c, v, w, inv.0, walls, dt, f64::EPSILON, size));
        }
        report = measure(&change, k);
        converged = convergence.converged(&mut report, params);
        if converged || report.worst.is_infinite() {
            break;
        }
    }
    report.capped = !converged;
    report
}

/// The report of one sweep from each contact's (|Δf|, |f|, resolution), judged against the floor of this
/// sweep's own forces.
fn measure(change: &[(f64, f64, f64)], iterations: u32) -> Report {
    let sums = change.iter().fold([0.0; 4], |a, &(d, f, res)| [a[0] + (d - res).max(0.0), a[1] + f, a[2] + if f > 0.0 { 1.0 } else { 0.0 }, 0.0]);
    let (_, floor) = check(&[sums], iterations);
    let worst = change.iter().map(|&(d, f, res)| relative_change(d, f, floor, res)).fold(0.0, f64::max);
    check(&[[sums[0], sums[1], sums[2], worst]], iterations).0
}
