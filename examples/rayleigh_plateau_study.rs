//! The Rayleigh–Plateau study of docs/capillary.md: the growth-rate error of the column's
//! fastest mode (`configs/rayleigh_plateau.toml`) against the inviscid two-fluid growth rate,
//! with the wall time, over resolutions, one wider box and one stiffer liquid, printed as a
//! Markdown table, with the fits over two later windows (|η| from 4εR and 6εR to 0.3R); and at
//! each run's end (past pinch-off with RP_T_END = 2.0) the fragments
//! against the one-drop-a-wavelength diameter (6R²λ)^{1/3}. Each run's series goes to series.csv under the system's temporary folder.
//! Minutes, so a study, not a test: `cargo run --release --example rayleigh_plateau_study`.
//! Environment: RP_STUDY (only the rows with these tags, `;`-separated), RP_SET (further
//! `--set` overrides, `;`-separated), RP_T_END (run length, default 1.2; past pinch-off: 2.0),
//! RP_THREADS (default 1). The relaxed rows damp the start's transient until t = 0.15 and run
//! 0.15 longer; every row also prints the two-root fit (from rest after a relaxation).

#[path = "../tests/it/rayleigh_plateau_measure.rs"]
mod rayleigh_plateau_measure;

use rayleigh_plateau_measure::{fit, fit_modes, measure, row, Measured};

/// A relaxed start (`hydro.relaxation`): the start's acoustic transient damped away before
/// t = 0.15, then growth from rest, fitted from there (docs/capillary.md).
const RELAXED: &str = "hydro.relaxation.rate = 100.0;hydro.relaxation.until = 0.15";

/// The rows: tag, spacing, lateral half-width of the box, and further overrides.
const ROWS: [(&str, f64, f64, &str); 8] = [
    ("6 a radius", 1.0 / 24.0, 0.5, ""),
    ("8 a radius (the scene)", 1.0 / 32.0, 0.5, ""),
    ("10 a radius", 1.0 / 40.0, 0.5, ""),
    ("6 a radius, box 3R", 1.0 / 24.0, 0.75, ""),
    (
        "6 a radius, c0 = 20",
        1.0 / 24.0,
        0.5,
        "fluids.1.eos.c0 = 20.0;regions.0.rho = 1.009712383",
    ),
    ("6 a radius, relaxed", 1.0 / 24.0, 0.5, RELAXED),
    ("8 a radius, relaxed", 1.0 / 32.0, 0.5, RELAXED),
    ("10 a radius, relaxed", 1.0 / 40.0, 0.5, RELAXED),
];

fn env_f64(key: &str, default: f64) -> f64 {
    std::env::var(key).map_or(default, |v| v.parse().unwrap())
}

fn fragments(m: &Measured, tag: &str) {
    let c = &m.column;
    let d_one = (6.0 * c.radius * c.radius * c.lx).powf(1.0 / 3.0);
    println!(
        "{tag}: neck emptied at t = {:?}; one drop a wavelength: d = (6R²λ)^(1/3) = {d_one:.4} ({:.3} R)",
        m.pinch,
        d_one / c.radius
    );
    if let Some(f) = &m.fragments {
        println!(
            "fragments at t = {:.3}: {} ({} single particles), SMD {:?}",
            f.t, f.fragments, f.singles, f.smd
        );
        for g in &f.largest {
            println!(
                "  {} particles, d = {:.4} ({:.3} R, {:.3} of d_one), copies {}, centroid {:.3?}",
                g.particles,
                g.d,
                g.d / c.radius,
                g.d / d_one,
                g.copies,
                g.centroid
            );
        }
    }
}

fn main() {
    let only = std::env::var("RP_STUDY").unwrap_or_default();
    let extra = std::env::var("RP_SET").unwrap_or_default();
    let t_end = env_f64("RP_T_END", 1.2);
    let threads = env_f64("RP_THREADS", 1.0) as usize;
    println!("| run | N | steps | wall s | ω | ω exact | error | fit window (samples) |");
    println!("|---|---|---|---|---|---|---|---|");
    for (tag, dx, half, more) in ROWS {
        if !only.is_empty() && !only.split(';').any(|o| o.trim() == tag) {
            continue;
        }
        let max = format!("[2.25, {half}, {half}]");
        let owned = [
            format!("regions.0.spacing = {dx}"),
            format!("regions.1.spacing = {dx}"),
            format!("domain.max = {max}"),
            format!("regions.0.max = {max}"),
            format!("regions.1.max = {max}"),
        ];
        let mut set: Vec<&str> = owned.iter().map(|s| s.as_str()).collect();
        set.extend(more.split(';').filter(|e| !e.trim().is_empty()));
        set.extend(extra.split(';').filter(|e| !e.trim().is_empty()));
        // a relaxed row runs 0.15 longer: the same time of growth after its release
        let t_row = if more == RELAXED { t_end + 0.15 } else { t_end };
        let m = measure("rayleigh_plateau", &set, t_row, threads);
        println!("{}", row(tag, &m));
        // later windows, past the start's transient (docs/capillary.md)
        let c = &m.column;
        for lo in [4.0, 6.0] {
            let (w, _, n) = fit(&m.series, lo * c.epsilon.abs() * c.radius, 0.3 * c.radius);
            println!(
                "  later window |η| ∈ [{lo}εR, 0.3R]: ω = {w:.3} ({:+.2} %, {n} samples)",
                100.0 * (w / c.omega - 1.0)
            );
        }
        // from rest after a relaxation: the growing and the decaying root together
        let (w, a, b, n) = fit_modes(&m.series, m.t0, 0.3 * c.radius);
        println!(
            "  two-root fit A e^(ωt') + B e^(-ωt') from t0 = {} to |η| = 0.3R: ω = {w:.3} ({:+.2} %, A = {a:.3e}, B = {b:.3e}, {n} samples)",
            m.t0,
            100.0 * (w / c.omega - 1.0)
        );
        let (dp, nl, ng) = m.jump;
        println!(
            "  Laplace jump at t = {:.4}: Δp = {dp:.4} against σ/R = {:.4} ({:+.2} %; liquid within R/2: {nl}, gas beyond 1.6R: {ng})",
            m.jump_t,
            c.sigma / c.radius,
            100.0 * (dp * c.radius / c.sigma - 1.0)
        );
        println!(
            "  (ω exact with a coaxial wall at the box's half-width {half}: {:.4})",
            m.column.omega_walled
        );
        fragments(&m, tag);
        let dir = std::env::temp_dir().join(format!(
            "jetsph_rayleigh_plateau_{}",
            tag.replace([' ', ',', '(', ')'], "_")
        ));
        std::fs::create_dir_all(&dir).unwrap();
        let csv: String = m
            .series
            .iter()
            .map(|(t, a, n)| format!("{t},{a},{n}\n"))
            .collect();
        std::fs::write(dir.join("series.csv"), format!("t,amplitude,neck\n{csv}")).unwrap();
        println!("series: {}", dir.join("series.csv").display());
    }
}
