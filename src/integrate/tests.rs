use super::*;

/// A system y' = f(y) without positions (dim = 0): its first column is the engine's u
/// column (`du`), its second the extra one (`dextra`).
struct Ode {
    y: Vec<Vec<f64>>,
    f: fn(&[f64]) -> Vec<f64>,
}

impl System for Ode {
    fn dim(&self) -> usize {
        0
    }
    fn y0(&self) -> Vec<&[f64]> {
        self.y.iter().map(Vec::as_slice).collect()
    }
    fn eval(&mut self, y: &mut [Vec<f64>], out: &mut RhsOutput) {
        let k = (self.f)(&y.iter().map(|c| c[0]).collect::<Vec<f64>>());
        out.du = vec![k[0]];
        out.dextra = k.get(1).map(|&v| vec![v]).unwrap_or_default();
    }
}

/// The oscillator x'' = −x in the engine's layout (dim = 1: x, v), so that the stages take
/// the position derivative from the stage velocities (state, alias, saved) as in a run.
struct Oscillator {
    y: Vec<Vec<f64>>,
}

impl System for Oscillator {
    fn dim(&self) -> usize {
        1
    }
    fn y0(&self) -> Vec<&[f64]> {
        self.y.iter().map(Vec::as_slice).collect()
    }
    fn eval(&mut self, y: &mut [Vec<f64>], out: &mut RhsOutput) {
        out.a[0] = vec![-y[0][0]];
    }
}

/// What the stage loop leaves: its outcome, the stage derivatives, the stage values and the
/// saved stage velocities.
type StageValues = (Stages, Vec<RhsOutput>, Vec<Vec<f64>>, Vec<Vec<Vec<f64>>>);

/// The stage derivatives of one step of size dt from the system's state, through the loop a
/// run uses ([`stages`]), and the stage values and saved velocities it left.
fn stage_values<S: System>(t: &Tableau, sys: &mut S, dt: f64) -> StageValues {
    let mut y0: Vec<Vec<f64>> = sys.y0().iter().map(|c| c.to_vec()).collect();
    let mut ks = vec![RhsOutput::default()];
    sys.eval(&mut y0, &mut ks[0]);
    let mut ys = vec![Vec::new(); y0.len()];
    let mut saved = vec![Vec::new(); t.stages()];
    let st = stages(t, sys, dt, &mut ks, &mut ys, &mut saved);
    (st, ks, ys, saved)
}

/// One step of size dt, as a run takes it: the stages, then (unless they solved it) the
/// combination with the weights b.
fn step<S: System>(t: &Tableau, sys: &mut S, dt: f64) -> Vec<Vec<f64>> {
    let (st, ks, mut ys, saved) = stage_values(t, sys, dt);
    if let Stages::Combine { alias } = st {
        combine(&mut ys, &sys.y0(), sys.dim(), dt, &t.b, &ks, &saved, alias);
    }
    ys
}

/// Integrate y' = −y over [0, 1] with n steps; return |y(1) − e^−1|.
fn error(kind: IntegratorKind, n: usize) -> f64 {
    let t = Tableau::of(kind);
    let dt = 1.0 / n as f64;
    let mut sys = Ode {
        y: vec![vec![1.0]],
        f: |y| vec![-y[0]],
    };
    for _ in 0..n {
        sys.y = step(&t, &mut sys, dt);
    }
    (sys.y[0][0] - (-1.0f64).exp()).abs()
}

#[test]
fn convergence_orders() {
    for (kind, order) in [
        (IntegratorKind::Rk2, 2.0),
        (IntegratorKind::Midpoint, 2.0),
        (IntegratorKind::SspRk3, 3.0),
        (IntegratorKind::SspRk3LowStorage, 3.0),
        (IntegratorKind::Rk4, 4.0),
        (IntegratorKind::Bs32, 3.0),
    ] {
        let (e1, e2) = (error(kind, 20), error(kind, 40));
        let p = (e1 / e2).log2();
        println!("{kind:?} y' = -y: observed order {p:.3} (expected {order} ± 0.15)");
        assert!((p - order).abs() < 0.15, "{kind:?}: observed order {p}");
    }
}

#[test]
fn embedded_weights_are_consistent() {
    let t = Tableau::of(IntegratorKind::Bs32);
    let s: f64 = t.b_hat.as_ref().unwrap().iter().sum();
    assert!((s - 1.0).abs() < 1e-15);
    assert!((t.b.iter().sum::<f64>() - 1.0).abs() < 1e-15);
}

const ALL: [IntegratorKind; 6] = [
    IntegratorKind::Rk2,
    IntegratorKind::Midpoint,
    IntegratorKind::SspRk3,
    IntegratorKind::SspRk3LowStorage,
    IntegratorKind::Rk4,
    IntegratorKind::Bs32,
];

/// A · v for the strictly lower-triangular stage matrix.
fn av(a: &[Vec<f64>], v: &[f64]) -> Vec<f64> {
    a.iter()
        .map(|row| row.iter().zip(v).map(|(x, y)| x * y).sum())
        .collect()
}

fn mul(u: &[f64], v: &[f64]) -> Vec<f64> {
    u.iter().zip(v).map(|(x, y)| x * y).collect()
}

fn dot(u: &[f64], v: &[f64]) -> f64 {
    u.iter().zip(v).map(|(x, y)| x * y).sum()
}

/// The order conditions Σ b Φ(t) = 1/γ(t) for the rooted trees t of order 1–5 (Hairer,
/// Nørsett & Wanner I, §II.2, Table 2.2; the nine of order 5 from Butcher's γ(t)), with
/// c_i = Σ_j a_ij. Returns (order of the tree, name, Σ b Φ − 1/γ).
fn order_residuals(a: &[Vec<f64>], b: &[f64]) -> Vec<(u32, &'static str, f64)> {
    let one = vec![1.0; b.len()];
    let c = av(a, &one);
    let c2 = mul(&c, &c);
    let c3 = mul(&c2, &c);
    let ac = av(a, &c);
    let ac2 = av(a, &c2);
    let aac = av(a, &ac);
    let cac = mul(&c, &ac);
    vec![
        (1, "Σb = 1", dot(b, &one) - 1.0),
        (2, "Σbc = 1/2", dot(b, &c) - 0.5),
        (3, "Σbc² = 1/3", dot(b, &c2) - 1.0 / 3.0),
        (3, "Σbac = 1/6", dot(b, &ac) - 1.0 / 6.0),
        (4, "Σbc³ = 1/4", dot(b, &c3) - 0.25),
        (4, "Σbcac = 1/8", dot(b, &cac) - 0.125),
        (4, "Σbac² = 1/12", dot(b, &ac2) - 1.0 / 12.0),
        (4, "Σbaac = 1/24", dot(b, &aac) - 1.0 / 24.0),
        (5, "Σbc⁴ = 1/5", dot(b, &mul(&c3, &c)) - 0.2),
        (5, "Σbc²ac = 1/10", dot(b, &mul(&c2, &ac)) - 0.1),
        (5, "Σb(ac)² = 1/20", dot(b, &mul(&ac, &ac)) - 0.05),
        (5, "Σbc·ac² = 1/15", dot(b, &mul(&c, &ac2)) - 1.0 / 15.0),
        (5, "Σbc·aac = 1/30", dot(b, &mul(&c, &aac)) - 1.0 / 30.0),
        (5, "Σbac³ = 1/20", dot(b, &av(a, &c3)) - 0.05),
        (5, "Σba(cac) = 1/40", dot(b, &av(a, &cac)) - 1.0 / 40.0),
        (5, "Σbaac² = 1/60", dot(b, &av(a, &ac2)) - 1.0 / 60.0),
        (5, "Σbaaac = 1/120", dot(b, &av(a, &aac)) - 1.0 / 120.0),
    ]
}

/// Largest |residual| among the conditions of order ≤ p, and among those of order p + 1.
fn worst(a: &[Vec<f64>], b: &[f64], p: u32) -> (f64, f64) {
    let r = order_residuals(a, b);
    let up_to = |k: u32| {
        r.iter()
            .filter(|(o, _, _)| *o <= k)
            .map(|t| t.2.abs())
            .fold(0.0, f64::max)
    };
    let next = r
        .iter()
        .filter(|(o, _, _)| *o == p + 1)
        .map(|t| t.2.abs())
        .fold(0.0, f64::max);
    (up_to(p), next)
}

/// Every tableau satisfies all order conditions up to its stated `order` to round-off, and
/// violates at least one of order + 1 by ≥ 5e-3 (the smallest such violation is Rk4's 0.0125),
/// so `order` is neither overstated nor understated. Bs32's embedded b̂ is of order 2
/// exactly (Bogacki & Shampine 1989).
#[test]
fn tableaux_satisfy_the_order_conditions_of_their_order_and_no_more() {
    let mut cases: Vec<(String, Tableau, Vec<f64>, u32)> = ALL
        .iter()
        .map(|&k| {
            let t = Tableau::of(k);
            let (b, p) = (t.b.clone(), t.order);
            (format!("{k:?}"), t, b, p)
        })
        .collect();
    let bs = Tableau::of(IntegratorKind::Bs32);
    let bh = bs.b_hat.clone().unwrap();
    cases.push(("Bs32 embedded b̂".into(), bs, bh, 2));
    for (name, t, b, p) in cases {
        assert_eq!(t.a.len(), b.len(), "{name}: stages");
        for (s, row) in t.a.iter().enumerate() {
            assert_eq!(row.len(), s, "{name}: explicit tableau, row {s}");
        }
        let (held, next) = worst(&t.a, &b, p);
        println!(
            "{name}: order {p}: max residual of order ≤ {p} {held:.1e} (bound 1e-15), \
             max of order {} {next:.4} (bound ≥ 5e-3)",
            p + 1
        );
        assert!(
            held <= 1e-15,
            "{name}: an order-≤{p} condition fails by {held:e}"
        );
        assert!(next >= 5e-3, "{name}: order {} holds too ({next:e})", p + 1);
    }
}

/// Integrate the autonomous system y' = rhs(y) from y0 over [0, t_end] with n steps.
fn solve(
    kind: IntegratorKind,
    rhs: fn(&[f64]) -> Vec<f64>,
    y0: &[f64],
    t_end: f64,
    n: usize,
) -> Vec<f64> {
    let t = Tableau::of(kind);
    let dt = t_end / n as f64;
    let mut sys = Ode {
        y: y0.iter().map(|&v| vec![v]).collect(),
        f: rhs,
    };
    for _ in 0..n {
        sys.y = step(&t, &mut sys, dt);
    }
    sys.y.iter().map(|c| c[0]).collect()
}

/// Logistic equation y' = y(1 − y); exact y(t) = 1/(1 + (1/y0 − 1) e^(−t)).
fn logistic(y: &[f64]) -> Vec<f64> {
    vec![y[0] * (1.0 - y[0])]
}

fn logistic_exact(y0: f64, t: f64) -> f64 {
    1.0 / (1.0 + (1.0 / y0 - 1.0) * (-t).exp())
}

/// Rotation at an amplitude-dependent rate: x' = −r² y, y' = r² x, r² = x² + y². r is
/// conserved, so the exact solution turns at the constant angular speed r0².
fn twist(y: &[f64]) -> Vec<f64> {
    let r2 = y[0] * y[0] + y[1] * y[1];
    vec![-r2 * y[1], r2 * y[0]]
}

fn twist_exact(y0: &[f64], t: f64) -> Vec<f64> {
    let r2 = y0[0] * y0[0] + y0[1] * y0[1];
    let (s, c) = (r2 * t).sin_cos();
    vec![c * y0[0] - s * y0[1], s * y0[0] + c * y0[1]]
}

/// Global error at t = 2 on two nonlinear problems with closed-form solutions (logistic from
/// y0 = 0.1; the twist from (1, 0.2), turned by r0² t = 2.08 rad), 20 → 40 steps:
/// the observed order log2(e20/e40) is the method's order ± 0.15.
#[test]
fn convergence_orders_on_nonlinear_problems() {
    for kind in ALL {
        let p = Tableau::of(kind).order as f64;
        let e_log = |n| (solve(kind, logistic, &[0.1], 2.0, n)[0] - logistic_exact(0.1, 2.0)).abs();
        let y0 = [1.0, 0.2];
        let ex = twist_exact(&y0, 2.0);
        let e_tw = |n| {
            let y = solve(kind, twist, &y0, 2.0, n);
            ((y[0] - ex[0]).powi(2) + (y[1] - ex[1]).powi(2)).sqrt()
        };
        for (name, e1, e2) in [
            ("logistic", e_log(20), e_log(40)),
            ("twist", e_tw(20), e_tw(40)),
        ] {
            let obs = (e1 / e2).log2();
            println!("{kind:?} {name}: errors {e1:.3e}, {e2:.3e}; observed order {obs:.3} (expected {p} ± 0.15)");
            assert!(
                (obs - p).abs() < 0.15,
                "{kind:?} {name}: observed order {obs}"
            );
        }
    }
}

/// Bs32's local error estimate dt·Σ(b − b̂)k over one step of the logistic equation is
/// O(dt³) (b̂ is of order 2, so its local error is O(dt³)), the scaling the controller's
/// exponent −1/order = −1/3 assumes. The estimate misses the true local error of the
/// b̂ solution by exactly the local error of the order-3 solution, which is O(dt⁴).
/// Steps dt = 0.1 → 0.05 from y0 = 0.1; observed orders within ± 0.15.
#[test]
fn embedded_error_estimate_is_third_order() {
    let t = Tableau::of(IntegratorKind::Bs32);
    let bh = t.b_hat.clone().unwrap();
    let diff = t.error_weights().unwrap();
    let y0 = 0.1;
    // (estimate, true local error of b̂ minus the estimate)
    let one_step = |dt: f64| {
        let mut sys = Ode {
            y: vec![vec![y0]],
            f: logistic,
        };
        let (st, k, _, saved) = stage_values(&t, &mut sys, dt);
        assert_eq!(st, Stages::Combine { alias: Some(3) });
        let mut est = vec![Vec::new()];
        combine(&mut est, &[&[0.0]], 0, dt, &diff, &k, &saved, None);
        let mut low = vec![Vec::new()];
        combine(&mut low, &sys.y0(), 0, dt, &bh, &k, &saved, None);
        let est = est[0][0];
        (est, logistic_exact(y0, dt) - low[0][0] - est)
    };
    let (e1, m1) = one_step(0.1);
    let (e2, m2) = one_step(0.05);
    let obs = (e1 / e2).log2();
    let obs_miss = (m1 / m2).abs().log2();
    println!(
        "Bs32 estimate: {e1:.4e} (dt 0.1), {e2:.4e} (dt 0.05): order {obs:.3} (3 ± 0.15); \
         true − estimate: {m1:.3e}, {m2:.3e}: order {obs_miss:.3} (4 ± 0.15)"
    );
    assert!(e1 / e2 > 0.0, "the estimate keeps its sign");
    assert!((obs - 3.0).abs() < 0.15, "estimate's order {obs}");
    assert!(
        (obs_miss - 4.0).abs() < 0.15,
        "order of true − estimate {obs_miss}"
    );
}

/// The controller (Hairer, Nørsett & Wanner I, §II.4, Eq. (4.13) with fac = 0.9,
/// facmax = 5, facmin = 0.2): dt_new = dt · clamp(0.9 err^(−1/order), 0.2, 5), and 5 dt
/// for err = 0. The clamps engage at err = (0.9/5)^order and (0.9/0.2)^order.
#[test]
fn controller_factor_and_clamps() {
    for kind in ALL {
        let t = Tableau::of(kind);
        let q = t.order as f64;
        let dt = 1.7e-3;
        for err in [1e-3_f64, 0.01, 0.1, 0.5, 1.0, 1.5, 3.0, 10.0, 50.0] {
            let want = dt * (0.9 * err.powf(-1.0 / q)).clamp(0.2, 5.0);
            let got = t.propose(dt, err);
            assert!(
                (got - want).abs() <= 1e-15 * want,
                "{kind:?} err {err}: {got} vs {want}"
            );
        }
        // unclamped just inside the two thresholds, clamped just outside
        let (lo, hi) = ((0.9_f64 / 5.0).powf(q), (0.9_f64 / 0.2).powf(q));
        let f = |err: f64| t.propose(dt, err) / dt;
        assert!(
            f(lo * 1.01) < 5.0 && f(lo * 1.01) > 4.9,
            "{kind:?}: {}",
            f(lo * 1.01)
        );
        assert!((f(lo * 0.99) - 5.0).abs() < 1e-14);
        assert!(
            f(hi * 0.99) > 0.2 && f(hi * 0.99) < 0.21,
            "{kind:?}: {}",
            f(hi * 0.99)
        );
        assert!((f(hi * 1.01) - 0.2).abs() < 1e-14);
        assert!(
            (f(1.0) - 0.9).abs() < 1e-15,
            "err = 1 gives the safety factor"
        );
        assert!((f(0.0) - 5.0).abs() < 1e-15, "err = 0 grows by the maximum");
        assert!((f(1e300) - 0.2).abs() < 1e-15);
    }
    // the exponent is −1/order: err = 8 → 0.9/∛8 for Bs32, err = 4 → 0.9/√4 for Rk2
    let bs = Tableau::of(IntegratorKind::Bs32);
    assert!((bs.propose(1.0, 8.0) - 0.45).abs() < 1e-15);
    assert!((Tableau::of(IntegratorKind::Rk2).propose(1.0, 4.0) - 0.45).abs() < 1e-15);
}

/// x'' = −x from (x, v) = (1, 0) to t = 2 in the engine's layout, 20 → 40 steps: every
/// method keeps its order when the position stages use the stage velocities (the state's,
/// the saved ones and the aliased one) instead of stored position derivatives.
#[test]
fn convergence_orders_with_positions_from_stage_velocities() {
    for kind in ALL {
        let t = Tableau::of(kind);
        let p = t.order as f64;
        let e = |n: usize| {
            let dt = 2.0 / n as f64;
            let mut sys = Oscillator {
                y: vec![vec![1.0], vec![0.0]],
            };
            for _ in 0..n {
                sys.y = step(&t, &mut sys, dt);
            }
            ((sys.y[0][0] - 2f64.cos()).powi(2) + (sys.y[1][0] + 2f64.sin()).powi(2)).sqrt()
        };
        let (e1, e2) = (e(20), e(40));
        let obs = (e1 / e2).log2();
        println!("{kind:?} oscillator: errors {e1:.3e}, {e2:.3e}; observed order {obs:.3}");
        assert!(
            (obs - p).abs() < 0.15,
            "{kind:?} oscillator: observed order {obs}"
        );
    }
}

/// The embedded error norm: |Δx|/H, |Δv|/(c_s + |v|) and |Δu|/max(|u|, c_s²) per particle,
/// Δ = dt Σ (b − b̂) k; the largest wins, first particle first.
#[test]
fn error_norm_scales_each_part_and_names_the_worst() {
    let t = Tableau::of(IntegratorKind::Bs32);
    let diff = t.error_weights().unwrap();
    let stages = t.stages();
    // two particles, one axis: x, v, u; constant stage derivatives k_j = (j + 1) · base
    let (x, v, u) = ([0.0, 1.0], [1.0, 3.0], [2.0, 0.0]);
    let y0: Vec<&[f64]> = vec![&x, &v, &u];
    let ks: Vec<RhsOutput> = (0..stages)
        .map(|j| {
            let mut k = RhsOutput::default();
            k.a[0] = vec![0.5 * (j + 1) as f64, 0.0];
            k.du = vec![0.0, 0.25 * (j + 1) as f64];
            k.cs = vec![1.0, 2.0];
            k
        })
        .collect();
    // the stage velocities: saved for stages 1, 2, the aliased stage 3 in ys
    let saved: Vec<Vec<Vec<f64>>> = (0..stages).map(|j| vec![vec![j as f64; 2]]).collect();
    let ys = vec![vec![0.0; 2], vec![3.0; 2], vec![0.0; 2]];
    let dt = 0.1;
    let est = error_norm(&y0, &ys, 1, dt, &diff, &ks, &saved, Some(3), |_| 0.5);
    let vel = |i: usize, j: usize| match j {
        0 => v[i],
        3 => ys[1][i],
        _ => saved[j][0][i],
    };
    let mut want = (0.0, 0, Quantity::Position);
    for i in 0..2 {
        let dx: f64 = diff.iter().enumerate().map(|(j, c)| c * vel(i, j)).sum();
        let dv: f64 = diff.iter().zip(&ks).map(|(c, k)| c * k.a[0][i]).sum();
        let du: f64 = diff.iter().zip(&ks).map(|(c, k)| c * k.du[i]).sum();
        let cs = ks[0].cs[i];
        for (e, q) in [
            ((dt * dx).abs() / 0.5, Quantity::Position),
            ((dt * dv).abs() / (cs + v[i].abs()), Quantity::Velocity),
            ((dt * du).abs() / u[i].abs().max(cs * cs), Quantity::Energy),
        ] {
            if e > want.0 {
                want = (e, i, q);
            }
        }
    }
    assert!(want.0 > 0.0);
    assert!(
        (est.worst - want.0).abs() <= 1e-15 * want.0,
        "{est:?} vs {want:?}"
    );
    assert_eq!(
        (est.culprit.particle, est.culprit.quantity),
        (want.1, want.2)
    );
}

/// The low-storage Shu–Osher form of Heun and SSP-RK3 is the Butcher form: the α_s give the
/// weights b (Y_s = y0 + dt Σ_j a_sj k_j with a from the α recursion), and one step of each
/// form agrees to round-off on the twist (u and extra columns) and on the oscillator
/// (positions from the stage velocities); the Shu–Osher form keeps no stage derivative.
#[test]
fn shu_osher_form_is_the_butcher_form_and_keeps_no_derivative() {
    for kind in [IntegratorKind::Rk2, IntegratorKind::SspRk3LowStorage] {
        let t = Tableau::of(kind);
        let alpha = t.shu_osher.clone().expect("Shu–Osher form");
        // weights implied by the recursion: Y_s = α_s y0 + (1 − α_s)(Y_{s−1} + dt k_{s−1}),
        // with c[s][j] the coefficient of dt k_j in Y_s
        let n = alpha.len();
        let mut c = vec![vec![0.0; n]; n + 1];
        for s in 1..=n {
            let beta = 1.0 - alpha[s - 1];
            for j in 0..n {
                c[s][j] = beta * c[s - 1][j];
            }
            c[s][s - 1] += beta;
        }
        for (s, row) in t.a.iter().enumerate() {
            for (j, &a) in row.iter().enumerate() {
                assert!((c[s][j] - a).abs() < 1e-15, "{kind:?}: a[{s}][{j}]");
            }
        }
        for (j, &b) in t.b.iter().enumerate() {
            assert!((c[n][j] - b).abs() < 1e-15, "{kind:?}: b[{j}]");
        }
        let butcher = Tableau {
            shu_osher: None,
            ..t.clone()
        };
        let y0 = [1.0, 0.2];
        let mut a = Ode {
            y: y0.iter().map(|&v| vec![v]).collect(),
            f: twist,
        };
        let mut b = Ode {
            y: y0.iter().map(|&v| vec![v]).collect(),
            f: twist,
        };
        let mut osc_a = Oscillator {
            y: vec![vec![1.0], vec![0.0]],
        };
        let mut osc_b = Oscillator {
            y: vec![vec![1.0], vec![0.0]],
        };
        for _ in 0..10 {
            let (st, ks, _, saved) = stage_values(&t, &mut a, 0.1);
            assert_eq!(st, Stages::Solved, "{kind:?}");
            assert!(ks.is_empty() && saved.iter().all(Vec::is_empty), "{kind:?}");
            a.y = step(&t, &mut a, 0.1);
            b.y = step(&butcher, &mut b, 0.1);
            osc_a.y = step(&t, &mut osc_a, 0.1);
            osc_b.y = step(&butcher, &mut osc_b, 0.1);
        }
        for (p, q) in a.y.iter().chain(&osc_a.y).zip(b.y.iter().chain(&osc_b.y)) {
            let d = (p[0] - q[0]).abs();
            println!("{kind:?}: Shu–Osher − Butcher after 10 steps {d:.1e}");
            assert!(d < 1e-14, "{kind:?}: {} against {}", p[0], q[0]);
        }
    }
}
