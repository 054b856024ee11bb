//! The seed's two contact dynamics figures on a pile (`sable bench --cd`): the number of
//! iterations against the convergence criterion ε_f for Gauss–Seidel and Jacobi, from zero forces;
//! and the normal force distribution after k Gauss–Seidel iterations, normalised by the mean
//! force of the converged state.
//!
//! The pile: `examples/pour_2d.toml` (400 frictional disks) settled by MD, at rest. Iterations,
//! the step bench and the tolerance study run under the seed's criterion (`Criterion::Change`),
//! the one their tables in the README measure; docs/validation.md has the error criterion's.

use crate::cd::{Acceleration, CdParams, Criterion, Solver};
use crate::cpu::CpuEngine;
use crate::math::{Dim, D2};
use crate::measure::forces::normal_force_distribution;
use crate::model::{Method, Model};
use crate::output::plot::{self, Figure, Series};
use crate::state::Particles;
use std::path::Path;

/// Iterations one cold-started solve took to reach ε_f.
pub struct IterationRow {
    pub solver: &'static str,
    pub tolerance: f64,
    pub iterations: u32,
    pub capped: bool,
    pub ms: f64,
}

/// The settled pile, as a CD model at rest.
pub fn pile() -> (Model<D2>, Particles<D2>) {
    let s = crate::scene::Scene::parse(include_str!("../../examples/pour_2d.toml"), Path::new("pour_2d.toml"))
        .and_then(|s| s.build::<D2>())
        .expect("the built-in example is valid");
    let mut md = CpuEngine::new(s.model.clone(), s.particles);
    for _ in 0..s.plan.n_steps {
        md.step();
    }
    let mut p = md.particles();
    for i in 0..p.len() {
        p.velocity[i] = D2::zero();
        p.velocity_half[i] = D2::zero();
        p.angular_velocity[i] = Default::default();
        p.angular_velocity_half[i] = Default::default();
    }
    let mut m = s.model;
    m.dt = 1e-4;
    (m, p)
}

/// One step from zero forces with `params`: the engine after it.
fn solve(model: &Model<D2>, p: &Particles<D2>, params: CdParams) -> CpuEngine<D2> {
    let mut m = model.clone();
    m.method = Method::Cd(params);
    let mut e = CpuEngine::new(m, p.clone());
    e.compute_forces();
    e
}

/// The solvers of the iterations figure.
const SOLVERS: [(Solver, Acceleration, &str); 3] = [
    (Solver::GaussSeidel, Acceleration::None, "gauss_seidel"),
    (Solver::Jacobi, Acceleration::None, "jacobi"),
    (Solver::Jacobi, Acceleration::Nesterov, "jacobi_nesterov"),
];

pub fn iterations_study(model: &Model<D2>, p: &Particles<D2>, tolerances: &[f64], cap: u32) -> Vec<IterationRow> {
    let mut rows = vec![];
    for (solver, acceleration, name) in SOLVERS {
        for &tolerance in tolerances {
            let params = CdParams { solver, acceleration, tolerance, criterion: Criterion::Change, max_iterations: cap, check_every: 1, ..Default::default() };
            let t = std::time::Instant::now();
            let e = solve(model, p, params);
            let r = e.cd_totals.last;
            rows.push(IterationRow { solver: name, tolerance, iterations: r.iterations, capped: r.capped, ms: t.elapsed().as_secs_f64() * 1e3 });
        }
    }
    rows
}

/// Per iteration count k (0: converged to 10⁻⁶): the density of f_n/⟨f_n⟩_converged in bins of 0.1
/// up to 5, after k Gauss–Seidel iterations from zero forces.
pub fn force_evolution(model: &Model<D2>, p: &Particles<D2>, counts: &[u32]) -> Vec<(u32, Vec<(f64, f64)>)> {
    let gs = |tolerance, max_iterations| CdParams { tolerance, max_iterations, ..Default::default() };
    let converged = solve(model, p, gs(1e-6, 20_000));
    let mean = normal_force_distribution(&converged.particles(), &model.domain, &converged.contact_state(), 0.1, 5.0).mean;
    let mut out = vec![];
    for &k in counts.iter().chain(std::iter::once(&0)) {
        let e = if k == 0 { solve(model, p, gs(1e-6, 20_000)) } else { solve(model, p, gs(1e-12, k)) };
        let d = normal_force_distribution(&e.particles(), &model.domain, &e.contact_state(), 0.1, 5.0);
        // Re-binned against the converged mean: x scales by ⟨f⟩_k / ⟨f⟩_conv, densities inversely.
        let s = if mean > 0.0 { d.mean / mean } else { 1.0 };
        out.push((k, d.edges.iter().zip(&d.density).map(|(&x, &y)| ((x + 0.5 * d.width) * s, y / s)).collect()));
    }
    out
}

/// Writes `cd_iterations.csv/.png` and `cd_force_evolution.csv/.png` into `dir`.
pub fn write(dir: &Path, rows: &[IterationRow], evolution: &[(u32, Vec<(f64, f64)>)]) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    let mut csv = String::from("solver,tolerance,iterations,capped,ms\n");
    for r in rows {
        csv += &format!("{},{},{},{},{}\n", r.solver, r.tolerance, r.iterations, r.capped, r.ms);
    }
    crate::output::write_atomic(&dir.join("cd_iterations.csv"), |w| w.write_all(csv.as_bytes()))?;
    let series = SOLVERS
        .iter()
        .map(|&(_, _, name)| Series {
            label: name.replace('_', "–"),
            points: rows.iter().filter(|r| r.solver == name).map(|r| (r.tolerance, r.iterations as f64)).collect(),
            markers: true,
        })
        .collect();
    plot::write(
        &dir.join("cd_iterations.png"),
        &Figure {
            title: "CD: iterations from zero forces (2D pile of 400)",
            x_label: "convergence criterion ε_f",
            y_label: "iterations",
            log_x: true,
            log_y: true,
            series,
        },
    )?;
    let mut csv = String::from("iterations,f_over_mean,density\n");
    for (k, points) in evolution {
        for (x, y) in points {
            csv += &format!("{k},{x},{y}\n");
        }
    }
    crate::output::write_atomic(&dir.join("cd_force_evolution.csv"), |w| w.write_all(csv.as_bytes()))?;
    let series = evolution
        .iter()
        .map(|(k, points)| Series {
            label: if *k == 0 { "converged".into() } else { format!("{k} iterations") },
            points: points.iter().filter(|p| p.1 > 0.0).cloned().collect(),
            markers: false,
        })
        .collect();
    plot::write(
        &dir.join("cd_force_evolution.png"),
        &Figure {
            title: "CD: normal force distribution over Gauss–Seidel iterations",
            x_label: "f_n / <f_n> (converged)",
            y_label: "probability density",
            log_x: false,
            log_y: true,
            series,
        },
    )
}

/// One row of the CD step bench.
pub struct StepRow {
    pub n: usize,
    pub backend: String,
    pub solver: &'static str,
    pub ms_per_step: f64,
    pub iterations: f64,
    pub capped: u64,
    pub steps: u64,
}

/// CD step time against N: a dense periodic 2D packing (`bench::search::packing`, span 0.5,
/// nominal φ = 0.85) agitated at 0.1 m/s in random directions, no gravity, δt = 10⁻⁵ s, ε_f =
/// 10⁻⁴, capped at `cap` iterations; Gauss–Seidel on the CPU and Jacobi on the GPU (and on the
/// CPU for comparison). One warm-up step, then `steps` timed.
pub fn step_bench(sizes: &[usize], backends: &[crate::engine::Backend], steps: u64, cap: u32) -> Vec<StepRow> {
    use crate::engine::{make_engine, Backend};
    use rand::{Rng, SeedableRng};
    let mut rows = vec![];
    for &n in sizes {
        let Ok((mut model, mut p)) = crate::bench::search::packing::<D2>(n, 0.5) else {
            eprintln!("sable bench --cd: N = {n} skipped: the packing does not fit");
            continue;
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for v in p.velocity.iter_mut() {
            let a: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
            *v = D2::from_slice(&[0.1 * a.cos(), 0.1 * a.sin()]).expect("two components");
        }
        p.velocity_half.clone_from(&p.velocity);
        model.dt = 1e-5;
        // The GPU runs Jacobi only.
        let cases = backends.iter().flat_map(|&b| SOLVERS.iter().filter(move |s| b != Backend::Gpu || s.0 == Solver::Jacobi).map(move |&s| (b, s)));
        for (backend, (solver, acceleration, name)) in cases {
            let mut m = model.clone();
            m.method = Method::Cd(CdParams { solver, acceleration, tolerance: 1e-4, criterion: Criterion::Change, max_iterations: cap, ..Default::default() });
            let mut e = match make_engine(backend, m, p.clone(), 0, &Default::default()) {
                Ok(e) => e,
                Err(err) => {
                    eprintln!("sable bench --cd: {backend:?} skipped: {err}");
                    continue;
                }
            };
            let run = |e: &mut Box<dyn crate::engine::Engine<D2>>| -> Result<(), crate::gpu::context::GpuError> {
                e.compute_forces()?;
                e.integrate()
            };
            if run(&mut e).is_err() {
                continue;
            }
            let before = e.observe().ok().and_then(|o| o.cd).unwrap_or_default();
            let t = std::time::Instant::now();
            let mut ok = true;
            for _ in 0..steps {
                ok &= run(&mut e).is_ok();
            }
            let _ = e.sync();
            let elapsed = t.elapsed().as_secs_f64();
            let after = e.observe().ok().and_then(|o| o.cd).unwrap_or_default();
            if !ok {
                continue;
            }
            // observe() follows the last integrate: its totals count the timed steps and one more
            // solve is not included (observe does not solve).
            let k = after.steps - before.steps;
            let row = StepRow {
                n,
                backend: e.backend(),
                solver: name,
                ms_per_step: elapsed * 1e3 / steps as f64,
                iterations: (after.iterations - before.iterations) as f64 / k.max(1) as f64,
                capped: after.capped - before.capped,
                steps: k,
            };
            eprintln!("{}", format_step_row(&row));
            rows.push(row);
        }
    }
    rows
}

pub fn format_step_row(r: &StepRow) -> String {
    format!("{:>7} {:<16} {:>10.2} {:>10.0} {:>6}/{:<3} {}", r.n, r.solver, r.ms_per_step, r.iterations, r.capped, r.steps, r.backend)
}

/// One point of the CD accuracy study: a solver at ε_f, the time of its step and the error of its
/// grains' resultants against a tightly converged reference.
pub struct ToleranceRow {
    pub solver: &'static str,
    pub backend: String,
    pub tolerance: f64,
    pub iterations: u32,
    pub capped: bool,
    pub ms: f64,
    /// Σ_i |R_i − R_i,ref| / Σ_i |R_i,ref|.
    pub error: f64,
}

/// Speed against error for CD: one step of the pile made frictionless, from rest and zero forces
/// (U⁺ is then the unique minimiser of a strictly convex problem, so each grain's resultant is
/// unique and a reference exists: Gauss–Seidel at ε_f = 10⁻¹⁰), for each ε_f and solver on each
/// backend, capped at `cap` iterations.
pub fn tolerance_study(backends: &[crate::engine::Backend], tolerances: &[f64], cap: u32) -> Vec<ToleranceRow> {
    use crate::engine::{make_engine, Backend};
    let (mut model, p) = pile();
    model.pairs.entries.iter_mut().for_each(|e| e.friction = 0.0);
    model.friction = false;
    // The grains' resultants, the report, ms, the backend's name.
    type Solved = (Vec<<D2 as Dim>::Vector>, crate::cd::Report, f64, String);
    let solve_on = |backend: Backend, params: CdParams| -> Result<Solved, crate::gpu::context::GpuError> {
        let mut m = model.clone();
        m.method = Method::Cd(params);
        let mut e = make_engine(backend, m, p.clone(), 0, &Default::default())?;
        let t = std::time::Instant::now();
        e.compute_forces()?;
        e.sync()?;
        let ms = t.elapsed().as_secs_f64() * 1e3;
        let report = e.observe()?.cd.unwrap_or_default().last;
        Ok((e.snapshot()?.force, report, ms, e.backend()))
    };
    let gs = |tolerance, max_iterations| CdParams { tolerance, max_iterations, ..Default::default() };
    let Ok((reference, _, _, _)) = solve_on(Backend::Cpu, gs(1e-10, 100_000)) else {
        return vec![];
    };
    let norm: f64 = reference.iter().map(|&r| D2::norm(r)).sum();
    let mut rows = vec![];
    for &backend in backends {
        for &(solver, acceleration, name) in SOLVERS.iter().filter(|s| backend != Backend::Gpu || s.0 == Solver::Jacobi) {
            for &tolerance in tolerances {
                let params = CdParams { solver, acceleration, tolerance, criterion: Criterion::Change, max_iterations: cap, ..Default::default() };
                match solve_on(backend, params) {
                    Ok((force, report, ms, label)) => {
                        let error = force.iter().zip(&reference).map(|(&a, &b)| D2::norm(a - b)).sum::<f64>() / norm;
                        rows.push(ToleranceRow { solver: name, backend: label, tolerance, iterations: report.iterations, capped: report.capped, ms, error });
                    }
                    Err(err) => {
                        eprintln!("sable bench --accuracy: {backend:?} skipped: {err}");
                        break;
                    }
                }
            }
        }
    }
    rows
}

/// Writes `accuracy_cd.csv` and `accuracy_cd.png` (time per step against the error, one curve
/// per solver and backend, one point per ε_f) into `dir`.
pub fn write_tolerance_study(dir: &Path, rows: &[ToleranceRow]) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    crate::output::write_atomic(&dir.join("accuracy_cd.csv"), |w| {
        let mut c = csv::Writer::from_writer(w);
        c.write_record(["solver", "backend", "tolerance", "iterations", "capped", "ms", "error"])?;
        for r in rows {
            let fields = [r.tolerance.to_string(), r.iterations.to_string(), r.capped.to_string(), r.ms.to_string(), r.error.to_string()];
            c.write_record([r.solver, r.backend.as_str()].into_iter().chain(fields.iter().map(String::as_str)))?;
        }
        c.flush()
    })?;
    let mut curves: Vec<(String, Vec<(f64, f64)>)> = vec![];
    for r in rows {
        let label = format!("{}, {}", r.solver.replace('_', " "), r.backend.split(' ').next().unwrap_or(""));
        match curves.iter_mut().find(|c| c.0 == label) {
            Some(c) => c.1.push((r.ms, r.error)),
            None => curves.push((label, vec![(r.ms, r.error)])),
        }
    }
    plot::write(
        &dir.join("accuracy_cd.png"),
        &Figure {
            title: "CD: time per step against the resultants' error (frictionless pile of 400, one step)",
            x_label: "ms per step",
            y_label: "Σ|R − R_ref| / Σ|R_ref|",
            log_x: true,
            log_y: true,
            series: curves.into_iter().map(|(label, points)| Series { label, points, markers: true }).collect(),
        },
    )
}
