//! The thin halo (issue 18 item 5): one support deep, the earlier passes' values relayed from
//! their owners before each chained pass; `final.csv` the serial run's bytes on 2 and 3 ranks,
//! the exchange blocking (2 ranks) and overlapped with the interior slabs (3 ranks).

use super::{bytes, run, summary};

/// `scene` with `sets` serially, and thin on 2 ranks (blocking) and 3 (overlap): final.csv the
/// same bytes; every right-hand side thin with `exchanges` exchanges. Returns the halo
/// particles per exchange on 2 ranks.
fn thin_matches_serial(scene: &str, tag: &str, sets: &[&str], exchanges: f64) -> f64 {
    let serial = run(scene, 0, tag, sets);
    let mut per_exchange = 0.0;
    for (ranks, overlap) in [(2, false), (3, true)] {
        let mut s: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        s.push("run.halo=\"thin\"".into());
        s.push(format!("run.halo_overlap={overlap}"));
        let s: Vec<&str> = s.iter().map(|s| s.as_str()).collect();
        let d = run(scene, ranks, &format!("{tag}_thin"), &s);
        let sm = summary(&d);
        assert_eq!(sm["ranks"], ranks);
        assert!(
            bytes(&d) == bytes(&serial),
            "{scene}: thin halo on {ranks} ranks (overlap {overlap}) differs from serial"
        );
        let h = &sm["halo"];
        assert_eq!(h["thin_share"].as_f64(), Some(1.0), "{scene}: {h}");
        assert_eq!(
            h["exchanges_per_rhs"].as_f64(),
            Some(exchanges),
            "{scene}: {h}"
        );
        if ranks == 2 {
            per_exchange = h["particles_per_exchange"][0].as_f64().unwrap();
        }
        println!("{scene}: thin on {ranks} ranks (overlap {overlap}) bit-identical; {h}");
        let _ = std::fs::remove_dir_all(&d);
    }
    let _ = std::fs::remove_dir_all(&serial);
    per_exchange
}

#[test]
fn thin_halo_sod_is_bit_identical_and_half_as_deep() {
    // summation and force: two chained passes, one relay point
    let sets = ["time.t_end=0.04"];
    let thin = thin_matches_serial("configs/sod.toml", "tsod", &sets, 2.0);
    let deep = run("configs/sod.toml", 2, "tsod_deep", &sets);
    let h = summary(&deep)["halo"].clone();
    assert_eq!(h["thin_share"].as_f64(), Some(0.0));
    assert_eq!(h["exchanges_per_rhs"].as_f64(), Some(1.0));
    let d = h["particles_per_exchange"][0].as_f64().unwrap();
    // 1-D: a halo of P·H holds P times the particles of one of H
    assert!(
        (d / thin - 2.0).abs() < 0.15,
        "deep halo {d} particles, thin {thin}: expected about twice"
    );
    let _ = std::fs::remove_dir_all(&deep);
}

#[test]
fn thin_halo_diesel_jet_is_bit_identical() {
    // two fluids, nozzle injection, walls (their ghosts relayed too), symmetry axis
    let sets = [
        "regions.0.spacing=2.5e-5",
        "time.t_end=0.1e-6",
        "output.snapshot_interval=0.1e-6",
        "output.picture=false",
        "run.balance_interval=5",
    ];
    thin_matches_serial("configs/diesel_quick.toml", "tjet", &sets, 2.0);
}

#[test]
fn thin_halo_viscous_gradient_pass_is_bit_identical() {
    // summation, viscous gradient, forces: three chained passes, two relay points
    let sets = [
        "time.max_steps=6",
        "output.vtu=false",
        "output.picture=false",
    ];
    thin_matches_serial("configs/box_2d_viscous2.toml", "tvisc", &sets, 3.0);
}

#[test]
fn thin_halo_on_a_2x2_grid_is_bit_identical() {
    // the relay along the grid's send lists: halo particles on the y faces too (every slab is
    // a border slab), walls, nozzle and symmetry axis
    let sets = [
        "regions.0.spacing=2.5e-5",
        "time.t_end=0.05e-6",
        "output.snapshot_interval=0.05e-6",
        "output.picture=false",
    ];
    let serial = run("configs/diesel_quick.toml", 0, "tgrid", &sets);
    let mut s: Vec<&str> = sets.to_vec();
    s.extend(["run.halo=\"thin\"", "run.rank_grid=[2,2]"]);
    let d = run("configs/diesel_quick.toml", 4, "tgrid_thin", &s);
    assert!(
        bytes(&d) == bytes(&serial),
        "thin halo on a 2 x 2 grid differs from serial"
    );
    let h = &summary(&d)["halo"];
    assert_eq!(h["thin_share"].as_f64(), Some(1.0), "{h}");
    let _ = std::fs::remove_dir_all(&d);
    let _ = std::fs::remove_dir_all(&serial);
}
