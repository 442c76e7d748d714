//! Capillary oscillations against their exact (Lamb 1932) frequencies: the mode-2 oscillation
//! of a 2-D droplet (`configs/droplet_oscillation.toml`) and the standing capillary wave
//! between two fluids (`configs/capillary_wave.toml`), each started from the undeformed
//! interface by its potential flow (`capillary_drop`, `capillary_wave` perturbations). The
//! period comes from the zero crossings of the mode's amplitude, sampled in time; one thread.
//! The study behind docs/capillary.md is `cargo run --release --example capillary_study` (minutes).

#[path = "capillary_measure.rs"]
mod capillary_measure;

use capillary_measure::{measure, period_and_decay, row, scene, Measured};
use jetsph::config::load;
use jetsph::config::Perturbation;
use jetsph::validation::prosperetti::CapillaryWave;
use std::path::Path;

/// The acceptance of both quick tests: the period within 5 % of the exact one and the first
/// peak's amplitude within 20 % of linear theory's A/ω, from a series that samples the period
/// finely (at least 50 samples a period: every step is recorded).
fn assert_period_and_amplitude(m: &Measured) {
    let span = m.series.last().map_or(0.0, |s| s.0) - m.series.first().map_or(0.0, |s| s.0);
    let per_period = m.series.len() as f64 * m.exact / span.max(f64::MIN_POSITIVE);
    assert!(per_period >= 50.0, "{per_period:.0} samples a period");
    let err = m.period / m.exact - 1.0;
    assert!(
        err.abs() < 0.05,
        "period {} vs {}: {err:+.3}",
        m.period,
        m.exact
    );
    assert!(
        (m.peak / m.peak_exact - 1.0).abs() < 0.2,
        "amplitude {} vs {}",
        m.peak,
        m.peak_exact
    );
}

/// Mode-2 droplet oscillation at 20 particles across the diameter, 1.6 periods (measured
/// +2.34 %): the period
/// from the quadrupole's zero crossings within 5 % of Lamb's T = 2π/ω,
/// ω² = 6σ/((ρ_l + ρ_g)R³) (issue 17's acceptance), and the amplitude within 20 % of A/ω.
#[test]
fn droplet_mode2_period_matches_lamb() {
    let m = measure(
        "droplet_oscillation",
        &["regions.0.spacing = 0.025", "regions.1.spacing = 0.025"],
        1.6,
    );
    println!("{}", row("droplet, 20 across", &m));
    assert_period_and_amplitude(&m);
}

/// Capillary wave at 40 particles a wavelength (the scene's), 2.6 periods: the period from the
/// interface mode's zero crossings within 5 % of Lamb's 2π/ω, ω² = σk³/(ρ1 coth kh1 +
/// ρ2 coth kh2) (issue 17's acceptance), and the amplitude within 20 % of A/ω. Measured
/// +3.14 %, first peak 0.85 A/ω (60 a wavelength: +1.98 %, docs/capillary.md).
#[test]
fn capillary_wave_period_matches_lamb() {
    let m = measure("capillary_wave", &[], 2.6);
    println!("{}", row("wave, 40 a wavelength", &m));
    assert_period_and_amplitude(&m);
}

/// The capillary wave (40 a wavelength, 2.6 periods) against Prosperetti's (1981) viscous
/// initial-value solution for the same start (a0 = 0, interface speed A, deep layers: kh = π
/// here, whose coth is 1.0037): the solution sampled at the run's own times goes through the
/// same crossing and extremum fits. With the scene's ν (measured: period +1.78 % of
/// Prosperetti's 0.4248, decay 0.776 against 0.465, 1.67 ×, RMS difference 0.141 of the peak)
/// and with ten times it (decay 3.34 against 2.69, 1.24 ×; RMS 0.180; the period, −14.1 %, from
/// crossings of a signal damped below the noise, is not held). The SPH wave damps faster than
/// viscosity alone (docs/capillary.md; 4.3 × and 2.1 × with the scene's earlier 30 neighbours and
/// density-weighted colour); the bounds hold the period within 5 %, the damping at least the
/// physical one and at most 1.25 × the measured ratio, and the RMS difference within 1.25 × the
/// measured one.
#[test]
fn capillary_wave_against_prosperetti() {
    // (tag, overrides, period bound (None: not held), decay ratio bound, RMS bound)
    for (tag, set, period_tol, ratio_max, rms_max) in [
        ("ν = 0.005 (the scene)", vec![], Some(0.05), 2.1, 0.18),
        (
            "ν = 0.05",
            vec![
                "fluids.0.viscosity.shear = 0.005",
                "fluids.1.viscosity.shear = 0.05",
            ],
            None,
            1.55,
            0.225,
        ),
    ] {
        let l = scene("capillary_wave", &set);
        let s = &l.scene;
        let (r1, r2) = (s.regions[0].rho, s.regions[1].rho);
        let liquid = s
            .fluids
            .iter()
            .find(|f| f.name == s.regions[0].fluid)
            .unwrap();
        let nu = liquid.viscosity.as_ref().map_or(0.0, |v| v.shear) / r1;
        let sigma = s.hydro.surface_tension.as_ref().unwrap()[0].sigma;
        let k = 2.0 * std::f64::consts::PI / (s.domain.max[0] - s.domain.min[0]);
        let Some(Perturbation::CapillaryWave { amplitude, .. }) = s.regions[0].perturbation else {
            panic!("capillary_wave perturbation");
        };
        let w = CapillaryWave::new(r1, r2, nu, sigma, k, 0.0, amplitude);
        let m = measure("capillary_wave", &set, 2.6);
        let ts: Vec<f64> = m.series.iter().map(|p| p.0).collect();
        let exact: Vec<f64> = ts.iter().map(|&t| w.amplitude(t)).collect();
        let (pe, ge) = period_and_decay("prosperetti", &ts, &exact);
        let peak = exact.iter().fold(0.0f64, |p, a| p.max(a.abs()));
        let rms = (m
            .series
            .iter()
            .zip(&exact)
            .map(|(a, b)| (a.1 - b).powi(2))
            .sum::<f64>()
            / exact.len() as f64)
            .sqrt();
        let s = w.normal_mode();
        println!(
            "{tag}: period {:.4} vs Prosperetti {pe:.4} ({:+.2} %; normal mode {:.4}), decay {:.3} vs {ge:.3} (normal mode {:.3}; ratio {:.2}), RMS difference {:.3} of the peak {peak:.4}, {} steps, {:.1} s",
            m.period,
            100.0 * (m.period / pe - 1.0),
            2.0 * std::f64::consts::PI / s.im,
            m.decay,
            -s.re,
            m.decay / ge,
            rms / peak,
            m.steps,
            m.wall
        );
        if let Some(tol) = period_tol {
            assert!(
                (m.period / pe - 1.0).abs() < tol,
                "{tag}: period {} vs {pe}",
                m.period
            );
        }
        let ratio = m.decay / ge;
        assert!(
            (1.0..ratio_max).contains(&ratio),
            "{tag}: decay ratio {ratio}"
        );
        assert!(rms / peak < rms_max, "{tag}: RMS difference {}", rms / peak);
    }
}

/// Bad perturbation keys are refused with the key and the reason: a capillary wave without
/// walls at the y ends, an interface outside the box, a drop's mode 1.
#[test]
fn capillary_perturbations_refuse_bad_keys() {
    for (name, set, key, reason) in [
        (
            "capillary_wave",
            "domain.boundary = [\"periodic\", \"periodic\"]",
            "regions[0].perturbation.kind",
            "walls",
        ),
        (
            "capillary_wave",
            "regions.0.perturbation.y0 = 1.5",
            "regions[0].perturbation.y0",
            "inside the domain",
        ),
        (
            "droplet_oscillation",
            "regions.0.perturbation.mode = 1",
            "regions[0].perturbation.mode",
            "2..=16",
        ),
    ] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("configs/{name}.toml"));
        let e = load(&path, &[set.to_string()]).unwrap_err().to_string();
        assert!(e.contains(key) && e.contains(reason), "{set}: {e}");
    }
}
