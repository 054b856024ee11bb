//! Nonlinear Gauss–Seidel over contacts (seed: "Multicontact problem"): each contact in turn gets
//! its local solution from the velocities its predecessors in the sweep left, and the impulse
//! change goes into the velocities at once; sweeps repeat until the seed's criterion
//! |f(k+1) − f(k)| ≤ ε_f |f(k+1)| holds at every contact, or the cap.

use super::local::{self, Contact};
use super::network::{apply, relative_velocity};
use super::{relative_change, CdParams, Order, Report};
use crate::boundary::Wall;
use crate::math::Dim;
use crate::state::Particles;
use rand::seq::SliceRandom;
use rand::SeedableRng;

#[allow(clippy::too_many_arguments)]
/// Solves for the forces `f` (on j, one per contact; given: the warm start) with `p.velocity`,
/// `p.angular_velocity` holding the free velocities U⁻ + δt g on entry and U⁺ on return.
pub fn solve<D: Dim>(
    contacts: &[Contact<D>],
    f: &mut [D::Vector],
    p: &mut Particles<D>,
    walls: &[Wall<D>],
    dt: f64,
    rotation: bool,
    params: &CdParams,
    step: u64,
) -> Report {
    let (mut v, mut w) = (std::mem::take(&mut p.velocity), std::mem::take(&mut p.angular_velocity));
    let inv = (&p.radius[..], &p.inv_mass[..], &p.inv_inertia[..]);
    for (c, &fc) in contacts.iter().zip(f.iter()) {
        apply(c, fc, dt, inv, rotation, &mut v, &mut w);
    }
    let mut order: Vec<usize> = (0..contacts.len()).collect();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(step);
    let mut change = vec![(0.0, 0.0); contacts.len()];
    let mut report = Report::default();
    for k in 1..=params.max_iterations {
        if params.order == Order::Shuffled {
            order.shuffle(&mut rng);
        }
        for &a in &order {
            let c = &contacts[a];
            let u = relative_velocity(c, &v, &w, inv.0, walls);
            let new = local::solve(c, u, f[a], dt);
            let df = new - f[a];
            apply(c, df, dt, inv, rotation, &mut v, &mut w);
            f[a] = new;
            change[a] = (D::norm(df), D::norm(new));
        }
        report = measure(&change, k);
        if report.worst <= params.tolerance || report.worst.is_infinite() {
            break;
        }
    }
    report.capped = report.worst > params.tolerance;
    (p.velocity, p.angular_velocity) = (v, w);
    report
}

/// The report of one iteration from each contact's (|Δf|, |f|); a non-finite force (a diverging
/// iteration) makes the criterion infinite.
pub fn measure(change: &[(f64, f64)], iterations: u32) -> Report {
    if change.iter().any(|c| !(c.0.is_finite() && c.1.is_finite())) {
        return Report { iterations, residual: f64::INFINITY, worst: f64::INFINITY, capped: false };
    }
    let (loaded, total) = change.iter().filter(|c| c.1 > 0.0).fold((0, 0.0), |(n, s), c| (n + 1, s + c.1));
    let floor = if loaded > 0 { 1e-3 * total / loaded as f64 } else { 0.0 };
    let worst = change.iter().map(|&(d, f)| relative_change(d, f, floor)).fold(0.0, f64::max);
    let (sd, sf) = change.iter().fold((0.0, 0.0), |(a, b), &(d, f)| (a + d, b + f));
    Report { iterations, residual: if sf > 0.0 { sd / sf } else { 0.0 }, worst, capped: false }
}
