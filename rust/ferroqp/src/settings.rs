//! Solver settings. Names and defaults follow OSQP where the meaning is the same.

use crate::error::{Error, Result};

/// Settings shared by the methods; each method reads the ones that apply to it.
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// Absolute tolerance on the primal and dual residuals.
    pub eps_abs: f64,
    /// Relative tolerance, scaled by the size of the terms in each residual.
    pub eps_rel: f64,
    /// Tolerance of the primal infeasibility certificate.
    pub eps_prim_inf: f64,
    /// Tolerance of the dual infeasibility certificate.
    pub eps_dual_inf: f64,
    /// Iteration cap. NNLS counts active-set changes plus proximal iterations, and reads it
    /// only when it differs from the default (see `nnls_max_changes`).
    pub max_iter: usize,
    /// ADMM step size ρ (initial value when `adaptive_rho`).
    pub rho: f64,
    /// ADMM proximal term σ on x.
    pub sigma: f64,
    /// ADMM over-relaxation α ∈ (0, 2).
    pub alpha: f64,
    pub adaptive_rho: bool,
    /// Iterations between ρ updates; 0 picks it from the cost of a factorization.
    pub adaptive_rho_interval: usize,
    /// ρ is refactored only when it changes by more than this factor.
    pub adaptive_rho_tolerance: f64,
    /// Ruiz equilibration passes (0 disables scaling).
    pub scaling: usize,
    /// Refine the solution on its guessed active set.
    pub polish: bool,
    /// Regularization δ of the polishing KKT system.
    pub delta: f64,
    /// Iterative-refinement steps while polishing.
    pub polish_refine_iter: usize,
    /// ADMM: also polish a solution the iterations brought within the tolerances. Off, such
    /// a solve ends unpolished (polishing stays the early exit tried once the active set has
    /// settled, and still follows a `SolvedInaccurate` end): fewer factorizations per solve,
    /// for warm-started loops that need the tolerance and not machine accuracy.
    pub polish_converged: bool,
    /// Start from the previous solution on repeated solves.
    pub warm_start: bool,
    /// Seconds for setup plus solve; 0 means no limit.
    pub time_limit: f64,
    /// Iterations between termination checks.
    pub check_termination: usize,
    pub verbose: bool,
    /// GPAD: Jacobi-scale the dual (unit diagonal of the dual Hessian).
    pub gpad_precondition: bool,
    /// GPAD: adaptive restart of the acceleration when the dual objective rises.
    pub gpad_restart: bool,
    /// GPAD: how the dual Hessian is applied: 0 auto, 1 formed Hessian, 2 factor `G L⁻ᵀ`,
    /// 3 factor with the bound rows applied by triangular solves.
    pub gpad_form: usize,
    /// NNLS proximal weight ε; 0 chooses it from P and q (see the `nnls` module).
    pub nnls_eps: f64,
    /// NNLS entering tolerance: a constraint `a x ≤ b` enters the active set when violated
    /// by more than `nnls_tol·(1 + |b|)`.
    pub nnls_tol: f64,
    /// NNLS cap on active-set changes plus proximal iterations; 0 (the default) means
    /// `max_iter` if that was changed from its default, else `50·(n + rows)` (at least the
    /// default `max_iter`): an active set can need a few changes per constraint row, far
    /// more than ADMM's 4000 iterations on problems with hundreds of rows.
    pub nnls_max_changes: usize,
}

/// The default `max_iter` (OSQP's).
pub const DEFAULT_MAX_ITER: usize = 4000;

impl Default for Settings {
    fn default() -> Self {
        Self {
            eps_abs: 1e-3,
            eps_rel: 1e-3,
            eps_prim_inf: 1e-4,
            eps_dual_inf: 1e-4,
            max_iter: DEFAULT_MAX_ITER,
            rho: 0.1,
            sigma: 1e-6,
            alpha: 1.6,
            adaptive_rho: true,
            adaptive_rho_interval: 0,
            adaptive_rho_tolerance: 5.0,
            scaling: 10,
            polish: true,
            delta: 1e-6,
            polish_refine_iter: 3,
            polish_converged: true,
            warm_start: true,
            time_limit: 0.0,
            check_termination: 25,
            verbose: false,
            gpad_precondition: true,
            gpad_restart: true,
            gpad_form: 0,
            nnls_eps: 0.0,
            nnls_tol: 1e-12,
            nnls_max_changes: 0,
        }
    }
}

fn positive(name: &'static str, v: f64) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(Error::setting(
            name,
            format!("must be a finite number > 0, got {v}"),
        ))
    }
}

fn nonnegative(name: &'static str, v: f64) -> Result<()> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(Error::setting(
            name,
            format!("must be a finite number >= 0, got {v}"),
        ))
    }
}

impl Settings {
    /// Checks every field's range.
    pub fn validate(&self) -> Result<()> {
        nonnegative("eps_abs", self.eps_abs)?;
        nonnegative("eps_rel", self.eps_rel)?;
        if self.eps_abs == 0.0 && self.eps_rel == 0.0 {
            return Err(Error::setting(
                "eps_abs",
                "eps_abs and eps_rel cannot both be 0",
            ));
        }
        positive("eps_prim_inf", self.eps_prim_inf)?;
        positive("eps_dual_inf", self.eps_dual_inf)?;
        if self.max_iter == 0 {
            return Err(Error::setting("max_iter", "must be at least 1"));
        }
        positive("rho", self.rho)?;
        positive("sigma", self.sigma)?;
        if !(self.alpha > 0.0 && self.alpha < 2.0) {
            return Err(Error::setting(
                "alpha",
                format!("must lie in (0, 2), got {}", self.alpha),
            ));
        }
        if !(self.adaptive_rho_tolerance.is_finite() && self.adaptive_rho_tolerance >= 1.0) {
            return Err(Error::setting(
                "adaptive_rho_tolerance",
                "must be a finite number >= 1",
            ));
        }
        if self.scaling > 100 {
            return Err(Error::setting("scaling", "must be at most 100 passes"));
        }
        positive("delta", self.delta)?;
        nonnegative("time_limit", self.time_limit)?;
        if self.check_termination == 0 {
            return Err(Error::setting("check_termination", "must be at least 1"));
        }
        if self.gpad_form > 3 {
            return Err(Error::setting(
                "gpad_form",
                "must be 0 (auto), 1 (Hessian), 2 (factor) or 3 (factor, triangular bounds)",
            ));
        }
        nonnegative("nnls_eps", self.nnls_eps)?;
        positive("nnls_tol", self.nnls_tol)?;
        Ok(())
    }
}

/// A setting's value, for setting and reading settings by name.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SettingValue {
    Float(f64),
    Int(usize),
    Bool(bool),
}

/// Declares, once, every setting's name and kind for [`Settings::set`] and
/// [`Settings::entries`].
macro_rules! by_name {
    ($($field:ident: $kind:ident),* $(,)?) => {
        impl Settings {
            /// Sets one setting by name (range checks are left to [`Settings::validate`]).
            pub fn set(&mut self, name: &str, value: SettingValue) -> Result<()> {
                match name {
                    $(stringify!($field) => self.$field = by_name!(@get $kind, $field, value),)*
                    _ => {
                        return Err(Error::InvalidSettings {
                            name: "settings",
                            msg: format!("unknown setting `{name}`"),
                        })
                    }
                }
                Ok(())
            }

            /// Every setting with its current value.
            pub fn entries(&self) -> Vec<(&'static str, SettingValue)> {
                vec![$((stringify!($field), SettingValue::$kind(self.$field.into()))),*]
            }
        }
    };
    (@get Float, $field:ident, $v:expr) => {
        match $v {
            SettingValue::Float(x) => x,
            SettingValue::Int(k) => k as f64,
            SettingValue::Bool(_) => return Err(Error::setting(stringify!($field), "expected a number, got a bool")),
        }
    };
    (@get Int, $field:ident, $v:expr) => {
        match $v {
            SettingValue::Int(k) => k,
            SettingValue::Float(x) if x >= 0.0 && x.fract() == 0.0 && x < usize::MAX as f64 => x as usize,
            _ => return Err(Error::setting(stringify!($field), "expected a non-negative integer")),
        }
    };
    (@get Bool, $field:ident, $v:expr) => {
        match $v {
            SettingValue::Bool(b) => b,
            _ => return Err(Error::setting(stringify!($field), "expected a bool")),
        }
    };
}

by_name! {
    eps_abs: Float,
    eps_rel: Float,
    eps_prim_inf: Float,
    eps_dual_inf: Float,
    max_iter: Int,
    rho: Float,
    sigma: Float,
    alpha: Float,
    adaptive_rho: Bool,
    adaptive_rho_interval: Int,
    adaptive_rho_tolerance: Float,
    scaling: Int,
    polish: Bool,
    delta: Float,
    polish_refine_iter: Int,
    polish_converged: Bool,
    warm_start: Bool,
    time_limit: Float,
    check_termination: Int,
    verbose: Bool,
    gpad_precondition: Bool,
    gpad_restart: Bool,
    gpad_form: Int,
    nnls_eps: Float,
    nnls_tol: Float,
    nnls_max_changes: Int,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        Settings::default().validate().unwrap();
    }

    #[test]
    fn set_by_name() {
        let mut s = Settings::default();
        s.set("eps_abs", SettingValue::Float(1e-6)).unwrap();
        s.set("max_iter", SettingValue::Int(10)).unwrap();
        s.set("polish", SettingValue::Bool(false)).unwrap();
        assert_eq!((s.eps_abs, s.max_iter, s.polish), (1e-6, 10, false));
        assert!(s.set("max_iter", SettingValue::Float(2.5)).is_err());
        assert!(s.set("polish", SettingValue::Float(1.0)).is_err());
        let e = s.set("nope", SettingValue::Bool(true)).unwrap_err();
        assert!(e.to_string().contains("nope"));
        assert_eq!(s.entries().len(), 26);
    }

    #[test]
    fn each_range_error_names_the_setting() {
        let cases: Vec<(&str, Settings)> = vec![
            (
                "eps_abs",
                Settings {
                    eps_abs: -1.0,
                    ..Default::default()
                },
            ),
            (
                "eps_abs",
                Settings {
                    eps_abs: 0.0,
                    eps_rel: 0.0,
                    ..Default::default()
                },
            ),
            (
                "eps_rel",
                Settings {
                    eps_rel: f64::NAN,
                    ..Default::default()
                },
            ),
            (
                "eps_prim_inf",
                Settings {
                    eps_prim_inf: 0.0,
                    ..Default::default()
                },
            ),
            (
                "eps_dual_inf",
                Settings {
                    eps_dual_inf: -1.0,
                    ..Default::default()
                },
            ),
            (
                "max_iter",
                Settings {
                    max_iter: 0,
                    ..Default::default()
                },
            ),
            (
                "rho",
                Settings {
                    rho: 0.0,
                    ..Default::default()
                },
            ),
            (
                "sigma",
                Settings {
                    sigma: f64::INFINITY,
                    ..Default::default()
                },
            ),
            (
                "alpha",
                Settings {
                    alpha: 2.0,
                    ..Default::default()
                },
            ),
            (
                "adaptive_rho_tolerance",
                Settings {
                    adaptive_rho_tolerance: 0.5,
                    ..Default::default()
                },
            ),
            (
                "scaling",
                Settings {
                    scaling: 1000,
                    ..Default::default()
                },
            ),
            (
                "delta",
                Settings {
                    delta: 0.0,
                    ..Default::default()
                },
            ),
            (
                "time_limit",
                Settings {
                    time_limit: -1.0,
                    ..Default::default()
                },
            ),
            (
                "check_termination",
                Settings {
                    check_termination: 0,
                    ..Default::default()
                },
            ),
            (
                "nnls_eps",
                Settings {
                    nnls_eps: -1.0,
                    ..Default::default()
                },
            ),
            (
                "nnls_tol",
                Settings {
                    nnls_tol: 0.0,
                    ..Default::default()
                },
            ),
        ];
        for (name, s) in cases {
            match s.validate() {
                Err(Error::InvalidSettings { name: got, .. }) => assert_eq!(got, name),
                other => panic!("{name}: expected an error, got {other:?}"),
            }
        }
    }
}
