//! Decomposed runs through the system's MPI (`cargo test --release --features mpi`, needs
//! `mpirun`): results independent of the rank count, migration without loss, load balancing.
//! Each test launches `mpirun -n N jetsph run …` as a subprocess (MPI initialises once per
//! process) and checks the world size the run reports. This machine has 2 cores, and MPICH
//! busy-waits, so 3 ranks are oversubscribed and slow: the scenes are small and short.

mod checkpoint;
mod grid;
mod thin;

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("jetsph_mpi_{}_{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// The binary `jetsph` on `ranks` ranks under `mpirun` (0: a plain serial start, no mpirun).
pub(crate) fn jetsph_command(ranks: usize) -> Command {
    let bin = env!("CARGO_BIN_EXE_jetsph");
    if ranks == 0 {
        Command::new(bin)
    } else {
        let mut c = Command::new("mpirun");
        c.args(["-n", &ranks.to_string(), bin]);
        c
    }
}

/// Run `scene` on `ranks` ranks (0: plain serial start, no mpirun) with `sets`; returns the
/// output folder.
fn run(scene: &str, ranks: usize, tag: &str, sets: &[&str]) -> PathBuf {
    let out = out_dir(&format!("{tag}_{ranks}"));
    let mut cmd = jetsph_command(ranks);
    cmd.current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["run", scene, "--quiet", "--threads", "1", "--out"])
        .arg(&out);
    for s in sets {
        cmd.args(["--set", s]);
    }
    let o = cmd.output().expect("start mpirun (is MPICH installed?)");
    assert!(
        o.status.success(),
        "{scene} on {ranks} rank(s) failed: {}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    out
}

fn summary(dir: &Path) -> Value {
    let t = std::fs::read_to_string(dir.join("summary.json")).expect("summary.json");
    serde_json::from_str(&t).expect("summary json")
}

fn bytes(dir: &Path) -> Vec<u8> {
    std::fs::read(dir.join("final.csv")).expect("final.csv")
}

/// Ids of final.csv, checked unique.
fn ids(dir: &Path) -> Vec<u64> {
    let text = String::from_utf8(bytes(dir)).unwrap();
    let mut ids: Vec<u64> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    let n = ids.len();
    ids.sort_unstable();
    ids.dedup();
    assert_eq!(ids.len(), n, "duplicated particle ids in {}", dir.display());
    ids
}

/// The summary of the run in `dir` on `ranks` ranks, after asserting its world size and that
/// its particle ids and `final.csv` are the serial run's (`want`: ids and bytes).
fn assert_serial_run(dir: &Path, ranks: usize, want: (&[u64], &[u8]), what: &str) -> Value {
    let s = summary(dir);
    assert_eq!(
        s["ranks"].as_u64(),
        Some(ranks as u64),
        "{what}: world size"
    );
    assert_eq!(ids(dir), want.0, "{what}: particles lost or added");
    assert!(
        bytes(dir) == want.1,
        "{what}: final.csv differs from the serial run"
    );
    s
}

/// The scene on 1, 2 and 3 ranks gives final.csv byte for byte as the serial start, the same
/// particles, and totals that agree to round-off, each rank having created only about its
/// share of the particles at set-up; returns the 3-rank summary.
fn rank_independent(scene: &str, tag: &str, sets: &[&str]) -> Value {
    let serial = run(scene, 0, tag, sets);
    let (ref_bytes, ref_ids, ref_sum) = (bytes(&serial), ids(&serial), summary(&serial));
    assert_eq!(ref_sum["ranks"], 1);
    let mut last = Value::Null;
    for ranks in 1..=3 {
        let d = run(scene, ranks, tag, sets);
        let what = format!("{scene} on {ranks} ranks");
        let s = assert_serial_run(&d, ranks, (&ref_ids, &ref_bytes), &what);
        assert_eq!(s["steps"], ref_sum["steps"]);
        // a jet's fragment statistics, computed on the gathered state: the same bytes
        let frag = |d: &Path| std::fs::read(d.join("fragments.csv")).ok();
        assert!(
            frag(&d) == frag(&serial),
            "{scene}: fragments.csv on {ranks} ranks differs from the serial run"
        );
        assert_eq!(s["fragments"], ref_sum["fragments"], "{scene}: fragments");
        let parts: u64 = s["particles_per_rank"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| p.as_u64().unwrap())
            .sum();
        assert_eq!(parts, ref_sum["particles"].as_u64().unwrap());
        // the set-up is distributed: each rank created about its share of the serial set-up's
        // particles (the initial cuts are count quantiles, each within a lattice column or so)
        let created: Vec<u64> = s["created_per_rank"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c.as_u64().unwrap())
            .collect();
        let n0 = ref_sum["created_per_rank"][0].as_u64().unwrap();
        assert_eq!(created.len(), ranks, "{scene}: created_per_rank");
        assert_eq!(
            created.iter().sum::<u64>(),
            n0,
            "{scene}: particles created"
        );
        for &c in &created {
            let share = n0 as f64 / ranks as f64;
            assert!(
                (c as f64 - share).abs() <= 0.1 * share,
                "{scene}: a rank of {ranks} created {c} of {n0} particles ({created:?})"
            );
        }
        // totals are sums over ranks, equal to the serial ones up to the order of summation:
        // the relative conservation errors agree to round-off, the injected mass relatively
        // (`null` for a scene that does not conserve the quantity, on any rank count), and
        // the budgets' relative residuals likewise
        for k in ["mass_error", "energy_error"] {
            assert_eq!(s[k].is_null(), ref_sum[k].is_null(), "{scene} {k}");
            if let (Some(a), Some(b)) = (s[k].as_f64(), ref_sum[k].as_f64()) {
                assert!(
                    (a - b).abs() <= 1e-12,
                    "{scene} {k}: {a:e} on {ranks} ranks, {b:e} serial"
                );
            }
        }
        for q in ["mass", "energy"] {
            let rel = |v: &Value| v["budget"][q]["residual_relative"].as_f64().unwrap();
            let (a, b) = (rel(&s), rel(&ref_sum));
            assert!(
                (a - b).abs() <= 1e-12,
                "{scene} budget {q}: residual {a:e} on {ranks} ranks, {b:e} serial"
            );
        }
        let (a, b) = (
            s["injected_mass"].as_f64().unwrap(),
            ref_sum["injected_mass"].as_f64().unwrap(),
        );
        assert!(
            (a - b).abs() <= 1e-12 * b.abs(),
            "injected mass {a:e} vs {b:e}"
        );
        println!(
            "{scene}: {ranks} rank(s) bit-identical; particles per rank {}, comm wait {:.2}, migrated {}",
            s["particles_per_rank"], s["comm_wait_fraction"].as_f64().unwrap(), s["migrated"]
        );
        let _ = std::fs::remove_dir_all(&d);
        last = s;
    }
    let _ = std::fs::remove_dir_all(&serial);
    last
}

#[test]
fn sod_is_bit_identical_on_1_2_3_ranks() {
    rank_independent("configs/sod.toml", "sod", &["time.t_end=0.04"]);
}

#[test]
fn diesel_jet_is_bit_identical_on_1_2_3_ranks() {
    // a small Diesel jet: two fluids, nozzle injection (at rank 0), walls, symmetry axis
    let s = rank_independent(
        "configs/diesel_quick.toml",
        "jet",
        &[
            "regions.0.spacing=2.5e-5",
            "time.t_end=0.2e-6",
            "output.snapshot_interval=0.1e-6",
            "output.picture=false",
            "run.balance_interval=5",
        ],
    );
    assert!(s["injected_mass"].as_f64().unwrap() > 0.0);
}

#[test]
fn particles_cross_several_slab_cuts_without_loss() {
    // the flow carries every particle more than once around the periodic box: across every cut
    let s = rank_independent("tests/data/mpi/advect_2d.toml", "advect", &[]);
    let n = s["particles"].as_u64().unwrap();
    let migrated = s["migrated"].as_u64().unwrap();
    assert!(
        migrated >= 2 * n,
        "each particle should migrate at least twice on 3 ranks: {migrated} migrations of {n}"
    );
}

#[test]
fn load_balancing_equalises_crowded_work() {
    let d = run("tests/data/mpi/crowd_2d.toml", 3, "crowd", &[]);
    let s = summary(&d);
    assert_eq!(s["ranks"], 3);
    // the scene is a real test: slabs of equal length would leave rank 0 most of the particles
    let text = std::fs::read_to_string(d.join("final.csv")).unwrap();
    let xs: Vec<f64> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap().parse().unwrap())
        .collect();
    let mut equal_len = [0.0f64; 3];
    for &x in &xs {
        equal_len[((x * 3.0) as usize).min(2)] += 1.0;
    }
    let mean = xs.len() as f64 / 3.0;
    let naive = equal_len.iter().cloned().fold(0.0, f64::max) / mean - 1.0;
    assert!(naive > 0.5, "equal-length slabs: imbalance {naive:.2}");
    let measured = s["imbalance"].as_f64().unwrap();
    println!(
        "crowded scene on 3 ranks: pair imbalance {measured:.3} after balancing (equal-length slabs: {naive:.2} in particles), pairs per rank {}",
        s["pairs_per_rank"]
    );
    assert!(s["balances"].as_u64().unwrap() >= 1);
    assert!(measured <= 0.10, "imbalance {measured:.3} > 10 %");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn checkpoint_of_2_ranks_resumes_on_3_ranks_bit_identically() {
    // a per-rank set, decomposed anew from its pieces on another rank count
    let full = run("tests/data/mpi/advect_2d.toml", 0, "ck_full", &[]);
    let first = run(
        "tests/data/mpi/advect_2d.toml",
        2,
        "ck_a",
        &["time.max_steps=30"],
    );
    let ck = first.join("checkpoints/ckpt_0000000030/manifest.toml");
    assert!(ck.exists(), "no checkpoint set at step 30");
    let out = out_dir("ck_b");
    let o = Command::new("mpirun")
        .args(["-n", "3", env!("CARGO_BIN_EXE_jetsph"), "resume"])
        .arg(&ck)
        .args([
            "--quiet",
            "--threads",
            "1",
            "--set",
            "time.max_steps=1000000",
            "--out",
        ])
        .arg(&out)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(summary(&out)["ranks"], 3);
    assert!(
        bytes(&out) == bytes(&full),
        "resumed on 3 ranks from a 2-rank checkpoint: final.csv differs from the uninterrupted run"
    );
    for d in [full, first, out] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn three_d_walls_and_viscous_two_fluid_are_bit_identical_on_2_ranks() {
    // 3-D with walls, variable H and the continuity equation; and the three-pass right-hand side
    // (summation, viscous gradient, forces) of two viscous fluids: the deepest halo
    let cases: [(&str, &[&str]); 2] = [
        (
            "configs/box_3d.toml",
            &[
                "regions.0.particles=[16,16,16]",
                "time.max_steps=20",
                "domain.boundary=[\"wall\",\"wall\",\"wall\"]",
                "kernel.smoothing=\"variable\"",
                "hydro.density=\"continuity\"",
                "output.vtu=false",
                "output.picture=false",
            ],
        ),
        (
            "configs/box_2d_viscous2.toml",
            &[
                "time.max_steps=10",
                "output.vtu=false",
                "output.picture=false",
            ],
        ),
    ];
    for (k, (scene, sets)) in cases.iter().enumerate() {
        let a = run(scene, 0, &format!("c{k}"), sets);
        let b = run(scene, 2, &format!("c{k}"), sets);
        assert_eq!(summary(&b)["ranks"], 2);
        assert!(
            bytes(&a) == bytes(&b),
            "{scene}: 2 ranks differ from serial"
        );
        for d in [a, b] {
            let _ = std::fs::remove_dir_all(d);
        }
    }
}

/// A VTU array: name, components, bytes per value, raw little-endian values.
type Array = (String, usize, usize, Vec<u8>);

/// The point count and arrays (name → (components, bytes per value, raw little-endian values))
/// of a `.vtu` in appended raw encoding with UInt64 headers, read by the VTK XML format
/// specification ("XML File Formats": each array a u64 byte count and its bytes at its offset
/// after the `_` that opens the appended block).
fn vtu_arrays(path: &Path) -> (usize, Vec<Array>) {
    let raw = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let key = b"<AppendedData encoding=\"raw\">";
    let at = raw.windows(key.len()).position(|w| w == key).unwrap();
    let head = std::str::from_utf8(&raw[..at]).unwrap();
    assert!(head.contains("header_type=\"UInt64\"") && head.contains("LittleEndian"));
    let base = at
        + key.len()
        + raw[at + key.len()..]
            .iter()
            .position(|&b| b == b'_')
            .unwrap()
        + 1;
    let attr = |tag: &str, k: &str| -> Option<String> {
        let pat = format!(" {k}=\"");
        let s = tag.find(&pat)? + pat.len();
        Some(tag[s..s + tag[s..].find('"')?].to_string())
    };
    let piece = &head[head.find("<Piece").unwrap()..];
    let n: usize = attr(piece, "NumberOfPoints").unwrap().parse().unwrap();
    assert_eq!(
        attr(piece, "NumberOfCells")
            .unwrap()
            .parse::<usize>()
            .unwrap(),
        n
    );
    let mut out = Vec::new();
    for tag in head.split("<DataArray").skip(1) {
        let tag = &tag[..tag.find("/>").unwrap()];
        let ty = attr(tag, "type").unwrap();
        let comps: usize = attr(tag, "NumberOfComponents").map_or(1, |c| c.parse().unwrap());
        let off: usize = attr(tag, "offset").unwrap().parse().unwrap();
        let size = if ty == "UInt8" { 1 } else { 8 };
        let count = u64::from_le_bytes(raw[base + off..base + off + 8].try_into().unwrap());
        assert_eq!(
            count as usize,
            n * comps * size,
            "{}: {tag}",
            path.display()
        );
        let bytes = raw[base + off + 8..base + off + 8 + count as usize].to_vec();
        out.push((attr(tag, "Name").unwrap(), comps, size, bytes));
    }
    (n, out)
}

/// Per particle id, the bytes of each point array (cells left out) of the files `paths`.
fn vtu_rows(paths: &[PathBuf]) -> (Vec<String>, std::collections::BTreeMap<u64, Vec<Vec<u8>>>) {
    let mut rows = std::collections::BTreeMap::new();
    let mut names = Vec::new();
    for p in paths {
        let (n, arrays) = vtu_arrays(p);
        let arrays: Vec<_> = arrays
            .into_iter()
            .filter(|a| !["connectivity", "offsets", "types"].contains(&a.0.as_str()))
            .collect();
        let these: Vec<String> = arrays.iter().map(|a| a.0.clone()).collect();
        assert!(
            names.is_empty() || names == these,
            "{}: arrays differ",
            p.display()
        );
        names = these;
        let id = &arrays.iter().find(|a| a.0 == "id").expect("id array").3;
        for i in 0..n {
            let key = u64::from_le_bytes(id[8 * i..8 * i + 8].try_into().unwrap());
            let row = arrays
                .iter()
                .map(|(_, c, s, b)| b[i * c * s..(i + 1) * c * s].to_vec())
                .collect();
            assert!(rows.insert(key, row).is_none(), "id {key} twice");
        }
    }
    (names, rows)
}

#[test]
fn output_on_2_ranks_is_pieces_and_the_serial_runs_pictures_without_gathering() {
    // a small two-fluid jet with pictures and VTU snapshots
    let sets = [
        "regions.0.spacing=2.5e-5",
        "time.t_end=0.2e-6",
        "output.snapshot_interval=0.1e-6",
        "output.picture=true",
        "output.vtu=true",
        "run.balance_interval=5",
    ];
    let serial = run("configs/diesel_quick.toml", 0, "dout", &sets);
    let two = run("configs/diesel_quick.toml", 2, "dout", &sets);
    assert_eq!(summary(&two)["ranks"], 2);
    for f in ["final.csv", "fragments.csv", "tip.csv", "liquid_state.csv"] {
        let read = |d: &Path| std::fs::read(d.join(f)).ok();
        assert!(read(&serial).is_some(), "serial run wrote no {f}");
        assert!(read(&serial) == read(&two), "{f} differs on 2 ranks");
    }
    // every picture the same bytes (particles drawn in id order from per-rank layers)
    let mut pngs = 0;
    for e in std::fs::read_dir(serial.join("pictures")).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_name().unwrap();
        let b = std::fs::read(two.join("pictures").join(name)).expect("picture on 2 ranks");
        assert!(
            std::fs::read(&p).unwrap() == b,
            "{name:?} differs on 2 ranks"
        );
        pngs += 1;
    }
    assert!(pngs >= 8, "{pngs} pictures");
    // the series lists .vtu (serial) and .pvtu (2 ranks); each .pvtu's pieces hold the
    // serial snapshot's particles with the same arrays, bit for bit
    let pvd = |d: &Path| std::fs::read_to_string(d.join("snapshots/snapshots.pvd")).unwrap();
    let (ps, p2) = (pvd(&serial), pvd(&two));
    assert_eq!(ps.matches(".vtu\"").count(), 3, "{ps}");
    assert_eq!(p2.replace(".pvtu\"", ".vtu\""), ps);
    let vtk = Command::new("python3").args(["-c", "import vtk"]).status();
    let vtk = vtk.is_ok_and(|s| s.success());
    for k in 0..3 {
        let snaps = two.join("snapshots");
        let pvtu = std::fs::read_to_string(snaps.join(format!("snap_{k:04}.pvtu"))).unwrap();
        assert!(pvtu.contains("type=\"PUnstructuredGrid\"") && pvtu.contains("<PPoints>"));
        let pieces: Vec<PathBuf> = pvtu
            .split("<Piece Source=\"")
            .skip(1)
            .map(|s| snaps.join(&s[..s.find('"').unwrap()]))
            .collect();
        assert_eq!(pieces.len(), 2, "{pvtu}");
        let (names, rows) = vtu_rows(&pieces);
        let (snames, srows) = vtu_rows(&[serial.join(format!("snapshots/snap_{k:04}.vtu"))]);
        assert_eq!(names, snames);
        let declared: Vec<&str> = pvtu
            .split("<PDataArray")
            .skip(1)
            .map(|s| {
                s.split("Name=\"")
                    .nth(1)
                    .unwrap()
                    .split('"')
                    .next()
                    .unwrap()
            })
            .filter(|n| !["connectivity", "offsets", "types"].contains(n))
            .collect();
        let mut want: Vec<&str> = names.iter().map(|s| s.as_str()).collect();
        want.retain(|n| *n != "Points");
        want.push("Points");
        assert_eq!(declared, want, "the .pvtu declares the pieces' arrays");
        assert!(
            rows == srows,
            "snapshot {k}: pieces differ from the serial file"
        );
        if vtk {
            let o = Command::new("python3")
                .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/mpi/vtk_read.py"))
                .arg(serial.join(format!("snapshots/snap_{k:04}.vtu")))
                .arg(snaps.join(format!("snap_{k:04}.pvtu")))
                .output()
                .unwrap();
            assert!(
                o.status.success(),
                "VTK's reader: {}",
                String::from_utf8_lossy(&o.stderr)
            );
            println!("{}", String::from_utf8_lossy(&o.stdout).trim());
        }
    }
    if !vtk {
        println!("python3 with vtk not found: the pieces checked against the format spec only");
    }
    let rss = summary(&two)["peak_rss_per_rank"].as_array().unwrap().len();
    assert_eq!(rss, 2);
    for d in [serial, two] {
        let _ = std::fs::remove_dir_all(d);
    }
}
