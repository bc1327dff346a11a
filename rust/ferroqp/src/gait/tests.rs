use super::ismpc::{IsMpc, Limits, PlanMut, Tail, TickInput};
use super::structure::{build, Options};
use super::support::{support, Foot, Timeline};
use crate::{Matrix, Method, Settings, Status};

const ETA: f64 = 3.9;
const DELTA: f64 = 0.01;

/// A straight walk at 0.2 m/s: feet 0.2 m apart, 0.1 m steps of 0.5 s after 1 s of double
/// support.
fn straight_plan(steps: usize) -> (Vec<f64>, Vec<f64>, Vec<bool>) {
    let n = steps + 2;
    let mut poses = Vec::with_capacity(3 * n);
    let mut starts = vec![0.0];
    let mut left = Vec::with_capacity(n);
    for j in 0..n {
        let is_left = j % 2 == 0;
        let x = if j < 2 { 0.0 } else { 0.1 * (j - 1) as f64 };
        poses.extend_from_slice(&[x, if is_left { 0.1 } else { -0.1 }, 0.0]);
        left.push(is_left);
        if j >= 1 {
            starts.push(1.0 + 0.5 * (j - 1) as f64);
        }
    }
    (poses, starts, left)
}

fn options(auto: bool, left: Vec<bool>) -> Options {
    Options {
        eta: ETA,
        delta: DELTA,
        horizon: 100,
        preview: 200,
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
    }
}

fn settings() -> Settings {
    Settings {
        eps_abs: 1e-7,
        eps_rel: 1e-7,
        ..Default::default()
    }
}

#[test]
fn support_follows_the_timeline() {
    let (poses, starts, _) = straight_plan(4);
    let plan = Timeline {
        starts: &starts,
        ss_fraction: 0.6,
        poses: &poses,
    };
    // Initial hold between the feet, single support on f_1 early in step 1, then moving.
    assert_eq!(support(&plan, 0.1).s, 0.5);
    let single = support(&plan, 1.1);
    assert!(single.single && single.a == 1 && single.s == 0.0);
    let moving = support(&plan, 1.0 + 0.5 * 0.8);
    assert_eq!((moving.a, moving.b), (1, 2));
    assert!((moving.s - 0.5).abs() < 1e-12);
    assert_eq!(plan.landed(1.1), 1);
    assert_eq!(plan.landed(1.4), 2);
}

/// Walks the LIP for `seconds` from rest; every tick is solved, each planned ZMP sample lies
/// in its box and the stability constraint holds to the tolerance.
fn walk(auto: bool, method: Method, seconds: f64) {
    let (mut poses, starts, left) = straight_plan(8);
    let mut candidates = poses.clone();
    let plan = Timeline {
        starts: &starts,
        ss_fraction: 0.6,
        poses: &poses,
    };
    let structure = build(&plan, &options(auto, left)).unwrap();
    let mut mpc = IsMpc::new(structure, method, settings()).unwrap();
    let mut state = [[0.0; 3]; 2];
    for tick in 0..(seconds / DELTA).round() as usize {
        let input = TickInput {
            t: tick as f64 * DELTA,
            state,
            offset: [0.0; 2],
            goal: [0.0; 2],
            half_planes: &[],
            disturbance: &[],
        };
        let plan = PlanMut {
            starts: &starts,
            ss_fraction: 0.6,
            poses: &mut poses,
            candidates: &mut candidates,
        };
        let out = mpc.tick(plan, &input).unwrap();
        assert_eq!(out.status, Status::Solved, "tick {tick}");
        let (_, lo, hi, a) = mpc.qp();
        let mut ax = vec![0.0; lo.len()];
        Matrix::Sparse(a.clone()).mul_vec(mpc.answer(), &mut ax);
        for r in 0..lo.len() {
            assert!(
                ax[r] >= lo[r] - 1e-5 && ax[r] <= hi[r] + 1e-5,
                "tick {tick}, row {r}"
            );
        }
        state = out.next_state;
    }
    // The CoM went forward with the footsteps.
    assert!(state[0][0] > 0.1 * seconds * 0.5, "{state:?}");
}

#[test]
fn fixed_footsteps_walk_with_every_tick_solved() {
    walk(false, Method::Nnls, 3.0);
    walk(false, Method::Admm, 3.0);
}

#[test]
fn footstep_variables_walk_with_every_tick_solved() {
    walk(true, Method::Admm, 3.0);
}
