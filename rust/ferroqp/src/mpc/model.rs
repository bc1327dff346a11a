//! The prediction model: one stage (LTI) or one per step of the horizon (LTV).

use crate::error::{Error, Result};

/// Dimensions of a prediction model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Dims {
    /// States.
    pub nx: usize,
    /// Manipulated inputs.
    pub nu: usize,
    /// Outputs.
    pub ny: usize,
    /// Measured disturbances (0 for none).
    pub nv: usize,
}

/// `x_{k+1} = A_k x_k + B_k u_k + E_k v_k` and `y_{k+1} = C_k x_{k+1} + D_k u_{k+1}`, with
/// matrices stored row-major and stacked over the stages.
///
/// Stage `k` (0-based) holds the transition from `x_k` and the output map of the state it
/// produces, `x_{k+1}`, so an LTV model linearized along a trajectory keeps each Jacobian
/// with the point it was taken at. The input after the horizon is the last one held
/// (`u_N = u_{N−1}`), which is what `D` sees at the last step. An LTI model has one stage.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    dims: Dims,
    stages: usize,
    a: Vec<f64>,
    b: Vec<f64>,
    c: Vec<f64>,
    d: Vec<f64>,
    e: Vec<f64>,
}

fn check(arg: &'static str, v: &[f64], stages: usize, r: usize, c: usize) -> Result<()> {
    if v.len() != stages * r * c {
        return Err(Error::problem(
            arg,
            format!(
                "has {} values, expected {stages} stage(s) of {r}×{c}",
                v.len()
            ),
        ));
    }
    match v.iter().position(|x| !x.is_finite()) {
        Some(k) => Err(Error::problem(
            arg,
            format!("entry {k} is not finite ({})", v[k]),
        )),
        None => Ok(()),
    }
}

impl Model {
    /// Validates shapes and finiteness. `d` and `e` may be empty for zero matrices.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        dims: Dims,
        stages: usize,
        a: Vec<f64>,
        b: Vec<f64>,
        c: Vec<f64>,
        d: Vec<f64>,
        e: Vec<f64>,
    ) -> Result<Self> {
        let Dims { nx, nu, ny, nv } = dims;
        if stages == 0 {
            return Err(Error::problem("A", "needs at least one stage"));
        }
        if nx == 0 || nu == 0 || ny == 0 {
            return Err(Error::problem(
                "A",
                format!("needs nx, nu, ny ≥ 1, got {nx}, {nu}, {ny}"),
            ));
        }
        let d = if d.is_empty() {
            vec![0.0; stages * ny * nu]
        } else {
            d
        };
        let e = if e.is_empty() {
            vec![0.0; stages * nx * nv]
        } else {
            e
        };
        check("A", &a, stages, nx, nx)?;
        check("B", &b, stages, nx, nu)?;
        check("C", &c, stages, ny, nx)?;
        check("D", &d, stages, ny, nu)?;
        check("E", &e, stages, nx, nv)?;
        Ok(Self {
            dims,
            stages,
            a,
            b,
            c,
            d,
            e,
        })
    }

    pub fn dims(&self) -> Dims {
        self.dims
    }

    /// 1 for an LTI model, the horizon for an LTV one.
    pub fn stages(&self) -> usize {
        self.stages
    }

    fn stage(&self, k: usize) -> usize {
        if self.stages == 1 {
            0
        } else {
            k
        }
    }

    /// Stage `k`'s block of a stacked matrix with `rows × cols` blocks.
    fn block<'a>(&self, stacked: &'a [f64], rows: usize, cols: usize, k: usize) -> &'a [f64] {
        let s = rows * cols;
        &stacked[self.stage(k) * s..][..s]
    }
    pub(super) fn a(&self, k: usize) -> &[f64] {
        self.block(&self.a, self.dims.nx, self.dims.nx, k)
    }
    pub(super) fn b(&self, k: usize) -> &[f64] {
        self.block(&self.b, self.dims.nx, self.dims.nu, k)
    }
    pub(super) fn c(&self, k: usize) -> &[f64] {
        self.block(&self.c, self.dims.ny, self.dims.nx, k)
    }
    pub(super) fn d(&self, k: usize) -> &[f64] {
        self.block(&self.d, self.dims.ny, self.dims.nu, k)
    }
    pub(super) fn e(&self, k: usize) -> &[f64] {
        self.block(&self.e, self.dims.nx, self.dims.nv, k)
    }
}
