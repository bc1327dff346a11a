//! Time limits and interrupts. The long loops of every method (iterations, factorizations
//! column by column, the forming of least-distance data) poll a [`Watch`], which reads the
//! clock on each poll and, every [`INTERRUPT_POLL`] of work, the interrupt hook the front end
//! registered ([`set_interrupt_hook`]; the Python binding's hook reads Python's signal state,
//! so Ctrl-C stops a solve), or inside a batch the batch's stop flag.

use std::cell::Cell;
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// How often a running solve asks the interrupt hook.
pub const INTERRUPT_POLL: Duration = Duration::from_millis(20);

/// Work between two polls of a blocked dense computation: about 10 ms on one core.
const BLOCK_FLOPS: usize = 40_000_000;
/// The fewest columns a blocked computation takes at a time (fewer run far below peak speed).
const MIN_BLOCK_COLUMNS: usize = 8;
/// Values a long copy moves between two polls (8 MB: about 1 ms).
pub(crate) const COPY_PER_POLL: usize = 1 << 20;

static HOOK: OnceLock<fn() -> bool> = OnceLock::new();

/// Columns per block for a dense computation over `total` columns of `flops_per_column`
/// each, polled between blocks.
pub(crate) fn block_columns(flops_per_column: usize, total: usize) -> usize {
    (BLOCK_FLOPS / flops_per_column.max(1))
        .max(MIN_BLOCK_COLUMNS)
        .min(total.max(1))
}

/// Registers the function that says whether the caller wants running solves to stop (once per
/// process; later calls are ignored). It runs on the solving thread.
pub fn set_interrupt_hook(hook: fn() -> bool) {
    let _ = HOOK.set(hook);
}

/// Why a watched loop must stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Alarm {
    TimeLimit,
    Interrupted,
}

/// The deadline of one solve (or none) and the next time to ask the interrupt hook.
#[derive(Debug)]
pub struct Watch {
    start: Instant,
    deadline: Option<Instant>,
    next_hook: Cell<Instant>,
}

impl Watch {
    /// A watch for `time_limit` seconds from now (0: no limit; validated by the settings).
    pub fn new(time_limit: f64) -> Self {
        let now = Instant::now();
        Self {
            start: now,
            deadline: (time_limit > 0.0).then(|| now + Duration::from_secs_f64(time_limit)),
            next_hook: Cell::new(now + INTERRUPT_POLL),
        }
    }

    /// A watch with no time limit: interrupts only (setup).
    pub fn untimed() -> Self {
        Self::new(0.0)
    }

    /// Whether the loop must stop now.
    pub fn alarm(&self) -> Option<Alarm> {
        self.alarm_ahead(Duration::ZERO)
    }

    /// [`Watch::alarm`] as a `Result`, for polls inside computations that return early with `?`.
    pub fn check(&self) -> Result<(), Alarm> {
        self.alarm().map_or(Ok(()), Err)
    }

    /// [`Watch::alarm`] for a loop of `done` iterations of about equal cost: it also rings
    /// when one more iteration and the closing work, about `closing` iterations (a
    /// termination check and the grading of the point), would end past the deadline, so
    /// that a solve whose iterations are long (a dense product at n = 3000 takes 15 ms) still
    /// ends within its limit.
    pub fn alarm_paced(&self, done: usize, closing: u32) -> Option<Alarm> {
        let per_iteration = self.start.elapsed() / u32::try_from(done.max(1)).unwrap_or(u32::MAX);
        self.alarm_ahead((1 + closing) * per_iteration)
    }

    fn alarm_ahead(&self, ahead: Duration) -> Option<Alarm> {
        let now = Instant::now();
        if self.deadline.is_some_and(|d| now + ahead >= d) {
            return Some(Alarm::TimeLimit);
        }
        if now >= self.next_hook.get() {
            self.next_hook.set(now + INTERRUPT_POLL);
            if interrupt_requested() {
                return Some(Alarm::Interrupted);
            }
        }
        None
    }
}

/// Whether the caller wants running solves to stop: inside a batch, its stop flag (the
/// thread that runs the batch polls the hook, see [`crate::batch`]); elsewhere the hook.
fn interrupt_requested() -> bool {
    crate::batch::stop_requested().unwrap_or_else(|| HOOK.get().is_some_and(|hook| hook()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_deadline_rings() {
        let w = Watch::new(1e-3);
        std::thread::sleep(Duration::from_millis(2));
        assert_eq!(w.alarm(), Some(Alarm::TimeLimit));
        assert_eq!(Watch::untimed().alarm(), None);
    }
}
