//! Full step and stages, CPU vs GPU, 2D and 3D, N = 10³, 10⁴, 10⁵: a frictional polydisperse
//! gas (diameters 1.6–2.4 mm, placed without overlap at a packing fraction of 0.5 in 2D and 0.3
//! in 3D, speeds up to 0.1 m/s) in a periodic box, δt = t_c/50, skin 0.2 mm.
//! Throughput is reported as particle-steps per second (criterion's "elements").
//! `cargo bench --bench step`; `SABLE_BENCH_N=1000,10000` picks sizes.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use rand::{Rng, SeedableRng};

use sable::boundary::Domain;
use sable::cpu::{bin_cells, neighbors, CpuEngine};
use sable::gpu::GpuEngine;
use sable::material::{Material, NormalDamping, PairTable, RestitutionMapping};
use sable::math::{Dim, D2, D3};
use sable::model::Model;
use sable::neighbor::Grid;
use sable::state::Particles;

fn packing<D: Dim>(n: usize) -> (Model<D>, Particles<D>) {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let (r_min, r_max) = (0.8e-3, 1.2e-3);
    let mean_volume = D::volume(1.0e-3);
    let fraction = if D::DIM == 2 { 0.5 } else { 0.3 };
    let l = (n as f64 * mean_volume / fraction).powf(1.0 / D::DIM as f64);
    let mut lo = D::zero();
    let mut hi = D::zero();
    for a in 0..D::DIM {
        lo[a] = 0.0;
        hi[a] = l;
    }
    let domain = Domain::<D> { lo, hi, periodic: [true; 3] };
    let mat = Material {
        name: "glass".into(),
        density: 2500.0,
        normal_stiffness: 1e4,
        tangential_stiffness: 2.0 / 7.0 * 1e4,
        friction: 0.5,
        damping: NormalDamping::Restitution { restitution: 0.5, mapping: RestitutionMapping::Seed },
        tangential_damping_ratio: 0.5,
    };
    let radii = sable::scene::packing::uniform_radii(&mut rng, n, r_min, r_max);
    let mut placer = sable::scene::packing::Placer::<D>::new(&domain, &[], &[], r_max);
    assert_eq!(placer.place(&mut rng, &radii, lo, hi, 10_000), n, "bench packing too dense");
    let mut p = Particles::<D>::default();
    for (&x, &r) in placer.position.iter().zip(&placer.radius) {
        let mut v = D::zero();
        for a in 0..D::DIM {
            v[a] = rng.gen_range(-0.1..0.1);
        }
        p.push(x, r, mat.density, v, Default::default(), 0);
    }
    let pairs = PairTable::new(&[mat]).unwrap();
    let m_min = 2500.0 * D::volume(r_min);
    let dt = pairs.get(0, 0).binary_collision(0.5 * m_min).1 / 50.0;
    (Model { domain, walls: vec![], gravity: D::zero(), pairs, dt, skin: 0.2e-3, friction: true }, p)
}

fn sizes() -> Vec<usize> {
    std::env::var("SABLE_BENCH_N")
        .ok()
        .map(|s| s.split(',').filter_map(|x| x.trim().parse().ok()).collect())
        .unwrap_or_else(|| vec![1_000, 10_000, 100_000])
}

fn bench_dim<D: Dim>(c: &mut Criterion) {
    let gpu_ok = sable::gpu::context::GpuContext::new().is_ok();
    let mut group = c.benchmark_group(format!("{}d", D::DIM));
    group.sample_size(10);
    group.measurement_time(std::time::Duration::from_secs(3));
    group.warm_up_time(std::time::Duration::from_millis(500));
    for n in sizes() {
        let (model, p) = packing::<D>(n);
        group.throughput(Throughput::Elements(n as u64));
        let mut cpu = CpuEngine::new(model.clone(), p.clone());
        for _ in 0..20 {
            cpu.step();
        }
        group.bench_with_input(BenchmarkId::new("cpu/step", n), &n, |b, _| b.iter(|| cpu.step()));
        let r_max = 1.2e-3;
        let grid = Grid::new(&model.domain, 2.0 * r_max + model.skin, n);
        group.bench_with_input(BenchmarkId::new("cpu/bin_cells", n), &n, |b, _| {
            b.iter(|| bin_cells::bin_cells(&grid, &cpu.particles.position))
        });
        let cells = bin_cells::bin_cells(&grid, &cpu.particles.position);
        let (list, _) = cpu.list();
        let list = list.clone();
        group.bench_with_input(BenchmarkId::new("cpu/neighbors", n), &n, |b, _| {
            b.iter(|| {
                neighbors::neighbors(&grid, &cells, &model.domain, &cpu.particles.position, &cpu.particles.radius, model.skin, &list, true)
            })
        });
        group.bench_with_input(BenchmarkId::new("cpu/compute_forces", n), &n, |b, _| b.iter(|| cpu.compute_forces()));
        if gpu_ok {
            let mut gpu = GpuEngine::new(model.clone(), p.clone()).unwrap();
            for _ in 0..20 {
                gpu.step().unwrap();
            }
            group.bench_with_input(BenchmarkId::new("gpu/step", n), &n, |b, _| b.iter(|| gpu.step().unwrap()));
            group.bench_with_input(BenchmarkId::new("gpu/rebuild_and_forces", n), &n, |b, _| {
                b.iter(|| {
                    gpu.request_rebuild();
                    gpu.compute_forces().unwrap();
                    gpu.sync().unwrap()
                })
            });
            group.bench_with_input(BenchmarkId::new("gpu/forces", n), &n, |b, _| {
                b.iter(|| {
                    gpu.compute_forces().unwrap();
                    gpu.sync().unwrap()
                })
            });
            group.bench_with_input(BenchmarkId::new("gpu/sync_readback", n), &n, |b, _| b.iter(|| gpu.sync().unwrap()));
        }
    }
    group.finish();
}

fn benches(c: &mut Criterion) {
    bench_dim::<D2>(c);
    bench_dim::<D3>(c);
}

criterion_group!(step, benches);
criterion_main!(step);
