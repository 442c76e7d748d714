//! Measuring the Rayleigh–Plateau growth rate (`tests/it/rayleigh_plateau.rs` and the study
//! `examples/rayleigh_plateau_study.rs`, which include this file): the amplitude of the column's
//! cos kx mode after every step, the exponential fit over its linear range, the neck radius,
//! and the fragments the column leaves, against the inviscid two-fluid growth rate.

use jetsph::config::{load, LoadedScene, Perturbation};
use jetsph::particles::Field;
use jetsph::sim::fragments::{Spec, Stats};
use jetsph::sim::Simulation;
use jetsph::validation::rayleigh_plateau::rp_omega;
use std::f64::consts::PI;
use std::path::Path;
use std::time::Instant;

/// The column of a `rayleigh_plateau` scene: regions[0] is the liquid column (with `column`
/// and the perturbation), regions[1] the fluid around it.
#[derive(Clone, Copy, Debug)]
pub struct Column {
    /// Mean radius R, ε, x_min and the wavelength λ (the domain's x length).
    pub radius: f64,
    pub epsilon: f64,
    pub x_min: f64,
    pub lx: f64,
    /// How many copies of the simulated part make the whole column: 2 per symmetry plane
    /// (a wall face through the axis).
    pub copies: f64,
    /// The liquid's fluid index and the axis (y, z).
    pub liquid: u64,
    pub center: [f64; 2],
    /// σ of the scene's first surface-tension pair.
    pub sigma: f64,
    /// The exact growth rate (unbounded ambient) and with a coaxial wall at the box's
    /// half-width (y extent beyond the axis).
    pub omega: f64,
    pub omega_walled: f64,
}

/// Loads `configs/<name>.toml` with `set`.
pub fn scene(name: &str, set: &[&str]) -> LoadedScene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("configs/{name}.toml"));
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    load(&path, &set).unwrap()
}

/// The column, the symmetry copies and the exact growth rate, from the scene (σ: the first
/// pair's; ρ_l, ρ_g: regions[0] and regions[1]).
pub fn column_of(l: &LoadedScene) -> Column {
    let s = &l.scene;
    let sigma = s.hydro.surface_tension.as_ref().unwrap()[0].sigma;
    let (r0, r1) = (&s.regions[0], &s.regions[1]);
    let c = r0.column.as_ref().expect("regions[0] needs a column");
    assert!(matches!(
        r0.perturbation,
        Some(Perturbation::RayleighPlateau { .. }) | None
    ));
    let lx = s.domain.max[0] - s.domain.min[0];
    let k = 2.0 * PI / lx;
    let copies = (1..3)
        .filter(|&a| {
            s.domain.boundary[a] != jetsph::config::BoundaryKind::Periodic
                && c.center[a - 1] == s.domain.min[a]
        })
        .fold(1.0, |p, _| 2.0 * p);
    let half = s.domain.max[1] - c.center[0];
    let omega = |r_out: f64| rp_omega(sigma, k, c.radius, r0.rho, r1.rho, r_out).unwrap();
    Column {
        radius: c.radius,
        epsilon: c.epsilon,
        x_min: s.domain.min[0],
        lx,
        copies,
        liquid: s.fluids.iter().position(|f| f.name == r0.fluid).unwrap() as u64,
        center: [c.center[0], c.center[1]],
        sigma,
        omega: omega(f64::INFINITY),
        omega_walled: omega(half),
    }
}

/// The mode's amplitude η now: r = R + η cos kx gives the whole column's cross-section
/// A(x) = π(R² + 2Rη cos kx + η² cos² kx), whose cos kx moment is π R η λ exactly, so
/// η = copies · Σ_liquid (m/ρ) cos(k(x − x_min)) / (π R λ); and the neck: the least radius
/// √(copies · V_bin/(π Δ)) over `bins` slices of width Δ = λ/bins.
pub fn amplitude(sim: &Simulation, c: &Column, bins: usize) -> (f64, f64) {
    let (x, m, rho) = (
        sim.store.get(Field::X),
        sim.store.get(Field::M),
        sim.store.get(Field::Rho),
    );
    let fl = sim.store.col(Field::Fluid).u64();
    let mut sum = 0.0;
    let mut slice = vec![0.0; bins];
    for i in 0..m.len() {
        if fl[i] != c.liquid {
            continue;
        }
        let v = m[i] / rho[i];
        let u = (x[i] - c.x_min) / c.lx;
        sum += v * (2.0 * PI * u).cos();
        let b = ((u - u.floor()) * bins as f64) as usize;
        slice[b.min(bins - 1)] += v;
    }
    let width = c.lx / bins as f64;
    let neck = slice
        .iter()
        .map(|v| (c.copies * v / (PI * width)).sqrt())
        .fold(f64::INFINITY, f64::min);
    (c.copies * sum / (PI * c.radius * c.lx), neck)
}

/// The column's Laplace jump now: the mean pressure of the liquid within R/2 of the axis less
/// the gas's beyond 1.6R, against σ/R for a cylinder (the cos kx perturbation averages out
/// over a wavelength). Returns (Δp, liquid particles, gas particles).
pub fn laplace_jump(sim: &Simulation, c: &Column) -> (f64, usize, usize) {
    let (y, z) = (sim.store.get(Field::Y), sim.store.get(Field::Z));
    let fl = sim.store.col(Field::Fluid).u64();
    let (mut pl, mut nl, mut pg, mut ng) = (0.0, 0, 0.0, 0);
    for i in 0..y.len() {
        let r = (y[i] - c.center[0]).hypot(z[i] - c.center[1]);
        let p = sim.p_cs_at(i).0;
        if fl[i] == c.liquid && r < 0.5 * c.radius {
            (pl, nl) = (pl + p, nl + 1);
        } else if fl[i] != c.liquid && r > 1.6 * c.radius {
            (pg, ng) = (pg + p, ng + 1);
        }
    }
    (pl / nl as f64 - pg / ng as f64, nl, ng)
}

/// Least-squares slope and intercept of ln |η| against t over the samples with |η| in
/// [lo, hi] (the linear range; |η|, since the mode that grows need not keep the initial
/// phase), and the samples used.
pub fn fit(series: &[(f64, f64, f64)], lo: f64, hi: f64) -> (f64, f64, usize) {
    let pts: Vec<(f64, f64)> = series
        .iter()
        .filter(|s| s.1.abs() >= lo && s.1.abs() <= hi)
        .map(|s| (s.0, s.1.abs().ln()))
        .collect();
    let n = pts.len() as f64;
    let (tm, ym) = (
        pts.iter().map(|p| p.0).sum::<f64>() / n,
        pts.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let sxy: f64 = pts.iter().map(|p| (p.0 - tm) * (p.1 - ym)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - tm).powi(2)).sum();
    let slope = sxy / sxx;
    (slope, ym - slope * tm, pts.len())
}

/// Growth from a state at rest (a relaxed start, `hydro.relaxation`): least-squares fit of
/// η(t) = A e^{ω(t−t0)} + B e^{−ω(t−t0)} (the growing and the decaying root of the linear
/// theory) over the samples from t0 until |η| first exceeds `hi`; ω by a scan over [0.2, 5)
/// in steps of 10⁻³, A and B linear for each ω. Returns (ω, A, B, samples).
pub fn fit_modes(series: &[(f64, f64, f64)], t0: f64, hi: f64) -> (f64, f64, f64, usize) {
    let mut pts: Vec<(f64, f64)> = Vec::new();
    for s in series.iter().filter(|s| s.0 >= t0) {
        if s.1.abs() > hi {
            break;
        }
        pts.push((s.0 - t0, s.1.abs()));
    }
    let solve = |w: f64| {
        let (mut s11, mut s12, mut s22, mut b1, mut b2) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for &(t, y) in &pts {
            let (e1, e2) = ((w * t).exp(), (-w * t).exp());
            s11 += e1 * e1;
            s12 += e1 * e2;
            s22 += e2 * e2;
            b1 += e1 * y;
            b2 += e2 * y;
        }
        let d = s11 * s22 - s12 * s12;
        let (a, b) = ((b1 * s22 - b2 * s12) / d, (s11 * b2 - s12 * b1) / d);
        let res: f64 = pts
            .iter()
            .map(|&(t, y)| (a * (w * t).exp() + b * (-w * t).exp() - y).powi(2))
            .sum();
        (res, a, b)
    };
    let (mut best, mut at) = ((f64::INFINITY, 0.0, 0.0), 0.0);
    for i in 200..5000 {
        let w = i as f64 * 1e-3;
        let r = solve(w);
        if r.0 < best.0 {
            (best, at) = (r, w);
        }
    }
    (at, best.1, best.2, pts.len())
}

/// What one run measured.
pub struct Measured {
    pub column: Column,
    /// Fitted growth rate over |η| ∈ [2εR, 0.3R], the samples in the fit and their time span.
    pub omega: f64,
    pub samples: usize,
    pub window: (f64, f64),
    /// The series (t, η, neck radius), after every step.
    pub series: Vec<(f64, f64, f64)>,
    /// The time the neck first emptied (a slice without liquid), if it did.
    pub pinch: Option<f64>,
    /// Fragment statistics at the end (if the scene asks for them).
    pub fragments: Option<Stats>,
    /// End of the start's relaxation (`hydro.relaxation.until`; 0 without one).
    pub t0: f64,
    /// The Laplace jump ([`laplace_jump`]) at the first step that ends at or after t0, and
    /// that step's end time.
    pub jump: (f64, usize, usize),
    pub jump_t: f64,
    /// Particles, steps and wall time.
    pub n: usize,
    pub steps: u64,
    pub wall: f64,
}

/// Runs the scene to `t_end` on `threads` threads, recording η and the neck after every step;
/// the growth rate is the fit of ln |η| over |η| ∈ [2εR, 0.3R].
pub fn measure(name: &str, set: &[&str], t_end: f64, threads: usize) -> Measured {
    let l = scene(name, set);
    let c = column_of(&l);
    let spec = Spec::of(&l.scene);
    // slices of about one lattice spacing
    let bins = (c.lx / l.scene.spacing0()).round().max(4.0) as usize;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let start = Instant::now();
        let mut sim = Simulation::new(&l).unwrap();
        let a0 = amplitude(&sim, &c, bins);
        let mut series = vec![(0.0, a0.0, a0.1)];
        let mut pinch = None;
        let t0 = l.scene.hydro.relaxation.map_or(0.0, |r| r.until);
        let mut jump = None;
        while sim.t < t_end {
            sim.advance(t_end).unwrap();
            if jump.is_none() && sim.t >= t0 {
                jump = Some((laplace_jump(&sim, &c), sim.t));
            }
            let (a, neck) = amplitude(&sim, &c, bins);
            series.push((sim.t, a, neck));
            if pinch.is_none() && neck == 0.0 {
                pinch = Some(sim.t);
            }
        }
        let wall = start.elapsed().as_secs_f64();
        let (lo, hi) = (2.0 * c.epsilon.abs() * c.radius, 0.3 * c.radius);
        // after a relaxation only: the damped steps are not the growth
        let from = series.iter().position(|s| s.0 >= t0).unwrap_or(0);
        let (omega, _, samples) = fit(&series[from..], lo, hi);
        let inside: Vec<f64> = series[from..]
            .iter()
            .filter(|s| s.1.abs() >= lo && s.1.abs() <= hi)
            .map(|s| s.0)
            .collect();
        Measured {
            column: c,
            omega,
            samples,
            window: (
                inside.first().copied().unwrap_or(f64::NAN),
                inside.last().copied().unwrap_or(f64::NAN),
            ),
            fragments: spec.map(|s| sim.fragment_stats(&s)),
            series,
            pinch,
            t0,
            jump: jump.map_or((f64::NAN, 0, 0), |j| j.0),
            jump_t: jump.map_or(f64::NAN, |j| j.1),
            n: sim.store.len(),
            steps: sim.step,
            wall,
        }
    })
}

/// One row: the run, its growth rate against the exact one, its cost.
pub fn row(tag: &str, m: &Measured) -> String {
    format!(
        "| {tag} | {} | {} | {:.1} | {:.3} | {:.3} | {:+.2} % | {:.3}–{:.3} ({}) |",
        m.n,
        m.steps,
        m.wall,
        m.omega,
        m.column.omega,
        100.0 * (m.omega / m.column.omega - 1.0),
        m.window.0,
        m.window.1,
        m.samples
    )
}
