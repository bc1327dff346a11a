use super::*;
use crate::test_util::{close, dense, sparse};
use crate::watch::Watch;
use crate::NnlsSettings;

fn tight() -> Settings {
    Settings {
        eps_abs: 1e-10,
        eps_rel: 0.0,
        ..Default::default()
    }
}

fn identity(n: usize, scale: f64) -> Vec<f64> {
    let mut v = vec![0.0; n * n];
    for i in 0..n {
        v[i * n + i] = scale;
    }
    v
}

#[test]
fn analytic_inequality_qp_dense_and_sparse() {
    // min ½‖x‖² − x₁ − x₂ s.t. x₁ + x₂ ≤ 1: x = (½, ½), y = ½.
    for mk in [dense, sparse] {
        let pr = Problem::new(mk(2, 2, &identity(2, 1.0)), Triangle::Full, vec![-1.0; 2])
            .unwrap()
            .with_constraints(mk(1, 2, &[1.0, 1.0]), None, Some(vec![1.0]))
            .unwrap();
        let sol = Nnls::new(pr, tight()).unwrap().solve();
        assert_eq!(sol.status, Status::Solved);
        close(&sol.x, &[0.5, 0.5], 1e-14);
        close(&sol.y, &[0.5], 1e-14);
        assert!(sol.prim_res <= 1e-14 && sol.dual_res <= 1e-14);
        assert!(matches!(sol.info, MethodInfo::Nnls { prox_eps, .. } if prox_eps == 0.0));
    }
}

#[test]
fn equality_and_box() {
    // min ½‖x‖² s.t. x₁ + 2x₂ + 3x₃ = 14, x₃ ≤ 2: the equality alone gives (1, 2, 3).
    let pr = Problem::new(dense(3, 3, &identity(3, 1.0)), Triangle::Full, vec![0.0; 3])
        .unwrap()
        .with_constraints(
            dense(1, 3, &[1.0, 2.0, 3.0]),
            Some(vec![14.0]),
            Some(vec![14.0]),
        )
        .unwrap()
        .with_bounds(None, Some(vec![10.0, 10.0, 2.0]))
        .unwrap();
    let sol = Nnls::new(pr, tight()).unwrap().solve();
    assert_eq!(sol.status, Status::Solved);
    // x₃ = 2, then min x₁² + x₂² s.t. x₁ + 2x₂ = 8: (8/5, 16/5).
    close(&sol.x, &[1.6, 3.2, 2.0], 1e-13);
    assert!(sol.y_box[2] > 0.0 && sol.y[0] < 0.0);
    assert!(sol.dual_res <= 1e-13);
}

#[test]
fn lp_with_bounded_feasible_set() {
    // min −x₁ − 2x₂ s.t. x₁ + x₂ ≤ 4, x₁ − x₂ ≥ −2, 0 ≤ x ≤ 10: x = (1, 3).
    let pr = Problem::new(dense(2, 2, &[0.0; 4]), Triangle::Full, vec![-1.0, -2.0])
        .unwrap()
        .with_constraints(
            dense(2, 2, &[1.0, 1.0, 1.0, -1.0]),
            Some(vec![f64::NEG_INFINITY, -2.0]),
            Some(vec![4.0, f64::INFINITY]),
        )
        .unwrap()
        .with_bounds(Some(vec![0.0; 2]), Some(vec![10.0; 2]))
        .unwrap();
    let sol = Nnls::new(pr, tight()).unwrap().solve();
    assert_eq!(sol.status, Status::Solved, "{sol:?}");
    assert!(matches!(sol.info, MethodInfo::Nnls { prox_eps, .. } if prox_eps > 0.0));
    close(&sol.x, &[1.0, 3.0], 1e-9);
    close(&sol.y, &[1.5, -0.5], 1e-9);
}

#[test]
fn infeasible_has_a_certificate() {
    // x₁ + x₂ ≤ 1 and x₁ + x₂ ≥ 2 (two rows), x ≥ 0.
    let pr = Problem::new(dense(2, 2, &identity(2, 1.0)), Triangle::Full, vec![0.0; 2])
        .unwrap()
        .with_constraints(
            dense(2, 2, &[1.0, 1.0, 1.0, 1.0]),
            Some(vec![f64::NEG_INFINITY, 2.0]),
            Some(vec![1.0, f64::INFINITY]),
        )
        .unwrap()
        .with_bounds(Some(vec![0.0; 2]), None)
        .unwrap();
    let sol = Nnls::new(pr, tight()).unwrap().solve();
    assert_eq!(sol.status, Status::PrimalInfeasible);
    let Some(Certificate::PrimalInfeasible { y, y_box }) = sol.certificate else {
        panic!("no certificate")
    };
    let aty = [y[0] + y[1] + y_box[0], y[0] + y[1] + y_box[1]];
    close(&aty, &[0.0, 0.0], 1e-12);
    assert!(y[0] > 0.0 && y[1] < 0.0);
}

#[test]
fn zero_row_infeasible() {
    let pr = Problem::new(dense(1, 1, &[1.0]), Triangle::Full, vec![0.0])
        .unwrap()
        .with_constraints(dense(1, 1, &[0.0]), Some(vec![1.0]), None)
        .unwrap();
    let sol = Nnls::new(pr, tight()).unwrap().solve();
    assert_eq!(sol.status, Status::PrimalInfeasible);
}

#[test]
fn unbounded_lp_is_dual_infeasible() {
    // min −x₁ s.t. x₁ − x₂ ≤ 1, x₂ free above: unbounded along (1, 1).
    let pr = Problem::new(dense(2, 2, &[0.0; 4]), Triangle::Full, vec![-1.0, 0.0])
        .unwrap()
        .with_constraints(dense(1, 2, &[1.0, -1.0]), None, Some(vec![1.0]))
        .unwrap();
    let sol = Nnls::new(pr, tight()).unwrap().solve();
    assert_eq!(sol.status, Status::DualInfeasible, "{sol:?}");
}

#[test]
fn indefinite_p_is_rejected_naming_p() {
    let pr = Problem::new(
        dense(2, 2, &[1.0, 0.0, 0.0, -1.0]),
        Triangle::Full,
        vec![0.0; 2],
    )
    .unwrap();
    match Nnls::new(pr, tight()) {
        Err(Error::InvalidProblem { arg: "P", .. }) => {}
        other => panic!("expected an error naming P, got {:?}", other.err()),
    }
}

#[test]
fn redundant_and_degenerate_constraints_terminate() {
    // The same row three times, plus one active at zero multiplier: min ½‖x − (2, 0)‖²
    // s.t. x₁ ≤ 1 (thrice), x₂ ≤ 0 (active, zero multiplier), x₁ + x₂ ≤ 1 (active too).
    let a = [1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 1.0];
    let pr = Problem::new(
        dense(2, 2, &identity(2, 1.0)),
        Triangle::Full,
        vec![-2.0, 0.0],
    )
    .unwrap()
    .with_constraints(dense(5, 2, &a), None, Some(vec![1.0, 1.0, 1.0, 0.0, 1.0]))
    .unwrap();
    let sol = Nnls::new(pr, tight()).unwrap().solve();
    assert_eq!(sol.status, Status::Solved);
    close(&sol.x, &[1.0, 0.0], 1e-13);
    assert!(sol.dual_res <= 1e-13);
    assert!(sol.y.iter().all(|&v| v >= -1e-15));
}

#[test]
fn warm_start_reuses_the_active_set() {
    let n = 6;
    let p = identity(n, 2.0);
    let a: Vec<f64> = (0..n * n).map(|k| ((k * 5 % 7) as f64) - 3.0).collect();
    let pr = Problem::new(dense(n, n, &p), Triangle::Full, vec![1.0; n])
        .unwrap()
        .with_constraints(dense(n, n, &a), Some(vec![-1.0; n]), Some(vec![0.5; n]))
        .unwrap();
    let mut s = Nnls::new(pr, tight()).unwrap();
    let cold = s.solve();
    assert_eq!(cold.status, Status::Solved);
    assert!(cold.iterations > 0);
    let again = s.solve();
    assert_eq!(again.iterations, 0);
    close(&again.x, &cold.x, 1e-13);
    // From duals: the same active set, no changes.
    let mut s2 = Nnls::new(s.problem().clone(), tight()).unwrap();
    s2.warm_start(Some(&cold.x), Some(&cold.y)).unwrap();
    assert_eq!(s2.solve().iterations, 0);
}

#[test]
fn limits_are_honoured() {
    let n = 8;
    let a: Vec<f64> = (0..n * n).map(|k| ((k * 3 % 11) as f64) - 5.0).collect();
    let pr = Problem::new(dense(n, n, &identity(n, 1.0)), Triangle::Full, vec![1.0; n])
        .unwrap()
        .with_constraints(dense(n, n, &a), Some(vec![1.0; n]), None)
        .unwrap();
    let settings = Settings {
        max_iter: Some(1),
        ..tight()
    };
    let sol = Nnls::new(pr, settings).unwrap().solve();
    assert_eq!(sol.status, Status::MaxIterations);
}

#[test]
fn semidefinite_qp_matches_the_analytic_solution() {
    // min ½(x₁ + x₂)² − x₁ s.t. 0 ≤ x ≤ 1: x₁ = 1, x₂ = 0.
    let pr = Problem::new(
        dense(2, 2, &[1.0, 1.0, 1.0, 1.0]),
        Triangle::Full,
        vec![-1.0, 0.0],
    )
    .unwrap()
    .with_bounds(Some(vec![0.0; 2]), Some(vec![1.0; 2]))
    .unwrap();
    let sol = Nnls::new(pr, tight()).unwrap().solve();
    assert_eq!(sol.status, Status::Solved);
    close(&sol.x, &[1.0, 0.0], 1e-9);
}

#[test]
fn change_cap_scales_with_size_and_honours_settings() {
    let n = 100;
    let pr = Problem::new(dense(n, n, &identity(n, 1.0)), Triangle::Full, vec![1.0; n])
        .unwrap()
        .with_bounds(Some(vec![0.0; n]), None)
        .unwrap();
    let cap = |settings: Settings| Nnls::new(pr.clone(), settings).unwrap().max_changes();
    // n variables plus n box rows.
    assert_eq!(cap(tight()), AUTO_CHANGES_PER_ROW * 2 * n);
    let user_max_iter = Settings {
        max_iter: Some(10),
        ..tight()
    };
    assert_eq!(cap(user_max_iter), 10);
}

#[test]
fn polish_recovers_the_exact_point_from_a_loose_one() {
    // min ½‖x‖² − 2x₁ − x₂ s.t. x₁ + x₂ ≤ 1, 0 ≤ x: x = (1, 0), y = 1, and x₂ sits at its
    // bound with a zero multiplier (x₂ − 1 + y + y_box₂ = 0).
    let pr = Problem::new(
        dense(2, 2, &identity(2, 1.0)),
        Triangle::Full,
        vec![-2.0, -1.0],
    )
    .unwrap()
    .with_constraints(dense(1, 2, &[1.0, 1.0]), None, Some(vec![1.0]))
    .unwrap()
    .with_bounds(Some(vec![0.0; 2]), None)
    .unwrap();
    // A large fixed ε and loose tolerances stop the proximal iterations far from x*.
    let loose = Settings {
        nnls: NnlsSettings {
            prox_eps: 10.0,
            ..Default::default()
        },
        eps_abs: 1e-2,
        eps_rel: 0.0,
        polish: false,
        ..Default::default()
    };
    let mut nnls = Nnls::new(pr, loose).unwrap();
    let sol = nnls.solve();
    assert!((sol.x[0] - 1.0).abs() > 1e-6, "{:?}", sol.x);
    nnls.settings = tight();
    let (mut sol, grade) = nnls.graded(Stop::Converged);
    assert_ne!(sol.status, Status::Solved);
    assert_eq!(
        nnls.polish(&mut sol, grade.as_ref(), Stop::Converged, &Watch::untimed()),
        PolishStatus::Succeeded
    );
    assert_eq!(sol.status, Status::Solved);
    close(&sol.x, &[1.0, 0.0], 1e-12);
    close(&sol.y, &[1.0], 1e-12);
}

#[test]
fn accelerated_centres_cut_the_proximal_iterations_of_an_lp() {
    // min −x₁ s.t. 0 ≤ x₁ ≤ 1e4 with ε fixed at 1: each plain proximal step moves x₁ by 1, so
    // 10⁴ of them; momentum covers the distance in about √(2·10⁴), well inside a cap of 1000.
    let pr = Problem::new(dense(1, 1, &[0.0]), Triangle::Full, vec![-1.0])
        .unwrap()
        .with_bounds(Some(vec![0.0]), Some(vec![1e4]))
        .unwrap();
    let settings = Settings {
        max_iter: Some(1000),
        nnls: NnlsSettings {
            prox_eps: 1.0,
            ..Default::default()
        },
        ..tight()
    };
    let sol = Nnls::new(pr, settings).unwrap().solve();
    assert_eq!(sol.status, Status::Solved, "{sol:?}");
    close(&sol.x, &[1e4], 1e-9);
}

#[test]
fn m_is_formed_only_when_a_row_is_violated() {
    // min ½‖x‖² − 3x₁ (x* = 3e₁ unconstrained) under 22 rows that x* satisfies: x₁ ± x₂ ≤ u₀,
    // then x₂ + k·x₃ ≤ 10 + k. With u₀ = 4 the answer is x* itself and M is never formed.
    let n = 3;
    let rows = 22;
    let mut a = vec![0.0; rows * n];
    a[..6].copy_from_slice(&[1.0, 1.0, 0.0, 1.0, -1.0, 0.0]);
    let mut u = vec![4.0, 4.0];
    for k in 0..20 {
        a[(2 + k) * n + 1] = 1.0;
        a[(2 + k) * n + 2] = k as f64;
        u.push(10.0 + k as f64);
    }
    let pr = Problem::new(
        dense(n, n, &identity(n, 1.0)),
        Triangle::Full,
        vec![-3.0, 0.0, 0.0],
    )
    .unwrap()
    .with_constraints(dense(rows, n, &a), None, Some(u.clone()))
    .unwrap();
    let mut nnls = Nnls::new(pr, tight()).unwrap();
    let sol = nnls.solve();
    assert_eq!(sol.status, Status::Solved);
    close(&sol.x, &[3.0, 0.0, 0.0], 1e-15);
    assert!(sol.y.iter().all(|&v| v == 0.0));
    assert!(!nnls.ldp.formed);

    // u₀ = 2 cuts x* off: M is formed and x₁ + x₂ ≤ 2 is active at (2.5, −0.5, 0), y₀ = ½
    // (x₁ − 3 + y₀ = 0, x₂ + y₀ = 0).
    u[0] = 2.0;
    nnls.update_bounds(None, Some(&u)).unwrap();
    let sol = nnls.solve();
    assert_eq!(sol.status, Status::Solved);
    assert!(nnls.ldp.formed);
    close(&sol.x, &[2.5, -0.5, 0.0], 1e-14);
    close(&sol.y[..2], &[0.5, 0.0], 1e-14);
    assert!(sol.y[2..].iter().all(|&v| v == 0.0));

    // Back to u₀ = 4, warm-started from that active set: M is kept, the answer is x* again.
    u[0] = 4.0;
    nnls.update_bounds(None, Some(&u)).unwrap();
    let sol = nnls.solve();
    assert_eq!(sol.status, Status::Solved);
    assert!(nnls.ldp.formed);
    close(&sol.x, &[3.0, 0.0, 0.0], 1e-14);
    assert!(sol.y.iter().all(|&v| v == 0.0));
}

/// A banded P (a ZMP-difference chain) with sparse A takes the lazy columns; dense A forms
/// every column. Both give the same answers, before and after new values of A in every row
/// and then in half of them (the others keep their norms and columns), with box rows among
/// the candidates.
#[test]
fn lazy_columns_agree_with_formed_ones() {
    let (n, m) = (96, 60);
    let mut p = vec![0.0; n * n];
    for i in 0..n {
        p[i * n + i] = if i + 1 < n { 2.0 } else { 1.0 } + 0.05;
        if i + 1 < n {
            p[i * n + i + 1] = -1.0;
            p[(i + 1) * n + i] = -1.0;
        }
    }
    let q: Vec<f64> = (0..n).map(|i| ((i * 7) % 11) as f64 - 5.0).collect();
    let a_of = |shift: f64, rows: usize| -> Vec<f64> {
        let mut a = vec![0.0; m * n];
        for r in 0..m {
            let j = (r * 13) % n;
            let s = if r < rows { shift } else { 0.3 };
            a[r * n + j] = 1.0 + s;
            a[r * n + (j + 5) % n] = -0.5 + s * (r as f64 / m as f64);
        }
        a
    };
    let (lo, hi) = (vec![-1.0; m], vec![1.0; m]);
    let ub: Vec<f64> = (0..n)
        .map(|j| if j % 9 == 0 { 0.5 } else { f64::INFINITY })
        .collect();
    let solve = |mk: fn(usize, usize, &[f64]) -> Matrix| {
        let pr = Problem::new(mk(n, n, &p), Triangle::Full, q.clone())
            .unwrap()
            .with_constraints(mk(m, n, &a_of(0.0, m)), Some(lo.clone()), Some(hi.clone()))
            .unwrap()
            .with_bounds(None, Some(ub.clone()))
            .unwrap();
        let mut s = Nnls::new(pr, tight()).unwrap();
        assert_eq!(
            s.ldp.lazy.is_some(),
            matches!(mk(1, 1, &[1.0]), Matrix::Sparse(_))
        );
        let first = s.solve();
        // New values in place, as the gait tick gives them (the stored order of A).
        let values = mk(m, n, &a_of(0.3, m)).values().to_vec();
        assert!(s.update_a_values(&values[1..]).is_err());
        s.update_a_values(&values).unwrap();
        let second = s.solve();
        s.update_a(mk(m, n, &a_of(-0.2, m / 2))).unwrap();
        (first, second, s.solve())
    };
    let (lazy, formed) = (solve(sparse), solve(dense));
    for (a, b) in [
        (&lazy.0, &formed.0),
        (&lazy.1, &formed.1),
        (&lazy.2, &formed.2),
    ] {
        assert_eq!(a.status, Status::Solved);
        assert_eq!(b.status, Status::Solved);
        assert!(
            a.y.iter().filter(|&&v| v != 0.0).count() >= 3,
            "rows must be active"
        );
        close(&a.x, &b.x, 1e-9);
        close(&a.y, &b.y, 1e-9);
    }
}
