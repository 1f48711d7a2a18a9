//! Neighbour-list construction for the fluid's particle cloud: 12 800 particles on a jittered
//! 2D lattice (row-major order), dp = 0.0125, radius 0.04 (about 32 neighbours each), f64.
//!
//! Besides criterion's figures (its `thrpt` is particles per second), a round-robin timing of
//! every builder prints the best and the median time per particle: on a shared machine the
//! load varies, and timing the builders in turn lets them share it.
//!
//! `NB_ROUNDS=0` skips the round-robin timing.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use mlsph::neighbors::{CellGrid, NeighborList, cell_list, kd_tree_list};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;
use std::time::Instant;

const NX: usize = 160;
const NY: usize = 80;
const DP: f64 = 0.0125;
const RADIUS: f64 = 0.04;

/// The lattice in row-major order, each particle jittered by up to ±0.2 dp per axis.
fn jittered_lattice() -> Vec<[f64; 2]> {
    let mut rng = ChaCha8Rng::seed_from_u64(2011);
    (0..NX * NY)
        .map(|i| {
            let (ix, iy) = (i % NX, i / NX);
            [
                (ix as f64 + 0.5 + rng.random_range(-0.2..0.2)) * DP,
                (iy as f64 + 0.5 + rng.random_range(-0.2..0.2)) * DP,
            ]
        })
        .collect()
}

/// A named neighbour-list builder.
type Builder<'a> = (&'static str, Box<dyn FnMut() -> NeighborList + 'a>);

/// Times the builders round-robin and prints the best and the median time per particle.
fn round_robin(n: usize, builders: &mut [Builder<'_>]) {
    let rounds: usize = std::env::var("NB_ROUNDS")
        .ok()
        .and_then(|r| r.parse().ok())
        .unwrap_or(200);
    if rounds == 0 {
        return;
    }
    let mut times: Vec<Vec<f64>> = vec![Vec::new(); builders.len()];
    for round in 0..=rounds {
        for ((_, f), t) in builders.iter_mut().zip(&mut times) {
            let start = Instant::now();
            black_box(f());
            if round > 0 {
                t.push(start.elapsed().as_secs_f64());
            }
        }
    }
    println!("round-robin, {rounds} rounds, time per particle:");
    for ((name, _), t) in builders.iter().zip(&mut times) {
        t.sort_by(f64::total_cmp);
        let us = |x: f64| x * 1e6 / n as f64;
        println!(
            "  {name:<44} best {:.3} µs  median {:.3} µs  (best {:.2} ms total)",
            us(t[0]),
            us(t[t.len() / 2]),
            t[0] * 1e3
        );
    }
}

fn bench(c: &mut Criterion) {
    let pts = jittered_lattice();
    let n = pts.len();
    let list = cell_list(&pts, RADIUS).unwrap();
    println!(
        "{n} particles, {} rayon threads, neighbours per particle: mean {:.1}, max {}",
        rayon::current_num_threads(),
        list.mean_neighbors(),
        list.max_neighbors()
    );
    // The grid `cell_list` uses (cells of radius / 2) and one with cells of the radius.
    let grid = CellGrid::new(&pts, RADIUS / 2.0).unwrap();
    let grid_r = CellGrid::new(&pts, RADIUS).unwrap();
    // The particles reordered by cell, as a fluid code would keep them.
    let sorted = grid.permute(&pts);

    let mut builders: Vec<Builder<'_>> = vec![
        (
            "cell_list (grid + list)",
            Box::new(|| cell_list(&pts, RADIUS).unwrap()),
        ),
        (
            "grid (cells r/2): neighbor_list",
            Box::new(|| grid.neighbor_list(&pts, RADIUS)),
        ),
        (
            "grid (cells r): neighbor_list",
            Box::new(|| grid_r.neighbor_list(&pts, RADIUS)),
        ),
        (
            "cell_list, particles sorted by cell",
            Box::new(|| cell_list(&sorted, RADIUS).unwrap()),
        ),
        (
            "kd_tree_list",
            Box::new(|| kd_tree_list(&pts, RADIUS).unwrap()),
        ),
    ];
    round_robin(n, &mut builders);

    let mut g = c.benchmark_group("neighbors_2d_12800");
    g.throughput(Throughput::Elements(n as u64));
    g.bench_function(BenchmarkId::new("cell_list", n), |b| {
        b.iter(|| cell_list(black_box(&pts), RADIUS).unwrap())
    });
    g.bench_function(BenchmarkId::new("cell_grid_build", n), |b| {
        b.iter(|| CellGrid::new(black_box(&pts), RADIUS / 2.0).unwrap())
    });
    g.bench_function(BenchmarkId::new("grid_neighbor_list", n), |b| {
        b.iter(|| grid.neighbor_list(black_box(&pts), RADIUS))
    });
    g.bench_function(BenchmarkId::new("cell_list_sorted_particles", n), |b| {
        b.iter(|| cell_list(black_box(&sorted), RADIUS).unwrap())
    });
    g.bench_function(BenchmarkId::new("kd_tree_list", n), |b| {
        b.iter(|| kd_tree_list(black_box(&pts), RADIUS).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
