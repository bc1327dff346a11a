//! The gait layer's per-tick work in compiled code: the support regions along a footstep
//! plan ([`support`]) and the IS-MPC QP, assembled in place and solved every control tick
//! ([`ismpc`]). The plan, the options and the metrics stay with the caller (the Python
//! package's `ferroqp.gait`), which owns the footstep arrays this module reads and writes.

pub mod ismpc;
pub mod structure;
pub mod support;
#[cfg(test)]
mod tests;

pub use ismpc::{IsMpc, IsMpcConfig, Layout, Limits, PlanMut, Shape, Tail, Tick, TickInput};
pub use structure::{build, com_rows, Options, Structure};
pub use support::{support, Foot, Support, Timeline};
