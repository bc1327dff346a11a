//! Bindings for the gait core (`ferroqp.gait`): IS-MPC's per-tick QP and the support
//! regions, conversion and forwarding only. The plan's arrays are read, and its footsteps
//! written, in place.

use ferroqp::gait::{self, Foot, IsMpc, Limits, Options, PlanMut, TickInput, Timeline};
use ferroqp::Settings;
use numpy::ndarray::Array2;
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2, PyReadwriteArray2,
    PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{self, problem_err};
use crate::{guarded, raise_interrupt, to_py};

/// A float64 array argument of the given shape (`None`: any length), read in place.
fn array2<'py>(
    arg: &str,
    obj: &Bound<'py, PyAny>,
    rows: Option<usize>,
    cols: usize,
) -> PyResult<PyReadonlyArray2<'py, f64>> {
    let arr: PyReadonlyArray2<f64> = obj.extract().map_err(|_| {
        problem_err(
            arg,
            format!("must be a 2-D float64 array with {cols} columns"),
        )
    })?;
    let shape = arr.shape();
    if shape[1] != cols || rows.is_some_and(|r| r != shape[0]) {
        let want = rows.map_or("n".to_string(), |r| r.to_string());
        return Err(problem_err(
            arg,
            format!("must have shape ({want}, {cols}), got {shape:?}"),
        ));
    }
    if !arr.is_c_contiguous() {
        return Err(problem_err(arg, "must be C-contiguous"));
    }
    Ok(arr)
}

/// [`array2`] for an optional argument (`None` or Python's None: absent).
fn opt_array2<'py>(
    arg: &str,
    obj: Option<&Bound<'py, PyAny>>,
    rows: Option<usize>,
    cols: usize,
) -> PyResult<Option<PyReadonlyArray2<'py, f64>>> {
    obj.filter(|o| !o.is_none())
        .map(|o| array2(arg, o, rows, cols))
        .transpose()
}

fn slice<'a>(arg: &str, arr: &'a PyReadonlyArray2<'_, f64>) -> PyResult<&'a [f64]> {
    arr.as_slice()
        .map_err(|_| problem_err(arg, "must be C-contiguous"))
}

/// The entries of an optional array argument, checked finite (empty when absent).
fn finite_entries<'a>(
    arg: &str,
    arr: &'a Option<PyReadonlyArray2<'_, f64>>,
) -> PyResult<&'a [f64]> {
    let Some(arr) = arr else {
        return Ok(&[]);
    };
    let v = slice(arg, arr)?;
    finite(arg, v)?;
    Ok(v)
}

fn finite(arg: &str, v: &[f64]) -> PyResult<()> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(problem_err(arg, "must be finite"))
    }
}

/// A state `[[c, ċ, z]_x, [c, ċ, z]_y]`.
fn state(arg: &str, obj: &Bound<'_, PyAny>) -> PyResult<[[f64; 3]; 2]> {
    let arr = array2(arg, obj, Some(2), 3)?;
    let v = arr.as_array();
    let s = [0, 1].map(|r| [0, 1, 2].map(|c| v[[r, c]]));
    finite(arg, s.as_flattened())?;
    Ok(s)
}

fn pair(arg: &str, obj: Option<&Bound<'_, PyAny>>) -> PyResult<Option<[f64; 2]>> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok(None);
    };
    let v: PyReadonlyArray1<f64> = obj
        .extract()
        .map_err(|_| problem_err(arg, "must be 2 finite float64 numbers"))?;
    let v = v.as_array();
    if v.len() != 2 || !v.iter().all(|x| x.is_finite()) {
        return Err(problem_err(arg, "must be 2 finite numbers"));
    }
    Ok(Some([v[0], v[1]]))
}

fn plan_arrays<'py>(
    poses: &Bound<'py, PyAny>,
    starts: &Bound<'py, PyAny>,
) -> PyResult<(PyReadonlyArray2<'py, f64>, PyReadonlyArray1<'py, f64>)> {
    let starts: PyReadonlyArray1<f64> = starts
        .extract()
        .map_err(|_| problem_err("plan", "starts must be a 1-D float64 array"))?;
    let poses = array2("plan", poses, Some(starts.len()), 3)?;
    Ok((poses, starts))
}

/// IS-MPC's per-tick core behind `ferroqp.gait.ISMPC`.
#[pyclass(module = "ferroqp._core")]
pub(crate) struct CoreIsMpc {
    inner: IsMpc,
    ss_fraction: f64,
}

impl CoreIsMpc {
    fn timeline<'a>(&self, poses: &'a [f64], starts: &'a [f64]) -> Timeline<'a> {
        Timeline {
            starts,
            ss_fraction: self.ss_fraction,
            poses,
        }
    }
}

#[pymethods]
impl CoreIsMpc {
    #[new]
    #[pyo3(signature = (
        poses, starts, ss_fraction, left, eta, delta, horizon, preview, tail, auto_footsteps,
        beta, foot, margin, limits, zmp_weight, stability_slack, goal_weight, goal_samples,
        half_planes, method, settings=None
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        poses: &Bound<'_, PyAny>,
        starts: &Bound<'_, PyAny>,
        ss_fraction: f64,
        left: Vec<bool>,
        eta: f64,
        delta: f64,
        horizon: usize,
        preview: usize,
        tail: &str,
        auto_footsteps: bool,
        beta: f64,
        foot: (f64, f64, f64),
        margin: (f64, f64),
        limits: ((f64, f64), (f64, f64)),
        zmp_weight: f64,
        stability_slack: Option<f64>,
        goal_weight: f64,
        goal_samples: usize,
        half_planes: usize,
        method: &Bound<'_, PyAny>,
        settings: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let (poses, starts) = plan_arrays(poses, starts)?;
        let method = convert::method("method", method)?;
        let mut s = Settings::default();
        convert::apply_settings(&mut s, Some(method), settings)?;
        let opt = Options {
            eta,
            delta,
            horizon,
            preview,
            tail: tail.parse().map_err(to_py)?,
            auto_footsteps,
            beta,
            foot: Foot {
                length: foot.0,
                width: foot.1,
                offset: foot.2,
            },
            margin: [margin.0, margin.1],
            limits: Limits {
                length: limits.0,
                width: limits.1,
            },
            zmp_weight,
            stability_slack,
            goal_weight,
            goal_samples,
            half_planes,
            left,
        };
        let (poses, starts) = (slice("plan", &poses)?, starts.as_slice()?);
        let plan = Timeline {
            starts,
            ss_fraction,
            poses,
        };
        let inner = py
            .detach(|| guarded(|| IsMpc::new(gait::build(&plan, &opt)?, method, s)))?
            .map_err(to_py)?;
        Ok(Self { inner, ss_fraction })
    }

    /// `(C, M, K, H, n, rows, stab, kin, goal, obst)`.
    #[getter]
    fn layout(
        &self,
    ) -> (
        usize,
        usize,
        usize,
        usize,
        usize,
        usize,
        usize,
        usize,
        usize,
        usize,
    ) {
        let (s, l) = (self.inner.config().shape, self.inner.config().layout);
        (
            s.c, s.m, s.k, s.h, l.n, l.rows, l.stab, l.kin, l.goal, l.obst,
        )
    }

    #[getter]
    fn stab_row<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.inner.config().stab_row.clone().into_pyarray(py)
    }

    #[getter]
    fn method(&self) -> &'static str {
        self.inner.solver().method().as_str()
    }

    /// The walk-to rows `(coef (K × C), state (K × 3), lambda (K), samples (K))`.
    #[allow(clippy::type_complexity)]
    fn goal_rows<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<(
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<usize>>,
    )> {
        let cfg = self.inner.config();
        let (k, c) = (cfg.shape.k, cfg.shape.c);
        Ok((
            matrix(py, cfg.goal_coef.clone(), k, c)?,
            matrix(py, cfg.goal_state.clone(), k, 3)?,
            cfg.goal_lambda.clone().into_pyarray(py),
            cfg.goal_samples.clone().into_pyarray(py),
        ))
    }

    /// The cost matrix and the last tick's constraint matrix as CSC arrays
    /// `(indptr, indices, data)`, and its `q, l, u`.
    #[allow(clippy::type_complexity)]
    fn qp<'py>(
        &self,
        py: Python<'py>,
    ) -> (
        (
            Bound<'py, PyArray1<usize>>,
            Bound<'py, PyArray1<usize>>,
            Bound<'py, PyArray1<f64>>,
        ),
        (
            Bound<'py, PyArray1<usize>>,
            Bound<'py, PyArray1<usize>>,
            Bound<'py, PyArray1<f64>>,
        ),
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<f64>>,
    ) {
        let csc = |m: &ferroqp::CscMatrix| {
            (
                m.colptr().to_vec().into_pyarray(py),
                m.rowind().to_vec().into_pyarray(py),
                m.values().to_vec().into_pyarray(py),
            )
        };
        let (q, l, u, a) = self.inner.qp();
        let p = match self.inner.solver().problem().p() {
            ferroqp::Matrix::Sparse(p) => p.clone(),
            ferroqp::Matrix::Dense(d) => ferroqp::CscMatrix::from_dense_all(d, false),
        };
        (
            csc(&p),
            csc(a),
            q.to_vec().into_pyarray(py),
            l.to_vec().into_pyarray(py),
            u.to_vec().into_pyarray(py),
        )
    }

    /// Highest index of the footsteps on the ground at `t`.
    fn landed(
        &self,
        t: f64,
        poses: &Bound<'_, PyAny>,
        starts: &Bound<'_, PyAny>,
    ) -> PyResult<usize> {
        let (poses, starts) = plan_arrays(poses, starts)?;
        Ok(self
            .timeline(slice("plan", &poses)?, starts.as_slice()?)
            .landed(t))
    }

    /// Right-hand side of the stability constraint at `t` from `state`, per axis.
    fn stability_rhs(
        &mut self,
        t: f64,
        state: &Bound<'_, PyAny>,
        poses: &Bound<'_, PyAny>,
        starts: &Bound<'_, PyAny>,
    ) -> PyResult<(f64, f64)> {
        let x0 = self::state("state", state)?;
        let (poses, starts) = plan_arrays(poses, starts)?;
        let plan = self.timeline(slice("plan", &poses)?, starts.as_slice()?);
        let b = self.inner.stability_rhs(&plan, t, &x0);
        Ok((b[0], b[1]))
    }

    /// One tick: `(zmp_velocity, next_state, com_acc, zmp_plan, solve_us, update_us,
    /// status, stability_violation, iterations)`; the decided footsteps are written into
    /// `poses`, the candidates re-anchored in `candidates`.
    #[pyo3(signature = (t, state, poses, starts, candidates, offset=None, goal=None, half_planes=None, disturbance=None))]
    #[allow(clippy::too_many_arguments)]
    fn tick<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        state: &Bound<'py, PyAny>,
        poses: &Bound<'py, PyAny>,
        starts: &Bound<'py, PyAny>,
        candidates: &Bound<'py, PyAny>,
        offset: Option<&Bound<'py, PyAny>>,
        goal: Option<&Bound<'py, PyAny>>,
        half_planes: Option<&Bound<'py, PyAny>>,
        disturbance: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let x0 = self::state("state", state)?;
        let offset = pair("footstep_offset", offset)?.unwrap_or_default();
        let cfg = self.inner.config();
        let (c, k) = (cfg.shape.c, cfg.shape.k);
        let goal = match pair("goal", goal)? {
            Some(g) => g,
            None if k > 0 => {
                return Err(problem_err(
                    "goal",
                    "is required: this ISMPC has a goal_weight",
                ))
            }
            None => [0.0; 2],
        };
        let planes = opt_array2("half_planes", half_planes, None, 3)?;
        let planes: Vec<[f64; 3]> = finite_entries("half_planes", &planes)?
            .chunks_exact(3)
            .map(|c| [c[0], c[1], c[2]])
            .collect();
        let dist = opt_array2("zmp_disturbance", disturbance, Some(c), 2)?;
        let dist = finite_entries("zmp_disturbance", &dist)?;
        let starts: PyReadonlyArray1<f64> = starts
            .extract()
            .map_err(|_| problem_err("plan", "starts must be a 1-D float64 array"))?;
        let n = starts.len();
        let mut poses = writable("plan", poses, n)?;
        let mut candidates = writable("candidates", candidates, n)?;
        let plan = PlanMut {
            starts: starts.as_slice()?,
            ss_fraction: self.ss_fraction,
            poses: poses.as_slice_mut()?,
            candidates: candidates.as_slice_mut()?,
        };
        let input = TickInput {
            t,
            state: x0,
            offset,
            goal,
            half_planes: &planes,
            disturbance: dist,
        };
        let inner = &mut self.inner;
        let out = py
            .detach(|| guarded(|| inner.tick(plan, &input)))?
            .map_err(to_py)?;
        raise_interrupt(out.status)?;
        let x = self.inner.answer();
        let zmp: Vec<f64> = (0..c).flat_map(|i| [x[i], x[c + i]]).collect();
        (
            out.zmp_velocity.to_vec().into_pyarray(py),
            matrix(py, out.next_state.as_flattened().to_vec(), 2, 3)?,
            out.com_acc.to_vec().into_pyarray(py),
            matrix(py, zmp, c, 2)?,
            out.solve_us,
            out.update_us,
            out.status.as_str(),
            out.stability_violation.to_vec().into_pyarray(py),
            out.iterations,
        )
            .into_pyobject(py)
            .map(|t| t.into_any())
    }

    /// See `ISMPC.reachable_fraction`.
    #[pyo3(signature = (t, base, target, shrink, poses, starts, disturbance=None))]
    #[allow(clippy::too_many_arguments)]
    fn reachable_fraction(
        &mut self,
        t: f64,
        base: &Bound<'_, PyAny>,
        target: &Bound<'_, PyAny>,
        shrink: f64,
        poses: &Bound<'_, PyAny>,
        starts: &Bound<'_, PyAny>,
        disturbance: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<f64> {
        let (base, target) = (state("base", base)?, state("target", target)?);
        let c = self.inner.config().shape.c;
        let dist = opt_array2("zmp_disturbance", disturbance, Some(c), 2)?;
        let dist = finite_entries("zmp_disturbance", &dist)?;
        let (poses, starts) = plan_arrays(poses, starts)?;
        let plan = self.timeline(slice("plan", &poses)?, starts.as_slice()?);
        self.inner
            .reachable_fraction(&plan, t, &base, &target, shrink, dist)
            .map_err(to_py)
    }

    /// See `ISMPC.com_prediction`.
    fn com_prediction<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        state: &Bound<'py, PyAny>,
        zmp: &Bound<'py, PyAny>,
        poses: &Bound<'py, PyAny>,
        starts: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let x0 = self::state("state", state)?;
        let c = self.inner.config().shape.c;
        let zmp = array2("zmp", zmp, Some(c), 2)?;
        let (poses, starts) = plan_arrays(poses, starts)?;
        let plan = self.timeline(slice("plan", &poses)?, starts.as_slice()?);
        let com = self
            .inner
            .com_prediction(&plan, t, &x0, slice("zmp", &zmp)?)
            .map_err(to_py)?;
        matrix(py, com, c, 2)
    }
}

fn writable<'py>(
    arg: &str,
    obj: &Bound<'py, PyAny>,
    rows: usize,
) -> PyResult<PyReadwriteArray2<'py, f64>> {
    let arr: PyReadwriteArray2<f64> = obj.extract().map_err(|_| {
        problem_err(
            arg,
            "must be a writable 2-D float64 array of footstep poses",
        )
    })?;
    if arr.shape() != [rows, 3] || !arr.is_c_contiguous() {
        return Err(problem_err(
            arg,
            format!(
                "must be C-contiguous of shape ({rows}, 3), got {:?}",
                arr.shape()
            ),
        ));
    }
    Ok(arr)
}

fn matrix(py: Python<'_>, v: Vec<f64>, r: usize, c: usize) -> PyResult<Bound<'_, PyArray2<f64>>> {
    Array2::from_shape_vec((r, c), v)
        .map(|a| a.into_pyarray(py))
        .map_err(|e| {
            pyo3::exceptions::PyRuntimeError::new_err(format!("ferroqp internal error: {e}"))
        })
}

/// The support regions of a plan at `times`: `(a, b, s, theta, single)` per time.
#[pyfunction]
#[allow(clippy::type_complexity)]
pub(crate) fn support_phase<'py>(
    py: Python<'py>,
    poses: &Bound<'py, PyAny>,
    starts: &Bound<'py, PyAny>,
    ss_fraction: f64,
    times: PyReadonlyArray1<'py, f64>,
) -> PyResult<(
    Bound<'py, PyArray1<i64>>,
    Bound<'py, PyArray1<i64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<bool>>,
)> {
    let (poses, starts) = plan_arrays(poses, starts)?;
    let plan = Timeline {
        starts: starts.as_slice()?,
        ss_fraction,
        poses: slice("plan", &poses)?,
    };
    if plan.len() < 2 {
        return Err(problem_err("plan", "needs at least two footsteps"));
    }
    let phases: Vec<_> = times
        .as_array()
        .iter()
        .map(|&t| gait::support(&plan, t))
        .collect();
    Ok((
        phases
            .iter()
            .map(|p| p.a as i64)
            .collect::<Vec<_>>()
            .into_pyarray(py),
        phases
            .iter()
            .map(|p| p.b as i64)
            .collect::<Vec<_>>()
            .into_pyarray(py),
        phases
            .iter()
            .map(|p| p.s)
            .collect::<Vec<_>>()
            .into_pyarray(py),
        phases
            .iter()
            .map(|p| p.theta)
            .collect::<Vec<_>>()
            .into_pyarray(py),
        phases
            .iter()
            .map(|p| p.single)
            .collect::<Vec<_>>()
            .into_pyarray(py),
    ))
}

/// `(A, B)` of the LIP `[c, ċ, z]` with `ż` held over `delta`.
#[pyfunction]
#[allow(clippy::type_complexity)]
pub(crate) fn zmp_velocity_model(
    py: Python<'_>,
    eta: f64,
    delta: f64,
) -> PyResult<(Bound<'_, PyArray2<f64>>, Bound<'_, PyArray1<f64>>)> {
    let (a, b) = ferroqp::gait::ismpc::zmp_velocity_model(eta, delta);
    Ok((
        matrix(py, a.as_flattened().to_vec(), 3, 3)?,
        b.to_vec().into_pyarray(py),
    ))
}
