//! One front for every method, so that callers (the Python binding, the MPC layer) pick a
//! method by name and drive it through the same parametric interface.

use crate::admm::Admm;
use crate::error::{Error, Result};
use crate::gpad::Gpad;
use crate::ipm::Ipm;
use crate::nnls::Nnls;
use crate::{Matrix, Problem, Settings, Solution, Triangle};

/// The parametric interface every method implements. Updates validate their input and keep
/// the problem structure; what each costs (a numeric refactorization, nothing) is the
/// method's business and documented there.
pub trait QpMethod: Send + Sync + CloneMethod {
    fn problem(&self) -> &Problem;
    fn settings(&self) -> &Settings;
    fn solve(&mut self) -> Solution;
    fn update_settings(&mut self, settings: Settings) -> Result<()>;
    fn update_q(&mut self, q: &[f64]) -> Result<()>;
    fn update_bounds(&mut self, l: Option<&[f64]>, u: Option<&[f64]>) -> Result<()>;
    fn update_variable_bounds(&mut self, lb: Option<&[f64]>, ub: Option<&[f64]>) -> Result<()>;
    fn update_p(&mut self, p: Matrix, triangle: Triangle) -> Result<()>;
    fn update_a(&mut self, a: Matrix) -> Result<()>;
    /// New values of A in its stored order ([`Problem::set_a_values`]); methods that can
    /// take them in place do, the others go through [`QpMethod::update_a`] on a copy.
    fn update_a_values(&mut self, values: &[f64]) -> Result<()> {
        let mut a = self.problem().a().clone();
        if a.values().len() != values.len() {
            return Err(Error::problem(
                "A",
                format!("has {} values, expected {}", values.len(), a.values().len()),
            ));
        }
        a.values_mut().copy_from_slice(values);
        self.update_a(a)
    }
    /// Starting point in the user's units; `y` holds the duals of `l ≤ Ax ≤ u`.
    fn warm_start(&mut self, x: Option<&[f64]>, y: Option<&[f64]>) -> Result<()>;
    /// An a-priori bound on the iterations needed for accuracy `eps`, for methods that have
    /// one (GPAD); `None` otherwise.
    fn iteration_bound(&mut self, eps: f64) -> Option<usize> {
        let _ = eps;
        None
    }
}

/// A copy of a set-up method, factorizations and warm-start state included, so that a batch
/// of parameter sets starts each one from the same solver ([`crate::batch`]). Every method
/// that is `Clone` has it.
pub trait CloneMethod {
    fn clone_method(&self) -> Box<dyn QpMethod>;
}

impl<T: QpMethod + Clone + 'static> CloneMethod for T {
    fn clone_method(&self) -> Box<dyn QpMethod> {
        Box::new(self.clone())
    }
}

/// A QP method.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// OSQP-style ADMM: any convex QP, dense or sparse.
    Admm,
    /// Accelerated dual gradient projection: dense, strictly convex (P ≻ 0) QPs, with an
    /// a-priori iteration bound.
    Gpad,
    /// Bemporad's NNLS active set with proximal-point iterations: small and medium dense
    /// problems, solved to machine precision.
    Nnls,
    /// Proximal primal-dual interior point (PIQP-style): any convex QP, dense or sparse;
    /// sparse and large problems, and high accuracy.
    Ipm,
}

impl Method {
    pub const ALL: [Method; 4] = [Method::Admm, Method::Gpad, Method::Nnls, Method::Ipm];

    pub fn as_str(self) -> &'static str {
        match self {
            Method::Admm => "admm",
            Method::Gpad => "gpad",
            Method::Nnls => "nnls",
            Method::Ipm => "ipm",
        }
    }

    fn setup(self, problem: Problem, settings: Settings) -> Result<Box<dyn QpMethod>> {
        Ok(match self {
            Method::Admm => Box::new(Admm::new(problem, settings)?),
            Method::Gpad => Box::new(Gpad::new(problem, settings)?),
            Method::Nnls => Box::new(Nnls::new(problem, settings)?),
            Method::Ipm => Box::new(Ipm::new(problem, settings)?),
        })
    }
}

impl std::str::FromStr for Method {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        Method::ALL
            .into_iter()
            .find(|m| m.as_str() == s)
            .ok_or_else(|| {
                let names: Vec<_> = Method::ALL.iter().map(|m| m.as_str()).collect();
                Error::setting(
                    "method",
                    format!("unknown method {s:?}; expected one of {names:?}"),
                )
            })
    }
}

/// A set-up solver for repeated solves of one problem structure.
pub struct Solver {
    method: Method,
    engine: Box<dyn QpMethod>,
}

impl Solver {
    pub fn new(method: Method, problem: Problem, settings: Settings) -> Result<Self> {
        Ok(Self {
            method,
            engine: method.setup(problem, settings)?,
        })
    }

    pub fn method(&self) -> Method {
        self.method
    }
}

impl Clone for Solver {
    fn clone(&self) -> Self {
        Self {
            method: self.method,
            engine: self.engine.clone_method(),
        }
    }
}

impl std::ops::Deref for Solver {
    type Target = dyn QpMethod;
    fn deref(&self) -> &Self::Target {
        self.engine.as_ref()
    }
}

impl std::ops::DerefMut for Solver {
    fn deref_mut(&mut self) -> &mut Self::Target {
        self.engine.as_mut()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn method_names_round_trip() {
        for m in Method::ALL {
            assert_eq!(m.as_str().parse::<Method>().unwrap(), m);
        }
        let e = "simplex".parse::<Method>().unwrap_err();
        assert!(matches!(e, Error::InvalidSettings { name: "method", .. }));
    }
}
