//! Surface tension (`[[hydro.surface_tension]]`, `physics/surface_tension.rs`): the colour
//! gradient and capillary force passes against the O(N²) reference on every lane, window and
//! precision, with Ott's mixture and the sharp option; momentum conserved by one right-hand
//! side; nothing added without the key; the capillary step limit; the static droplet's Laplace
//! jump and spurious currents (`configs/droplet_laplace.toml`).

use crate::physics::{
    check_against_reference, jiggle, max_rel, sweep_and_reference, two_fluid_scene_with,
};
use jetsph::config::{load, LoadedScene, SurfaceTension};
use jetsph::particles::Field;
use jetsph::sim::Simulation;
use jetsph::sweep::{LaneKind, PairPrecision, RhsOutput};
use std::path::Path;

/// The heavy fluid of the test scenes (as in `sharp.rs`): a stiff Tait liquid against the light
/// ideal gas of `physics::two_fluid_scene_with`.
const TAIT: &str = "kind = \"tait\", rho0 = 10.0, c0 = 20.0, gamma = 7.0, p0 = 1.0";

/// The two-fluid scene (flat interface at y = 0.5, jiggled by the caller) with σ between the
/// fluids, or without.
fn st_scene(boundary: &str, multiphase: &str, av: bool, sigma: Option<f64>) -> LoadedScene {
    let mut l = two_fluid_scene_with(boundary, multiphase, av, 16, TAIT);
    l.scene.hydro.surface_tension = sigma.map(|sigma| {
        vec![SurfaceTension {
            fluids: ["heavy".into(), "light".into()],
            sigma,
        }]
    });
    l
}

/// A wavy interface: particles within 0.3 of y = 0.5 have their fluid set by
/// y < 0.5 + 0.08 sin(2πx) (masses unchanged), so the interface is curved.
fn wave(sim: &mut Simulation) {
    let (x, y) = (
        sim.store.get(Field::X).to_vec(),
        sim.store.get(Field::Y).to_vec(),
    );
    let fl = sim.store.col_mut(Field::Fluid).u64_mut();
    for i in 0..x.len() {
        let yi = 0.5 + 0.08 * (2.0 * std::f64::consts::PI * x[i]).sin();
        fl[i] = if y[i] < yi { 1 } else { 0 };
    }
}

/// The sweep (scalar, f64x4 with windows 1 and 8, f64x8 with window 2; f64 and f32 pairs)
/// against the O(N²) reference on a jiggled two-fluid scene with a wavy interface and σ = 5,
/// with walls and periodic axes, with and without artificial viscosity, with Ott's
/// fraction-weighted mixture and with the sharp option. Tolerances as for every pass: ρ 1e-13
/// and the derivatives 1e-11 of their largest value with f64 pairs, 1e-6 and 1e-5 with f32.
/// The surface tension must change dv/dt by more than 1e-2 of its largest value.
#[test]
fn surface_tension_sweep_matches_reference() {
    for mp in ["fraction_weighted", "sharp"] {
        for (b, av) in [("wall", true), ("periodic", false)] {
            let mut off = Simulation::new(&st_scene(b, mp, av, None)).unwrap();
            jiggle(&mut off, 0.01);
            wave(&mut off);
            let mut out_off = RhsOutput::default();
            off.rhs(None, &mut out_off);
            for (lane, window, prec) in [
                (LaneKind::Scalar, 1, PairPrecision::F64),
                (LaneKind::F64x4, 1, PairPrecision::F64),
                (LaneKind::F64x4, 8, PairPrecision::F64),
                (LaneKind::F64x8, 2, PairPrecision::F64),
                (LaneKind::F64x4, 1, PairPrecision::F32),
            ] {
                let tag = format!("{mp} {b} av={av} {lane:?} window {window} {prec:?}");
                let mut sim = Simulation::new(&st_scene(b, mp, av, Some(5.0))).unwrap();
                jiggle(&mut sim, 0.01);
                wave(&mut sim);
                sim.eval.lane = lane;
                sim.eval.window = window;
                sim.eval.precision = prec;
                let (out, r) = sweep_and_reference(&mut sim);
                let (tr, t) = match prec {
                    PairPrecision::F64 => (1e-13, 1e-11),
                    PairPrecision::F32 => (1e-6, 1e-5),
                };
                check_against_reference(&tag, &out, sim.store.get(Field::Rho), &r, 2, tr, t);
                let change =
                    max_rel(&out_off.a[1], &out.a[1]).max(max_rel(&out_off.a[0], &out.a[0]));
                assert!(change > 1e-2, "{tag}: σ changes dv/dt by only {change:e}");
            }
        }
    }
}

/// One right-hand side with surface tension conserves the momentum Σ m a to round-off on a
/// periodic scene (the capillary pair force (Π_i V_i² + Π_j V_j²)·∇_iW_ij is antisymmetric;
/// σ = 5, so it dominates dv/dt), with both multi-phase options: |Σ m a| ≤ 1e-15 Σ m |a|.
#[test]
fn surface_tension_conserves_momentum_by_one_rhs() {
    for mp in ["fraction_weighted", "sharp"] {
        let mut sim = Simulation::new(&st_scene("periodic", mp, false, Some(5.0))).unwrap();
        jiggle(&mut sim, 0.01);
        wave(&mut sim);
        let mut out = RhsOutput::default();
        sim.rhs(None, &mut out);
        let m = sim.store.get(Field::M);
        let (mut p, mut scale) = ([0.0f64; 2], 0.0);
        for i in 0..m.len() {
            for d in 0..2 {
                p[d] += m[i] * out.a[d][i];
            }
            scale += m[i] * out.a[0][i].hypot(out.a[1][i]);
        }
        let rate = p[0].abs().max(p[1].abs()) / scale;
        println!("{mp}: momentum rate {rate:.2e} of Σ m|a| (bound 1e-15)");
        assert!(rate < 1e-15, "{mp}: momentum rate {rate:e}");
    }
}

/// Loads `configs/droplet_laplace.toml` with `set`.
fn droplet_scene(set: &[String]) -> LoadedScene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/droplet_laplace.toml");
    load(&path, set).unwrap()
}

/// The capillary force's magnitude against its exact value: at t = 0 (no pressure jump yet) the
/// capillary force on the droplet's upper half, Σ_{y > y_c} m a_y, is the stress's flux through
/// the cut y = y_c: ∫ Π·(−ŷ) dx with Π = σ|∇c|(I/d − n̂n̂) and n̂ = ±x̂ where the cut crosses the
/// interface, so −(σ/d) ∫|∇c| dx = −2σ/d over the two crossings (−1 here: σ = 1, d = 2; the
/// (I − n̂n̂) form would give −2σ, the pressure taking up the difference inside the band).
/// Measured −0.981 (−1.9 %) at 30 particles across; bound 5 %.
#[test]
fn droplet_capillary_pull_across_a_chord_is_two_sigma_over_d() {
    let l = droplet_scene(&[]);
    let mut on = Simulation::new(&l).unwrap();
    let mut l0 = l.clone();
    l0.scene.hydro.surface_tension = None;
    let mut off = Simulation::new(&l0).unwrap();
    let (mut o1, mut o0) = (RhsOutput::default(), RhsOutput::default());
    on.rhs(None, &mut o1);
    off.rhs(None, &mut o0);
    let y = on.store.get(Field::Y);
    let m = on.store.get(Field::M);
    let fy: f64 = (0..m.len())
        .filter(|&i| y[i] > 0.5)
        .map(|i| m[i] * (o1.a[1][i] - o0.a[1][i]))
        .sum();
    let sigma = l.scene.hydro.surface_tension.as_ref().unwrap()[0].sigma;
    let want = -2.0 * sigma / 2.0;
    println!(
        "Σ_(y>0.5) m a_y = {fy:.4e} against −2σ/d = {want:.4e} ({:+.2} %, bound 5 %)",
        100.0 * (fy / want - 1.0)
    );
    assert!((fy / want - 1.0).abs() < 0.05, "pull {fy} against {want}");
}
