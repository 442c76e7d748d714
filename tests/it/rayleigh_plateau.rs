//! The 3-D Rayleigh–Plateau instability of a periodic liquid column
//! (`configs/rayleigh_plateau.toml`): its start (densities, volume, the mode's amplitude) and
//! the new keys' refusals; and the growth rate at the coarsest resolution, 6 particles a radius
//! (2–3 minutes on one core). The study behind docs/capillary.md is
//! `cargo run --release --example rayleigh_plateau_study` (minutes).

// the study's example reads the fragments, the pinch-off time and the walled ω too
#[allow(dead_code)]
#[path = "rayleigh_plateau_measure.rs"]
mod rayleigh_plateau_measure;

use jetsph::config::load;
use jetsph::particles::Field;
use jetsph::sim::Simulation;
use rayleigh_plateau_measure::{amplitude, column_of, fit, measure, row, scene};
use std::path::Path;

/// 6 particles a radius (Δx = 1/24).
const DX6: [&str; 2] = [
    "regions.0.spacing = 0.041666666666666664",
    "regions.1.spacing = 0.041666666666666664",
];

/// The scene's start at 6 particles a radius (no step): every particle at its region's
/// density (the calibrated masses count the column's lattice points: a column region once
/// took the other region's density, so the gas started at the liquid's); the liquid exactly
/// the lattice points inside r < R(1 + ε cos kx), counted here; each liquid volume m/ρ the
/// lattice's Δx³/Σ_lattice W (both fluids on one lattice, mirror ghosts at the planes: no
/// neighbour missing) within 1e-9, so the SPH volume and η(0) are the lattice's
/// own. What the lattice itself gives (not the code's error, reported and bounded): its
/// quantised column holds +1.65 % of πR²λ (+1.0 % at 8 a radius) and seeds η(0) = εR + 3.3 %
/// (bounds 2 % and 5 %).
/// (Until the scene took 200 neighbours this test compared the SPH volume with πR²λ to 1e-3,
/// met at +0.02 % only because the 60-neighbour lattice sum, 1.0163, cancelled the count's
/// +1.65 %.)
#[test]
fn rayleigh_plateau_starts_as_prescribed() {
    let l = scene("rayleigh_plateau", &[DX6[0], DX6[1]]);
    let c = column_of(&l);
    let sim = Simulation::new(&l).unwrap();
    let (rho, m, fl) = (
        sim.store.get(Field::Rho),
        sim.store.get(Field::M),
        sim.store.col(Field::Fluid).u64(),
    );
    let want = |f: u64| {
        let r = if f == c.liquid { 0 } else { 1 };
        l.scene.regions[r].rho
    };
    let worst = (0..rho.len())
        .map(|i| (rho[i] / want(fl[i]) - 1.0).abs())
        .fold(0.0f64, f64::max);
    assert!(worst < 1e-9, "density off by {worst:e}");
    // the lattice points of the box (Δx/2 from its faces) inside the column, and their cos kx
    // moment
    let s = &l.scene;
    let dx = s.regions[0].spacing.expect("a lattice spacing");
    let n: Vec<usize> = (0..3)
        .map(|a| ((s.domain.max[a] - s.domain.min[a]) / dx).round() as usize)
        .collect();
    let k = 2.0 * std::f64::consts::PI / c.lx;
    let (mut count, mut moment) = (0usize, 0.0);
    for i in 0..n[0] {
        let x = (i as f64 + 0.5) * dx;
        let r_max = c.radius * (1.0 + c.epsilon * (k * x).cos());
        for j in 0..n[1] {
            for q in 0..n[2] {
                let (y, z) = ((j as f64 + 0.5) * dx, (q as f64 + 0.5) * dx);
                if y.hypot(z) < r_max {
                    count += 1;
                    moment += (k * x).cos();
                }
            }
        }
    }
    let liquid: Vec<usize> = (0..m.len()).filter(|&i| fl[i] == c.liquid).collect();
    assert_eq!(
        liquid.len(),
        count,
        "liquid particles against lattice points"
    );
    // the scene's support, H = Δx (3 N_ngb/(4π))^{1/3}
    let ngb = s.kernel.neighbours.expect("the scene gives neighbours");
    let h = dx * (3.0 * ngb / (4.0 * std::f64::consts::PI)).cbrt();
    let v_lattice = 1.0 / sim.eval.phys.kernel.lattice_sum(h, [dx; 3]);
    let v_worst = liquid
        .iter()
        .map(|&i| (m[i] / rho[i] / v_lattice - 1.0).abs())
        .fold(0.0f64, f64::max);
    assert!(
        v_worst < 1e-9,
        "a liquid volume off the lattice's by {v_worst:e}"
    );
    let exact = std::f64::consts::PI * c.radius * c.radius * c.lx;
    let dv = c.copies * count as f64 * dx.powi(3) / exact - 1.0;
    let a_lattice = c.copies * moment * v_lattice / (std::f64::consts::PI * c.radius * c.lx);
    let a = amplitude(&sim, &c, 54).0;
    let a0 = a / (c.epsilon * c.radius) - 1.0;
    println!(
        "{count} liquid particles; lattice column {dv:+.2e} of πR²λ; η(0)/(εR) − 1 = {a0:+.4}; η(0) against the lattice's moment {:+.1e}",
        a / a_lattice - 1.0
    );
    assert!(
        (a / a_lattice - 1.0).abs() < 1e-9,
        "η(0) {a} against {a_lattice}"
    );
    assert!(dv.abs() < 0.02 && a0.abs() < 0.05, "{dv} {a0}");
}

/// The fastest mode's growth at 6 particles a radius with the scene's 200 neighbours, to
/// t = 1.1 (|η| passes 0.3R at t ≈ 1.06; about 780 steps of 7776 particles, 2–3 minutes on one
/// core): the study's fit of ln |η| over |η| ∈ [2εR, 0.3R] within 10 % of the inviscid
/// two-fluid ω = 2.672 (issue 17's acceptance; measured −7.4 %), and the fit over the later
/// window from 4εR, past the start's transient, too (measured −3.0 %).
#[test]
fn rayleigh_plateau_grows_at_the_inviscid_rate() {
    let m = measure("rayleigh_plateau", &DX6, 1.1, 1);
    println!("{}", row("6 a radius", &m));
    let c = &m.column;
    let err = m.omega / c.omega - 1.0;
    let (late, _, n) = fit(&m.series, 4.0 * c.epsilon.abs() * c.radius, 0.3 * c.radius);
    let err_late = late / c.omega - 1.0;
    println!(
        "later window from 4εR: ω = {late:.3} ({:+.2} %, {n} samples)",
        100.0 * err_late
    );
    assert!(
        err.abs() < 0.10 && err_late.abs() < 0.10,
        "growth rate {:.3} ({err:+.3}), later window {late:.3} ({err_late:+.3}) against {:.3}",
        m.omega,
        c.omega
    );
}

/// Bad keys are refused with the key and the reason: a column in 2-D, |ε| ≥ 1, the
/// perturbation without a periodic x axis, a column's centre of the wrong length.
#[test]
fn rayleigh_plateau_keys_are_checked() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/rayleigh_plateau.toml");
    for (set, key, reason) in [
        (
            "regions.0.column.epsilon = 1.0",
            "regions[0].column.epsilon",
            "|ε| < 1",
        ),
        (
            "domain.boundary = [\"wall\", \"wall\", \"wall\"]",
            "regions[0].perturbation.kind",
            "periodic x",
        ),
        (
            "regions.1.column.center = [0.0]",
            "regions[1].column.center",
            "2",
        ),
    ] {
        let e = load(&path, &[set.to_string()]).unwrap_err().to_string();
        assert!(e.contains(key) && e.contains(reason), "{set}: {e}");
    }
    let p2 = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/droplet_oscillation.toml");
    let e = load(
        &p2,
        &["regions.0.column = { center = [0.5, 0.5], radius = 0.25 }".to_string()],
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("regions[0].column") && e.contains("3-D"), "{e}");
}
