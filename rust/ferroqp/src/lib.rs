//! ferroqp: convex quadratic programming in pure Rust on faer.
//!
//! Problems take the canonical form
//! `minimize ½xᵀPx + qᵀx  subject to  l ≤ Ax ≤ u,  lb ≤ x ≤ ub`
//! and are solved by one of the methods in their own modules (`admm`, `gpad`, `nnls`, `ipm`);
//! `batch` solves many at once on a thread pool.
//! Invalid input is an [`Error`]; what a solve ends with is a [`Status`].

// Index loops over several parallel arrays read clearer than zipped iterators in numerical
// kernels.
#![allow(clippy::needless_range_loop)]

pub mod admm;
pub mod auto;
pub mod batch;
mod constraints;
mod error;
pub mod explicit;
pub mod gait;
pub mod gpad;
pub mod ipm;
pub mod linalg;
pub mod matrix;
mod memory;
pub mod mpc;
pub mod nnls;
mod polish;
mod problem;
mod qpsolvers;
mod scaling;
mod settings;
mod solution;
mod solver;
mod status;
mod termination;
#[cfg(test)]
mod test_util;
pub mod watch;

pub use auto::AutoSolution;
pub use error::{Error, Result};
pub use matrix::{CscMatrix, DenseMatrix, Matrix};
pub use problem::{Problem, Triangle};
pub use qpsolvers::QpsolversForm;
pub use settings::{
    AdmmSettings, GpadForm, GpadSettings, IpmSettings, NnlsSettings, SettingValue, Settings,
};
pub use solution::{Certificate, MethodInfo, PolishStatus, Solution};
pub use solver::{CloneMethod, Method, QpMethod, Solver};
pub use status::Status;
