//! One full right-hand side per iteration on four scenes, every lane, one thread first and then
//! two threads, all in the same run. Throughput = ordered pairs inside the support per RHS, so
//! criterion's "elem/s" is pair interactions per second. `tools/bench_track` runs this bench,
//! saves a baseline per commit and keeps the figures in a CSV.
//!
//! Cases (criterion group `rhs_<case>`, benchmark `<lane>_<T>thread(s)/<particles>`):
//! * `box2d`: the 2-D periodic box (`configs/box_2d.toml`, ~80 neighbours), inviscid single
//!   fluid, with the naive-loop baseline (`physics::reference::naive_cell_rhs`) beside the sweep;
//! * `diesel2`: a 2-D periodic box of tabulated Diesel (lower half) and air (upper half) at the
//!   Table 1 states with Ott's fraction-weighted multi-phase summation, inviscid, as the jet
//!   scenes (`configs/interface_static.toml` widened by `--set` overrides, ~80 neighbours, a
//!   Taylor–Green velocity field);
//! * `viscous2`: the two-fluid viscous box (`configs/box_2d_viscous2.toml`: multi-phase
//!   summation, EOS, velocity gradient, force with viscous stress, as the paper's Fig. 5 jet);
//! * `box3d`: the 3-D periodic box (`configs/box_3d.toml`, ~100 neighbours).
//!
//! Lanes: `scalar`, `f64x4`, `f64x8` on one thread; `f64x4`, `f64x8` on `JETSPH_BENCH_THREADS`
//! threads (default 2; none when it is 1).
//!
//! Selection: `JETSPH_BENCH_CASE=box2d,viscous2` (comma list; default all four) skips the other
//! cases' set-up; criterion's own filter also works (`cargo bench --bench rhs -- rhs_box3d`).
//! Sizes: `JETSPH_BENCH_N` particles per axis of the 2-D boxes, 316 (default, 99,856 particles)
//! or 1000 (10^6); `JETSPH_BENCH_N3` per axis of the 3-D box, 40 (default, 64,000) or 64
//! (262,144, the full size).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use jetsph::config::load;
use jetsph::particles::Field;
use jetsph::physics::reference;
use jetsph::sim::Simulation;
use jetsph::sweep::{LaneKind, RhsOutput};
use std::path::Path;

/// The cases in the order they run.
const CASES: [&str; 4] = ["box2d", "diesel2", "viscous2", "box3d"];

/// An environment variable parsed as a number, or `default`.
fn env_usize(name: &str, default: usize) -> usize {
    std::env::var(name)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

/// The scene of `case` at `n2` particles per axis (2-D) or `n3` (3-D).
fn setup(case: &str, n2: usize, n3: usize) -> Simulation {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let half = n2 / 2;
    let (file, sets): (&str, Vec<String>) = match case {
        "box2d" => (
            "configs/box_2d.toml",
            vec![format!("regions.0.particles=[{n2},{n2}]")],
        ),
        "diesel2" => {
            // interface_static's Diesel (region 0, below y = 0) and air (region 1) at 50 bar,
            // made a periodic 1 mm x 1 mm box with n2 x n2 particles, 80 neighbours (the paper's
            // Table 1 run) and a Taylor–Green velocity field of 10 m/s
            let s = 1.0e-3 / n2 as f64;
            let tg = "{kind=\"taylor_green\",amplitude=10.0}";
            let mut v = vec![
                "domain.min=[0.0,-0.5e-3]".to_string(),
                "domain.max=[1.0e-3,0.5e-3]".to_string(),
                "domain.boundary=[\"periodic\",\"periodic\"]".to_string(),
                "kernel.neighbours=80.0".to_string(),
                "regions.0.min=[0.0,-0.5e-3]".to_string(),
                "regions.0.max=[1.0e-3,0.0]".to_string(),
                "regions.1.min=[0.0,0.0]".to_string(),
                "regions.1.max=[1.0e-3,0.5e-3]".to_string(),
            ];
            for r in 0..2 {
                v.push(format!("regions.{r}.spacing={s:e}"));
                v.push(format!("regions.{r}.perturbation={tg}"));
            }
            ("configs/interface_static.toml", v)
        }
        "viscous2" => (
            "configs/box_2d_viscous2.toml",
            vec![
                format!("regions.0.particles=[{n2},{half}]"),
                format!("regions.1.particles=[{n2},{half}]"),
            ],
        ),
        "box3d" => (
            "configs/box_3d.toml",
            vec![format!("regions.0.particles=[{n3},{n3},{n3}]")],
        ),
        _ => panic!("unknown JETSPH_BENCH_CASE `{case}` (one of {CASES:?})"),
    };
    let l = load(&root.join(file), &sets).unwrap_or_else(|e| panic!("{case} scene: {e}"));
    Simulation::new(&l).expect("set-up")
}

/// The naive-loop baseline of the inviscid box: plain scalar cell-list passes on a full frame.
fn bench_naive(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    sim: &Simulation,
) {
    let n = sim.store.len();
    let dim = sim.dim();
    let st = &sim.store;
    let empty: &[f64] = &[];
    let mut x = [empty; 3];
    let mut v = [empty; 3];
    for d in 0..dim {
        x[d] = st.get(Field::pos(d));
        v[d] = st.get(Field::vel(d));
    }
    let h: Vec<f64> = (0..n).map(|i| sim.h_of(i)).collect();
    let (frame, _) = reference::frame_for(
        &sim.eval.phys,
        x,
        v,
        st.get(Field::U),
        st.get(Field::M),
        &h,
        &[],
        None,
        &sim.eval.ghosts,
    );
    g.bench_function(BenchmarkId::new("naive_loop_1thread", n), |b| {
        b.iter(|| {
            let mut f = frame.clone();
            reference::naive_cell_rhs(&sim.eval.phys, &sim.eval.geo, &mut f)
        })
    });
}

fn rhs(c: &mut Criterion) {
    let n2 = env_usize("JETSPH_BENCH_N", 316);
    let n3 = env_usize("JETSPH_BENCH_N3", 40);
    let threads = env_usize("JETSPH_BENCH_THREADS", 2);
    let chosen: Vec<String> = match std::env::var("JETSPH_BENCH_CASE") {
        Ok(s) if !s.trim().is_empty() => s.split(',').map(|c| c.trim().to_string()).collect(),
        _ => CASES.iter().map(|c| c.to_string()).collect(),
    };
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let many = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    for case in &chosen {
        let mut sim = setup(case, n2, n3);
        let mut out = RhsOutput::default();
        sim.rhs(None, &mut out);
        let pairs = sim.eval.stats.last_pairs as u64;
        let n = sim.store.len();
        println!(
            "{case}: {n} particles, {pairs} ordered pairs per RHS ({:.1} per particle), passes {:?}",
            pairs as f64 / n as f64,
            sim.eval.phys.passes()
        );
        let mut g = c.benchmark_group(format!("rhs_{case}"));
        g.throughput(Throughput::Elements(pairs));
        g.sample_size(10);
        if case == "box2d" {
            bench_naive(&mut g, &sim);
        }
        for (name, lane) in [
            ("scalar", LaneKind::Scalar),
            ("f64x4", LaneKind::F64x4),
            ("f64x8", LaneKind::F64x8),
        ] {
            sim.eval.lane = lane;
            g.bench_function(BenchmarkId::new(format!("{name}_1thread"), n), |b| {
                b.iter(|| one.install(|| sim.rhs(None, &mut out)))
            });
        }
        // the SIMD lanes on `threads` threads (none when that is one: the names would clash)
        let many_lanes: &[(&str, LaneKind)] = if threads > 1 {
            &[("f64x4", LaneKind::F64x4), ("f64x8", LaneKind::F64x8)]
        } else {
            &[]
        };
        for &(name, lane) in many_lanes {
            sim.eval.lane = lane;
            g.bench_function(
                BenchmarkId::new(format!("{name}_{threads}threads"), n),
                |b| b.iter(|| many.install(|| sim.rhs(None, &mut out))),
            );
        }
        g.finish();
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .warm_up_time(std::time::Duration::from_secs(1))
        .measurement_time(std::time::Duration::from_secs(5));
    targets = rhs
}
criterion_main!(benches);
