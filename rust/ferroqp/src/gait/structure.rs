//! What an IS-MPC generator fixes when it is built: the QP's blocks and their sparsity
//! pattern, the cost matrix, and the rows that depend only on the horizon (the stability
//! weights and the walk-to CoM rows).
//!
//! The ZMP-velocity cost `Σ ż²` with `ż_i = (z_{i+1} − z_i)/δ` is banded in the ZMP
//! samples, and each ZMP row touches its two samples plus the footstep variables it can
//! involve at some tick of the plan, so the QP is sparse where the condensed one is dense.

use super::ismpc::{zmp_velocity_model, IsMpcConfig, Layout, Limits, Shape, Tail};
use super::support::{support, Foot, Timeline};
use crate::error::{Error, Result};
use crate::matrix::CscMatrix;

/// The options an IS-MPC generator is built with (validated by the caller, which names
/// them for its users; [`build`] checks what they must satisfy together).
#[derive(Debug, Clone)]
pub struct Options {
    pub eta: f64,
    pub delta: f64,
    /// Control horizon and the anticipative tail's preview, in samples.
    pub horizon: usize,
    pub preview: usize,
    pub tail: Tail,
    /// Footstep positions inside the control horizon as variables.
    pub auto_footsteps: bool,
    pub beta: f64,
    pub foot: Foot,
    /// The foot rectangle's shrinkage for the ZMP constraint (x, y).
    pub margin: [f64; 2],
    pub limits: Limits,
    pub zmp_weight: f64,
    /// Weight of the stability slacks' squares; `None`: a hard constraint.
    pub stability_slack: Option<f64>,
    pub goal_weight: f64,
    pub goal_samples: usize,
    pub half_planes: usize,
    /// Whether each footstep is a left one.
    pub left: Vec<bool>,
}

/// The generator's fixed data and the QP's cost and constraint pattern.
pub struct Structure {
    pub config: IsMpcConfig,
    /// Upper and lower triangles of the cost matrix.
    pub cost: CscMatrix,
    /// The constraint pattern (values 1).
    pub pattern: CscMatrix,
}

fn bad(arg: &'static str, msg: impl Into<String>) -> Error {
    Error::problem(arg, msg)
}

/// The fixed part of an IS-MPC generator over `plan` (its timeline fixes which footsteps
/// each ZMP sample can involve).
pub fn build(plan: &Timeline<'_>, opt: &Options) -> Result<Structure> {
    let c = opt.horizon;
    if c == 0 || opt.preview < c {
        return Err(bad(
            "t_c",
            "the horizon needs a sample, and the preview at least the horizon",
        ));
    }
    if plan.len() < 2 || plan.poses.len() != 3 * plan.len() || opt.left.len() != plan.len() {
        return Err(bad(
            "plan",
            "needs at least two footsteps, each with a pose and a side",
        ));
    }
    let half = [
        opt.foot.length / 2.0 - opt.margin[0],
        opt.foot.width / 2.0 - opt.margin[1],
    ];
    if !(half[0] > 0.0 && half[1] > 0.0) {
        return Err(bad("margin", "leaves no support area"));
    }
    let m = if opt.auto_footsteps {
        max_free_steps(plan, c, opt.delta)
    } else {
        0
    };
    let k = if opt.goal_weight > 0.0 {
        opt.goal_samples
    } else {
        0
    };
    let h = opt.half_planes;
    let slack = opt.stability_slack.is_some();
    let shape = Shape {
        c,
        m,
        k,
        h,
        slack,
        preview: opt.preview,
    };
    let ns = if slack { 2 } else { 0 };
    let stab = 2 * c;
    let layout = Layout {
        n: 2 * c + 2 * m + 2 * k + ns,
        rows: stab + 2 + 2 * m + 2 * k + h * m,
        stab,
        kin: stab + 2,
        goal: stab + 2 + 2 * m,
        obst: stab + 2 + 2 * m + 2 * k,
    };
    let foot_mask = footstep_pattern(plan, c, m, opt.delta);
    let ed = (-opt.eta * opt.delta).exp();
    let w: Vec<f64> = (0..opt.preview)
        .map(|i| ed.powi(i as i32) * (1.0 - ed) / opt.eta)
        .collect();
    // Σ_{i<C} w_i (z_{i+1} − z_i)/δ: the coefficient of z_i (i = 1..C) is (w_{i−1} − w_i)/δ.
    let stab_row: Vec<f64> = (0..c)
        .map(|i| (w[i] - if i + 1 < c { w[i + 1] } else { 0.0 }) / opt.delta)
        .collect();
    let mut config = IsMpcConfig {
        shape,
        layout,
        eta: opt.eta,
        delta: opt.delta,
        tail: opt.tail,
        foot: opt.foot,
        half,
        limits: opt.limits,
        beta: opt.beta,
        zmp_weight: opt.zmp_weight,
        goal_weight: opt.goal_weight,
        left: opt.left.clone(),
        foot_mask,
        stab_row,
        w,
        goal_coef: Vec::new(),
        goal_state: Vec::new(),
        goal_lambda: Vec::new(),
        goal_samples: (1..=k).map(|j| (j * c).div_ceil(k)).collect(),
    };
    (config.goal_coef, config.goal_state, config.goal_lambda) =
        com_rows(&config, &config.goal_samples);
    let cost = cost_matrix(&config, opt.stability_slack.unwrap_or(0.0));
    let pattern = constraint_pattern(&config)?;
    Ok(Structure {
        config,
        cost,
        pattern,
    })
}

/// Free footsteps: as many as can start inside the control horizon, plus two.
fn max_free_steps(plan: &Timeline<'_>, c: usize, delta: f64) -> usize {
    let shortest = if plan.len() > 2 {
        plan.starts[1..]
            .windows(2)
            .map(|w| w[1] - w[0])
            .fold(f64::INFINITY, f64::min)
    } else {
        1.0
    };
    (c as f64 * delta / shortest).ceil() as usize + 2
}

/// `mask[i·M + m]`: ZMP sample `i` may involve free footstep `m` at some control tick
/// (multiple of δ) of the plan, widened by one footstep each way for ticks off the grid.
/// The pattern then survives the footsteps shifting through the horizon while the KKT
/// factor stays banded.
fn footstep_pattern(plan: &Timeline<'_>, c: usize, m: usize, delta: f64) -> Vec<bool> {
    let mut mask = vec![false; c * m];
    if m == 0 {
        return mask;
    }
    let end = plan.starts[plan.len() - 1] + plan.duration(plan.len() - 1);
    let ticks = (end / delta).ceil() as usize + 1;
    for tick in 0..ticks {
        let first = plan.landed(tick as f64 * delta) as i64 + 1;
        for i in 0..c {
            let ph = support(plan, delta * (tick + i + 1) as f64);
            for idx in [ph.a, ph.b] {
                for shift in -1..=1 {
                    let k = idx as i64 - first + shift;
                    if (0..m as i64).contains(&k) {
                        mask[i * m + k as usize] = true;
                    }
                }
            }
        }
    }
    mask
}

/// `2/δ²·DᵀD + 2w_z·I` per axis (D the first differences), `2β·I` on the footsteps, the
/// walk-to and the slack weights.
fn cost_matrix(cfg: &IsMpcConfig, slack_weight: f64) -> CscMatrix {
    let Shape { c, m, k, slack, .. } = cfg.shape;
    let n = cfg.layout.n;
    let d2 = 2.0 / (cfg.delta * cfg.delta);
    let (mut rows, mut cols, mut vals) = (Vec::new(), Vec::new(), Vec::new());
    let mut push = |r: usize, col: usize, v: f64| {
        rows.push(r as i64);
        cols.push(col as i64);
        vals.push(v);
    };
    for ax in 0..2 {
        for i in 0..c {
            let j = ax * c + i;
            let diff = if i + 1 < c { 2.0 } else { 1.0 };
            push(j, j, d2 * diff + 2.0 * cfg.zmp_weight);
            if i + 1 < c {
                push(j, j + 1, -d2);
                push(j + 1, j, -d2);
            }
        }
    }
    let diagonal = [
        (2 * m, cfg.beta),
        (2 * k, cfg.goal_weight),
        (if slack { 2 } else { 0 }, slack_weight),
    ];
    let mut j = 2 * c;
    for (len, weight) in diagonal {
        for _ in 0..len {
            push(j, j, 2.0 * weight);
            j += 1;
        }
    }
    CscMatrix::from_triplets("P", n, n, &rows, &cols, &vals).expect("a valid cost pattern")
}

/// Which entries each row holds (see the module docs of [`super::ismpc`]).
fn constraint_pattern(cfg: &IsMpcConfig) -> Result<CscMatrix> {
    let Shape {
        c, m, k, h, slack, ..
    } = cfg.shape;
    let lay = cfg.layout;
    let (fx, fy) = (2 * c, 2 * c + m);
    let (mut rows, mut cols) = (Vec::new(), Vec::new());
    let mut push = |r: usize, col: usize| {
        rows.push(r as i64);
        cols.push(col as i64);
    };
    for i in 0..c {
        for r in [2 * i, 2 * i + 1] {
            push(r, i);
            push(r, c + i);
            for f in (0..m).filter(|&f| cfg.foot_mask[i * m + f]) {
                push(r, fx + f);
                push(r, fy + f);
            }
        }
    }
    for ax in 0..2 {
        let row = lay.stab + ax;
        (ax * c..ax * c + c).for_each(|col| push(row, col));
        if slack {
            push(row, lay.n - 2 + ax);
        }
    }
    for f in 0..m {
        for r in [lay.kin + 2 * f, lay.kin + 2 * f + 1] {
            push(r, fx + f);
            push(r, fy + f);
            if f > 0 {
                push(r, fx + f - 1);
                push(r, fy + f - 1);
            }
        }
    }
    for ax in 0..2 {
        for s in 0..k {
            let row = lay.goal + ax * k + s;
            push(row, 2 * c + 2 * m + ax * k + s);
            (ax * c..ax * c + c).for_each(|col| push(row, col));
            if slack {
                push(row, lay.n - 2 + ax);
            }
        }
    }
    for f in 0..m {
        for p in 0..h {
            push(lay.obst + f * h + p, fx + f);
            push(lay.obst + f * h + p, fy + f);
        }
    }
    let ones = vec![1.0; rows.len()];
    CscMatrix::from_triplets("A", lay.rows, lay.n, &rows, &cols, &ones)
}

/// The CoM at the given samples (1…C) as `c = T x_0 + coef · z` (the LIP forward in time
/// from `x_0 = [c, ċ, z]`), in the stable form `c = T x_0 − λ b(x_0) + (coef + λ s) · z`,
/// which equals it wherever the stability constraint `s · z = b(x_0)` holds: `λ` cancels
/// the unstable mode, whose forward coefficients grow as `e^{ηt}` (to 10³ over a 1.6 s
/// horizon). Returns the stable `coef + λ s` (samples × C), `T` (samples × 3) and `λ`.
pub fn com_rows(cfg: &IsMpcConfig, samples: &[usize]) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let c = cfg.shape.c;
    let (a, b) = zmp_velocity_model(cfg.eta, cfg.delta);
    // First rows of A^m (the CoM after m samples), m = 0..=C.
    let mut power = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let mut first_rows = Vec::with_capacity(c + 1);
    for _ in 0..=c {
        first_rows.push(power[0]);
        power = std::array::from_fn(|r| {
            std::array::from_fn(|j| (0..3).map(|l| a[r][l] * power[l][j]).sum())
        });
    }
    // The CoM after m more samples of a unit ż.
    let g: Vec<f64> = (0..c)
        .map(|m| (0..3).map(|l| first_rows[m][l] * b[l]).sum())
        .collect();
    // ∂x_0/∂x_u with x_s and z fixed (c = (x_u + x_s)/2, ċ = η(x_u − x_s)/2), and ∂b/∂x_u:
    // the periodic tail scales the constraint, the others do not.
    let d_xu = [0.5, cfg.eta / 2.0, 0.0];
    let scale = match cfg.tail {
        Tail::Periodic => 1.0 - (-(c as f64) * cfg.eta * cfg.delta).exp(),
        _ => 1.0,
    };
    let (mut coef, mut state, mut lam) = (vec![0.0; samples.len() * c], Vec::new(), Vec::new());
    for (s, &i) in samples.iter().enumerate() {
        // z_j enters through ż_{j−1} (+) and ż_j (−), j = 1..i.
        for j in 1..=i {
            let later = if j < i { g[i - 1 - j] } else { 0.0 };
            coef[s * c + j - 1] = (g[i - j] - later) / cfg.delta;
        }
        let mut t = first_rows[i];
        t[2] -= g[i - 1] / cfg.delta; // the known z_0 of ż_0 = (z_1 − z_0)/δ
        let l = (0..3).map(|r| t[r] * d_xu[r]).sum::<f64>() / scale;
        state.extend_from_slice(&t);
        lam.push(l);
        for j in 0..c {
            coef[s * c + j] += l * cfg.stab_row[j];
        }
    }
    (coef, state, lam)
}
