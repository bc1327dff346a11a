//! One IS-MPC tick (Scianca et al., T-RO 2020): the QP's vectors and constraint values
//! written in place from the plan and the state, the solver updated, warm-started from the
//! previous solution shifted by the elapsed samples, and solved.
//!
//! The QP's variables are the ZMP samples `z_1 … z_C` of both axes, then (with footstep
//! variables) the positions of the next `M` footsteps, the `K` walk-to CoM samples per axis
//! and the stability slacks; its rows are the ZMP boxes (two per sample, along the region's
//! heading and across it), the stability equalities, the kinematic boxes (two per free
//! footstep), the walk-to equalities and the obstacle half-planes. Which entries exist
//! (the sparsity pattern), the cost matrix and the rows' weights that depend only on the
//! horizon are fixed when the caller builds the solver; [`Layout`] says where each block
//! starts. A tick writes every value of the fixed pattern in one pass over it, so the
//! entries that did not change are rewritten with the same value and the solver is told of
//! a new constraint matrix only when a value moved.

use std::time::Instant;

use super::structure::{com_rows, Structure};
use super::support::{support, Foot, Support, Timeline};
use crate::error::{Error, Result};
use crate::matrix::{CscMatrix, Matrix};
use crate::{Method, Problem, Settings, Solver, Status, Triangle};

/// Bounds standing for "no bound" on rows that have nothing to constrain this tick
/// (kinematic rows of footsteps past the end of the plan, unused half-planes).
pub const NO_BOUND: f64 = 1e20;

/// Headings that agree to this many (decimal) digits share their edge normals in
/// [`IsMpc::reachable_fraction`].
const ANGLE_DIGITS: f64 = 1e9;

/// The stability constraint's tail (Scianca et al. 2020).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tail {
    Truncated,
    Periodic,
    Anticipative,
}

impl std::str::FromStr for Tail {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "truncated" => Ok(Tail::Truncated),
            "periodic" => Ok(Tail::Periodic),
            "anticipative" => Ok(Tail::Anticipative),
            _ => Err(Error::setting(
                "tail",
                format!("must be 'truncated', 'periodic' or 'anticipative', got {s:?}"),
            )),
        }
    }
}

/// Bounds on a footstep relative to the previous one, in the previous foot's frame.
#[derive(Debug, Clone, Copy)]
pub struct Limits {
    pub length: (f64, f64),
    /// Towards the new foot's side.
    pub width: (f64, f64),
}

/// Sizes of the QP's blocks.
#[derive(Debug, Clone, Copy)]
pub struct Shape {
    /// ZMP samples per axis (control horizon).
    pub c: usize,
    /// Free footsteps.
    pub m: usize,
    /// Walk-to CoM samples per axis.
    pub k: usize,
    /// Obstacle half-planes per free footstep.
    pub h: usize,
    /// Whether the stability constraint has a slack per axis (the last two variables).
    pub slack: bool,
    /// Preview samples of the anticipative tail (at least `c`).
    pub preview: usize,
}

/// Where each block of rows starts, and the problem's size.
#[derive(Debug, Clone, Copy)]
pub struct Layout {
    pub n: usize,
    pub rows: usize,
    pub stab: usize,
    pub kin: usize,
    pub goal: usize,
    pub obst: usize,
}

/// What is fixed for the life of the generator.
#[derive(Debug, Clone)]
pub struct IsMpcConfig {
    pub shape: Shape,
    pub layout: Layout,
    pub eta: f64,
    pub delta: f64,
    pub tail: Tail,
    pub foot: Foot,
    /// Half sizes of the ZMP box (the foot rectangle less the margins).
    pub half: [f64; 2],
    pub limits: Limits,
    pub beta: f64,
    pub zmp_weight: f64,
    pub goal_weight: f64,
    /// Whether each footstep is a left one.
    pub left: Vec<bool>,
    /// `mask[i·M + m]`: whether ZMP sample `i`'s rows hold footstep `m`'s columns.
    pub foot_mask: Vec<bool>,
    /// Coefficients `s_i` of the stability constraint `Σ s_i z_i = b`, length C.
    pub stab_row: Vec<f64>,
    /// The tail's weights `e^{−iηδ}(1 − e^{−ηδ})/η`, length `preview`.
    pub w: Vec<f64>,
    /// Walk-to rows (stable form): CoM coefficients (K × C), state coefficients (K × 3)
    /// and the multipliers of the stability right-hand side (K).
    pub goal_coef: Vec<f64>,
    pub goal_state: Vec<f64>,
    pub goal_lambda: Vec<f64>,
    /// The samples (1…C) of the walk-to rows.
    pub goal_samples: Vec<usize>,
}

/// One tick's input beyond the plan.
#[derive(Debug, Clone, Copy)]
pub struct TickInput<'a> {
    pub t: f64,
    /// `[[c, ċ, z]_x, [c, ċ, z]_y]`.
    pub state: [[f64; 3]; 2],
    /// Shift of the footstep candidates for this tick.
    pub offset: [f64; 2],
    pub goal: [f64; 2],
    /// `(n_x, n_y, b)` of each obstacle half-plane `n · p ≥ b`.
    pub half_planes: &'a [[f64; 3]],
    /// Known ZMP additions at `z_1 … z_C`, row by row (C × 2), or empty.
    pub disturbance: &'a [f64],
}

/// The plan as the caller holds it: the footsteps this tick decides are written back into
/// `poses`, and the candidates are re-anchored as footsteps land.
pub struct PlanMut<'a> {
    pub starts: &'a [f64],
    pub ss_fraction: f64,
    pub poses: &'a mut [f64],
    pub candidates: &'a mut [f64],
}

/// What a tick returns (the ZMP plan and the whole solution stay in [`IsMpc::answer`]).
#[derive(Debug, Clone)]
pub struct Tick {
    pub zmp_velocity: [f64; 2],
    pub next_state: [[f64; 3]; 2],
    pub com_acc: [f64; 2],
    pub status: Status,
    pub iterations: usize,
    pub solve_us: f64,
    pub update_us: f64,
    pub stability_violation: [f64; 2],
}

/// The per-tick state: the QP's data buffers, the regions, and the last solution.
pub struct IsMpc {
    cfg: IsMpcConfig,
    solver: Solver,
    /// The constraint matrix of the fixed pattern, with this tick's values.
    a: CscMatrix,
    /// Whether `a`'s values differ from those the solver holds.
    a_dirty: bool,
    q: Vec<f64>,
    lo: Vec<f64>,
    hi: Vec<f64>,
    regions: Vec<Support>,
    /// Heading and side unit vectors of the ZMP boxes, per sample.
    dirs: Vec<[[f64; 2]; 2]>,
    /// Per footstep, its rectangle's centre relative to the ankle (this tick's headings).
    offsets: Vec<[f64; 2]>,
    /// Region centres' fixed part, and the weight of each free footstep in them (C × M).
    fixed: Vec<[f64; 2]>,
    wfoot: Vec<f64>,
    /// Kinematic box directions of each free footstep (None past the plan's end).
    kin_dirs: Vec<Option<[[f64; 2]; 2]>>,
    /// The last solved tick's solution (what the next warm start shifts), and the last
    /// tick's answer (that solution, or the shifted one when the tick failed).
    last_x: Vec<f64>,
    last_y: Vec<f64>,
    answer: Vec<f64>,
    guess: Vec<f64>,
    guess_y: Vec<f64>,
    /// Whether `x`, `y` hold the last solved tick, its first free footstep and time.
    primed: bool,
    prev_first_free: usize,
    prev_t: f64,
    lip: ([[f64; 3]; 3], [f64; 3]),
    /// The stable-form CoM rows of every sample, for [`IsMpc::com_prediction`] (built on
    /// first use).
    com: Option<(Vec<f64>, Vec<f64>, Vec<f64>)>,
}

/// Exact discretization of the LIP `[c, ċ, z]` with `ż` held over `delta`: `x⁺ = A x + B ż`.
pub fn zmp_velocity_model(eta: f64, delta: f64) -> ([[f64; 3]; 3], [f64; 3]) {
    let (ch, sh) = ((eta * delta).cosh(), (eta * delta).sinh());
    (
        [
            [ch, sh / eta, 1.0 - ch],
            [eta * sh, ch, -eta * sh],
            [0.0, 0.0, 1.0],
        ],
        [delta - sh / eta, 1.0 - ch, delta],
    )
}

fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

impl IsMpc {
    /// A generator with its fixed data, solving its QP by `method` with `settings`.
    pub fn new(structure: Structure, method: Method, settings: Settings) -> Result<Self> {
        let Structure {
            config: cfg,
            cost,
            pattern,
        } = structure;
        let lay = cfg.layout;
        let (c, m) = (cfg.shape.c, cfg.shape.m);
        let problem = Problem::new(Matrix::Sparse(cost), Triangle::Full, vec![0.0; lay.n])?
            .with_constraints(
                Matrix::Sparse(pattern.clone()),
                Some(vec![-1.0; lay.rows]),
                Some(vec![1.0; lay.rows]),
            )?;
        let solver = Solver::new(method, problem, settings)?;
        let lip = zmp_velocity_model(cfg.eta, cfg.delta);
        Ok(Self {
            solver,
            a: pattern,
            a_dirty: true,
            q: vec![0.0; lay.n],
            lo: vec![0.0; lay.rows],
            hi: vec![0.0; lay.rows],
            regions: Vec::with_capacity(c),
            dirs: vec![[[0.0; 2]; 2]; c],
            offsets: Vec::with_capacity(cfg.left.len()),
            fixed: vec![[0.0; 2]; c],
            wfoot: vec![0.0; c * m],
            kin_dirs: vec![None; m],
            last_x: vec![0.0; lay.n],
            last_y: vec![0.0; lay.rows],
            answer: vec![0.0; lay.n],
            guess: vec![0.0; lay.n],
            guess_y: vec![0.0; lay.rows],
            primed: false,
            prev_first_free: 0,
            prev_t: 0.0,
            lip,
            com: None,
            cfg,
        })
    }

    pub fn config(&self) -> &IsMpcConfig {
        &self.cfg
    }

    pub fn solver(&self) -> &Solver {
        &self.solver
    }

    /// The last tick's answer: its solution, or the previous one shifted when it failed.
    pub fn answer(&self) -> &[f64] {
        &self.answer
    }

    /// The last tick's QP data: linear cost, row bounds and constraint matrix.
    pub fn qp(&self) -> (&[f64], &[f64], &[f64], &CscMatrix) {
        (&self.q, &self.lo, &self.hi, &self.a)
    }

    /// The first footstep that is still free at `t` (the plan's length without footstep
    /// variables).
    fn first_free(&self, plan: &Timeline<'_>, t: f64) -> usize {
        if self.cfg.shape.m > 0 {
            plan.landed(t) + 1
        } else {
            plan.len()
        }
    }

    /// The support regions of the samples `t + δ … t + Cδ` with the footsteps from
    /// `first_free` on as variables: each centre is `fixed_i + Σ_m wfoot[i, m] · p_m`.
    fn regions(&mut self, plan: &Timeline<'_>, t: f64, first_free: usize) -> Result<()> {
        let Shape { c, m: nm, .. } = self.cfg.shape;
        self.load_offsets(plan);
        self.regions.clear();
        self.wfoot.fill(0.0);
        let mut heading = (f64::NAN, [[0.0; 2]; 2]);
        for i in 0..c {
            let ph = support(plan, t + self.cfg.delta * (i + 1) as f64);
            // Consecutive samples mostly share their heading (all of them, walking straight).
            if ph.theta != heading.0 {
                let (sin, cos) = ph.theta.sin_cos();
                heading = (ph.theta, [[cos, sin], [-sin, cos]]);
            }
            self.dirs[i] = heading.1;
            let mut fixed = [0.0; 2];
            for (idx, wt) in [(ph.a, 1.0 - ph.s), (ph.b, ph.s)] {
                let off = self.offsets[idx];
                let (px, py) = (plan.poses[3 * idx], plan.poses[3 * idx + 1]);
                fixed[0] += wt * off[0];
                fixed[1] += wt * off[1];
                match idx.checked_sub(first_free).filter(|&k| k < nm) {
                    Some(k) => {
                        if wt != 0.0 && !self.cfg.foot_mask[i * nm + k] {
                            return Err(Error::problem(
                                "plan",
                                "the footstep plan's timing changed after ISMPC was built: \
                                 build a new ISMPC",
                            ));
                        }
                        self.wfoot[i * nm + k] += wt;
                    }
                    None => {
                        fixed[0] += wt * px;
                        fixed[1] += wt * py;
                    }
                }
            }
            self.fixed[i] = fixed;
            self.regions.push(ph);
        }
        Ok(())
    }

    /// Each footstep's rectangle centre relative to its ankle, `offset·(cos θ, sin θ)`.
    fn load_offsets(&mut self, plan: &Timeline<'_>) {
        let offset = self.cfg.foot.offset;
        self.offsets.clear();
        self.offsets.extend(plan.poses.chunks_exact(3).map(|p| {
            let (sin, cos) = p[2].sin_cos();
            [offset * cos, offset * sin]
        }));
    }

    /// World centre of the support region `ph` (after [`Self::load_offsets`]).
    fn region_centre(&self, plan: &Timeline<'_>, ph: &Support) -> [f64; 2] {
        let centre = |j: usize| {
            let off = self.offsets[j];
            [plan.poses[3 * j] + off[0], plan.poses[3 * j + 1] + off[1]]
        };
        let (ca, cb) = (centre(ph.a), centre(ph.b));
        [
            (1.0 - ph.s) * ca[0] + ph.s * cb[0],
            (1.0 - ph.s) * ca[1] + ph.s * cb[1],
        ]
    }

    /// The part of the stability right-hand side linear in the state, per axis.
    fn stability_linear(&self, state: &[[f64; 3]; 2]) -> [f64; 2] {
        let (c, eta, delta) = (self.cfg.shape.c, self.cfg.eta, self.cfg.delta);
        let scale = match self.cfg.tail {
            Tail::Periodic => 1.0 - (-(c as f64) * eta * delta).exp(),
            _ => 1.0,
        };
        // The z_0 term of Σ w_i ż_i is known: −w_0 z_0/δ moves to the right-hand side.
        state.map(|[p, v, z]| (p + v / eta - z) * scale + self.cfg.w[0] * z / delta)
    }

    /// Right-hand side `b` (per axis) of the stability constraint `Σ s_i z_i = b` at `t`.
    pub fn stability_rhs(
        &mut self,
        plan: &Timeline<'_>,
        t: f64,
        state: &[[f64; 3]; 2],
    ) -> [f64; 2] {
        let mut b = self.stability_linear(state);
        if self.cfg.tail == Tail::Anticipative {
            // The preview's ZMP reference (region centres) beyond the horizon.
            self.load_offsets(plan);
            let (c, p, delta) = (self.cfg.shape.c, self.cfg.shape.preview, self.cfg.delta);
            let at = |i: usize| self.region_centre(plan, &support(plan, t + delta * i as f64));
            let mut prev = at(c);
            for i in c..p {
                let next = at(i + 1);
                for ax in 0..2 {
                    b[ax] -= self.cfg.w[i] * (next[ax] - prev[ax]) / delta;
                }
                prev = next;
            }
        }
        b
    }

    /// The largest `λ ∈ [0, 1]` for which the stability constraint at `t` can be met from
    /// the state `base + λ (target − base)` with every ZMP sample in its box (0 if `base`
    /// itself cannot), i.e. for which the tick's QP is feasible.
    ///
    /// The constraint reads `Σ s_i z_i = b(state)` with `s_i > 0` and `z_i` in a rectangle
    /// `R_i`; with footstep variables the rectangles move with the footsteps, whose steps
    /// lie in their kinematic boxes. So it can be met iff `b` lies in a zonogon (a Minkowski
    /// sum of rectangles), tested along its edge normals: linear in λ, in closed form.
    /// `shrink` (0…1) scales the zonogon about its centre, keeping λ off the boundary where
    /// the QP is degenerate; `disturbance` is the tick's (it shifts the rectangles).
    pub fn reachable_fraction(
        &mut self,
        plan: &Timeline<'_>,
        t: f64,
        base: &[[f64; 3]; 2],
        target: &[[f64; 3]; 2],
        shrink: f64,
        disturbance: &[f64],
    ) -> Result<f64> {
        if !(0.0..1.0).contains(&shrink) {
            return Err(Error::problem(
                "shrink",
                format!("must lie in [0, 1), got {shrink}"),
            ));
        }
        if !disturbance.is_empty() && disturbance.len() != 2 * self.cfg.shape.c {
            return Err(Error::problem("zmp_disturbance", "must be C × 2"));
        }
        let nm = self.cfg.shape.m;
        let first_free = self.first_free(plan, t);
        self.regions(plan, t, first_free)?;
        let rhs = self.stability_rhs(plan, t, base);
        let s = &self.cfg.stab_row;
        // Σ s_i z_i ranges over centre + Σ_i s_i R_i (+ with free footsteps, Σ_k V_k K_k:
        // the step displacements in their kinematic boxes K_k, weighted by the stability
        // weight V_k of every region centre that footstep k and later ones move). Every
        // generator lies along some heading's axes, so those axes are the edge normals.
        let mut centre = [0.0; 2];
        for (i, fixed) in self.fixed.iter().enumerate() {
            for ax in 0..2 {
                let d = disturbance.get(2 * i + ax).copied().unwrap_or(0.0);
                centre[ax] += s[i] * (fixed[ax] - d);
            }
        }
        let mut angles: Vec<f64> = self.regions.iter().map(|r| r.theta).collect();
        let mut steps: Vec<[f64; 2]> = Vec::new();
        let free = nm.min(plan.len().saturating_sub(first_free));
        if free > 0 {
            let lim = self.cfg.limits;
            // V_k = Σ_{m ≥ k} W_m, W_m the stability weight of footstep m in the centres.
            let mut weight = vec![0.0; free];
            for k in (0..free).rev() {
                let wk: f64 = (0..s.len()).map(|i| s[i] * self.wfoot[i * nm + k]).sum();
                weight[k] = wk + weight.get(k + 1).copied().unwrap_or(0.0);
            }
            let anchor = plan.pose(first_free - 1);
            centre[0] += weight[0] * anchor[0];
            centre[1] += weight[0] * anchor[1];
            for k in 0..free {
                angles.push(plan.pose(first_free - 1 + k)[2]);
                let dirs = self.step_frame(plan, first_free + k);
                for (d, (lo, hi)) in dirs.into_iter().zip([lim.length, lim.width]) {
                    for ax in 0..2 {
                        centre[ax] += weight[k] * (lo + hi) / 2.0 * d[ax];
                    }
                    steps.push([
                        weight[k] * (hi - lo) / 2.0 * d[0],
                        weight[k] * (hi - lo) / 2.0 * d[1],
                    ]);
                }
            }
        }
        let quarter = std::f64::consts::FRAC_PI_2;
        for a in angles.iter_mut() {
            *a = (a.rem_euclid(quarter) * ANGLE_DIGITS).round() / ANGLE_DIGITS;
        }
        angles.sort_by(f64::total_cmp);
        angles.dedup();
        let delta_state = [0, 1].map(|ax| [0, 1, 2].map(|r| target[ax][r] - base[ax][r]));
        let moved = self.stability_linear(&delta_state);
        let mut fraction: f64 = 1.0;
        for a in angles.iter().flat_map(|&a| [a, a + quarter]) {
            let (sin, cos) = a.sin_cos();
            let normal = [cos, sin];
            let mut reach: f64 = self
                .dirs
                .iter()
                .zip(s)
                .map(|(d, si)| {
                    si * (dot(normal, d[0]).abs() * self.cfg.half[0]
                        + dot(normal, d[1]).abs() * self.cfg.half[1])
                })
                .sum();
            reach += steps.iter().map(|st| dot(normal, *st).abs()).sum::<f64>();
            reach *= 1.0 - shrink;
            let at = dot(normal, [rhs[0] - centre[0], rhs[1] - centre[1]]);
            let e = dot(normal, moved);
            if at.abs() > reach {
                return Ok(0.0);
            }
            if e != 0.0 {
                fraction = fraction.min((reach - e.signum() * at) / e.abs());
            }
        }
        Ok(fraction.clamp(0.0, 1.0))
    }

    /// The bounded CoM at the samples `t + δ … t + Cδ` (row by row, C × 2) for the state and
    /// the ZMP samples `zmp` (C × 2): the CoM of the stable form of [`com_rows`], exact where
    /// the stability constraint holds.
    pub fn com_prediction(
        &mut self,
        plan: &Timeline<'_>,
        t: f64,
        state: &[[f64; 3]; 2],
        zmp: &[f64],
    ) -> Result<Vec<f64>> {
        let c = self.cfg.shape.c;
        if zmp.len() != 2 * c {
            return Err(Error::problem("zmp", "must be C × 2"));
        }
        if self.com.is_none() {
            let samples: Vec<usize> = (1..=c).collect();
            self.com = Some(com_rows(&self.cfg, &samples));
        }
        let b = self.stability_rhs(plan, t, state);
        let (coef, tmat, lam) = self.com.as_ref().expect("set above");
        let mut out = vec![0.0; 2 * c];
        for i in 0..c {
            for ax in 0..2 {
                let free: f64 = (0..3).map(|r| tmat[3 * i + r] * state[ax][r]).sum();
                let zs: f64 = (0..c).map(|j| coef[i * c + j] * zmp[2 * j + ax]).sum();
                out[2 * i + ax] = free - lam[i] * b[ax] + zs;
            }
        }
        Ok(out)
    }

    /// One tick: assemble, update the solver, warm-start, solve, write the decided
    /// footsteps into the plan.
    pub fn tick(&mut self, plan: PlanMut<'_>, input: &TickInput<'_>) -> Result<Tick> {
        let Shape { c, m: nm, h, .. } = self.cfg.shape;
        self.check_input(&plan, input)?;
        let timeline = Timeline {
            starts: plan.starts,
            ss_fraction: plan.ss_fraction,
            poses: plan.poses,
        };
        let first_free = self.first_free(&timeline, input.t);
        if nm > 0 && self.primed && self.prev_first_free < first_free.min(timeline.len()) {
            reanchor(
                plan.poses,
                plan.candidates,
                first_free.min(timeline.len()) - 1,
            );
        }
        let timeline = Timeline {
            poses: plan.poses,
            ..timeline
        };
        self.regions(&timeline, input.t, first_free)?;
        let rhs = self.stability_rhs(&timeline, input.t, &input.state);
        self.zmp_bounds(input);
        self.stability_bounds(rhs);
        self.cost(&timeline, input);
        if nm > 0 {
            self.kinematic_bounds(&timeline, first_free, plan.candidates, input.offset);
        }
        self.goal_bounds(rhs, input);
        if h > 0 {
            self.half_plane_bounds(&timeline, first_free, input.half_planes);
        }
        self.constraint_values(timeline.len().saturating_sub(first_free), input.half_planes);

        let solver = &mut self.solver;
        let start = Instant::now();
        if self.a_dirty {
            solver.update_a_values(self.a.values())?;
            self.a_dirty = false;
        }
        solver.update_q(&self.q)?;
        solver.update_bounds(Some(&self.lo), Some(&self.hi))?;
        let update_us = start.elapsed().as_secs_f64() * 1e6;
        let with_duals = self.warm_start(&timeline, input.t, first_free, input.state);
        let solver = &mut self.solver;
        solver.warm_start(Some(&self.guess), with_duals.then_some(&self.guess_y[..]))?;

        let start = Instant::now();
        let sol = solver.solve();
        let solve_us = start.elapsed().as_secs_f64() * 1e6;
        let solved = sol.status == Status::Solved && sol.x.iter().all(|v| v.is_finite());
        // Unsolved (the state left the region from which the stability constraint can be
        // met): keep the last plan, shifted to now, and the last solution to shift from.
        if solved {
            self.last_x.copy_from_slice(&sol.x);
            self.last_y.copy_from_slice(&sol.y);
            self.primed = true;
            self.prev_first_free = first_free;
            self.prev_t = input.t;
        }
        self.answer
            .copy_from_slice(if solved { &sol.x } else { &self.guess });
        let x = &self.answer;
        for k in 0..nm.min(timeline.len().saturating_sub(first_free)) {
            let j = first_free + k;
            plan.poses[3 * j] = x[2 * c + k];
            plan.poses[3 * j + 1] = x[2 * c + nm + k];
        }
        Ok(self.outputs(x, input, sol.status, sol.iterations, solve_us, update_us))
    }

    fn check_input(&self, plan: &PlanMut<'_>, input: &TickInput<'_>) -> Result<()> {
        let n = plan.starts.len();
        if n < 2
            || plan.poses.len() != 3 * n
            || plan.candidates.len() != 3 * n
            || self.cfg.left.len() != n
        {
            return Err(Error::problem(
                "plan",
                "poses, candidates and sides must have one entry per start time (at least 2)",
            ));
        }
        if !input.t.is_finite() || input.state.iter().flatten().any(|v| !v.is_finite()) {
            return Err(Error::problem("state", "t and the state must be finite"));
        }
        if input.half_planes.len() > self.cfg.shape.h {
            return Err(Error::problem(
                "half_planes",
                format!(
                    "{} given, this ISMPC was built for {}",
                    input.half_planes.len(),
                    self.cfg.shape.h
                ),
            ));
        }
        if !input.disturbance.is_empty() && input.disturbance.len() != 2 * self.cfg.shape.c {
            return Err(Error::problem("zmp_disturbance", "must be C × 2"));
        }
        Ok(())
    }

    /// ZMP boxes: along and across each region's heading, about its fixed centre (the free
    /// footsteps' share is in the matrix).
    fn zmp_bounds(&mut self, input: &TickInput<'_>) {
        for (i, (dirs, fixed)) in self.dirs.iter().zip(&self.fixed).enumerate() {
            let mut centre = *fixed;
            if !input.disturbance.is_empty() {
                centre[0] -= input.disturbance[2 * i];
                centre[1] -= input.disturbance[2 * i + 1];
            }
            for k in 0..2 {
                let c0 = dot(dirs[k], centre);
                self.lo[2 * i + k] = c0 - self.cfg.half[k];
                self.hi[2 * i + k] = c0 + self.cfg.half[k];
            }
        }
    }

    fn stability_bounds(&mut self, rhs: [f64; 2]) {
        let stab = self.cfg.layout.stab;
        self.lo[stab..stab + 2].copy_from_slice(&rhs);
        self.hi[stab..stab + 2].copy_from_slice(&rhs);
    }

    /// `Σ ż²` pulls towards the current ZMP through its first sample; the centring weight
    /// towards the region centres (with free footsteps, their candidates' share is left to β).
    fn cost(&mut self, plan: &Timeline<'_>, input: &TickInput<'_>) {
        let (c, delta) = (self.cfg.shape.c, self.cfg.delta);
        self.q.fill(0.0);
        self.q[0] = -2.0 * input.state[0][2] / (delta * delta);
        self.q[c] = -2.0 * input.state[1][2] / (delta * delta);
        if self.cfg.zmp_weight != 0.0 {
            let wz = 2.0 * self.cfg.zmp_weight;
            for (i, ph) in self.regions.iter().enumerate() {
                let centre = self.region_centre(plan, ph);
                self.q[i] -= wz * centre[0];
                self.q[c + i] -= wz * centre[1];
            }
        }
    }

    /// Kinematic boxes of the free footsteps, each relative to the one before it (to the
    /// last landed one for the first), and their pull towards the candidates.
    fn kinematic_bounds(
        &mut self,
        plan: &Timeline<'_>,
        first_free: usize,
        candidates: &[f64],
        offset: [f64; 2],
    ) {
        let (c, nm, kin) = (self.cfg.shape.c, self.cfg.shape.m, self.cfg.layout.kin);
        let lim = self.cfg.limits;
        for k in 0..nm {
            let j = first_free + k;
            let rows = [kin + 2 * k, kin + 2 * k + 1];
            if j >= plan.len() {
                self.kin_dirs[k] = None;
                for r in rows {
                    self.lo[r] = -NO_BOUND;
                    self.hi[r] = NO_BOUND;
                }
                continue;
            }
            self.q[2 * c + k] = -2.0 * self.cfg.beta * (candidates[3 * j] + offset[0]);
            self.q[2 * c + nm + k] = -2.0 * self.cfg.beta * (candidates[3 * j + 1] + offset[1]);
            let dirs = self.step_frame(plan, j);
            let prev = plan.pose(j - 1);
            for (r, (d, (bl, bh))) in rows
                .into_iter()
                .zip(dirs.into_iter().zip([lim.length, lim.width]))
            {
                let shift = if k == 0 {
                    dot(d, [prev[0], prev[1]])
                } else {
                    0.0
                };
                self.lo[r] = bl + shift;
                self.hi[r] = bh + shift;
            }
            self.kin_dirs[k] = Some(dirs);
        }
    }

    /// Unit vectors of footstep `j`'s kinematic box: along the previous foot's heading, and
    /// sideways towards footstep `j`'s side.
    fn step_frame(&self, plan: &Timeline<'_>, j: usize) -> [[f64; 2]; 2] {
        let (sin, cos) = plan.pose(j - 1)[2].sin_cos();
        let side = if self.cfg.left[j] { 1.0 } else { -1.0 };
        [[cos, sin], [-side * sin, side * cos]]
    }

    /// Walk-to rows: each goal variable equals the CoM the LIP predicts at its sample.
    fn goal_bounds(&mut self, rhs: [f64; 2], input: &TickInput<'_>) {
        let Shape { c, m, k: nk, .. } = self.cfg.shape;
        let goal = self.cfg.layout.goal;
        for ax in 0..2 {
            for k in 0..nk {
                let st = &self.cfg.goal_state[3 * k..3 * k + 3];
                let x0 = input.state[ax];
                let v = st[0] * x0[0] + st[1] * x0[1] + st[2] * x0[2]
                    - self.cfg.goal_lambda[k] * rhs[ax];
                let r = goal + ax * nk + k;
                self.lo[r] = v;
                self.hi[r] = v;
                self.q[2 * c + 2 * m + ax * nk + k] = -2.0 * self.cfg.goal_weight * input.goal[ax];
            }
        }
    }

    fn half_plane_bounds(&mut self, plan: &Timeline<'_>, first_free: usize, planes: &[[f64; 3]]) {
        let Shape { m: nm, h, .. } = self.cfg.shape;
        let obst = self.cfg.layout.obst;
        self.lo[obst..obst + h * nm].fill(-NO_BOUND);
        self.hi[obst..obst + h * nm].fill(NO_BOUND);
        for k in 0..nm.min(plan.len().saturating_sub(first_free)) {
            for (hp, plane) in planes.iter().enumerate() {
                self.lo[obst + k * h + hp] = plane[2];
            }
        }
    }

    /// Every value of the fixed pattern, in one pass over it; marks the matrix dirty if any
    /// moved. `free` footsteps remain in the plan; `planes` half-planes are in use.
    fn constraint_values(&mut self, free: usize, planes: &[[f64; 3]]) {
        let cfg = &self.cfg;
        let Shape {
            c,
            m: nm,
            k: nk,
            h,
            slack,
            ..
        } = cfg.shape;
        let lay = cfg.layout;
        let (fx, fy) = (2 * c, 2 * c + nm); // first column of footsteps' x and y
        let goal_var = 2 * c + 2 * nm;
        let slack_col = |ax: usize| slack.then_some(lay.n - 2 + ax);
        let mut dirty = self.a_dirty;
        let (colptr, rowind, values) = self.a.parts_mut();
        for col in 0..lay.n {
            for p in colptr[col]..colptr[col + 1] {
                let r = rowind[p];
                let v = if r < lay.stab {
                    let (i, d) = (r / 2, self.dirs[r / 2][r % 2]);
                    if col == i {
                        d[0]
                    } else if col == c + i {
                        d[1]
                    } else if (fx..fy).contains(&col) {
                        -self.wfoot[i * nm + col - fx] * d[0]
                    } else if (fy..fy + nm).contains(&col) {
                        -self.wfoot[i * nm + col - fy] * d[1]
                    } else {
                        0.0
                    }
                } else if r < lay.kin {
                    let ax = r - lay.stab;
                    if col / c == ax && col < 2 * c {
                        cfg.stab_row[col - ax * c]
                    } else if slack_col(ax) == Some(col) {
                        -1.0
                    } else {
                        0.0
                    }
                } else if r < lay.goal {
                    let (k, side) = ((r - lay.kin) / 2, (r - lay.kin) % 2);
                    match self.kin_dirs[k] {
                        Some(dirs) => {
                            let d = dirs[side];
                            if col == fx + k {
                                d[0]
                            } else if col == fy + k {
                                d[1]
                            } else if k > 0 && col == fx + k - 1 {
                                -d[0]
                            } else if k > 0 && col == fy + k - 1 {
                                -d[1]
                            } else {
                                0.0
                            }
                        }
                        None => 0.0,
                    }
                } else if r < lay.obst {
                    let (ax, k) = ((r - lay.goal) / nk, (r - lay.goal) % nk);
                    if col == goal_var + ax * nk + k {
                        1.0
                    } else if col / c == ax && col < 2 * c {
                        -cfg.goal_coef[k * c + col - ax * c]
                    } else if slack_col(ax) == Some(col) {
                        cfg.goal_lambda[k]
                    } else {
                        0.0
                    }
                } else {
                    let (k, hp) = ((r - lay.obst) / h, (r - lay.obst) % h);
                    match planes.get(hp).filter(|_| k < free) {
                        Some(plane) if col == fx + k => plane[0],
                        Some(plane) if col == fy + k => plane[1],
                        _ => 0.0,
                    }
                };
                if values[p] != v {
                    values[p] = v;
                    dirty = true;
                }
            }
        }
        self.a_dirty = dirty;
    }

    /// The last solution shifted by the samples elapsed since (one per tick), primal and
    /// dual: the duals carry the active set over, which halves ADMM's iterations against a
    /// primal-only warm start. Returns whether there are duals to start from.
    fn warm_start(
        &mut self,
        plan: &Timeline<'_>,
        t: f64,
        first_free: usize,
        state: [[f64; 3]; 2],
    ) -> bool {
        let Shape {
            c,
            m: nm,
            k: nk,
            h,
            slack,
            ..
        } = self.cfg.shape;
        let lay = self.cfg.layout;
        let g0 = 2 * c + 2 * nm;
        let last = plan.len() - 1;
        let x = &mut self.guess;
        for k in 0..nm {
            let p = plan.pose((first_free + k).min(last));
            x[2 * c + k] = p[0];
            x[2 * c + nm + k] = p[1];
        }
        if slack {
            x[lay.n - 2] = 0.0;
            x[lay.n - 1] = 0.0;
        }
        if !self.primed {
            for ax in 0..2 {
                x[ax * c..ax * c + c].fill(state[ax][2]);
                x[g0 + ax * nk..g0 + ax * nk + nk].fill(state[ax][2]);
            }
            return false;
        }
        let px = &self.last_x;
        let k = ((t - self.prev_t) / self.cfg.delta)
            .round_ties_even()
            .clamp(0.0, (c - 1) as f64) as usize;
        for ax in 0..2 {
            let z = ax * c;
            x[z..z + c - k].copy_from_slice(&px[z + k..z + c]);
            x[z + c - k..z + c].fill(px[z + c - 1]);
        }
        x[g0..g0 + 2 * nk].copy_from_slice(&px[g0..g0 + 2 * nk]);
        let (py, y) = (&self.last_y, &mut self.guess_y);
        y.fill(0.0);
        // ZMP rows, two per sample; the new ones start at 0.
        y[..2 * (c - k)].copy_from_slice(&py[2 * k..2 * c]);
        y[lay.stab..lay.stab + 2].copy_from_slice(&py[lay.stab..lay.stab + 2]);
        if nm > 0 {
            // Kinematic rows (two per free footstep) and obstacle rows (h per free footstep)
            // move up as footsteps land.
            if let Some(landed) = first_free.checked_sub(self.prev_first_free) {
                for (start, per) in [(lay.kin, 2), (lay.obst, h)] {
                    let (len, d) = (per * nm, per * landed);
                    if d < len {
                        y[start..start + len - d].copy_from_slice(&py[start + d..start + len]);
                    }
                }
            }
        }
        y[lay.goal..lay.goal + 2 * nk].copy_from_slice(&py[lay.goal..lay.goal + 2 * nk]);
        true
    }

    fn outputs(
        &self,
        x: &[f64],
        input: &TickInput<'_>,
        status: Status,
        iterations: usize,
        solve_us: f64,
        update_us: f64,
    ) -> Tick {
        let (c, n, delta, eta) = (
            self.cfg.shape.c,
            self.cfg.layout.n,
            self.cfg.delta,
            self.cfg.eta,
        );
        let (a, b) = &self.lip;
        let s = &input.state;
        let zdot = [(x[0] - s[0][2]) / delta, (x[c] - s[1][2]) / delta];
        let next = [0, 1].map(|ax| {
            [0, 1, 2].map(|r| {
                a[r][0] * s[ax][0] + a[r][1] * s[ax][1] + a[r][2] * s[ax][2] + b[r] * zdot[ax]
            })
        });
        Tick {
            zmp_velocity: zdot,
            next_state: next,
            com_acc: [0, 1].map(|ax| eta * eta * (s[ax][0] - s[ax][2])),
            status,
            iterations,
            solve_us,
            update_us,
            stability_violation: if self.cfg.shape.slack {
                [x[n - 2], x[n - 1]]
            } else {
                [0.0; 2]
            },
        }
    }
}

/// Footsteps up to `j` have landed: shift the later candidates by the deviation of footstep
/// `j`, so the walk goes on from where the feet are (after a push, say) instead of pulling
/// them back to the original path.
fn reanchor(poses: &[f64], candidates: &mut [f64], j: usize) {
    let shift = [
        poses[3 * j] - candidates[3 * j],
        poses[3 * j + 1] - candidates[3 * j + 1],
    ];
    for row in candidates[3 * j..].chunks_exact_mut(3) {
        row[0] += shift[0];
        row[1] += shift[1];
    }
}
