//! The sparse-GP bound plus its full gradient (kernel, noise, mean, pseudo-inputs), in process,
//! at the sizes (D = 2) on 1 and 2 threads, a faer matrix product of the same shape
//! for the machine's attainable GFLOP/s, and fresh L-BFGS fits at policy-search sizes.
//!
//! `cargo bench --bench sgp` (all), or with a filter, e.g. `cargo bench --bench sgp -- bound`.

mod common;

use common::{pool, problem};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, Par};
use gpstps_policies::{fit_sparse_gp, FitOptions, Workspace};
use std::time::Duration;

/// (N, M, D) of the bound-plus-gradient speed goals against GPflow (BENCHMARKS.md, 2.1).
pub const BOUND_SIZES: [(usize, usize, usize); 3] =
    [(1_000, 20, 2), (10_000, 50, 2), (100_000, 200, 2)];

fn bound_and_grad(c: &mut Criterion) {
    let mut group = c.benchmark_group("bound_grad");
    for &(n, m, d) in &BOUND_SIZES {
        let (gp, data) = problem(n, m, d, 1);
        group.throughput(Throughput::Elements(common::bound_grad_flops(n, m) as u64));
        if n >= 100_000 {
            group
                .sample_size(10)
                .measurement_time(Duration::from_secs(10));
        } else {
            group
                .sample_size(30)
                .measurement_time(Duration::from_secs(3));
        }
        for threads in [1, 2] {
            let pool = pool(threads);
            let mut ws = Workspace::new();
            group.bench_function(
                BenchmarkId::new(format!("N{n}_M{m}_D{d}"), format!("{threads}t")),
                |b| b.iter(|| pool.install(|| gp.bound_and_grad_with(&data, &mut ws).unwrap())),
            );
        }
    }
    group.finish();
}

/// faer's matrix product `C (M x M) += A (M x N) A^T` and `C (M x N) = G (M x M) B (M x N)`,
/// the shapes of the bound's products, with faer's own parallelism: what a tuned product
/// reaches on this machine.
fn faer_matmul(c: &mut Criterion) {
    let mut group = c.benchmark_group("faer_matmul");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(5));
    for &(n, m) in &[(10_000usize, 50usize), (100_000, 200)] {
        let a = Mat::<f64>::from_fn(m, n, |i, j| ((i * 7 + j * 3) % 11) as f64 * 0.1);
        let g = Mat::<f64>::from_fn(m, m, |i, j| ((i + 2 * j) % 5) as f64 * 0.2);
        let mut cmm = Mat::<f64>::zeros(m, m);
        let mut cmn = Mat::<f64>::zeros(m, n);
        group.throughput(Throughput::Elements((2 * n * m * m) as u64));
        for threads in [1, 2] {
            let par = if threads == 1 {
                Par::Seq
            } else {
                Par::rayon(threads)
            };
            let pool = pool(threads);
            group.bench_function(
                BenchmarkId::new(format!("AAt_N{n}_M{m}"), format!("{threads}t")),
                |b| {
                    b.iter(|| {
                        pool.install(|| {
                            matmul(
                                cmm.as_mut(),
                                Accum::Replace,
                                a.as_ref(),
                                a.transpose(),
                                1.0,
                                par,
                            )
                        })
                    })
                },
            );
            group.bench_function(
                BenchmarkId::new(format!("GB_N{n}_M{m}"), format!("{threads}t")),
                |b| {
                    b.iter(|| {
                        pool.install(|| {
                            matmul(
                                cmn.as_mut(),
                                Accum::Replace,
                                g.as_ref(),
                                a.as_ref(),
                                1.0,
                                par,
                            )
                        })
                    })
                },
            );
        }
    }
    group.finish();
}

/// A fresh fit (default options: at most 100 L-BFGS iterations) from the same start, at
/// policy-search sizes, one thread.
fn fits(c: &mut Criterion) {
    let mut group = c.benchmark_group("fit");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(3));
    let pool = pool(1);
    for &(n, m, d) in &[(100usize, 5usize, 1usize), (300, 10, 2), (1_000, 20, 3)] {
        let (gp, data) = problem(n, m, d, 2);
        group.bench_function(format!("N{n}_M{m}_D{d}"), |b| {
            b.iter(|| {
                pool.install(|| {
                    let mut g = gp.clone();
                    fit_sparse_gp(&mut g, &data, &FitOptions::default()).unwrap()
                })
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bound_and_grad, faer_matmul, fits);
criterion_main!(benches);
