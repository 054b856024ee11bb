//! Full step and stages, CPU vs GPU, 2D and 3D, N = 10³, 10⁴, 10⁵, on `sable bench`'s standard
//! packing (frictional, polydisperse, periodic: `sable::bench::standard_scene`); and the
//! contact dynamics step on it in 2D.
//! Throughput is reported as particle-steps per second (criterion's "elements").
//! `cargo bench --bench step`; `SABLE_BENCH_N=1000,10000` picks sizes.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use sable::cpu::{bin_cells, neighbors, CpuEngine};
use sable::gpu::GpuEngine;
use sable::math::{Dim, D2, D3};
use sable::neighbor::Hierarchy;
use sable::order::Order;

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
        let (model, p) = sable::bench::standard_scene::<D>(n, true, false);
        group.throughput(Throughput::Elements(n as u64));
        let mut cpu = CpuEngine::new(model.clone(), p.clone());
        for _ in 0..20 {
            cpu.step();
        }
        group.bench_with_input(BenchmarkId::new("cpu/step", n), &n, |b, _| b.iter(|| cpu.step()));
        // The list stage on the state in input order: binned, moved to cell order, built with
        // its springs carried from the engine's list.
        let p = cpu.particles();
        let grid = Hierarchy::new(&model.domain, &p.radius, model.skin);
        group.bench_with_input(BenchmarkId::new("cpu/bin_cells", n), &n, |b, _| {
            b.iter(|| bin_cells::bin_cells(&grid, &p.position, &p.radius))
        });
        let cells = bin_cells::bin_cells(&grid, &p.position, &p.radius);
        let before = Order::identity(n);
        let after = before.reordered(&cells.particles);
        let q = p.gather(&cells.particles);
        let (list, _) = cpu.list();
        group.bench_with_input(BenchmarkId::new("cpu/neighbors", n), &n, |b, _| {
            b.iter(|| {
                neighbors::neighbors(&grid, &cells, &model.domain, &q.position, &q.radius, &after.index, &list, &before.index, true)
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

/// The contact dynamics step on the same packing of rigid grains (δt = 10⁻⁴ s, ε_f = 10⁻⁴):
/// Gauss–Seidel and Jacobi with momentum on the CPU, Jacobi on the GPU; N ≤ 10⁴ (a step costs
/// some hundred MD steps).
fn bench_cd(c: &mut Criterion) {
    use sable::cd::{CdParams, Criterion, Solver};
    let gpu_ok = sable::gpu::context::GpuContext::new().is_ok();
    let mut group = c.benchmark_group("2d_cd");
    group.sample_size(10);
    group.measurement_time(std::time::Duration::from_secs(3));
    group.warm_up_time(std::time::Duration::from_millis(500));
    for n in sizes().into_iter().filter(|&n| n <= 10_000) {
        let (mut model, p) = sable::bench::standard_scene::<D2>(n, true, false);
        model.dt = 1e-4;
        group.throughput(Throughput::Elements(n as u64));
        for (solver, name) in [(Solver::GaussSeidel, "gauss_seidel"), (Solver::Jacobi, "jacobi")] {
            let mut m = model.clone();
            // The seed's criterion, as in the README's CD speed tables.
            m.method = sable::model::Method::Cd(CdParams { solver, criterion: Criterion::Change, ..Default::default() });
            let mut cpu = CpuEngine::new(m.clone(), p.clone());
            cpu.step();
            group.bench_with_input(BenchmarkId::new(format!("cpu/cd_{name}_step"), n), &n, |b, _| b.iter(|| cpu.step()));
            if gpu_ok && solver == Solver::Jacobi {
                let mut gpu = GpuEngine::new(m, p.clone()).unwrap();
                gpu.step().unwrap();
                group.bench_with_input(BenchmarkId::new("gpu/cd_jacobi_step", n), &n, |b, _| {
                    b.iter(|| {
                        gpu.step().unwrap();
                        gpu.sync().unwrap()
                    })
                });
            }
        }
    }
    group.finish();
}

fn benches(c: &mut Criterion) {
    bench_dim::<D2>(c);
    bench_dim::<D3>(c);
    bench_cd(c);
}

criterion_group!(step, benches);
criterion_main!(step);
