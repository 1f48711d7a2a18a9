//! Stencil construction per point: order 1 and 2, D = 2 and 3, LDLᵀ vs Jacobi, f32 vs f64.
//!
//! `cargo bench --bench stencils`. One core (the per-row functions `stencil_row` and
//! `stencil_row_projected`, no rayon; each row in the copy compiled for AVX2 and FMA where the
//! CPU has them, as `MlsStencil::build` runs it), about 32 neighbours in 2D (jittered lattice,
//! h/Δp = 1.6) and about 137 in 3D.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use mlsph::Real;
use mlsph::basis::{Basis, Linear, Quadratic};
use mlsph::cloud::CloudKind;
use mlsph::kernel::{Kernel, WendlandC2};
use mlsph::mls::{grad_lap_projection, stencil_row, stencil_row_projected};
use mlsph::neighbors::NeighborList;
use mlsph::solve::{Jacobi, Ldlt, SymSolver, paper_epsilon};
use std::hint::black_box;

struct Case<T, const D: usize> {
    points: Vec<[T; D]>,
    volumes: Vec<T>,
    nl: NeighborList,
    h: T,
    centres: Vec<usize>,
}

fn case<T: Real, const D: usize>(n: usize) -> Case<T, D> {
    let c = CloudKind::Jittered.build::<D>(n, 1);
    let h = 1.6 * c.dp;
    let nl = NeighborList::brute_force(&c.points, WendlandC2::radius(h));
    // Interior centres only, so every row has the full neighbourhood.
    let centres = (0..c.points.len())
        .filter(|&i| mlsph::cloud::edge_distance(&c.points[i]) > WendlandC2::radius(h))
        .collect();
    Case {
        points: c.points.iter().map(|x| x.map(T::c)).collect(),
        volumes: c.volumes.iter().map(|&v| T::c(v)).collect(),
        nl,
        h: T::c(h),
        centres,
    }
}

fn bench_one<T: Real, const D: usize, const N: usize, B: Basis<D, N>, S: SymSolver>(
    c: &mut Criterion,
    cs: &Case<T, D>,
) {
    let mean = cs
        .centres
        .iter()
        .map(|&i| cs.nl.neighbors(i).len())
        .sum::<usize>() as f64
        / cs.centres.len() as f64;
    let mut g = c.benchmark_group(format!("stencil_{D}d"));
    g.throughput(Throughput::Elements(cs.centres.len() as u64));
    let id = format!("order{}_{}_{}_{:.0}nb", B::ORDER, S::NAME, T::NAME, mean);
    let mut out = [[T::zero(); N]; 512];
    let eps = paper_epsilon::<T>(N);
    g.bench_function(BenchmarkId::from_parameter(id), |b| {
        b.iter(|| {
            for &i in &cs.centres {
                let nb = cs.nl.neighbors(i);
                let row = &mut out[..nb.len()];
                stencil_row::<T, D, N, B, WendlandC2, S>(
                    i,
                    nb,
                    &cs.points,
                    &cs.volumes,
                    cs.h,
                    eps,
                    row,
                )
                .unwrap();
                black_box(&row);
            }
        })
    });
    g.finish();
}

/// The fluid's case: only the gradient and the Laplacian rows (2D, order 2, R = 3), every
/// centre through `stencil_row_projected` (the AVX2 copy where the CPU has it), and again with
/// `mlsph::wide::set_baseline_only(true)` (`order2_gradlap_baseline_*`: the portable copy).
fn bench_grad_lap<T: Real, S: SymSolver>(c: &mut Criterion, cs: &Case<T, 2>) {
    let mut g = c.benchmark_group("stencil_2d");
    g.throughput(Throughput::Elements(cs.centres.len() as u64));
    let proj = grad_lap_projection::<T, 2, 5, 3, Quadratic>();
    let eps = paper_epsilon::<T>(5);
    let mut scratch = [[T::zero(); 5]; 512];
    let mut out = [[T::zero(); 3]; 512];
    let mut rows = || {
        for &i in &cs.centres {
            let nb = cs.nl.neighbors(i);
            stencil_row_projected::<T, 2, 5, 3, Quadratic, WendlandC2, S>(
                i,
                nb,
                &cs.points,
                &cs.volumes,
                cs.h,
                eps,
                &proj,
                &mut scratch,
                &mut out[..nb.len()],
            )
            .unwrap();
            black_box(&out);
        }
    };
    g.bench_function(
        BenchmarkId::from_parameter(format!("order2_gradlap_{}_{}", S::NAME, T::NAME)),
        |b| b.iter(&mut rows),
    );
    mlsph::wide::set_baseline_only(true);
    g.bench_function(
        BenchmarkId::from_parameter(format!("order2_gradlap_baseline_{}", T::NAME)),
        |b| b.iter(&mut rows),
    );
    mlsph::wide::set_baseline_only(false);
    g.finish();
}

fn stencils(c: &mut Criterion) {
    let c2d64 = case::<f64, 2>(40);
    let c2d32 = case::<f32, 2>(40);
    let c3d64 = case::<f64, 3>(12);
    bench_one::<f64, 2, 5, Quadratic, Ldlt>(c, &c2d64);
    bench_grad_lap::<f64, Ldlt>(c, &c2d64);
    bench_grad_lap::<f32, Ldlt>(c, &c2d32);
    bench_one::<f64, 2, 5, Quadratic, Jacobi>(c, &c2d64);
    bench_one::<f32, 2, 5, Quadratic, Ldlt>(c, &c2d32);
    bench_one::<f32, 2, 5, Quadratic, Jacobi>(c, &c2d32);
    bench_one::<f64, 2, 2, Linear, Ldlt>(c, &c2d64);
    bench_one::<f64, 2, 2, Linear, Jacobi>(c, &c2d64);
    bench_one::<f32, 2, 2, Linear, Ldlt>(c, &c2d32);
    bench_one::<f64, 3, 9, Quadratic, Ldlt>(c, &c3d64);
    bench_one::<f64, 3, 9, Quadratic, Jacobi>(c, &c3d64);
    bench_one::<f64, 3, 3, Linear, Ldlt>(c, &c3d64);
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(std::time::Duration::from_millis(500))
        .measurement_time(std::time::Duration::from_secs(2)).sample_size(20);
    targets = stencils
}
criterion_main!(benches);
