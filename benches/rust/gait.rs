//! Criterion bench for one IS-MPC tick (`ferroqp::gait::IsMpc::tick`): assembly in place,
//! update, warm start and solve, on the walking demo's gait (0.2 m/s straight, C = 160,
//! δ = 10 ms, the closed loop's centring weight), fixed footsteps and footsteps as
//! variables, by NNLS and ADMM. Each measured tick continues a walk on the exact LIP from
//! the previous one (restarted every 11 s of walking, outside the timing).
//!
//!     cargo bench -p ferroqp --bench gait

use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use ferroqp::gait::{build, Foot, IsMpc, Limits, Options, PlanMut, Tail, TickInput, Timeline};
use ferroqp::{AdmmSettings, Method, Settings};

const DELTA: f64 = 0.01;
const ETA: f64 = 3.9;
const WALK_TICKS: usize = 1100;

/// The plan of `ferroqp.gait.plan_from_velocity(0.2, 0, 0, 15)`: 0.1 m steps of 0.5 s after
/// 1 s of double support, feet 0.237 m apart.
fn plan() -> (Vec<f64>, Vec<f64>, Vec<bool>) {
    let n = 30;
    let (mut poses, mut starts, mut left) = (Vec::new(), vec![0.0], Vec::new());
    for j in 0..n {
        let is_left = j % 2 == 0;
        let x = if j < 2 { 0.0 } else { 0.1 * (j - 1) as f64 };
        poses.extend_from_slice(&[x, if is_left { 0.1185 } else { -0.1185 }, 0.0]);
        left.push(is_left);
        if j >= 1 {
            starts.push(1.0 + 0.5 * (j - 1) as f64);
        }
    }
    (poses, starts, left)
}

struct Walk {
    mpc: IsMpc,
    poses: Vec<f64>,
    candidates: Vec<f64>,
    starts: Vec<f64>,
    state: [[f64; 3]; 2],
    tick: usize,
}

impl Walk {
    fn new(auto: bool, method: Method) -> Self {
        let (poses, starts, left) = plan();
        let timeline = Timeline {
            starts: &starts,
            ss_fraction: 0.6,
            poses: &poses,
        };
        let options = Options {
            eta: ETA,
            delta: DELTA,
            horizon: 160,
            preview: 320,
            tail: Tail::Periodic,
            auto_footsteps: auto,
            beta: 1e4,
            foot: Foot {
                length: 0.17,
                width: 0.055,
                offset: 0.035,
            },
            margin: [0.01, 0.008],
            limits: Limits {
                length: (-0.15, 0.25),
                width: (0.18, 0.32),
            },
            zmp_weight: 1000.0,
            stability_slack: None,
            goal_weight: 0.0,
            goal_samples: 8,
            half_planes: 0,
            left,
        };
        // `ferroqp.gait.ISMPC`'s settings.
        let defaults = Settings::default();
        let admm = method == Method::Admm;
        let settings = Settings {
            eps_abs: 1e-5,
            eps_rel: 1e-5,
            check_termination: if admm { 5 } else { defaults.check_termination },
            admm: AdmmSettings {
                polish_converged: !admm,
                ..Settings::default().admm
            },
            ..defaults
        };
        let mpc = IsMpc::new(build(&timeline, &options).expect("valid"), method, settings)
            .expect("valid");
        Self {
            mpc,
            candidates: poses.clone(),
            poses,
            starts,
            state: [[0.0; 3]; 2],
            tick: 0,
        }
    }

    /// One tick, timed alone.
    fn step(&mut self) -> Duration {
        let input = TickInput {
            t: self.tick as f64 * DELTA,
            state: self.state,
            offset: [0.0; 2],
            goal: [0.0; 2],
            half_planes: &[],
            disturbance: &[],
        };
        let plan = PlanMut {
            starts: &self.starts,
            ss_fraction: 0.6,
            poses: &mut self.poses,
            candidates: &mut self.candidates,
        };
        let start = Instant::now();
        let out = self.mpc.tick(plan, &input).expect("valid");
        let took = start.elapsed();
        self.state = out.next_state;
        self.tick += 1;
        took
    }
}

fn ticks(c: &mut Criterion) {
    let mut group = c.benchmark_group("ismpc_tick");
    for (name, auto) in [("fixed_footsteps", false), ("footstep_variables", true)] {
        for method in [Method::Nnls, Method::Admm] {
            let mut walk = Walk::new(auto, method);
            group.bench_function(BenchmarkId::new(name, method.as_str()), |b| {
                b.iter_custom(|iters| {
                    let mut total = Duration::ZERO;
                    for _ in 0..iters {
                        if walk.tick == WALK_TICKS {
                            walk = Walk::new(auto, method);
                        }
                        total += walk.step();
                    }
                    total
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, ticks);
criterion_main!(benches);
