//! `jetsph study`: the Sod study's quick form writes its three files, prints the fitted order
//! of L1(ρ) in resolution (asserted in [0.5, 1.5] by the study's own bounds), and holds the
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
    assert!((0.5..=1.5).contains(&order), "order {order}");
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

/// The Sedov study's quick form (100² particles): the shock radius error is measured against
/// the similarity solution and held to the study's bound (≤ 4 %), and is not zero.
#[test]
fn sedov_quick_study_measures_the_shock_radius() {
    let (out, _) = run_quick("configs/studies/sedov_2d.toml", "study_sedov");
    let csv = std::fs::read_to_string(out.join("study.csv")).unwrap();
    let line = csv.lines().nth(1).expect("one run");
    let err: f64 = line.split(',').nth_back(1).unwrap().parse().unwrap();
    assert!(err > 0.0 && err <= 0.04, "shock radius error {err}");
    assert!(line.contains(",10000,"), "{line}");
    let _ = std::fs::remove_dir_all(&out);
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

/// The smooth-flow studies' quick forms. Taylor–Green and Gresho–Chan run their diagonal, the
/// neighbour count rising with resolution (30² at 80, 45² at 120, 60² at 160): the decay-rate
/// error and L1(v_phi) fall at every step and the fitted order along the diagonal lies in
/// [0.5, 1.5] (measured 0.68 and 0.70; at a fixed 40 neighbours neither converges, orders
/// −0.8 and 0.1). The acoustic wave's L1(ρ) after one period stays below A/10 and falls. Each
/// error is positive (a measure that is not identically zero).
#[test]
fn smooth_flow_quick_studies_measure_their_errors() {
    let (out, tg) = quick_errors("configs/studies/taylor_green_2d.toml", "study_tg");
    assert_eq!(tg.len(), 3, "{out}");
    assert!(tg.iter().all(|&e| e > 0.0 && e < 0.05), "{tg:?}");
    assert!(tg[2] < tg[1] && tg[1] < tg[0], "decay-rate errors {tg:?}");
    let p = printed_order(&out, "|rate/4nu k^2 - 1|", "diagonal", "nb rising");
    assert!((0.5..=1.5).contains(&p), "Taylor-Green diagonal order {p}");
    assert!(out.contains("bounds: all hold"), "{out}");
    let (out, gr) = quick_errors("configs/studies/gresho_2d.toml", "study_gresho");
    assert_eq!(gr.len(), 3, "{out}");
    assert!(gr.iter().all(|&e| e > 1e-3 && e < 0.1), "L1(v_phi) {gr:?}");
    assert!(gr[2] < gr[1] && gr[1] < gr[0], "L1(v_phi) {gr:?}");
    let p = printed_order(&out, "L1(v_phi)", "diagonal", "nb rising");
    assert!((0.5..=1.5).contains(&p), "Gresho diagonal order {p}");
    assert!(out.contains("bounds: all hold"), "{out}");
    let (out, ac) = quick_errors("configs/studies/acoustic_1d.toml", "study_acoustic");
    assert_eq!(ac.len(), 3, "{out}");
    assert!(ac.iter().all(|&e| e > 0.0 && e < 1e-5), "L1(rho) {ac:?}");
    assert!(ac[2] < ac[1] && ac[1] < ac[0], "L1(rho) {ac:?}");
    assert!(out.contains("bounds: all hold"), "{out}");
}

/// The 3-D Sedov study's quick form (one octant of 20³ particles behind mirror walls, the
/// full blast of 40³): the shock radius is found and within 3 % of the similarity solution
/// r_s = 1.0328 (E t²/ρ₀)^{1/5} (measured 1.8 %; the shock lags), and not exactly on it.
#[test]
fn sedov_3d_quick_study_measures_the_shock_radius() {
    let (out, e) = quick_errors("configs/studies/sedov_3d.toml", "study_sedov_3d");
    assert_eq!(e.len(), 1, "{out}");
    assert!(e[0] > 0.0 && e[0] <= 0.03, "shock radius error {e:?}");
    assert!(out.contains("| 8000 |"), "{out}");
    assert!(out.contains("bounds: all hold"), "{out}");
}

/// The shock-tube studies' quick forms: Toro test 3 (pressure ratio 1e5) and the water–air
/// tube against the two-material stiffened-gas solution; L1(ρ) falls between the two
/// resolutions and the studies' own bounds (error, order in [0.5, 1.5]) hold.
#[test]
fn strong_and_two_fluid_shock_tubes_converge() {
    let (out, e) = quick_errors("configs/studies/sod_strong.toml", "study_sod_strong");
    assert_eq!(e.len(), 2, "{out}");
    assert!(e[1] < 0.7 * e[0] && e[0] < 0.05, "L1(rho) {e:?}");
    assert!(out.contains("bounds: all hold"), "{out}");
    let (out, e) = quick_errors("configs/studies/two_fluid_shock.toml", "study_two_fluid");
    assert_eq!(e.len(), 2, "{out}");
    // kg/m³ against densities 50 ... 1000
    assert!(e[1] < 0.7 * e[0] && e[0] < 20.0, "L1(rho) {e:?}");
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
