//! The rank grid (`run.rank_grid`, issue 18 item 4) through the system's MPI: x slabs split
//! along y (and z) into blocks give `final.csv` byte for byte as the serial run, on the quick
//! jet and on 3-D boxes (periodic on every axis, and walled); a grid that does not match the
//! rank count is refused naming the key; a per-rank set written on a 2 × 2 grid resumes on 2
//! slabs, and a slab set and a serial checkpoint on grids, as the uninterrupted run. The machine has 2 cores and MPICH
//! busy-waits, so 4 ranks are slow: the scenes are small and short.

use super::{assert_serial_run, bytes, ids, run, summary};
use serde_json::Value;
use std::path::Path;

/// Halo particles per rank (mean over ranks) of the last right-hand side.
fn halo(s: &Value) -> f64 {
    s["halo_particles"].as_f64().unwrap()
}

/// `scene` with `sets` serially and on each (ranks, grid) of `grids`: final.csv the serial
/// bytes, the same particles, every rank holding some; returns each run's summary.
fn grid_independent(scene: &str, tag: &str, sets: &[&str], grids: &[(usize, &str)]) -> Vec<Value> {
    let serial = run(scene, 0, tag, sets);
    let (want, want_ids) = (bytes(&serial), ids(&serial));
    let mut out = Vec::new();
    for (k, &(ranks, grid)) in grids.iter().enumerate() {
        let g = format!("run.rank_grid={grid}");
        let mut s: Vec<&str> = sets.to_vec();
        if !grid.is_empty() {
            s.push(&g);
        }
        let d = run(scene, ranks, &format!("{tag}{k}"), &s);
        let grid = if grid.is_empty() { "slabs" } else { grid };
        let what = format!("{scene} on {ranks} ranks as {grid}");
        let sum = assert_serial_run(&d, ranks, (&want_ids, &want), &what);
        let per: Vec<u64> = sum["particles_per_rank"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| p.as_u64().unwrap())
            .collect();
        assert!(
            per.iter().all(|&p| p > 0),
            "{scene} {grid}: an empty rank {per:?}"
        );
        println!(
            "{scene}: {ranks} ranks as {grid:?} bit-identical; particles per rank {per:?}, halo per rank {:.0}, migrated {}",
            halo(&sum),
            sum["migrated"]
        );
        let _ = std::fs::remove_dir_all(&d);
        out.push(sum);
    }
    let _ = std::fs::remove_dir_all(&serial);
    out
}

#[test]
fn the_jet_on_2x2_1x2_and_1x3_grids_is_bit_identical() {
    // the quick jet of mpi::diesel_jet_is_bit_identical_on_1_2_3_ranks (1, 2, 3 slabs): two
    // fluids, nozzle injection, walls, the symmetry axis at y = 0 cut by the grid
    let s = grid_independent(
        "configs/diesel_quick.toml",
        "gjet",
        &[
            "regions.0.spacing=2.5e-5",
            "time.t_end=0.2e-6",
            "output.snapshot_interval=0.1e-6",
            "output.picture=false",
            "run.balance_interval=5",
        ],
        &[(4, "[2,2]"), (2, "[1,2]"), (3, "[1,3]")],
    );
    assert!(s[0]["injected_mass"].as_f64().unwrap() > 0.0);
    assert!(s[0]["balances"].as_u64().unwrap() >= 1);
}

#[test]
fn three_d_boxes_on_grids_are_bit_identical() {
    // periodic on every axis (images across every block face): 1 rank, grids of 2, 3 and 4
    grid_independent(
        "configs/box_3d.toml",
        "gbox",
        &[
            "regions.0.particles=[12,12,12]",
            "time.t_end=1",
            "time.max_steps=6",
            "run.balance_interval=3",
            "output.vtu=false",
            "output.picture=false",
        ],
        &[
            (1, ""),
            (2, "[1,2]"),
            (3, "[1,1,3]"),
            (4, "[2,2]"),
            (4, "[1,2,2]"),
        ],
    );
    // walls, variable H and the continuity equation: the grid's halo is smaller than the slabs'
    let walls = [
        "regions.0.particles=[16,16,16]",
        "time.t_end=1",
        "time.max_steps=4",
        "domain.boundary=[\"wall\",\"wall\",\"wall\"]",
        "kernel.smoothing=\"variable\"",
        "hydro.density=\"continuity\"",
        "kernel.neighbours=40",
        "output.vtu=false",
        "output.picture=false",
    ];
    let s = grid_independent(
        "configs/box_3d.toml",
        "gwall",
        &walls,
        &[(4, ""), (4, "[2,2]"), (4, "[1,2,2]")],
    );
    let (slabs, grid, yz) = (halo(&s[0]), halo(&s[1]), halo(&s[2]));
    println!("walled 16³ box on 4 ranks: halo particles per rank: slabs {slabs:.0}, 2×2 {grid:.0}, 1×2×2 {yz:.0}");
    assert!(grid < slabs, "2×2 halo {grid} not below the slabs' {slabs}");
}

#[test]
fn a_grid_that_does_not_fit_the_rank_count_is_refused() {
    let out = super::out_dir("gbad");
    let o = super::jetsph_command(2)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["run", "tests/data/mpi/advect_2d.toml", "--quiet", "--out"])
        .arg(&out)
        .args(["--set", "run.rank_grid=[2,2]"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        err.contains("advect_2d.toml")
            && err.contains("run.rank_grid")
            && err.contains("the run has 2"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&out);
}

/// Resume the newest set under `from` on `ranks` ranks with `sets`, into a fresh folder.
fn resume(from: &Path, ranks: usize, tag: &str, sets: &[&str]) -> std::path::PathBuf {
    let out = super::out_dir(tag);
    let mut cmd = super::jetsph_command(ranks);
    cmd.current_dir(env!("CARGO_MANIFEST_DIR"))
        .arg("resume")
        .arg(from)
        .args([
            "--quiet",
            "--threads",
            "1",
            "--set",
            "time.max_steps=1000000",
        ]);
    for s in sets {
        cmd.args(["--set", s]);
    }
    let o = cmd.arg("--out").arg(&out).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(summary(&out)["ranks"].as_u64(), Some(ranks as u64));
    out
}

#[test]
fn a_2x2_grid_set_resumes_on_2_slabs_and_slab_and_serial_checkpoints_on_grids_bit_identically() {
    let scene = "tests/data/mpi/advect_2d.toml";
    let full = run(scene, 0, "gck_full", &[]);
    let want = bytes(&full);
    let a = run(
        scene,
        4,
        "gck_a",
        &["time.max_steps=12", "run.rank_grid=[2,2]"],
    );
    let set = a.join("checkpoints");
    // the same count on a grid: each rank its own piece; the set's grid stays in the scene,
    // so 2 ranks need the key reset to slabs
    let own = resume(&set, 4, "gck_own", &[]);
    assert!(
        bytes(&own) == want,
        "2×2 set resumed on its grid: final.csv differs"
    );
    let slabs = resume(&set, 2, "gck_slabs", &["run.rank_grid=[2]"]);
    assert!(
        bytes(&slabs) == want,
        "2×2 set resumed on 2 slabs: final.csv differs"
    );
    let b = run(scene, 2, "gck_b", &["time.max_steps=12"]);
    let grid = resume(
        &b.join("checkpoints"),
        2,
        "gck_grid",
        &["run.rank_grid=[1,2]"],
    );
    assert!(
        bytes(&grid) == want,
        "2-slab set resumed on a 1×2 grid: final.csv differs"
    );
    // a serial run's single-file checkpoint, loaded whole and split on a 2 × 2 grid
    let c = run(scene, 0, "gck_c", &["time.max_steps=12"]);
    let whole = resume(
        &c.join("checkpoints"),
        4,
        "gck_whole",
        &["run.rank_grid=[2,2]"],
    );
    assert!(
        bytes(&whole) == want,
        "serial checkpoint resumed on 2×2: final.csv differs"
    );
    for d in [full, a, own, slabs, b, grid, c, whole] {
        let _ = std::fs::remove_dir_all(d);
    }
}
