//! `jetsph study`: the Sod study's quick form writes its three files, prints the fitted order
//! of L1(ρ) in resolution (first order: within 1 ± 0.15, measured 1.00), and holds the
//! resolution × neighbours grid; a bad study file is one line naming the file and key, exit 2.

use crate::util::{jetsph, root, tmp};
use std::path::Path;

#[test]
fn sod_quick_study_writes_files_and_order() {
    let (out, stdout) = run_quick("configs/studies/sod.toml", "study_sod");
    for f in ["study.csv", "study.md", "error_vs_time.png"] {
        let m = std::fs::metadata(out.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert!(m.len() > 100, "{f} is nearly empty");
    }
    // one CSV line per combination of the quick axes (3 resolutions × 2 neighbour counts)
    let csv = std::fs::read_to_string(out.join("study.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 1 + 6, "{csv}");
    assert!(lines[0].starts_with("series,resolution,particles"));
    // the printed order of L1(rho) in resolution at the scene's support, in [0.5, 1.5]
    let order: f64 = stdout
        .lines()
        .find(|l| {
            l.starts_with("convergence order of L1(rho) in resolution") && l.contains("nb 4,")
        })
        .and_then(|l| l.split(": ").nth(1))
        .and_then(|v| v.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no order line:\n{stdout}"));
    order_near("Sod quick study, nb 4", order, 1.0);
    assert!(stdout.contains("bounds: all hold"), "{stdout}");
    // the 2-D grid: a header with both neighbour counts and a row per resolution
    let md = std::fs::read_to_string(out.join("study.md")).unwrap();
    assert!(md.contains("resolution × neighbours"), "{md}");
    assert!(
        md.contains("| resolution (particles/length) | nb 4 | nb 6 |"),
        "{md}"
    );
    for r in ["| 1 (360) |", "| 2 (720) |", "| 4 (1440) |"] {
        assert!(md.contains(r), "grid row {r} missing:\n{md}");
    }
    // errors fall along resolution at nb 4 (the data behind the order)
    let errs: Vec<f64> = lines[1..4]
        .iter()
        .map(|l| l.split(',').nth_back(1).unwrap().parse().unwrap())
        .collect();
    assert!(errs[1] < errs[0] && errs[2] < errs[1], "{errs:?}");
    let all: Vec<&str> = lines[1..]
        .iter()
        .map(|l| l.split(',').nth_back(1).unwrap())
        .collect();
    println!("Sod quick study: order {order}, errors {all:?}");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn bad_study_files_name_the_file_and_key() {
    let dir = tmp("study_bad");
    let scene = root().join("configs/sod.toml");
    let base = format!(
        "[study]\nname = \"x\"\nscene = \"{}\"\n[error]\nmeasure = \"l1\"\n",
        scene.display()
    );
    let cases = [
        ("[axes]\nresolutoin = [1]\n", "axes"),
        ("[axes]\nresolution = [1, -2]\n", "axes.resolution[1]"),
        ("[axes]\nkernel = [\"cubic\"]\n", "axes.kernel"),
        (
            "[bounds]\norder = { steps = [0, 1] }\n",
            "bounds.order.steps",
        ),
        ("[axes]\ndiagonal = [[1, -2]]\n", "axes.diagonal[0]"),
    ];
    for (k, (extra, key)) in cases.iter().enumerate() {
        let f = dir.join(format!("bad{k}.toml"));
        std::fs::write(&f, format!("{base}{extra}")).unwrap();
        let o = jetsph(&[
            "study",
            f.to_str().unwrap(),
            "--quiet",
            "--out",
            dir.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "case {k}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "case {k}: {err}");
        assert!(err.contains(f.to_str().unwrap()), "case {k}: {err}");
        assert!(err.contains(&format!("`{key}")), "case {k}: {err}");
    }
    // a study whose scene lacks a reference solution is refused before any run
    let f = dir.join("noref.toml");
    let box2d = root().join("configs/box_2d.toml");
    std::fs::write(
        &f,
        format!(
            "[study]\nname = \"x\"\nscene = \"{}\"\n[error]\nmeasure = \"l1\"\n",
            box2d.display()
        ),
    )
    .unwrap();
    let o = jetsph(&[
        "study",
        f.to_str().unwrap(),
        "--quiet",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("validation"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The signed shock-radius error r_s,measured / r_s,exact − 1 of the Sedov scene `scene` at
/// `resolution`, measured as the study does (half-height of the binned density profile, bins
/// of one mean spacing, against [`jetsph::validation::sedov::Sedov::shock_radius`]).
fn sedov_signed_error(scene: &str, resolution: f64) -> f64 {
    let l = jetsph::config::load(
        &root().join(scene),
        &[format!("scene.resolution={resolution}")],
    )
    .unwrap();
    let wall = std::time::Instant::now();
    let mut sim = jetsph::sim::Simulation::new(&l).unwrap();
    let t_end = l.scene.time.t_end;
    while sim.t < t_end {
        sim.advance(t_end).unwrap();
    }
    sim.refresh_derived();
    println!(
        "{scene} at resolution {resolution}: {} steps, {:.1} s wall",
        sim.step,
        wall.elapsed().as_secs_f64()
    );
    jetsph::study::sedov_shock_radius_error(&sim).unwrap()
}

/// Check a Sedov quick study's one error (`errs`) against the scene run here: the study's
/// |error| is the magnitude of the signed error (to the CSV's seven digits), and the signed
/// error lies in `band` (the shock lags: negative).
fn check_sedov(label: &str, errs: &[f64], signed: f64, band: [f64; 2]) {
    println!(
        "{label}: study error {:.4} %, signed error here {:+.4} % (bound {:+.2} ... {:+.2} %)",
        100.0 * errs[0],
        100.0 * signed,
        100.0 * band[0],
        100.0 * band[1]
    );
    assert!(
        (signed.abs() - errs[0]).abs() <= 1e-6 * errs[0],
        "{label}: study {} against {signed} here",
        errs[0]
    );
    assert!(
        (band[0]..=band[1]).contains(&signed),
        "{label}: shock radius error {signed} outside {band:?}"
    );
}

/// The Sedov study's quick form (100² particles): its shock radius error against the
/// similarity solution r_s = 1.0040 (E t²/ρ₀)^{1/4} is the magnitude of the signed error of the
/// same run here, which lags: −4.5 % … −1.5 % (measured −3.01 %; 1.5× and ½×). Since
/// r_s ∝ E^{1/4}, blast energies off by more than about ±6 % fail.
#[test]
fn sedov_quick_study_measures_the_shock_radius() {
    let (out, e) = quick_errors("configs/studies/sedov_2d.toml", "study_sedov");
    assert_eq!(e.len(), 1, "{out}");
    assert!(out.contains("| 10000 |"), "{out}");
    assert!(out.contains("bounds: all hold"), "{out}");
    let signed = sedov_signed_error("configs/sedov_2d.toml", 0.25);
    check_sedov("Sedov 2-D, 100²", &e, signed, [-0.0451, -0.015]);
}

/// Run the quick form of `study` (relative to the crate root) into scratch folder `name`,
/// which must succeed; the output folder and stdout.
fn run_quick(study: &str, name: &str) -> (std::path::PathBuf, String) {
    let out = tmp(name);
    let study = root().join(study);
    let o = jetsph(&[
        "study",
        study.to_str().unwrap(),
        "--quick",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&o.stdout).to_string();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{stdout}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    (out, stdout)
}

/// Run a study's quick form; the (stdout, study.csv error column).
fn quick_errors(study: &str, name: &str) -> (String, Vec<f64>) {
    let (out, stdout) = run_quick(study, name);
    let csv = std::fs::read_to_string(out.join("study.csv")).unwrap();
    let errs = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth_back(1).unwrap().parse().unwrap())
        .collect();
    let _ = std::fs::remove_dir_all(&out);
    println!("{study}: errors {errs:?}");
    for l in stdout
        .lines()
        .filter(|l| l.starts_with("convergence order"))
    {
        println!("{study}: {l}");
    }
    (stdout, errs)
}

/// The printed order of `label` along `axis` (the line `convergence order of LABEL in AXIS: P
/// (...)`), for the series whose description contains `series`.
fn printed_order(stdout: &str, label: &str, axis: &str, series: &str) -> f64 {
    let head = format!("convergence order of {label} in {axis}: ");
    stdout
        .lines()
        .find(|l| l.starts_with(&head) && l.contains(series))
        .and_then(|l| l[head.len()..].split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no `{head}` line for {series}:\n{stdout}"))
}

/// Each of `errs` positive and below 1.5× its measured value in `measured`.
fn within_1_5x(label: &str, errs: &[f64], measured: &[f64]) {
    assert_eq!(errs.len(), measured.len(), "{label}: {errs:?}");
    for (e, m) in errs.iter().zip(measured) {
        println!(
            "{label}: error {e:.4e} (measured {m:.3e}, bound {:.3e})",
            1.5 * m
        );
        assert!(
            *e > 0.0 && *e <= 1.5 * m,
            "{label}: error {e:e} against 1.5 × {m:e}"
        );
    }
}

/// `order` within ±0.15 of `measured`.
fn order_near(label: &str, order: f64, measured: f64) {
    println!("{label}: order {order:.3} (bound {measured} ± 0.15)");
    assert!(
        (order - measured).abs() <= 0.15,
        "{label}: order {order} against {measured} ± 0.15"
    );
}

/// The smooth-flow studies' quick forms. Taylor–Green and Gresho–Chan run their diagonal, the
/// neighbour count rising with resolution (30² at 80, 45² at 120, 60² at 160): the decay-rate
/// error and L1(v_phi) fall at every step, each below 1.5× its measured value (Taylor–Green
/// 2.29e-2, 1.74e-2, 1.43e-2; Gresho 6.62e-2, 5.01e-2, 4.08e-2) and the fitted order along the
/// diagonal within ±0.15 of the measured 0.68 and 0.70 (at a fixed 40 neighbours neither
/// converges, orders −0.8 and 0.1). The acoustic wave's L1(ρ) after one period, 8.5e-6,
/// 2.1e-6, 4.9e-7 at 50, 100, 200 particles per wavelength, below 1.5× each, order 2.06 ± 0.15
/// (second order: smooth flow, Wendland C4 with 24 neighbours).
#[test]
fn smooth_flow_quick_studies_measure_their_errors() {
    let (out, tg) = quick_errors("configs/studies/taylor_green_2d.toml", "study_tg");
    within_1_5x("Taylor-Green", &tg, &[2.29e-2, 1.74e-2, 1.43e-2]);
    assert!(tg[2] < tg[1] && tg[1] < tg[0], "decay-rate errors {tg:?}");
    let p = printed_order(&out, "|rate/4nu k^2 - 1|", "diagonal", "nb rising");
    order_near("Taylor-Green diagonal", p, 0.68);
    assert!(out.contains("bounds: all hold"), "{out}");
    let (out, gr) = quick_errors("configs/studies/gresho_2d.toml", "study_gresho");
    within_1_5x("Gresho", &gr, &[6.62e-2, 5.01e-2, 4.08e-2]);
    assert!(gr[2] < gr[1] && gr[1] < gr[0], "L1(v_phi) {gr:?}");
    let p = printed_order(&out, "L1(v_phi)", "diagonal", "nb rising");
    order_near("Gresho diagonal", p, 0.70);
    assert!(out.contains("bounds: all hold"), "{out}");
    let (out, ac) = quick_errors("configs/studies/acoustic_1d.toml", "study_acoustic");
    within_1_5x("acoustic", &ac, &[8.53e-6, 2.12e-6, 4.94e-7]);
    let p = printed_order(&out, "L1(rho)", "resolution", "nb 24");
    order_near("acoustic", p, 2.06);
    assert!(out.contains("bounds: all hold"), "{out}");
}

/// The 3-D Sedov study's quick form (one octant of 20³ particles behind mirror walls, the
/// full blast of 40³): the shock radius error against r_s = 1.0328 (E t²/ρ₀)^{1/5} is the
/// magnitude of the signed error here, which lags: −2.75 % … −0.9 % (measured −1.83 %; 1.5×
/// and ½×; r_s ∝ E^{1/5}, so blast energies off by more than about ±4.5 % fail).
#[test]
fn sedov_3d_quick_study_measures_the_shock_radius() {
    let (out, e) = quick_errors("configs/studies/sedov_3d.toml", "study_sedov_3d");
    assert_eq!(e.len(), 1, "{out}");
    assert!(out.contains("| 8000 |"), "{out}");
    assert!(out.contains("bounds: all hold"), "{out}");
    let signed = sedov_signed_error("configs/sedov_3d.toml", 0.125);
    check_sedov("Sedov 3-D, 20³", &e, signed, [-0.0275, -0.0092]);
}

/// The shock-tube studies' quick forms: Toro test 3 (pressure ratio 1e5; L1(ρ) 3.14e-2 and
/// 1.23e-2 at 400 and 800 particles, two-point order 1.35) and the water–air tube against the
/// two-material stiffened-gas solution (12.4 and 6.29 kg/m³ at 400 and 800, order 0.975):
/// errors below 1.5× measured, orders within ±0.15 of measured, the studies' own bounds hold.
#[test]
fn strong_and_two_fluid_shock_tubes_converge() {
    let (out, e) = quick_errors("configs/studies/sod_strong.toml", "study_sod_strong");
    within_1_5x("Toro 3", &e, &[3.14e-2, 1.23e-2]);
    order_near(
        "Toro 3",
        printed_order(&out, "L1(rho)", "resolution", "nb 4"),
        1.35,
    );
    assert!(out.contains("bounds: all hold"), "{out}");
    let (out, e) = quick_errors("configs/studies/two_fluid_shock.toml", "study_two_fluid");
    // kg/m³ against densities 50 ... 1000
    within_1_5x("water-air", &e, &[12.4, 6.29]);
    order_near(
        "water-air",
        printed_order(&out, "L1(rho)", "resolution", "nb 4"),
        0.975,
    );
    assert!(out.contains("bounds: all hold"), "{out}");
}

/// The smooth references refuse scenes they cannot describe, naming the key: a Gresho
/// reference without its perturbation, an acoustic reference in 2-D, a Taylor–Green reference
/// without viscosity, a Gresho vortex off a periodic box.
#[test]
fn smooth_references_name_what_they_need() {
    let base = std::fs::read_to_string(root().join("configs/gresho_2d.toml")).unwrap();
    let path = Path::new("gresho_2d.toml");
    let err = |text: &str, sets: &[&str]| -> String {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        match jetsph::config::load_str(text, path, &sets) {
            Ok(_) => panic!("accepted: {sets:?}"),
            Err(e) => e.to_string(),
        }
    };
    assert!(jetsph::config::load_str(&base, path, &[]).is_ok());
    let no_pert = base.replace(
        "perturbation = { kind = \"gresho\", center = [0.5, 0.5] }",
        "",
    );
    let e = err(&no_pert, &[]);
    assert!(e.contains("validation.kind") && e.contains("gresho"), "{e}");
    let e = err(&base, &["validation.kind=\"acoustic_wave\""]);
    assert!(e.contains("validation.kind") && e.contains("1-D"), "{e}");
    let e = err(&base, &["validation.kind=\"taylor_green\""]);
    assert!(
        e.contains("validation.kind") && e.contains("taylor_green"),
        "{e}"
    );
    let e = err(&base, &["domain.boundary=[\"periodic\", \"wall\"]"]);
    assert!(
        e.contains("domain.boundary") && e.contains("periodic"),
        "{e}"
    );
    let tg = std::fs::read_to_string(root().join("configs/taylor_green_2d.toml")).unwrap();
    let e = err(&tg.replace("viscosity = { shear = 0.01 }", ""), &[]);
    assert!(e.contains("fluids[0].viscosity"), "{e}");
}
