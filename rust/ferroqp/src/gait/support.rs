//! ZMP support regions along a footstep plan (the timeline of `ferroqp.gait.footsteps`).
//!
//! Footsteps `f_0, f_1` are the initial stance; step `j ≥ 1` occupies `[T_j, T_{j+1})`:
//! single support on `f_j` for its first `ss_fraction`, then double support moving from
//! `f_j` to `f_{j+1}`. The region at a time is a foot-sized rectangle whose centre is
//! `(1 − s)·centre(f_a) + s·centre(f_b)` and whose heading moves likewise: an affine
//! combination of two footsteps, which is what lets IS-MPC make the footsteps variables.

use std::f64::consts::PI;

/// Fraction of the initial double support during which the region stays between the feet:
/// starting at rest, the stability constraint only admits a ZMP that leaves the middle late
/// enough (its e^{−ηt}-weighted mean must stay near x_u).
pub const INITIAL_HOLD: f64 = 0.4;

/// A plan's timeline and poses as the caller holds them: `starts[j] = T_j` (`starts[0] = 0`)
/// and the poses `[x, y, θ]` row by row.
#[derive(Debug, Clone, Copy)]
pub struct Timeline<'a> {
    pub starts: &'a [f64],
    pub ss_fraction: f64,
    pub poses: &'a [f64],
}

/// The support region at one time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Support {
    pub a: usize,
    pub b: usize,
    /// Weight of `f_b` in the centre and heading.
    pub s: f64,
    pub theta: f64,
    /// Single support: `f_a` alone on the ground (`s = 0`).
    pub single: bool,
}

/// Support rectangle of a foot in its ankle frame.
#[derive(Debug, Clone, Copy)]
pub struct Foot {
    pub length: f64,
    pub width: f64,
    /// Centre of the rectangle ahead of the ankle.
    pub offset: f64,
}

impl Timeline<'_> {
    pub fn len(&self) -> usize {
        self.starts.len()
    }

    pub fn is_empty(&self) -> bool {
        self.starts.is_empty()
    }

    pub fn pose(&self, j: usize) -> [f64; 3] {
        [
            self.poses[3 * j],
            self.poses[3 * j + 1],
            self.poses[3 * j + 2],
        ]
    }

    /// Step `j` with `T_j ≤ t < T_{j+1}` (0 during the initial double support).
    pub fn step_index(&self, t: f64) -> usize {
        self.starts.partition_point(|&s| s <= t).saturating_sub(1)
    }

    /// Duration of step `j` (the last lasts as long as the one before it; 1 for `j = 0`).
    pub fn duration(&self, j: usize) -> f64 {
        let n = self.len();
        if j == 0 || n <= 2 {
            1.0
        } else if j + 1 < n {
            self.starts[j + 1] - self.starts[j]
        } else {
            self.starts[n - 1] - self.starts[n - 2]
        }
    }

    /// Highest index of the footsteps on the ground (fixed) at `t`.
    pub fn landed(&self, t: f64) -> usize {
        let j = self.step_index(t);
        if j == 0 {
            return 1;
        }
        let tau = (t - self.starts[j]) / self.duration(j);
        if tau >= self.ss_fraction || j == self.len() - 1 {
            j + 1
        } else {
            j
        }
    }
}

/// The support region of `plan` at `t` (a plan has at least two footsteps).
pub fn support(plan: &Timeline<'_>, t: f64) -> Support {
    let n = plan.len();
    let j = plan.step_index(t).min(n - 1);
    let tau = (t - plan.starts[j]) / plan.duration(j);
    let ss = plan.ss_fraction;
    let (a, b, s, single) = if j == 0 {
        let ramp = ((t / plan.starts[1] - INITIAL_HOLD) / (1.0 - INITIAL_HOLD)).clamp(0.0, 1.0);
        (0, 1, 0.5 + 0.5 * ramp, false)
    } else if j == n - 1 {
        // After the last footstep: settle between the last two feet.
        (n - 2, n - 1, 1.0 - 0.5 * tau.min(1.0), false)
    } else if tau < ss {
        (j, j + 1, 0.0, true)
    } else {
        (j, j + 1, (tau - ss) / (1.0 - ss), false)
    };
    let (th_a, th_b) = (plan.poses[3 * a + 2], plan.poses[3 * b + 2]);
    let turn = (th_b - th_a + PI).rem_euclid(2.0 * PI) - PI;
    Support {
        a,
        b,
        s,
        theta: th_a + s * turn,
        single,
    }
}
