//! Measuring a capillary oscillation's period (`tests/it/capillary.rs` and the study
//! `examples/capillary_study.rs`, which include this file): the mode's amplitude after every
//! step, its zero crossings, the period and decay against Lamb's exact frequency.

use jetsph::config::{load, LoadedScene, Perturbation};
use jetsph::particles::Field;
use jetsph::sim::Simulation;
use jetsph::validation::capillary::{drop_omega, wave_omega};
use std::f64::consts::PI;
use std::path::Path;
use std::time::Instant;

/// Which mode's amplitude to follow.
#[derive(Clone, Copy)]
pub enum Mode {
    /// The drop's quadrupole: δ = Σ m((x − x_c)² − (y − y_c)²)/(M R) over the liquid, the
    /// radial amplitude of r = R + δ cos 2θ (∫(x² − y²) dA = π R⁴ δ/R to first order).
    Drop { center: [f64; 2], radius: f64 },
    /// The wave's first Fourier mode: a = 2 Σ (m/ρ_l) cos(k(x − x_min))/L over the liquid,
    /// the amplitude of y = y0 + a cos kx (the liquid volume's cos kx moment).
    Wave { x_min: f64, lx: f64, rho: f64 },
}

/// What one run measured.
pub struct Measured {
    /// Period from the zero crossings, and the exact one.
    pub period: f64,
    pub exact: f64,
    /// Largest |amplitude| and the linear theory's A/ω.
    pub peak: f64,
    pub peak_exact: f64,
    /// Decay rate γ: the least-squares slope of ln|a| at the extrema between crossings.
    pub decay: f64,
    /// The sampled series (t, amplitude).
    pub series: Vec<(f64, f64)>,
    /// Particles, steps and wall time (one thread).
    pub n: usize,
    pub steps: u64,
    pub wall: f64,
}

/// Loads `configs/<name>.toml` with `set`.
pub fn scene(name: &str, set: &[&str]) -> LoadedScene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("configs/{name}.toml"));
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    load(&path, &set).unwrap()
}

/// The mode, its exact angular frequency and the perturbation's speed A, from the scene: the
/// liquid is regions[0] and the fluid around it regions[1]; σ is the first pair's.
pub fn mode_of(l: &LoadedScene) -> (Mode, f64, f64) {
    let s = &l.scene;
    let sigma = s.hydro.surface_tension.as_ref().unwrap()[0].sigma;
    let (r0, r1) = (&s.regions[0], &s.regions[1]);
    match r0.perturbation.as_ref().unwrap() {
        Perturbation::CapillaryDrop {
            amplitude,
            center,
            radius,
            mode,
        } => (
            Mode::Drop {
                center: [center[0], center[1]],
                radius: *radius,
            },
            drop_omega(*mode, sigma, r0.rho, r1.rho, *radius),
            *amplitude,
        ),
        Perturbation::CapillaryWave { amplitude, y0 } => {
            let lx = s.domain.max[0] - s.domain.min[0];
            let k = 2.0 * PI / lx;
            let (h1, h2) = (y0 - s.domain.min[1], s.domain.max[1] - y0);
            (
                Mode::Wave {
                    x_min: s.domain.min[0],
                    lx,
                    rho: r0.rho,
                },
                wave_omega(sigma, k, r0.rho, h1, r1.rho, h2),
                *amplitude,
            )
        }
        _ => panic!("regions[0] needs a capillary_drop or capillary_wave perturbation"),
    }
}

/// The mode's amplitude now (liquid = fluid index of regions[0]).
pub fn amplitude(sim: &Simulation, mode: Mode, liquid: u64) -> f64 {
    let (x, y, m) = (
        sim.store.get(Field::X),
        sim.store.get(Field::Y),
        sim.store.get(Field::M),
    );
    let fl = sim.store.col(Field::Fluid).u64();
    let (mut sum, mut mass) = (0.0, 0.0);
    for i in 0..m.len() {
        if fl[i] != liquid {
            continue;
        }
        mass += m[i];
        sum += m[i]
            * match mode {
                Mode::Drop { center, .. } => {
                    (x[i] - center[0]).powi(2) - (y[i] - center[1]).powi(2)
                }
                Mode::Wave { x_min, lx, .. } => (2.0 * PI * (x[i] - x_min) / lx).cos(),
            };
    }
    match mode {
        Mode::Drop { radius, .. } => sum / (mass * radius),
        Mode::Wave { lx, rho, .. } => 2.0 * sum / (rho * lx),
    }
}

/// Times where the series crosses zero (linear interpolation), with hysteresis against the
/// particle noise: a crossing counts once the series has reached a quarter of its peak with
/// the other sign since the last one (the start, a(0) = 0, is not a crossing).
pub fn zero_crossings(t: &[f64], a: &[f64]) -> Vec<f64> {
    let th = 0.25 * a.iter().fold(0.0f64, |p, v| p.max(v.abs()));
    let mut out = Vec::new();
    let mut armed = 0.0; // sign of the last excursion beyond ±th
    for k in 1..a.len() {
        if armed != 0.0 && (a[k] < 0.0) == (armed > 0.0) {
            out.push(t[k - 1] + (t[k] - t[k - 1]) * a[k - 1] / (a[k - 1] - a[k]));
            armed = 0.0;
        }
        if a[k].abs() > th && (armed == 0.0) {
            armed = a[k].signum();
        }
    }
    out
}

/// Runs the scene to `periods` exact periods on one thread, recording the mode's amplitude
/// after every step (the steps are the scene's own: sampling does not clip them); the period
/// is twice the least-squares slope of the zero crossings' times against their index (half
/// periods of the damped sine), over the crossings after the start.
pub fn measure(name: &str, set: &[&str], periods: f64) -> Measured {
    let l = scene(name, set);
    let (mode, omega, speed) = mode_of(&l);
    let exact = 2.0 * PI / omega;
    let liquid = l
        .scene
        .fluids
        .iter()
        .position(|f| f.name == l.scene.regions[0].fluid)
        .unwrap() as u64;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    pool.install(|| {
        let start = Instant::now();
        let mut sim = Simulation::new(&l).unwrap();
        let (mut ts, mut amps) = (vec![0.0], vec![amplitude(&sim, mode, liquid)]);
        let t_end = periods * exact;
        while sim.t < t_end {
            sim.advance(t_end).unwrap();
            ts.push(sim.t);
            amps.push(amplitude(&sim, mode, liquid));
        }
        let wall = start.elapsed().as_secs_f64();
        let (period, decay) = period_and_decay(name, &ts, &amps);
        let peak = amps.iter().fold(0.0f64, |p, a| p.max(a.abs()));
        Measured {
            decay,
            period,
            exact,
            peak,
            peak_exact: speed / omega,
            series: ts.iter().copied().zip(amps.iter().copied()).collect(),
            n: sim.store.len(),
            steps: sim.step,
            wall,
        }
    })
}

/// The period (twice the least-squares slope of the zero crossings' times against their index)
/// and the decay rate γ (the least-squares slope of −ln|a| at the extrema between crossings)
/// of a sampled series.
pub fn period_and_decay(name: &str, ts: &[f64], amps: &[f64]) -> (f64, f64) {
    let c = zero_crossings(ts, amps);
    println!("{name}: zero crossings at {c:.4?}");
    assert!(c.len() >= 2, "{name}: only {} zero crossings", c.len());
    // least-squares slope of t_j against j
    let n = c.len() as f64;
    let jm = (n - 1.0) / 2.0;
    let tm = c.iter().sum::<f64>() / n;
    let (mut num, mut den) = (0.0, 0.0);
    for (j, t) in c.iter().enumerate() {
        num += (j as f64 - jm) * (t - tm);
        den += (j as f64 - jm).powi(2);
    }
    let period = 2.0 * num / den;
    // the extrema: the largest |a| before the first crossing and between crossings
    let mut ext = Vec::new();
    let mut lo = 0.0;
    for &hi in &c {
        let (mut tb, mut ab) = (0.0, 0.0f64);
        for k in 0..ts.len() {
            if ts[k] > lo && ts[k] < hi && amps[k].abs() > ab {
                (tb, ab) = (ts[k], amps[k].abs());
            }
        }
        ext.push((tb, ab.ln()));
        lo = hi;
    }
    let (n, xm) = (
        ext.len() as f64,
        ext.iter().map(|e| e.0).sum::<f64>() / ext.len() as f64,
    );
    let ym = ext.iter().map(|e| e.1).sum::<f64>() / n;
    let sxy: f64 = ext.iter().map(|e| (e.0 - xm) * (e.1 - ym)).sum();
    let sxx: f64 = ext.iter().map(|e| (e.0 - xm).powi(2)).sum();
    (period, -sxy / sxx)
}

/// Prints one row: the run, its period against the exact one, its amplitude, its cost.
pub fn row(tag: &str, m: &Measured) -> String {
    format!(
        "| {tag} | {} | {} | {:.4} | {:.4} | {:+.2} % | {:.4} | {:.4} | {:.2} | {:.1} |",
        m.n,
        m.steps,
        m.period,
        m.exact,
        100.0 * (m.period / m.exact - 1.0),
        m.peak,
        m.peak_exact,
        m.decay,
        m.wall
    )
}
