//! Python bindings for the ferroqp core: conversion and forwarding only. Arrays are read in
//! place (no intermediate copies for contiguous float64 input), the GIL is released while
//! solving, Ctrl-C reaches running solves through the core's interrupt hook, and a panic in
//! the core becomes a Python `RuntimeError`, never an abort.

use ferroqp::{Error, Status};
use pyo3::exceptions::{PyKeyboardInterrupt, PyMemoryError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::Mutex;

mod batch;
mod convert;
mod core_solver;
mod explicit;
mod gait;
mod mpc;
mod result;
mod solve;

#[global_allocator]
static ALLOC: mimalloc::MiMalloc = mimalloc::MiMalloc;

pyo3::create_exception!(
    _core,
    InvalidProblemError,
    PyValueError,
    "A problem argument is malformed; the message names it."
);
pyo3::create_exception!(
    _core,
    InvalidSettingsError,
    PyValueError,
    "A setting is unknown or out of range; the message names it."
);

/// The exception a signal handler raised while a solve ran without the GIL, to be raised
/// once the solve has stopped.
static PENDING: Mutex<Option<PyErr>> = Mutex::new(None);

/// The core's interrupt hook: runs Python's pending signal handlers (briefly taking the GIL)
/// and keeps what they raise (KeyboardInterrupt for Ctrl-C).
fn signals_pending() -> bool {
    Python::attach(|py| match py.check_signals() {
        Ok(()) => false,
        Err(e) => {
            *PENDING.lock().unwrap_or_else(|p| p.into_inner()) = Some(e);
            true
        }
    })
}

/// The exception for an interrupted solve: what the signal handler raised.
fn interrupted() -> PyErr {
    PENDING
        .lock()
        .unwrap_or_else(|p| p.into_inner())
        .take()
        .unwrap_or_else(|| PyKeyboardInterrupt::new_err("interrupted"))
}

pub(crate) fn to_py(e: Error) -> PyErr {
    match e {
        Error::InvalidProblem { .. } => InvalidProblemError::new_err(e.to_string()),
        Error::InvalidSettings { .. } => InvalidSettingsError::new_err(e.to_string()),
        Error::OutOfMemory { .. } => PyMemoryError::new_err(e.to_string()),
        Error::Interrupted => interrupted(),
    }
}

/// An interrupted solve as the exception it stands for; any other status passes.
pub(crate) fn raise_interrupt(status: Status) -> PyResult<()> {
    if status == Status::Interrupted {
        Err(interrupted())
    } else {
        Ok(())
    }
}

/// Runs core code, turning a panic into a `RuntimeError`.
pub(crate) fn guarded<T>(f: impl FnOnce() -> T) -> PyResult<T> {
    catch_unwind(AssertUnwindSafe(f)).map_err(|p| {
        let msg = p
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| p.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".into());
        PyRuntimeError::new_err(format!("ferroqp internal error (please report): {msg}"))
    })
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    ferroqp::watch::set_interrupt_hook(signals_pending);
    let py = m.py();
    m.add("InvalidProblemError", py.get_type::<InvalidProblemError>())?;
    m.add(
        "InvalidSettingsError",
        py.get_type::<InvalidSettingsError>(),
    )?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("METHODS", ferroqp::Method::ALL.map(|x| x.as_str()).to_vec())?;
    m.add_class::<core_solver::CoreSolver>()?;
    m.add_class::<mpc::CondensedMpc>()?;
    m.add_class::<gait::CoreIsMpc>()?;
    m.add_function(wrap_pyfunction!(gait::support_phase, m)?)?;
    m.add_function(wrap_pyfunction!(gait::zmp_velocity_model, m)?)?;
    m.add_function(wrap_pyfunction!(mpc::dare, m)?)?;
    m.add_function(wrap_pyfunction!(solve::default_settings, m)?)?;
    m.add_function(wrap_pyfunction!(solve::solve_qp, m)?)?;
    m.add_function(wrap_pyfunction!(solve::solve_qpsolvers, m)?)?;
    m.add_function(wrap_pyfunction!(solve::qpsolvers_residuals, m)?)?;
    m.add_function(wrap_pyfunction!(solve::auto_plan, m)?)?;
    m.add_function(wrap_pyfunction!(batch::solve_many, m)?)?;
    m.add_function(wrap_pyfunction!(batch::solve_params, m)?)?;
    m.add_class::<explicit::ParametricQp>()?;
    m.add_class::<explicit::MpqpPartition>()?;
    m.add_class::<explicit::ExplicitLaw>()?;
    m.add_class::<explicit::CertificateResult>()?;
    m.add_function(wrap_pyfunction!(explicit::polyhedron_is_empty, m)?)?;
    m.add_function(wrap_pyfunction!(explicit::polyhedron_chebyshev, m)?)?;
    m.add_function(wrap_pyfunction!(explicit::polyhedron_irredundant, m)?)?;
    m.add_function(wrap_pyfunction!(explicit::polyhedron_maximize, m)?)?;
    Ok(())
}
