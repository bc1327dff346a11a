//! Criterion benches for condensed-MPC assembly: the per-step vector update of an LTI
//! problem (x0 changes), full LTI assembly (`Condensed::new`) and LTV reassembly
//! (`set_model`), for AFTI-16 (nx 4, nu 2) and a 12-state, 4-input plant at N = 16, 50, 100.
//!
//!     cargo bench -p ferroqp --bench condensing

#[allow(dead_code)] // shared with the methods target, which uses the QP families
mod problems;

use criterion::{criterion_group, criterion_main, BatchSize, BenchmarkId, Criterion};
use ferroqp::mpc::{Condensed, Params};

fn condensing(c: &mut Criterion) {
    let mut group = c.benchmark_group("condensing");
    for (name, nx, nu) in [("afti16", 4, 2), ("nx12_nu4", 12, 4)] {
        for n in [16, 50, 100] {
            let id = format!("{name}_N{n}");
            let design = problems::mpc_design(nu, n);
            let lti = problems::mpc_model(nx, nu, 1, 3);
            let mut core = Condensed::new(lti.clone(), design.clone()).expect("valid");
            let x0s: Vec<Vec<f64>> = (0..2)
                .map(|s| {
                    (0..nx)
                        .map(|i| if (i + s) % 2 == 0 { 0.1 } else { -0.1 })
                        .collect()
                })
                .collect();
            let mut step = 0;
            group.bench_function(BenchmarkId::new("lti_update", &id), |b| {
                b.iter(|| {
                    // Alternate x0 so every call sees a new parameter.
                    step ^= 1;
                    let p = Params {
                        x0: &x0s[step],
                        ..Default::default()
                    };
                    core.update(&p).expect("valid")
                })
            });
            // The clones are a few hundred bytes; building each problem right after the
            // last one is dropped reuses its memory, as an MPC loop would.
            group.bench_function(BenchmarkId::new("lti_assembly", &id), |b| {
                b.iter(|| Condensed::new(lti.clone(), design.clone()).expect("valid"))
            });
            let ltv = problems::mpc_model(nx, nu, n, 5);
            let mut core = Condensed::new(ltv.clone(), design.clone()).expect("valid");
            // One fresh model per call, cloned just before it as a linearization would be
            // (a batch of clones made ahead would leave the model out of cache).
            group.bench_function(BenchmarkId::new("ltv_assembly", &id), |b| {
                b.iter_batched(
                    || ltv.clone(),
                    |m| core.set_model(m).expect("valid"),
                    BatchSize::PerIteration,
                )
            });
        }
    }
    group.finish();
}

criterion_group!(benches, condensing);
criterion_main!(benches);
