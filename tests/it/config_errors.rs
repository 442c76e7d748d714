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

/// The shipped scenes pass `check`.
#[test]
fn shipped_scenes_check_ok() {
    let mut names: Vec<String> = std::fs::read_dir(root().join("configs"))
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .map(|p| format!("configs/{}", p.file_name().unwrap().to_string_lossy()))
        .collect();
    names.sort();
    assert!(names.len() >= 10, "shipped scenes: {names:?}");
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
