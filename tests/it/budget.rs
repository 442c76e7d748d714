//! Open-system budgets (`jetsph::sim::budget`): initial + injected + boundary − final.
//! Mass and momentum close to round-off in the quick Diesel jet (nozzle injection, walls, the
//! symmetry axis, wall reflections) and in a closed periodic box; the energy residual is the
//! integrator's error and falls with the step at its order.

use jetsph::config::load;
use jetsph::sim::{Report, Simulation};
use std::path::Path;

fn scene(file: &str, sets: &[&str]) -> Simulation {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(file);
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Simulation::new(&load(&path, &sets).unwrap()).unwrap()
}

fn run_to_end(sim: &mut Simulation) -> Report {
    let t_end = sim.scene.time.t_end;
    while sim.t < t_end {
        sim.advance(t_end).unwrap();
    }
    sim.budget_report().expect("a budget")
}

fn show(what: &str, r: &Report) {
    let line = |q: &str, l: &jetsph::sim::budget::Line| {
        println!(
            "{what} {q}: initial {:+.6e} injected {:+.6e} boundary {:+.6e} final {:+.6e} \
             residual {:+.3e} (relative {:.3e})",
            l.initial, l.injected, l.boundary, l.final_, l.residual, l.residual_relative
        )
    };
    line("mass", &r.mass);
    for (d, l) in r.momentum.iter().enumerate() {
        line(&format!("momentum[{d}]"), l);
    }
    line("energy", &r.energy);
    println!(
        "{what}: flow work p·V of what entered {:.6e} (inside the boundary work); reflections' \
         impulse {:?}, work {:.3e}",
        r.flow_work, r.reflected_impulse, r.reflected_energy
    );
}

/// The quick jet (`configs/diesel_quick.toml` in a 0.3 mm box, 0.15 µs: six buffer layers
/// released): the mass budget (injected = Σ m of the released particles) and the momentum
/// budget (injected m v at release, the walls', symmetry axis' and buffer neighbours' impulse
/// with the integrator's weights, the reflections' flips) close to ≤ 1e-9 of the largest term.
#[test]
fn quick_jet_budget_closes_mass_and_momentum() {
    let mut sim = scene(
        "configs/diesel_quick.toml",
        &[
            "domain.max=[0.3e-3, 0.3e-3]",
            "regions.0.max=[0.3e-3, 0.3e-3]",
            "time.t_end=0.15e-6",
        ],
    );
    let r = run_to_end(&mut sim);
    show("quick jet", &r);
    assert!(r.mass.injected > 0.0, "nothing injected");
    assert!(r.momentum[0].injected > 0.0 && r.energy.injected > 0.0);
    assert_eq!(r.mass.boundary, 0.0);
    assert!(
        r.mass.residual_relative <= 1e-9,
        "mass residual {:e}",
        r.mass.residual_relative
    );
    for (d, l) in r.momentum.iter().enumerate() {
        assert!(l.boundary != 0.0, "no boundary impulse on axis {d}");
        assert!(
            l.residual_relative <= 1e-9,
            "momentum[{d}] residual {:e} of the largest term",
            l.residual_relative
        );
    }
    assert!(r.energy.residual.is_finite());
}

/// A closed periodic box (`configs/box_2d.toml`, Taylor–Green, 40 × 40, 0.02 s): nothing
/// injected, no boundary impulse beyond round-off; the mass residual is 0 and the momentum
/// residual ≤ 1e-9 of Σ m|v|.
#[test]
fn periodic_box_budget_closes_mass_and_momentum() {
    let mut sim = scene(
        "configs/box_2d.toml",
        &[
            "regions.0.particles=[40, 40]",
            "kernel.neighbours=30.0",
            "time.t_end=0.02",
        ],
    );
    let r = run_to_end(&mut sim);
    show("periodic box", &r);
    assert_eq!(r.mass.injected, 0.0);
    assert_eq!(r.mass.residual, 0.0);
    for (d, l) in r.momentum.iter().enumerate() {
        assert!(
            l.residual_relative <= 1e-9,
            "momentum[{d}] residual {:e}",
            l.residual_relative
        );
    }
}

/// The energy residual of fixed steps dt, dt/2, dt/4 (dt_max below the CFL limit; dyadic, so
/// that eight, 16 and 32 steps, or 16, 32 and 64 for the jet, end exactly at t_end) falls at least at the integrator's order
/// p and at most one order faster: the ratio of successive residuals lies in
/// [0.75 · 2^p, 1.25 · 2^(p+1)], for Heun (RK2, Shu–Osher form, p = 2) and SSP-RK3 (p = 3),
/// in the closed periodic box (the right-hand side conserves energy, so the residual is the
/// time integration's; on such oscillatory flows Heun's energy error is one order better than
/// its order, |R(iω dt)|² = 1 + (ω dt)⁴/4) and in the quick jet's first steps (nozzle, walls,
/// reflections: the boundary work booked with the stage weights).
#[test]
fn energy_residual_falls_at_the_integrators_order() {
    let cases: [(&str, &[&str], f64, f64); 2] = [
        (
            "configs/box_2d.toml",
            &[
                "regions.0.particles=[40, 40]",
                "kernel.neighbours=30.0",
                "time.cfl=0.9",
            ],
            2f64.powi(-5),
            2f64.powi(-2),
        ),
        (
            "configs/diesel_quick.toml",
            &[
                "domain.max=[0.3e-3, 0.3e-3]",
                "regions.0.max=[0.3e-3, 0.3e-3]",
                "time.cfl=0.9",
            ],
            // dt from 2^-29 s (16 steps): at 2^-28 (8 steps, CFL ≈ 0.9) SSP-RK3's first ratio is
            // pre-asymptotic since the calibrated nozzle and channel ghosts (5.97, then 7.79 at
            // the next halving)
            2f64.powi(-29),
            2f64.powi(-25),
        ),
    ];
    for (file, sets, dt, t_end) in cases {
        for (integrator, order) in [("rk2", 2), ("ssp_rk3", 3)] {
            let mut res = Vec::new();
            for k in 0..3 {
                let h = dt / f64::from(1 << k);
                let mut all: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
                all.push(format!("time.integrator=\"{integrator}\""));
                all.push(format!("time.dt_max={h:e}"));
                all.push(format!("time.t_end={t_end:e}"));
                let refs: Vec<&str> = all.iter().map(|s| s.as_str()).collect();
                let mut sim = scene(file, &refs);
                let r = run_to_end(&mut sim);
                let steps = sim.step;
                assert!(
                    sim.dts.iter().all(|&d| (d / h - 1.0).abs() < 1e-6),
                    "{file} {integrator}: steps not fixed at {h:e}"
                );
                println!(
                    "{file} {integrator}: dt {h:.3e} ({steps} steps): energy residual \
                     {:+.4e} (relative {:.3e}), momentum {:.2e}",
                    r.energy.residual,
                    r.energy.residual_relative,
                    r.momentum_residual()
                );
                res.push(r.energy.residual.abs());
            }
            let want = f64::from(1 << order);
            for k in 0..2 {
                let ratio = res[k] / res[k + 1];
                println!(
                    "{file} {integrator}: ratio {ratio:.3} (2^{order} = {want}; bounds {} .. {})",
                    0.75 * want,
                    2.5 * want
                );
                assert!(
                    ratio >= 0.75 * want && ratio <= 1.25 * 2.0 * want,
                    "{file} {integrator}: energy residual ratio {ratio} at dt/{} (order {order}: \
                     want {} .. {})",
                    1 << k,
                    0.75 * want,
                    2.5 * want
                );
            }
        }
    }
}

/// `hydro.relaxation` (velocity damping −γ v while a step starts before `until`): in the closed
/// periodic box moving at a uniform (1, 0.5) plus its Taylor–Green field, internal forces
/// cancel, so the total momentum P obeys dP/dt = −γ P and each Heun step multiplies it by
/// 1 − γ dt + (γ dt)²/2 exactly (to round-off: ≤ 1e-12 of P). A step ends exactly at `until`;
/// after it P is constant (≤ 1e-12 of P₀); the damping's impulse is booked as boundary work, so
/// the momentum budget closes to ≤ 1e-9.
#[test]
fn relaxation_damps_momentum_at_heuns_factor_and_books_it() {
    let (rate, until) = (10.0, 0.06);
    let mut sim = scene(
        "configs/box_2d.toml",
        &[
            "regions.0.particles=[20, 20]",
            "kernel.neighbours=30.0",
            "regions.0.velocity=[1.0, 0.5]",
            "time.t_end=0.08",
            &format!("hydro.relaxation.rate={rate}"),
            &format!("hydro.relaxation.until={until}"),
        ],
    );
    let momentum = |s: &Simulation| -> [f64; 2] {
        let m = s.store.get(jetsph::particles::Field::M);
        std::array::from_fn(|d| {
            let v = s.store.get(jetsph::particles::Field::vel(d));
            m.iter().zip(v).map(|(m, v)| m * v).sum()
        })
    };
    let p0 = momentum(&sim);
    let mut expect = p0;
    let mut hit_until = false;
    let t_end = sim.scene.time.t_end;
    while sim.t < t_end {
        let damped = sim.t < until;
        let dt = sim.advance(t_end).unwrap();
        let p = momentum(&sim);
        if damped {
            let g = rate * dt;
            assert!(g <= 0.3, "γ dt = {g}: take a smaller rate for this check");
            for d in 0..2 {
                expect[d] *= 1.0 - g + 0.5 * g * g;
            }
            hit_until |= sim.t == until;
        }
        for d in 0..2 {
            assert!(
                (p[d] - expect[d]).abs() <= 1e-12 * p0[d].abs(),
                "t = {}: P[{d}] = {:e}, Heun's factor gives {:e}",
                sim.t,
                p[d],
                expect[d]
            );
        }
    }
    assert!(hit_until, "no step ended at until = {until}");
    // the damping acted: Heun's factors lie above e^{−γ dt} each (1 − g + g²/2 > e^{−g}),
    // within 1 % of it at γ dt ≤ 0.3
    let (ratio, exact) = (expect[0] / p0[0], (-rate * until).exp());
    assert!(
        ratio >= exact && ratio <= 1.01 * exact,
        "P/P₀ = {ratio} against e^(−γ until) = {exact}"
    );
    let r = sim.budget_report().expect("a budget");
    show("relaxed box", &r);
    for (d, l) in r.momentum.iter().take(2).enumerate() {
        assert!(l.boundary < 0.0, "no damping impulse booked on axis {d}");
        assert!(
            l.residual_relative <= 1e-9,
            "momentum[{d}] residual {:e}",
            l.residual_relative
        );
    }
}
