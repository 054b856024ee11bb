//! Analytic cases on the CPU reference path, each for 2D disks and 3D spheres.

mod common;

use common::*;
use sable::cpu::reduce::velocities_at;
use sable::cpu::{CpuEngine, History};
use sable::engine::{make_engine, Backend, Engine};
use sable::material::{PairTable, RestitutionMapping};
use sable::model::Model;
use sable::math::{Dim, D2, D3};
use sable::state::Particles;

/// An engine of `backend` at step 0.
fn engine<D: Dim>(backend: Backend, model: Model<D>, p: Particles<D>) -> Box<dyn Engine<D>> {
    let p = if backend == Backend::Gpu { f32_rounded(&p) } else { p };
    make_engine(backend, model, p, 0, &History::default()).unwrap()
}

/// U(t) of every particle and their positions (after `compute_forces`).
fn state<D: Dim>(e: &mut Box<dyn Engine<D>>) -> (Vec<D::Vector>, Vec<D::Vector>) {
    let p = e.snapshot().unwrap();
    let lag = e.model().velocity_lag(e.step_index());
    (p.position.clone(), velocities_at(&p, e.model().gravity, lag).0)
}

/// Runs `f` for the CPU, and for the GPU when there is one.
fn on_backends(test: &str, f: impl Fn(Backend)) {
    f(Backend::Cpu);
    if gpu_available(test) {
        f(Backend::Gpu);
    }
}

/// The head-on collision of `sable::bench::accuracy` at t_c/n: ((e, t_c) measured, expected).
fn binary_collision<D: Dim>(backend: Backend, mapping: RestitutionMapping, steps_per_contact: f64) -> ((f64, f64), (f64, f64)) {
    let c = sable::bench::accuracy::binary_collision::<D>(backend, mapping, steps_per_contact).unwrap();
    ((c.restitution, c.contact_time), (c.expected_restitution, c.expected_contact_time))
}

fn check_binary_collision<D: Dim>(backend: Backend) {
    for mapping in [RestitutionMapping::Seed, RestitutionMapping::Clamped] {
        let ((e50, t50), (e_exp, t_exp)) = binary_collision::<D>(backend, mapping, 50.0);
        let ((e200, t200), _) = binary_collision::<D>(backend, mapping, 200.0);
        let (de50, dt50) = ((e50 - e_exp).abs() / e_exp, (t50 - t_exp).abs() / t_exp);
        let (de200, dt200) = ((e200 - e_exp).abs() / e_exp, (t200 - t_exp).abs() / t_exp);
        eprintln!("{backend:?} {}D {mapping:?}: e {e50:.6} vs {e_exp:.6} ({de50:.2e} -> {de200:.2e}), t_c {t50:.4e} vs {t_exp:.4e} ({dt50:.2e} -> {dt200:.2e})", D::DIM);
        assert!(de50 < 0.01 && dt50 < 0.01, "1 % at t_c/50");
        assert!(de200 < de50 && dt200 < dt50, "the error must shrink with dt");
        if mapping == RestitutionMapping::Clamped {
            assert!((e50 - 0.5).abs() < 0.005, "the clamped mapping gives the requested e_n");
        } else {
            assert!(e50 > 0.5 + 0.02, "the seed mapping with the clamp gives a higher e_n");
        }
    }
}

#[test]
fn binary_collision_2d() {
    on_backends("binary_collision_2d", check_binary_collision::<D2>);
}
#[test]
fn binary_collision_3d() {
    on_backends("binary_collision_3d", check_binary_collision::<D3>);
}

/// A grain launched sliding along a floor ends rolling at 5/7 (sphere) or 2/3 (disk) of its speed.
fn check_sliding_to_rolling<D: Dim>(backend: Backend) {
    let (r, k, v0, mu) = (1e-3, 1e3, 0.5, 0.3);
    let mut mat = material(k, 0.5, mu, RestitutionMapping::Seed);
    mat.tangential_damping_ratio = 1.0;
    let mut p = Particles::<D>::default();
    let density = mat.density;
    let mass = density * D::volume(r);
    let rest = r - mass * 9.81 / k;
    p.push(vec_of::<D>(&[0.0, 0.0, 0.0]), r, density, vec_of::<D>(&[v0]), Default::default(), 0);
    p.position[0][D::DIM - 1] = rest;
    let params = *PairTable::new(std::slice::from_ref(&mat)).unwrap().get(0, 0);
    let dt = params.binary_collision(mass).1 / 50.0;
    let mut domain = cube::<D>(-1.0, 1.0, false);
    domain.lo[D::DIM - 1] = 0.0;
    let mut eng = engine(backend, model(&mat, domain, vec![floor::<D>()], gravity::<D>(), dt, 0.1 * r), p);
    let inertia = D::INERTIA_FACTOR;
    // Sliding ends when v0 − μ g t = ω r = μ g t m r²/I.
    let slide_time = v0 * inertia / ((1.0 + inertia) * mu * 9.81);
    let steps = (3.0 * slide_time / dt) as usize;
    for _ in 0..steps {
        eng.compute_forces().unwrap();
        eng.integrate().unwrap();
    }
    eng.compute_forces().unwrap();
    let (_, v) = state(&mut eng);
    let expected = v0 / (1.0 + inertia);
    let rel = (v[0][0] - expected).abs() / expected;
    eprintln!("{backend:?} {}D: final speed {:.6} m/s, expected {expected:.6} ({rel:.2e})", D::DIM, v[0][0]);
    assert!(rel < 0.01);
}

#[test]
fn sliding_to_rolling_2d() {
    on_backends("sliding_to_rolling_2d", check_sliding_to_rolling::<D2>);
}
#[test]
fn sliding_to_rolling_3d() {
    on_backends("sliding_to_rolling_3d", check_sliding_to_rolling::<D3>);
}

/// A column of equal grains on a floor: once settled, each contact carries the weight above it.
/// The stiffness makes the top overlap 0.5 % of the radius (5 µm), so f32 positions (rounding
/// about 10⁻⁹ m here) still resolve it to 0.1 %.
fn check_resting_column<D: Dim>(backend: Backend) {
    let (r, n) = (1e-3, 10usize);
    let m = 2500.0 * D::volume(r);
    let k = m * 9.81 / (0.005 * r);
    let mat = material(k, 0.3, 0.0, RestitutionMapping::Seed);
    let mut p = Particles::<D>::default();
    for i in 0..n {
        let mut x = D::zero();
        x[D::DIM - 1] = r + 2.0 * r * i as f64;
        p.push(x, r, mat.density, D::zero(), Default::default(), 0);
    }
    let weight = p.mass(0) * 9.81;
    let params = *PairTable::new(std::slice::from_ref(&mat)).unwrap().get(0, 0);
    let dt = params.binary_collision(0.5 * p.mass(0)).1 / 50.0;
    let mut domain = cube::<D>(-0.01, 0.05, false);
    domain.lo[D::DIM - 1] = 0.0;
    let mut eng = engine(backend, model(&mat, domain, vec![floor::<D>()], gravity::<D>(), dt, 0.1 * r), p);
    for _ in 0..40_000 {
        eng.compute_forces().unwrap();
        eng.integrate().unwrap();
    }
    eng.compute_forces().unwrap();
    let contacts = eng.contacts().unwrap();
    assert_eq!(contacts.len(), n);
    let mut worst = 0.0f64;
    for c in &contacts {
        let above = if c.wall { n } else { n - 1 - c.first.min(c.second) as usize };
        let expected = above as f64 * weight;
        worst = worst.max((c.normal_force - expected).abs() / expected);
    }
    eprintln!("{backend:?} {}D column of {n}: worst relative force error {worst:.2e}", D::DIM);
    assert!(worst < 1e-3);
}

#[test]
fn resting_column_2d() {
    on_backends("resting_column_2d", check_resting_column::<D2>);
}
#[test]
fn resting_column_3d() {
    on_backends("resting_column_3d", check_resting_column::<D3>);
}

/// Free fall: leap-frog with a half kick at the start is exact for constant acceleration.
fn check_free_fall<D: Dim>() {
    let mat = material(1e3, 0.5, 0.0, RestitutionMapping::Seed);
    let mut p = Particles::<D>::default();
    let v0 = vec_of::<D>(&[0.3, 2.0, 1.0]);
    p.push(D::zero(), 1e-3, mat.density, v0, Default::default(), 0);
    let dt = 1e-4;
    let mut eng = CpuEngine::new(model(&mat, cube::<D>(-10.0, 10.0, false), vec![], gravity::<D>(), dt, 1e-4), p);
    for _ in 0..10_000 {
        eng.step();
    }
    let t = eng.time();
    let exact = v0 * t + gravity::<D>() * (0.5 * t * t);
    let err = D::norm(eng.particles.position[0] - exact) / D::norm(exact);
    eng.compute_forces();
    let (v, _) = eng.velocities_at_step();
    let verr = D::norm(v[0] - (v0 + gravity::<D>() * t)) / D::norm(v0 + gravity::<D>() * t);
    eprintln!("{}D free fall over {t} s: position error {err:.2e}, velocity error {verr:.2e}", D::DIM);
    assert!(err < 1e-12 && verr < 1e-12);
}

#[test]
fn free_fall_2d() {
    check_free_fall::<D2>();
}
#[test]
fn free_fall_3d() {
    check_free_fall::<D3>();
}

/// An elastic (γ_n = 0), frictionless dense gas in a periodic box: total energy KE + ½ k ξ² is
/// conserved up to leap-frog's bounded fluctuation. Its size is the energy error of one contact,
/// of order (ω δt)² ≈ (π/50)² ≈ 4·10⁻³ of the energy stored in contacts, which is a small part of
/// the total in a gas; and leap-frog is symplectic, so it does not drift. Bound: 10⁻³ of E(0).
fn check_energy_conservation<D: Dim>() {
    use rand::{Rng, SeedableRng};
    // Stiffness for overlaps of about 2 % of the diameter at these speeds (2D grains are heavier).
    let (r, l) = (1e-3, 0.03);
    let k = if D::DIM == 2 { 1e6 } else { 1e3 };
    let mat = elastic(k);
    let domain = cube::<D>(0.0, l, true);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let mut placer = sable::scene::packing::Placer::<D>::new(&domain, &[], &[], r);
    let n = if D::DIM == 2 { 120 } else { 700 };
    assert_eq!(placer.place(&mut rng, &vec![r; n], domain.lo, domain.hi, 10_000), n);
    let mut p = Particles::<D>::default();
    for &x in &placer.position {
        let mut v = D::zero();
        for a in 0..D::DIM {
            v[a] = rng.gen_range(-0.5..0.5);
        }
        p.push(x, r, mat.density, v, Default::default(), 0);
    }
    let params = *PairTable::new(std::slice::from_ref(&mat)).unwrap().get(0, 0);
    let dt = params.binary_collision(0.5 * p.mass(0)).1 / 50.0;
    let mut eng = CpuEngine::new(model(&mat, domain, vec![], D::zero(), dt, 0.2 * r), p);
    let (mut e0, mut worst, mut collisions) = (0.0, 0.0f64, 0usize);
    for s in 0..20_000 {
        eng.compute_forces();
        if s % 50 == 0 {
            let o = eng.observe();
            let e = o.ke_trans + o.elastic_energy;
            if s == 0 {
                e0 = e;
            }
            worst = worst.max((e - e0).abs() / e0);
            collisions += o.n_contacts;
        }
        eng.integrate();
    }
    eprintln!("{}D elastic gas, {n} grains, 20000 steps, {collisions} sampled contacts: max |E − E0|/E0 = {worst:.2e}", D::DIM);
    assert!(collisions > 100, "the gas must collide");
    assert!(worst < 1e-3);
}

#[test]
fn energy_conservation_2d() {
    check_energy_conservation::<D2>();
}
#[test]
fn energy_conservation_3d() {
    check_energy_conservation::<D3>();
}
