//! Criterion benches, one group per QP method: setup and solve tracked separately, cold and
//! warm, on fixed problem families (condensed LIP walking N = 16..200, input-constrained
//! MPC: AFTI-16 and a random 12-state plant, random dense n = 10..300, sparse random, small
//! Maros–Meszaros problems). The condensing benches are in `condensing.rs`.
//!
//!     cargo bench -p ferroqp --bench methods

#[allow(dead_code)] // shared with the condensing target, which uses the MPC models
mod problems;

use criterion::{criterion_group, criterion_main, BatchSize, BenchmarkId, Criterion};
use ferroqp::{Method, Problem, Settings, Solver, Status};

fn settings(warm_start: bool) -> Settings {
    Settings {
        eps_abs: 1e-6,
        eps_rel: 0.0,
        warm_start,
        ..Default::default()
    }
}

/// The families each method is meant for: GPAD and NNLS are dense methods.
fn families(method: Method) -> Vec<(String, Problem)> {
    let mut out: Vec<(String, Problem)> = [10, 50, 150, 300]
        .into_iter()
        .map(|n| (format!("dense_n{n}"), problems::random_dense(n, 7)))
        .collect();
    for n in [16, 50, 100, 200] {
        out.push((format!("lip_walking_N{n}"), problems::lip_walking(n)));
    }
    for n in [10, 20] {
        let p = problems::input_constrained_mpc(4, 2, n, 25.0);
        out.push((format!("afti16_N{n}"), p));
    }
    for n in [20, 50] {
        let p = problems::input_constrained_mpc(12, 4, n, 1.0);
        out.push((format!("random_mpc_nx12_N{n}"), p));
    }
    out.extend(problems::maros_meszaros_small());
    if method == Method::Admm {
        for n in [1000, 10000] {
            out.push((format!("sparse_n{n}"), problems::random_sparse(n, 7)));
        }
    }
    out
}

fn bench_method(c: &mut Criterion, method: Method) {
    let mut group = c.benchmark_group(method.as_str());
    for (id, problem) in families(method) {
        let mut probe = Solver::new(method, problem.clone(), settings(false)).expect("valid");
        let status = probe.solve().status;
        if status != Status::Solved {
            // e.g. GPAD on a semidefinite P: nothing meaningful to time.
            eprintln!("{}/{id}: {status}, not timed", method.as_str());
            continue;
        }
        group.bench_function(BenchmarkId::new("setup", &id), |b| {
            b.iter_batched(
                || problem.clone(),
                |p| Solver::new(method, p, settings(true)).expect("valid"),
                BatchSize::SmallInput,
            )
        });
        let mut cold = Solver::new(method, problem.clone(), settings(false)).expect("valid");
        group.bench_function(BenchmarkId::new("solve_cold", &id), |b| {
            b.iter(|| cold.solve())
        });
        let mut warm = Solver::new(method, problem.clone(), settings(true)).expect("valid");
        warm.solve();
        group.bench_function(BenchmarkId::new("solve_warm", &id), |b| {
            b.iter(|| warm.solve())
        });
    }
    group.finish();
}

fn methods(c: &mut Criterion) {
    for method in Method::ALL {
        bench_method(c, method);
    }
}

criterion_group!(benches, methods);
criterion_main!(benches);
