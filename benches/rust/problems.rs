//! Problem families for the criterion benches, built deterministically in Rust (a small
//! xorshift generator keeps them independent of any crate's random streams). Shared by the
//! bench targets; each uses only its part.

use ferroqp::mpc::{Condensed, Design, Dims, Model, Params};
use ferroqp::{CscMatrix, DenseMatrix, Matrix, Problem, Triangle};

pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    /// Uniform in [-1, 1).
    pub fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

/// Random strictly convex dense QP with 2n inequality rows and box bounds, feasible by
/// construction around a random point.
pub fn random_dense(n: usize, seed: u64) -> Problem {
    let mut r = Rng::new(seed);
    let m: Vec<f64> = (0..n * n).map(|_| r.next()).collect();
    let mut p = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..n {
            p[i * n + j] = (0..n).map(|k| m[i * n + k] * m[j * n + k]).sum::<f64>()
                + if i == j { 1e-2 } else { 0.0 };
        }
    }
    let q: Vec<f64> = (0..n).map(|_| r.next()).collect();
    let x0: Vec<f64> = (0..n).map(|_| r.next()).collect();
    let rows = 2 * n;
    let g: Vec<f64> = (0..rows * n).map(|_| r.next()).collect();
    let u: Vec<f64> = (0..rows)
        .map(|i| (0..n).map(|j| g[i * n + j] * x0[j]).sum::<f64>() + 0.5 * (r.next() + 1.0))
        .collect();
    let lb: Vec<f64> = x0.iter().map(|v| v - 1.0).collect();
    let ub: Vec<f64> = x0.iter().map(|v| v + 1.0).collect();
    Problem::new(dense("P", n, n, p), Triangle::Full, q)
        .and_then(|pr| pr.with_constraints(dense("A", rows, n, g), None, Some(u)))
        .and_then(|pr| pr.with_bounds(Some(lb), Some(ub)))
        .expect("generated problem is valid")
}

/// Sparse random QP: tridiagonal-plus-diagonal P, A with 3 nonzeros per row.
pub fn random_sparse(n: usize, seed: u64) -> Problem {
    let mut r = Rng::new(seed);
    let mut pd = DenseMatrix::zeros(n, n);
    for i in 0..n {
        pd.row_mut(i)[i] = 2.0 + r.next().abs();
        if i + 1 < n {
            let v = 0.5 * r.next();
            pd.row_mut(i)[i + 1] = v;
            pd.row_mut(i + 1)[i] = v;
        }
    }
    let rows = n;
    let mut ad = DenseMatrix::zeros(rows, n);
    for i in 0..rows {
        for k in 0..3 {
            let j = (i * 7 + k * 13) % n;
            ad.row_mut(i)[j] = r.next();
        }
    }
    let q: Vec<f64> = (0..n).map(|_| r.next()).collect();
    let l = vec![-1.0; rows];
    let u = vec![1.0; rows];
    Problem::new(
        Matrix::Sparse(CscMatrix::from_dense(&pd)),
        Triangle::Full,
        q,
    )
    .and_then(|pr| {
        pr.with_constraints(Matrix::Sparse(CscMatrix::from_dense(&ad)), Some(l), Some(u))
    })
    .expect("generated problem is valid")
}

fn dense(arg: &'static str, r: usize, c: usize, v: Vec<f64>) -> Matrix {
    Matrix::Dense(DenseMatrix::new(arg, r, c, v).expect("sizes match"))
}

/// A few small Maros–Meszaros problems, written out (HS21, HS35, HS118's structure is too
/// large to inline; HS51 and HS76 stand in for equality- and inequality-constrained ones).
pub fn maros_meszaros_small() -> Vec<(String, Problem)> {
    let inf = f64::INFINITY;
    let hs21 = Problem::new(
        dense("P", 2, 2, vec![0.02, 0.0, 0.0, 2.0]),
        Triangle::Full,
        vec![0.0, 0.0],
    )
    .and_then(|p| {
        p.with_constraints(
            dense("A", 1, 2, vec![10.0, -1.0]),
            Some(vec![10.0]),
            Some(vec![inf]),
        )
    })
    .and_then(|p| p.with_bounds(Some(vec![2.0, -50.0]), Some(vec![50.0, 50.0])));
    let hs35 = Problem::new(
        dense("P", 3, 3, vec![4.0, 2.0, 2.0, 2.0, 4.0, 0.0, 2.0, 0.0, 2.0]),
        Triangle::Full,
        vec![-8.0, -6.0, -4.0],
    )
    .and_then(|p| {
        p.with_constraints(
            dense("A", 1, 3, vec![-1.0, -1.0, -2.0]),
            Some(vec![-3.0]),
            None,
        )
    })
    .and_then(|p| p.with_bounds(Some(vec![0.0; 3]), None));
    #[rustfmt::skip]
    let p51 = vec![
        2.0, -2.0, 0.0, 0.0, 0.0,
        -2.0, 4.0, 2.0, 0.0, 0.0,
        0.0, 2.0, 2.0, 0.0, 0.0,
        0.0, 0.0, 0.0, 2.0, 0.0,
        0.0, 0.0, 0.0, 0.0, 2.0,
    ];
    #[rustfmt::skip]
    let a51 = vec![
        1.0, 3.0, 0.0, 0.0, 0.0,
        0.0, 0.0, 1.0, 1.0, -2.0,
        0.0, 1.0, 0.0, 0.0, -1.0,
    ];
    let hs51 = Problem::new(
        dense("P", 5, 5, p51),
        Triangle::Full,
        vec![0.0, -4.0, -4.0, -2.0, -2.0],
    )
    .and_then(|p| {
        p.with_constraints(
            dense("A", 3, 5, a51),
            Some(vec![4.0, 0.0, 0.0]),
            Some(vec![4.0, 0.0, 0.0]),
        )
    });
    #[rustfmt::skip]
    let p76 = vec![
        2.0, 0.0, -1.0, 0.0,
        0.0, 1.0, 0.0, 0.0,
        -1.0, 0.0, 2.0, 1.0,
        0.0, 0.0, 1.0, 1.0,
    ];
    #[rustfmt::skip]
    let a76 = vec![
        -1.0, -2.0, -1.0, -1.0,
        -3.0, -1.0, -2.0, 1.0,
        0.0, 1.0, 4.0, 0.0,
    ];
    let hs76 = Problem::new(
        dense("P", 4, 4, p76),
        Triangle::Full,
        vec![-1.0, -3.0, 1.0, -1.0],
    )
    .and_then(|p| {
        p.with_constraints(
            dense("A", 3, 4, a76),
            Some(vec![-5.0, -4.0, 1.5]),
            Some(vec![inf, inf, inf]),
        )
    })
    .and_then(|p| p.with_bounds(Some(vec![0.0; 4]), None));
    [
        ("mm_HS21", hs21),
        ("mm_HS35", hs35),
        ("mm_HS51", hs51),
        ("mm_HS76", hs76),
    ]
    .into_iter()
    .map(|(n, p)| (n.to_string(), p.expect("valid problem")))
    .collect()
}

/// AFTI-16 (`ferroqp.mpc.models.afti16()`: ZOH at 0.05 s), row-major A (4×4), B (4×2), and
/// C (2×4, attack and pitch angles).
#[rustfmt::skip]
const AFTI16: ([f64; 16], [f64; 8], [f64; 8]) = (
    [
        0.9992524461753275, -3.008304833160842, -0.1130655148206974, -1.6080967549390717,
        -4.703043419674828e-06, 0.986205051289605, 0.04782235649680124, 3.8500630314945885e-06,
        3.7028180919606205e-06, 2.083288347225292, 1.0089171343741608, -4.36160436869331e-06,
        1.3556301263724962e-07, 0.05258132814781934, 0.04979443282351843, 0.9999999156086297,
    ],
    [
        -0.08044906294603184, -0.6347076932337965, -0.02913532680334139, -0.014275595879944224,
        -0.867885088039223, -0.0917266294416549, -0.021591283821969832, -0.0021812586115374567,
    ],
    [0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
);

/// A condensed-MPC benchmark model with `stages` stages (1: LTI): AFTI-16 when `nx` = 4
/// and `nu` = 2, else a random contractive plant; two outputs. LTV stages perturb the LTI
/// matrices by 1 %, as a linearization along a trajectory would.
pub fn mpc_model(nx: usize, nu: usize, stages: usize, seed: u64) -> Model {
    let ny = 2;
    let mut r = Rng::new(seed);
    let (a, b, c) = if (nx, nu) == (4, 2) {
        (AFTI16.0.to_vec(), AFTI16.1.to_vec(), AFTI16.2.to_vec())
    } else {
        let mut a: Vec<f64> = (0..nx * nx).map(|_| r.next()).collect();
        // Row sums of |A| at most 0.98: no overflow over long horizons.
        let norm = (0..nx)
            .map(|i| a[i * nx..(i + 1) * nx].iter().map(|v| v.abs()).sum::<f64>())
            .fold(0.0, f64::max);
        a.iter_mut().for_each(|v| *v *= 0.98 / norm);
        let b = (0..nx * nu).map(|_| r.next()).collect();
        let c = (0..ny * nx).map(|_| r.next()).collect();
        (a, b, c)
    };
    let mut stack = |m: &[f64]| -> Vec<f64> {
        (0..stages)
            .flat_map(|_| m.to_vec())
            .map(|v| {
                if stages > 1 {
                    v * (1.0 + 0.01 * r.next())
                } else {
                    v
                }
            })
            .collect()
    };
    let (a, b, c) = (stack(&a), stack(&b), stack(&c));
    let dims = Dims { nx, nu, ny, nv: 0 };
    Model::new(dims, stages, a, b, c, Vec::new(), Vec::new()).expect("valid model")
}

/// The benchmark design over horizon `n` (as in `benches/mpc_assembly.py`): unit output
/// weight, input weight 0.1, N_u = N, both outputs bounded at every step.
pub fn mpc_design(nu: usize, n: usize) -> Design {
    let mut d = Design::new(n, vec![1.0, 0.0, 0.0, 1.0]);
    d.r = (0..nu * nu)
        .map(|i| if i % (nu + 1) == 0 { 0.1 } else { 0.0 })
        .collect();
    d.y_min = vec![-1.0; 2];
    d.y_max = vec![1.0; 2];
    d
}

/// The QP of a condensed MPC problem after `update` from `x0` (dense, as `CondensedMpc`
/// hands it to the solver).
pub fn condensed_qp(model: Model, design: Design, x0: &[f64]) -> Problem {
    let mut core = Condensed::new(model, design).expect("valid design");
    core.update(&Params {
        x0,
        ..Default::default()
    })
    .expect("valid parameters");
    let (n, m) = (core.n(), core.m());
    let bound = |v: &[f64]| Some(v.to_vec());
    Problem::new(
        dense("P", n, n, core.hessian().to_vec()),
        Triangle::Full,
        core.q().to_vec(),
    )
    .and_then(|p| {
        p.with_constraints(
            dense("A", m, n, core.constraint_matrix().to_vec()),
            bound(core.l()),
            bound(core.u()),
        )
    })
    .and_then(|p| p.with_bounds(bound(core.lb()), bound(core.ub())))
    .expect("condensed problem is valid")
}

/// Condensed LIP walking QP on one axis over `n` steps of a 1 s preview: cart-table model
/// (state c, ċ, c̈; jerk input), ZMP output `c − (h/g) c̈` bounded to a ±5 cm box, starting
/// 3 cm off centre and moving at 0.2 m/s so that the box binds.
pub fn lip_walking(n: usize) -> Problem {
    let (dt, h_over_g) = (1.0 / n as f64, 0.66 / 9.81);
    let a = vec![1.0, dt, dt * dt / 2.0, 0.0, 1.0, dt, 0.0, 0.0, 1.0];
    let b = vec![dt * dt * dt / 6.0, dt * dt / 2.0, dt];
    let c = vec![1.0, 0.0, -h_over_g];
    let dims = Dims {
        nx: 3,
        nu: 1,
        ny: 1,
        nv: 0,
    };
    let model = Model::new(dims, 1, a, b, c, Vec::new(), Vec::new()).expect("valid model");
    let mut design = Design::new(n, vec![1.0]);
    design.r = vec![1e-6];
    design.y_min = vec![-0.05];
    design.y_max = vec![0.05];
    condensed_qp(model, design, &[0.03, 0.2, 0.0])
}

/// Input-constrained MPC: [`mpc_model`] (AFTI-16 for nx 4, nu 2) with inputs bounded by
/// `u_max` and the outputs by ±1, from a state that makes both bind.
pub fn input_constrained_mpc(nx: usize, nu: usize, n: usize, u_max: f64) -> Problem {
    let mut design = mpc_design(nu, n);
    design.u_min = vec![-u_max; nu];
    design.u_max = vec![u_max; nu];
    let x0: Vec<f64> = (0..nx)
        .map(|i| if i % 2 == 0 { 0.8 } else { -0.5 })
        .collect();
    condensed_qp(mpc_model(nx, nu, 1, 3), design, &x0)
}
