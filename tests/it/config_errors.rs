//! Malformed scene files are rejected with exit code 2 and ONE line on stderr that names the
//! file and the dotted key path, never with a panic.
//!
//! Every file under `tests/data/bad/` is [`BASE`] with exactly one defect (its first comment
//! lines say which). The table [`CASES`] pairs each file with the key its message must name.

use crate::util::{jetsph, root};
use std::path::{Path, PathBuf};
use std::process::Output;

/// The valid scene every bad file is derived from (checked by `base_scene_is_valid`).
const BASE: &str = r#"[scene]
name = "bad"
dimension = 2

[domain]
min = [0.0, 0.0]
max = [0.1, 0.1]
boundary = ["periodic", "periodic"]

[kernel]
kind = "wendland_c2"
support = 0.0125

[[fluids]]
name = "air"
eos = { kind = "ideal_gas", gamma = 1.4 }

[[regions]]
fluid = "air"
min = [0.0, 0.0]
max = [0.1, 0.1]
particles = [20, 20]
rho = 1.2
p = 1.0e5

[time]
t_end = 1.0e-4
"#;

/// Which subcommands a bad file is fed to.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Via {
    /// `check <file>` only.
    Check,
    /// `check <file>` and `run <file> --out <tempdir>`.
    CheckAndRun,
}
use Via::{Check, CheckAndRun};

/// (file under `tests/data/bad/`, key the message must name, subcommands).
///
/// The key must appear in backticks (`` `time.t_end` ``), as the messages quote keys; an entry
/// starting with `line ` is a position in the file (TOML syntax errors) and is matched as is.
const CASES: &[(&str, &str, Via)] = &[
    ("wrong_type_t_end.toml", "time.t_end", CheckAndRun),
    (
        "unknown_pair_arithmetic.toml",
        "run.pair_arithmetic",
        CheckAndRun,
    ),
    ("rank_grid_3_axes_in_2d.toml", "run.rank_grid", CheckAndRun),
    ("wrong_type_dimension.toml", "scene.dimension", Check),
    ("zero_length_domain.toml", "domain.max[0]", Check),
    ("negative_length_domain.toml", "domain.max[1]", Check),
    ("negative_spacing.toml", "regions[0].spacing", Check),
    ("zero_particles.toml", "regions[0].particles", Check),
    ("negative_region_length.toml", "regions[0].max", Check),
    ("unknown_key_kernal.toml", "kernal", Check),
    ("unknown_key_cfl_number.toml", "time.cfl_number", Check),
    ("missing_time_section.toml", "time", CheckAndRun),
    ("missing_t_end.toml", "time.t_end", Check),
    ("unknown_kernel_kind.toml", "kernel.kind", CheckAndRun),
    ("unknown_boundary_kind.toml", "domain.boundary[1]", Check),
    ("unknown_integrator.toml", "time.integrator", Check),
    ("unknown_density_method.toml", "hydro.density", Check),
    ("unknown_eos_kind.toml", "fluids[0].eos.kind", Check),
    ("t_end_before_start.toml", "time.t_end", Check),
    ("dimension_4.toml", "scene.dimension", CheckAndRun),
    ("vector_length_domain_min.toml", "domain.min", Check),
    ("vector_length_velocity.toml", "regions[0].velocity", Check),
    ("boundary_length_mismatch.toml", "domain.boundary", Check),
    ("unknown_fluid_name.toml", "regions[0].fluid", CheckAndRun),
    ("gamma_equal_1.toml", "fluids[0].eos.gamma", CheckAndRun),
    ("gamma_below_1.toml", "fluids[0].eos.gamma", Check),
    ("negative_density.toml", "regions[0].rho", Check),
    ("negative_pressure.toml", "regions[0].p", Check),
    ("negative_support.toml", "kernel.support", Check),
    ("negative_cfl.toml", "time.cfl", Check),
    ("toml_syntax_error.toml", "line 11", CheckAndRun),
    ("support_and_neighbours.toml", "kernel", CheckAndRun),
    ("region_min_outside_domain.toml", "regions[0].min", Check),
    ("region_max_outside_domain.toml", "regions[0].max", Check),
    ("periodic_axis_too_short.toml", "domain.boundary[0]", Check),
    (
        "density_diffusion_without_continuity.toml",
        "hydro.density_diffusion",
        CheckAndRun,
    ),
    (
        "periodic_axis_too_short_neighbours.toml",
        "domain.boundary[0]",
        CheckAndRun,
    ),
];

fn bad_dir() -> PathBuf {
    root().join("tests/data/bad")
}

fn names_key(line: &str, key: &str) -> bool {
    if key.starts_with("line ") {
        line.contains(key)
    } else {
        line.contains(&format!("`{key}`"))
    }
}

/// Every way `out` fails the contract for a bad scene `file` with expected `key`.
fn contract_violations(out: &Output, file: &Path, key: &str) -> Vec<String> {
    let mut why = Vec::new();
    let stderr = String::from_utf8_lossy(&out.stderr);
    let code = out.status.code();
    if code != Some(2) {
        why.push(format!("exit code {code:?}, expected Some(2)"));
    }
    let text = stderr.strip_suffix('\n').unwrap_or(&stderr);
    let lines = text.lines().count();
    if lines != 1 || text.contains('\n') {
        why.push(format!("stderr has {lines} lines, expected exactly 1"));
    }
    if !text.starts_with("error: ") {
        why.push("stderr does not start with `error: `".into());
    }
    let shown = file.display().to_string();
    if !text.contains(&shown) {
        why.push(format!("stderr does not contain the file path {shown}"));
    }
    if !names_key(text, key) {
        why.push(format!("stderr does not name the key `{key}`"));
    }
    for bad in ["panicked", "RUST_BACKTRACE"] {
        if text.contains(bad) {
            why.push(format!("stderr contains {bad:?}"));
        }
    }
    why
}

fn describe(out: &Output) -> String {
    format!(
        "exit {:?}, stderr:\n{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stderr)
    )
}

/// Each bad file, through `check` (and `run` where the table says so), fails with exit 2 and one
/// line naming the file and the key. All cases run; the failure lists every broken one.
#[test]
fn bad_scenes_fail_with_one_line_naming_the_key() {
    let tmp = Path::new(env!("CARGO_TARGET_TMPDIR")).join("config_errors");
    let mut failures = Vec::new();
    for &(name, key, via) in CASES {
        let file = bad_dir().join(name);
        let path = file.to_str().expect("UTF-8 path");
        let mut runs: Vec<(String, Output)> =
            vec![(format!("check {name}"), jetsph(&["check", path]))];
        if via == CheckAndRun {
            let out_dir = tmp.join(name.trim_end_matches(".toml"));
            let _ = std::fs::remove_dir_all(&out_dir);
            let o = jetsph(&["run", path, "--out", out_dir.to_str().unwrap(), "--quiet"]);
            if out_dir.exists() {
                failures.push(format!(
                    "run {name}: wrote the output folder {} for a bad scene",
                    out_dir.display()
                ));
            }
            runs.push((format!("run {name}"), o));
        }
        for (what, out) in runs {
            let why = contract_violations(&out, &file, key);
            if !why.is_empty() {
                failures.push(format!(
                    "{what} (expected key `{key}`): {}\n  {}",
                    why.join("; "),
                    describe(&out).replace('\n', "\n  ")
                ));
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} of the bad-scene checks failed:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

/// The table and the folder agree: every bad file is tested, every entry has its file, and
/// there are at least 12.
#[test]
fn every_bad_file_is_in_the_table() {
    let mut on_disk: Vec<String> = std::fs::read_dir(bad_dir())
        .expect("tests/data/bad")
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".toml"))
        .collect();
    on_disk.sort();
    let mut listed: Vec<String> = CASES.iter().map(|c| c.0.to_string()).collect();
    listed.sort();
    let before = listed.len();
    listed.dedup();
    assert_eq!(before, listed.len(), "a file is listed twice in CASES");
    assert_eq!(on_disk, listed, "tests/data/bad and CASES differ");
    assert!(listed.len() >= 12);
}

/// [`BASE`] itself is valid, so each bad file's single change is what makes it bad.
#[test]
fn base_scene_is_valid() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("config_errors");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("base.toml");
    std::fs::write(&file, BASE).unwrap();
    let out = jetsph(&["check", file.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
}

/// The shipped scenes (`configs/` and the stability cases of `configs/stability/`) pass
/// `check` with nothing on stderr: no error and no range warning.
#[test]
fn shipped_scenes_check_ok() {
    let mut names: Vec<String> = Vec::new();
    for dir in ["configs", "configs/stability"] {
        names.extend(
            std::fs::read_dir(root().join(dir))
                .unwrap()
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "toml"))
                .map(|p| format!("{dir}/{}", p.file_name().unwrap().to_string_lossy())),
        );
    }
    names.sort();
    assert!(names.len() >= 20, "shipped scenes: {names:?}");
    for name in &names {
        let file = root().join(name);
        let out = jetsph(&["check", file.to_str().unwrap()]);
        assert_eq!(out.status.code(), Some(0), "{name}: {}", describe(&out));
        assert!(out.stderr.is_empty(), "{name}: {}", describe(&out));
    }
}

/// A bad `--set` override is reported against the overridden key.
#[test]
fn bad_override_names_the_key() {
    let file = root().join("configs/sod.toml");
    let out = jetsph(&["check", file.to_str().unwrap(), "--set", "time.t_end=-1"]);
    let why = contract_violations(&out, &file, "time.t_end");
    assert!(why.is_empty(), "{}\n{}", why.join("; "), describe(&out));
}

/// Every scene a shipped study runs (each combination of its `[axes]` and of its `[quick]`
/// axes, as `--set` overrides on its base scene) loads without an error or a range warning.
#[test]
fn shipped_study_combinations_load_without_warnings() {
    let mut files: Vec<PathBuf> = std::fs::read_dir(root().join("configs/studies"))
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 5, "{files:?}");
    for f in &files {
        let st = jetsph::study::load(f).unwrap();
        let scene = jetsph::study::scene_path(f, &st);
        for axes in [&st.axes, &st.quick] {
            for c in jetsph::study::combinations(axes) {
                let sets: Vec<String> = c.overrides().into_iter().map(|o| o.1).collect();
                let l = jetsph::config::load(&scene, &sets)
                    .unwrap_or_else(|e| panic!("{}: {sets:?}: {e}", f.display()));
                assert!(
                    l.warnings.is_empty(),
                    "{}: {sets:?}: {:?}",
                    f.display(),
                    l.warnings
                );
            }
        }
    }
}

/// Refused (exit 2, one `error:` line) or warned (exit 0, a `warning:` line on stderr).
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Verdict {
    Refused,
    Warned,
}
use Verdict::{Refused, Warned};

/// Where a nonsense value is set: [`BASE`] or a shipped scene.
#[derive(Clone, Copy, Debug)]
enum On {
    Base,
    Shipped(&'static str),
}

/// Values that parse but make no sense (issue 14): (what, scene, `--set` overrides, the key
/// the message must name, refused or warned). Each is checked against `config::ranges`.
const NONSENSE: &[(&str, On, &[&str], &str, Verdict)] = &[
    (
        "a relaxation that lasts the whole run (nothing left to measure)",
        On::Base,
        &["hydro.relaxation.rate=100", "hydro.relaxation.until=1e-4"],
        "hydro.relaxation.until",
        Refused,
    ),
    (
        "a relaxation with a negative damping rate (it would amplify)",
        On::Base,
        &["hydro.relaxation.rate=-5", "hydro.relaxation.until=1e-5"],
        "hydro.relaxation.rate",
        Refused,
    ),
    (
        "CFL 50, far beyond every tableau's stability region",
        On::Base,
        &["time.cfl=50"],
        "time.cfl",
        Refused,
    ),
    (
        "CFL 0.8 with RK2 (stable up to 0.4)",
        On::Base,
        &["time.cfl=0.8"],
        "time.cfl",
        Warned,
    ),
    (
        "a 1-D Sod with a million neighbours (more than its particles)",
        On::Shipped("configs/sod.toml"),
        &["kernel.neighbours=1e6"],
        "kernel.neighbours",
        Refused,
    ),
    (
        "a support wider than a wall-bounded channel",
        On::Base,
        &[
            "domain.boundary=[\"wall\", \"wall\"]",
            "domain.max=[0.1, 0.01]",
            "regions.0.max=[0.1, 0.01]",
            "regions.0.particles=[20, 2]",
        ],
        "kernel.support",
        Refused,
    ),
    (
        "a support narrower than the spacing (no neighbour)",
        On::Base,
        &["kernel.support=0.004"],
        "kernel.support",
        Refused,
    ),
    (
        "η = 1.3: too few neighbours for a consistent kernel",
        On::Base,
        &["kernel.support=0.0065"],
        "kernel.support",
        Warned,
    ),
    (
        "artificial viscosity α = 50",
        On::Base,
        &["hydro.artificial_viscosity={alpha=50.0, beta=2.0}"],
        "hydro.artificial_viscosity.alpha",
        Warned,
    ),
    (
        "density diffusion δ = 2",
        On::Base,
        &[
            "hydro.density=\"continuity\"",
            "hydro.density_diffusion={delta=2.0}",
        ],
        "hydro.density_diffusion.delta",
        Refused,
    ),
    (
        "dt_max below dt_min",
        On::Base,
        &["time.dt_max=1e-16"],
        "time.dt_max",
        Refused,
    ),
    (
        "an error tolerance of 200 %",
        On::Base,
        &["time.integrator=\"bs32\"", "time.tolerance=2"],
        "time.tolerance",
        Refused,
    ),
    (
        "a snapshot interval longer than the run",
        On::Base,
        &["output.snapshot_interval=1.0"],
        "output.snapshot_interval",
        Warned,
    ),
    (
        "a Riemann error range outside the tube",
        On::Shipped("configs/sod.toml"),
        &["validation.error_range=[-2.0, 0.4]"],
        "validation.error_range",
        Refused,
    ),
    (
        "an initial Diesel density off its table (off_table = error)",
        On::Shipped("configs/interface_static.toml"),
        &["regions.0.rho=500.0"],
        "regions[0].rho",
        Refused,
    ),
    (
        "a nozzle outside the lower-x wall",
        On::Shipped("configs/diesel_quick.toml"),
        &["nozzles.0.center=[1.0]"],
        "nozzles[0].center",
        Refused,
    ),
    (
        "a cavitation pressure with a clamped table",
        On::Shipped("configs/diesel_quick.toml"),
        &["fluids.1.eos.cavitation_pressure=0.0"],
        "fluids[1].eos.cavitation_pressure",
        Refused,
    ),
    (
        "a cavitation pressure above the table's lowest pressure",
        On::Shipped("configs/diesel_quick.toml"),
        &[
            "fluids.1.eos.off_table=\"extrapolate\"",
            "fluids.1.eos.cavitation_pressure=2.0e5",
        ],
        "fluids[1].eos.cavitation_pressure",
        Refused,
    ),
];

/// Each nonsense value is refused (exit 2, one line naming the file, the key and the valid
/// range) or warned (exit 0; a `warning:` line naming the file, the key and the advised range),
/// by `check`; and the first refused and warned values also by `run`.
#[test]
fn nonsense_values_are_refused_or_warned_naming_the_key() {
    assert!(NONSENSE.len() >= 10);
    let tmp = Path::new(env!("CARGO_TARGET_TMPDIR")).join("config_nonsense");
    std::fs::create_dir_all(&tmp).unwrap();
    let base = tmp.join("base.toml");
    std::fs::write(&base, BASE).unwrap();
    let mut failures = Vec::new();
    let mut ran = [false; 2];
    for (k, &(what, on, sets, key, verdict)) in NONSENSE.iter().enumerate() {
        let file = match on {
            On::Base => base.clone(),
            On::Shipped(name) => root().join(name),
        };
        let mut args: Vec<String> = vec!["check".into(), file.to_str().unwrap().into()];
        for s in sets {
            args.push("--set".into());
            args.push(s.to_string());
        }
        let mut runs = vec![("check", args.clone())];
        let first = &mut ran[(verdict == Warned) as usize];
        if !*first && matches!(on, On::Base) {
            *first = true;
            let out_dir = tmp.join(format!("run_{k}"));
            let _ = std::fs::remove_dir_all(&out_dir);
            let mut a = args.clone();
            a[0] = "run".into();
            a.extend(["--set", "time.max_steps=1", "--quiet", "--out"].map(String::from));
            a.push(out_dir.to_str().unwrap().into());
            runs.push(("run", a));
        }
        for (sub, a) in runs {
            let a: Vec<&str> = a.iter().map(String::as_str).collect();
            let out = jetsph(&a);
            let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
            let mut why = Vec::new();
            match verdict {
                Refused => {
                    why = contract_violations(&out, &file, key);
                    if !stderr.contains("outside the valid range") {
                        why.push("stderr does not state the valid range".into());
                    }
                }
                Warned => {
                    if out.status.code() != Some(0) {
                        why.push(format!(
                            "exit code {:?}, expected Some(0)",
                            out.status.code()
                        ));
                    }
                    let shown = file.display().to_string();
                    let hit = stderr.lines().any(|l| {
                        l.starts_with("warning: ")
                            && l.contains(&shown)
                            && names_key(l, key)
                            && l.contains("outside the advised range")
                    });
                    if !hit {
                        why.push(format!(
                            "no `warning:` line naming {shown}, `{key}` and the advised range"
                        ));
                    }
                }
            }
            if !why.is_empty() {
                failures.push(format!(
                    "{sub} {what} ({verdict:?}, key `{key}`): {}\n  {}",
                    why.join("; "),
                    describe(&out).replace('\n', "\n  ")
                ));
            }
        }
    }
    assert!(ran[0] && ran[1], "run was not exercised for both verdicts");
    assert!(
        failures.is_empty(),
        "{} of the nonsense-value checks failed:\n{}",
        failures.len(),
        failures.join("\n")
    );
}
