//! Physical viscosity (paper §3.4, Flebbe et al. 1994) against analytic viscous flows.

use jetsph::config::load_str;
use jetsph::particles::Field;
use jetsph::sim::Simulation;
use std::path::Path;

/// 2-D Taylor–Green vortex, v = U (sin kx cos ky, −cos kx sin ky), with its own pressure field,
/// in a periodic unit box at Mach 0.085 (Re = 10): its kinetic energy decays as exp(−4 ν k² t).
/// Measured over the first 0.1 s (0.16 e-foldings): later, the particle disorder that plain
/// SPH develops along the vortex's stagnation lines adds a numerical dissipation that grows in
/// time (visible in the inviscid run; PySPH's notes report the same for its WCSPH scheme).
/// That numerical dissipation adds to the physical one, so the error is signed: the rate
/// exceeds 4νk² by less than 2 % (measured +1.48 %), and the inviscid run decays, at less than
/// 3 % of 4νk² (measured 2.07 %). ν 30 % low would give −30 %.
#[test]
fn taylor_green_decays_at_the_analytic_rate() {
    let (rho, p, u0, nu) = (1.0, 1.0, 0.1, 0.01);
    let text = format!(
        r#"
[scene]
name = "tg"
dimension = 2
[domain]
min = [0.0, 0.0]
max = [1.0, 1.0]
boundary = ["periodic", "periodic"]
[kernel]
kind = "wendland_c4"
neighbours = 40.0
[hydro]
density = "summation"
calibrate_masses = true
[[fluids]]
name = "gas"
eos = {{ kind = "ideal_gas", gamma = 1.4 }}
viscosity = {{ shear = {eta} }}
[[regions]]
fluid = "gas"
min = [0.0, 0.0]
max = [1.0, 1.0]
particles = [50, 50]
rho = {rho}
p = {p}
perturbation = {{ kind = "taylor_green", amplitude = {u0} }}
[time]
t_end = 1.0
integrator = "rk4"
cfl = 0.3
"#,
        eta = nu * rho
    );
    let ke = |s: &Simulation| -> f64 {
        let (m, vx, vy) = (
            s.store.get(Field::M),
            s.store.get(Field::Vx),
            s.store.get(Field::Vy),
        );
        (0..m.len())
            .map(|i| 0.5 * m[i] * (vx[i] * vx[i] + vy[i] * vy[i]))
            .sum()
    };
    let decay = |overrides: &[String]| -> (f64, u64) {
        let l = load_str(&text, Path::new("tg.toml"), overrides).unwrap();
        let mut sim = Simulation::new(&l).unwrap();
        let (t1, t2) = (0.0, 0.1);
        let e1 = ke(&sim);
        while sim.t < t2 {
            sim.advance(t2).unwrap();
        }
        ((e1 / ke(&sim)).ln() / (t2 - t1), sim.step)
    };
    let k = 2.0 * std::f64::consts::PI;
    let exact = 4.0 * nu * k * k;
    let (rate, steps) = decay(&[]);
    let (inviscid, _) = decay(&["fluids.0.viscosity.shear=0.0".to_string()]);
    println!(
        "Taylor–Green: kinetic-energy decay rate {rate:.5} /s, analytic 4νk² = {exact:.5} /s, error {:.3} % ({steps} steps); inviscid run {inviscid:.5} /s",
        100.0 * (rate / exact - 1.0)
    );
    let err = rate / exact - 1.0;
    println!(
        "Taylor–Green: signed rate error {:+.3} % (bound 0 ... +2 %); inviscid rate {:.3} % of 4νk² (bound 0 ... 3 %)",
        100.0 * err,
        100.0 * inviscid / exact
    );
    assert!(err > 0.0 && err < 0.02, "decay rate {rate} vs {exact}");
    assert!(
        inviscid > 0.0 && inviscid < 0.03 * exact,
        "inviscid decay {inviscid} against {exact}"
    );
}

/// A periodic-in-x channel 0 < y < L of viscous gas (ν = 1 m²/s, c = 10 m/s, ρ = 1) between
/// no-slip walls, 12 × 40 particles, Wendland C4 with 40 neighbours; `extra` adds TOML lines to
/// `[domain]` and `[hydro]`. Runs to each of `times` (in L²/ν) and returns the particles'
/// (y, v_x, v_y) there.
fn channel(
    name: &str,
    domain_extra: &str,
    hydro_extra: &str,
    op: &str,
    times: &[f64],
) -> Vec<ChannelRun> {
    let (l, nu, c, gamma) = (1.0f64, 1.0f64, 10.0f64, 1.4f64);
    let (nx, ny) = (12usize, 40usize);
    let dx = l / ny as f64;
    let text = format!(
        r#"
[scene]
name = "{name}"
dimension = 2
[domain]
min = [0.0, 0.0]
max = [{w}, {l}]
boundary = ["periodic", "no_slip_wall"]
{domain_extra}
[kernel]
kind = "wendland_c4"
neighbours = 40.0
[hydro]
density = "summation"
viscous_operator = "{op}"
{hydro_extra}
[[fluids]]
name = "gas"
eos = {{ kind = "ideal_gas", gamma = {gamma} }}
viscosity = {{ shear = {nu} }}
[[regions]]
fluid = "gas"
min = [0.0, 0.0]
max = [{w}, {l}]
particles = [{nx}, {ny}]
rho = 1.0
p = {p}
[time]
t_end = 1.0
integrator = "rk2"
cfl = 0.2
"#,
        w = nx as f64 * dx,
        p = c * c / gamma
    );
    let ld = load_str(&text, Path::new(&format!("{name}.toml")), &[]).unwrap();
    let mut sim = Simulation::new(&ld).unwrap();
    times
        .iter()
        .map(|&tau| {
            let t_end = tau * l * l / nu;
            while sim.t < t_end {
                sim.advance(t_end).unwrap();
            }
            ChannelRun {
                y: sim.store.get(Field::Y).to_vec(),
                vx: sim.store.get(Field::Vx).to_vec(),
                vy: sim.store.get(Field::Vy).to_vec(),
                t: sim.t,
                steps: sim.step,
                dx,
            }
        })
        .collect()
}

struct ChannelRun {
    y: Vec<f64>,
    vx: Vec<f64>,
    vy: Vec<f64>,
    t: f64,
    steps: u64,
    dx: f64,
}

impl ChannelRun {
    /// (largest error of the profile — v_x averaged over each particle row — and of any single
    /// particle, both relative to `scale`; largest |v_y| / scale).
    fn errors(&self, exact: impl Fn(f64, f64) -> f64, scale: f64) -> (f64, f64, f64) {
        let mut rows = std::collections::BTreeMap::new();
        let (mut worst, mut vy) = (0.0f64, 0.0f64);
        for i in 0..self.y.len() {
            let e = self.vx[i] - exact(self.y[i], self.t);
            worst = worst.max(e.abs() / scale);
            vy = vy.max(self.vy[i].abs() / scale);
            rows.entry((self.y[i] / self.dx).floor() as i64)
                .or_insert_with(Vec::new)
                .push(e);
        }
        let profile = rows
            .values()
            .map(|e| (e.iter().sum::<f64>() / e.len() as f64).abs() / scale)
            .fold(0.0, f64::max);
        (profile, worst, vy)
    }
}

/// The bounds one channel flow is held to (fractions of the reference speed).
struct ChannelBounds {
    /// The early comparison time, in L²/ν, while the transient still depends on ν.
    early: f64,
    /// The split operator's profile error at `early`.
    early_profile: f64,
    /// The split operator's profile error at 0.6 L²/ν.
    late_profile: f64,
    /// The nested operator's largest particle error at 0.6 L²/ν is above this (it fails).
    nested_particle_above: f64,
}

/// Run the channel with both viscous operators, to `b.early` and on to 0.6 L²/ν, and compare
/// with `exact(y, t, ν)` (relative to `scale`). The split operator's profile must meet both
/// bounds, and the early bound must be tighter than the distance between the exact profiles
/// for ν and 0.7 ν (so a viscosity 30 % low would fail it). The nested operator must show its
/// 2Δx null mode (see `hydro.viscous_operator`): a particle error above the stated threshold.
fn check_channel(
    name: &str,
    domain_extra: &str,
    hydro_extra: &str,
    exact: impl Fn(f64, f64, f64) -> f64 + Copy,
    scale: f64,
    b: ChannelBounds,
) {
    let late = 0.6;
    // the exact profiles for ν and 0.7 ν at the early time, at the particle rows
    let dx = 1.0 / 40.0;
    let low_nu = (0..40)
        .map(|j| {
            let y = (j as f64 + 0.5) * dx;
            (exact(y, b.early, 1.0) - exact(y, b.early, 0.7)).abs() / scale
        })
        .fold(0.0, f64::max);
    println!(
        "{name}: at t = {} L²/ν the exact profiles for ν and 0.7 ν differ by {:.2} % (early bound {:.2} %)",
        b.early,
        100.0 * low_nu,
        100.0 * b.early_profile
    );
    assert!(
        b.early_profile < low_nu,
        "{name}: the early bound {} would pass ν 30 % low ({low_nu})",
        b.early_profile
    );
    for op in ["split", "nested"] {
        let runs = channel(
            &name.to_lowercase(),
            domain_extra,
            hydro_extra,
            op,
            &[b.early, late],
        );
        let mut errs = Vec::new();
        for run in &runs {
            let e = run.errors(|y, t| exact(y, t, 1.0), scale);
            println!(
                "{name} ({op} operator): profile error {:.3} %, largest particle error {:.3} %, largest |v_y| {:.2} % (of the reference speed) at t = {:.2} s ({} steps)",
                100.0 * e.0,
                100.0 * e.1,
                100.0 * e.2,
                run.t,
                run.steps
            );
            errs.push(e);
        }
        if op == "split" {
            for (k, bound) in [(0, b.early_profile), (1, b.late_profile)] {
                println!(
                    "{name} split, t = {:.2}: profile error {:.3} % (bound {:.2} %)",
                    runs[k].t,
                    100.0 * errs[k].0,
                    100.0 * bound
                );
                assert!(
                    errs[k].0 < bound,
                    "{name} profile error {} at t = {} (bound {bound})",
                    errs[k].0,
                    runs[k].t
                );
            }
        } else {
            println!(
                "{name} nested, t = {:.2}: largest particle error {:.3} % (must exceed {:.1} %)",
                runs[1].t,
                100.0 * errs[1].1,
                100.0 * b.nested_particle_above
            );
            assert!(
                errs[1].1 > b.nested_particle_above,
                "{name}: the nested operator's null mode is gone ({} <= {})",
                errs[1].1,
                b.nested_particle_above
            );
        }
    }
}

/// Plane Couette flow started from rest: the lower wall (y = 0) is fixed, the upper (y = L)
/// moves at U = 1 m/s (Re = 1). The exact transient (e.g. Morris, Fox & Zhu 1997, eq. 21) is
/// v(y,t) = U y/L + Σ_n (2U/(nπ)) (−1)^n sin(nπy/L) exp(−n²π²νt/L²). Split operator, profile
/// (row averages) against U: at t = 0.1 L²/ν within 0.25 % (measured 0.17 %; ν 30 % low is
/// 8.6 % away), at 0.6 L²/ν within 0.96 % (measured 0.63 %). The paper's nested operator is
/// worse: a particle error above 1.5 % at 0.6 L²/ν (measured 2.23 %, the split operator's
/// 0.63 %). Before stage positions were wrapped for the pair search (issue 13), particles that
/// crossed the periodic boundary inside a step saw their neighbours a period away, and the
/// largest particle errors read 10.9–11.3 % (nested) and 2.1 % (split): those were that bug.
#[test]
fn couette_flow_reaches_the_analytic_profile() {
    let (l, u) = (1.0f64, 1.0f64);
    let pi = std::f64::consts::PI;
    let exact = |y: f64, t: f64, nu: f64| -> f64 {
        let mut v = u * y / l;
        for n in 1..400 {
            let nf = n as f64;
            let s = if n % 2 == 0 { 1.0 } else { -1.0 };
            v += 2.0 * u / (nf * pi)
                * s
                * (nf * pi * y / l).sin()
                * (-(nf * pi).powi(2) * nu * t / (l * l)).exp();
        }
        v
    };
    let wall = r#"moving_walls = [{ axis = 1, side = "max", velocity = [1.0, 0.0] }]"#;
    let b = ChannelBounds {
        early: 0.1,
        early_profile: 0.0025,
        late_profile: 0.0096,
        nested_particle_above: 0.015,
    };
    check_channel("Couette", wall, "", exact, u, b);
}

/// Plane Poiseuille flow from rest between fixed no-slip walls at y = 0 and y = L, driven by a
/// body force g = 8 m/s² along x (centre-line speed 1 m/s, Re = 1). Exact transient (Morris,
/// Fox & Zhu 1997, eq. 22): v(y,t) = g y (L − y)/(2ν) − Σ_{n odd} 4gL²/(νπ³n³) sin(nπy/L)
/// exp(−n²π²νt/L²). Split operator, profile against the centre-line speed: at 0.1 L²/ν within
/// 0.2 % (measured 0.14 %; ν 30 % low is 7.5 % away), at 0.6 L²/ν within 0.88 % (measured
/// 0.60 %). Nested operator: a particle error above 20 % at 0.6 L²/ν (measured 27.0 %; 30.7 %
/// before stage positions were wrapped for the pair search).
#[test]
fn poiseuille_flow_reaches_the_analytic_profile() {
    let (l, nu0) = (1.0f64, 1.0f64);
    let g = 8.0 * nu0 / (l * l);
    let pi = std::f64::consts::PI;
    let exact = |y: f64, t: f64, nu: f64| -> f64 {
        let mut v = g * y * (l - y) / (2.0 * nu);
        for n in (1..800).step_by(2) {
            let nf = n as f64;
            v -= 4.0 * g * l * l / (nu * pi.powi(3) * nf.powi(3))
                * (nf * pi * y / l).sin()
                * (-(nf * pi).powi(2) * nu * t / (l * l)).exp();
        }
        v
    };
    let vmax = g * l * l / (8.0 * nu0);
    let b = ChannelBounds {
        early: 0.1,
        early_profile: 0.002,
        late_profile: 0.0088,
        nested_particle_above: 0.2,
    };
    check_channel(
        "Poiseuille",
        "",
        &format!("body_force = [{g}, 0.0]"),
        exact,
        vmax,
        b,
    );
}
