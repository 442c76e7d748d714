//! Surface tension (`[[hydro.surface_tension]]`, `physics/surface_tension.rs`): the colour
//! gradient and capillary force passes against the O(N²) reference on every lane, window and
//! precision, with Ott's mixture and the sharp option; momentum conserved by one right-hand
//! side; nothing added without the key; the capillary step limit; the static droplet's Laplace
//! jump and spurious currents (`configs/droplet_laplace.toml`).

use crate::physics::{
    check_against_reference, jiggle, max_rel, sweep_and_reference, two_fluid_scene_with,
};
use jetsph::config::{load, CapillaryStress, LoadedScene, PairColour, PairStress, SurfaceTension};
use jetsph::particles::Field;
use jetsph::sim::Simulation;
use jetsph::sweep::RhsOutput;
use std::path::Path;

/// The heavy fluid of the test scenes (as in `sharp.rs`): a stiff Tait liquid against the light
/// ideal gas of `physics::two_fluid_scene_with`.
const TAIT: &str = "kind = \"tait\", rho0 = 10.0, c0 = 20.0, gamma = 7.0, p0 = 1.0";

/// The two-fluid scene (flat interface at y = 0.5, jiggled by the caller) with σ between the
/// fluids and the density-weighted pair colour, or without σ.
fn st_scene(boundary: &str, multiphase: &str, av: bool, sigma: Option<f64>) -> LoadedScene {
    st_scene_with(
        boundary,
        multiphase,
        av,
        sigma,
        PairColour::Density,
        CapillaryStress::Traceless,
        PairStress::Sum,
    )
}

/// [`st_scene`] with the pair colour `colour`, the stress form `stress` and the force's pair
/// stress `pair_stress`.
fn st_scene_with(
    boundary: &str,
    multiphase: &str,
    av: bool,
    sigma: Option<f64>,
    pair_colour: PairColour,
    stress: CapillaryStress,
    pair_stress: PairStress,
) -> LoadedScene {
    let mut l = two_fluid_scene_with(boundary, multiphase, av, 16, TAIT);
    l.scene.hydro.surface_tension = sigma.map(|sigma| {
        vec![SurfaceTension {
            fluids: ["heavy".into(), "light".into()],
            sigma,
            pair_colour,
            stress,
        }]
    });
    l.scene.hydro.capillary_pair = pair_stress;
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
/// fraction-weighted mixture and with the sharp option, with both pair colours (the ½ colour
/// must change dv/dt against the density-weighted one), with the CSF stress and with the
/// density-averaged pair stress (each must change it against the default). Tolerances as for
/// every pass: ρ 1e-13 and the derivatives 1e-11 of their largest value with f64 pairs, 1e-6
/// and 1e-5 with f32.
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
            let mut dens = Simulation::new(&st_scene(b, mp, av, Some(5.0))).unwrap();
            jiggle(&mut dens, 0.01);
            wave(&mut dens);
            let mut out_dens = RhsOutput::default();
            dens.rhs(None, &mut out_dens);
            let (tl, csf) = (CapillaryStress::Traceless, CapillaryStress::Csf);
            let (sum, avg) = (PairStress::Sum, PairStress::DensityAverage);
            for ((lane, window, prec, arith), colour, stress, pair) in
                crate::util::SWEEP_VARIANTS.into_iter().flat_map(|v| {
                    [
                        (v, PairColour::Density, tl, sum),
                        (v, PairColour::Half, tl, sum),
                        (v, PairColour::Density, csf, sum),
                        (v, PairColour::Density, tl, avg),
                    ]
                })
            {
                let tag = format!(
                    "{mp} {b} av={av} {lane:?} window {window} {prec:?} {arith:?} {colour:?} {stress:?} {pair:?}"
                );
                let scene = st_scene_with(b, mp, av, Some(5.0), colour, stress, pair);
                let mut sim = Simulation::new(&scene).unwrap();
                jiggle(&mut sim, 0.01);
                wave(&mut sim);
                sim.eval.lane = lane;
                sim.eval.window = window;
                sim.eval.precision = prec;
                sim.eval.arithmetic = arith;
                let (out, r) = sweep_and_reference(&mut sim);
                let (tr, t) = crate::util::sweep_tolerances(prec, arith);
                check_against_reference(&tag, &out, sim.store.get(Field::Rho), &r, 2, tr, t);
                let change =
                    max_rel(&out_off.a[1], &out.a[1]).max(max_rel(&out_off.a[0], &out.a[0]));
                assert!(change > 1e-2, "{tag}: σ changes dv/dt by only {change:e}");
                // each variant must change dv/dt against the default (density colour, traceless, sum)
                if colour == PairColour::Half || stress == csf || pair == avg {
                    let c = max_rel(&out_dens.a[1], &out.a[1]);
                    assert!(c > 1e-3, "{tag}: the variant changes dv/dt by only {c:e}");
                }
            }
        }
    }
}

/// One right-hand side with surface tension conserves the momentum Σ m a to round-off on a
/// periodic scene (the capillary pair force (Π_i V_i² + Π_j V_j²)·∇_iW_ij is antisymmetric, and
/// so is the density-averaged one; σ = 5, so it dominates dv/dt), with both multi-phase
/// options: |Σ m a| ≤ 1e-15 Σ m |a|.
#[test]
fn surface_tension_conserves_momentum_by_one_rhs() {
    let pairs = [PairStress::Sum, PairStress::DensityAverage];
    for (mp, pair) in ["fraction_weighted", "sharp"]
        .into_iter()
        .flat_map(|m| pairs.map(|p| (m, p)))
    {
        let mut scene = st_scene("periodic", mp, false, Some(5.0));
        scene.scene.hydro.capillary_pair = pair;
        let mut sim = Simulation::new(&scene).unwrap();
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
        println!("{mp} {pair:?}: momentum rate {rate:.2e} of Σ m|a| (bound 1e-15)");
        assert!(rate < 1e-15, "{mp} {pair:?}: momentum rate {rate:e}");
    }
}

/// The static droplet's earlier setting (30 neighbours, the density-weighted pair colour), which
/// the scene's ½ colour and 70 neighbours replaced; the other capillary scenes keep it.
const EARLIER: [&str; 2] = [
    "kernel.neighbours=30",
    "hydro.surface_tension.0.pair_colour=\"density\"",
];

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
/// Measured at 30 particles across: −0.981 (−1.9 %) with the earlier setting, −0.991 (−0.95 %)
/// with the scene's; bound 5 %.
#[test]
fn droplet_capillary_pull_across_a_chord_is_two_sigma_over_d() {
    let earlier: Vec<String> = EARLIER.iter().map(|s| s.to_string()).collect();
    for (name, set) in [("the scene", Vec::new()), ("earlier setting", earlier)] {
        chord_pull(name, &droplet_scene(&set));
    }
}

/// Σ_(y > 0.5) m a_y of σ alone against −2σ/d (bound 5 %).
fn chord_pull(name: &str, l: &LoadedScene) {
    let mut on = Simulation::new(l).unwrap();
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
        "{name}: Σ_(y>0.5) m a_y = {fy:.4e} against −2σ/d = {want:.4e} ({:+.2} %, bound 5 %)",
        100.0 * (fy / want - 1.0)
    );
    assert!(
        (fy / want - 1.0).abs() < 0.05,
        "{name}: pull {fy} against {want}"
    );
}

/// The static droplet's state at one instant: the Laplace jump Δp (mean pressure inside
/// r < R/2 minus the mean beyond r > 3R/2, r from the liquid's centre of mass) and the peak and
/// RMS particle speeds.
fn droplet_probe(sim: &Simulation, r0: f64) -> (f64, f64, f64) {
    let (x, y) = (sim.store.get(Field::X), sim.store.get(Field::Y));
    let (vx, vy) = (sim.store.get(Field::Vx), sim.store.get(Field::Vy));
    let (m, p) = (sim.store.get(Field::M), sim.store.get(Field::P));
    let fl = sim.store.col(Field::Fluid).u64();
    let liq = |i: &usize| fl[*i] == 1;
    let n = m.len();
    let ml: f64 = (0..n).filter(liq).map(|i| m[i]).sum();
    let cx = (0..n).filter(liq).map(|i| m[i] * x[i]).sum::<f64>() / ml;
    let cy = (0..n).filter(liq).map(|i| m[i] * y[i]).sum::<f64>() / ml;
    let (mut pin, mut nin, mut pout, mut nout) = (0.0, 0.0, 0.0, 0.0);
    let (mut vmax, mut v2) = (0.0f64, 0.0);
    for i in 0..n {
        let r = (x[i] - cx).hypot(y[i] - cy);
        if r < 0.5 * r0 {
            (pin, nin) = (pin + p[i], nin + 1.0);
        } else if r > 1.5 * r0 {
            (pout, nout) = (pout + p[i], nout + 1.0);
        }
        let s2 = vx[i] * vx[i] + vy[i] * vy[i];
        vmax = vmax.max(s2.sqrt());
        v2 += s2;
    }
    (pin / nin - pout / nout, vmax, (v2 / n as f64).sqrt())
}

/// The static droplet (`configs/droplet_laplace.toml`, from Δp = 0 at rest): the time average
/// (per step, weighted by dt) of the Laplace jump over a window after the liquid disc's radial
/// acoustic mode (period 2πR/(2.405 c0) = 0.033) has been damped by the bulk viscosity, against
/// the exact σ/R = 4; and the spurious speeds over the same window (largest peak |v|, mean RMS
/// |v|), in units of σ/η_liquid and of the capillary speed √(σ/(ρR)). Three runs
/// (docs/physics.md "Static droplet"):
/// - the scene as shipped (pair colour ½, 70 neighbours) at its 30 particles across, t ∈ [0.5,
///   1]: Δp = 3.9940 (−0.15 %; the acceptance of issue 17 is 2 %), peak |v| 0.0285 (1.43e-2
///   √(σ/ρR)), RMS 0.0045 (2.26e-3 √(σ/ρR));
/// - the earlier setting (density-weighted colour, 30 neighbours) at 20 across, t ∈ [0.4, 0.8],
///   sharp option: Δp = 4.230 (+5.76 %), peak |v| 0.170 (8.5e-2 √(σ/ρR)), RMS 0.031 (1.6e-2
///   √(σ/ρR));
/// - the same with Ott's mixture: Δp = 4.084 (+2.09 %), peak 0.346 (0.17 √(σ/ρR)), RMS 0.052
///   (2.6e-2 √(σ/ρR)).
///
/// Bounds: the error within ±2 % of the measured one for the earlier setting and ±1 % for the
/// scene (σ 10 % off moves Δp by 10 %), the speeds 1.24 × the measured ones.
#[test]
fn droplet_laplace_jump_and_spurious_speeds() {
    let earlier_at = |mp: &str| -> Vec<String> {
        let mut set: Vec<String> = EARLIER.iter().map(|s| s.to_string()).collect();
        set.push(format!("hydro.multiphase=\"{mp}\""));
        set.push("regions.0.spacing=0.025".into());
        set.push("regions.1.spacing=0.025".into());
        set
    };
    // run, --set, window, error bounds, bounds on the peak and RMS speeds in units of √(σ/(ρR))
    for (mp, set, (t_a, t_b), lo, hi, peak_max, rms_max) in [
        (
            "scene",
            Vec::new(),
            (0.5, 1.0),
            -0.0115,
            0.0085,
            0.0177,
            0.0028,
        ),
        (
            "sharp, earlier",
            earlier_at("sharp"),
            (0.4, 0.8),
            0.0375,
            0.0775,
            0.105,
            0.0195,
        ),
        (
            "fraction_weighted, earlier",
            earlier_at("fraction_weighted"),
            (0.4, 0.8),
            0.001,
            0.041,
            0.215,
            0.0325,
        ),
    ] {
        let l = droplet_scene(&set);
        let sigma = l.scene.hydro.surface_tension.as_ref().unwrap()[0].sigma;
        let (r0, rho_l) = (0.25, 1.0);
        let eta = l.scene.fluids[1].viscosity.as_ref().unwrap().shear;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let (mut sum, mut tw, mut vpeak, mut rms, mut nrms) = (0.0, 0.0, 0.0f64, 0.0, 0.0);
        pool.install(|| {
            let mut sim = Simulation::new(&l).unwrap();
            while sim.t < t_b {
                let t0 = sim.t;
                sim.advance(t_b).unwrap();
                if t0 >= t_a {
                    let (dp, vmax, vrms) = droplet_probe(&sim, r0);
                    sum += dp * (sim.t - t0);
                    tw += sim.t - t0;
                    vpeak = vpeak.max(vmax);
                    (rms, nrms) = (rms + vrms, nrms + 1.0);
                }
            }
        });
        let dp = sum / tw;
        let rms = rms / nrms;
        let err = dp / (sigma / r0) - 1.0;
        let (u_visc, u_cap) = (sigma / eta, (sigma / (rho_l * r0)).sqrt());
        println!(
            "{mp}: Δp = {dp:.4} against σ/R = {:.4} ({:+.2} %, bound {:+.1} .. {:+.1} %); \
             peak |v| = {vpeak:.3e} ({:.2e} σ/η, {:.2e} √(σ/ρR), bound {peak_max:.2e}), \
             RMS |v| = {rms:.3e} ({:.2e} σ/η, {:.2e} √(σ/ρR), bound {rms_max:.2e})",
            sigma / r0,
            100.0 * err,
            100.0 * lo,
            100.0 * hi,
            vpeak / u_visc,
            vpeak / u_cap,
            rms / u_visc,
            rms / u_cap
        );
        assert!(
            (lo..hi).contains(&err),
            "{mp}: Laplace jump {dp} ({err:+e})"
        );
        assert!(
            vpeak / u_cap < peak_max,
            "{mp}: peak spurious speed {vpeak}"
        );
        assert!(rms / u_cap < rms_max, "{mp}: RMS spurious speed {rms}");
    }
}

/// The square droplet (`configs/droplet_square.toml`: side a = 0.4, 20 particles along a side,
/// sharp option, from rest at Δp = 0) relaxes to the disc of the same area, R = a/√π: the
/// fourfold shape moment m4 = Σ V r⁴ cos 4θ / Σ V r⁴ of the liquid (about its centre of mass)
/// falls from the square's −0.43 to near zero by t = 0.6 (mode 4 rings at its capillary period
/// 2π/√(60σ/((ρ_l + ρ_g)R³)) = 0.091 and is damped), and the jump, time-averaged per step over
/// t ∈ [0.3, 0.6], approaches σ/R. Measured: m4 = −0.4316 at t = 0 and +0.0065 at t = 0.6
/// (bound |m4| < 0.01); Δp = 4.595 against σ/R = 4.431 (+3.71 %; bound +1.7 .. +5.7 %, as for
/// the static droplet: the measured error ±2 %). docs/physics.md "Square droplet".
#[test]
fn square_droplet_relaxes_to_a_circle() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/droplet_square.toml");
    let l = load(&path, &[]).unwrap();
    let sigma = l.scene.hydro.surface_tension.as_ref().unwrap()[0].sigma;
    let r_eq = 0.4 / std::f64::consts::PI.sqrt();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let m4 = |sim: &Simulation| {
        let (x, y) = (sim.store.get(Field::X), sim.store.get(Field::Y));
        let (m, rho) = (sim.store.get(Field::M), sim.store.get(Field::Rho));
        let fl = sim.store.col(Field::Fluid).u64();
        let liq: Vec<usize> = (0..m.len()).filter(|&i| fl[i] == 1).collect();
        let ml: f64 = liq.iter().map(|&i| m[i]).sum();
        let cx = liq.iter().map(|&i| m[i] * x[i]).sum::<f64>() / ml;
        let cy = liq.iter().map(|&i| m[i] * y[i]).sum::<f64>() / ml;
        let (mut num, mut den) = (0.0, 0.0);
        for &i in &liq {
            let (dx, dy) = (x[i] - cx, y[i] - cy);
            let r4 = (dx * dx + dy * dy).powi(2);
            let c4 = (4.0 * dy.atan2(dx)).cos();
            num += m[i] / rho[i] * r4 * c4;
            den += m[i] / rho[i] * r4;
        }
        num / den
    };
    let (t_a, t_b) = (0.3, 0.6);
    let (mut sum, mut tw) = (0.0, 0.0);
    let (m4_0, m4_end, vpeak) = pool.install(|| {
        let mut sim = Simulation::new(&l).unwrap();
        let m4_0 = m4(&sim);
        let mut vpeak = 0.0f64;
        while sim.t < t_b {
            let t0 = sim.t;
            sim.advance(t_b).unwrap();
            if t0 >= t_a {
                let (dp, vmax, _) = droplet_probe(&sim, r_eq);
                sum += dp * (sim.t - t0);
                tw += sim.t - t0;
                vpeak = vpeak.max(vmax);
            }
        }
        (m4_0, m4(&sim), vpeak)
    });
    let dp = sum / tw;
    let err = dp / (sigma / r_eq) - 1.0;
    println!(
        "square droplet: m4 {m4_0:+.4} at t = 0, {m4_end:+.4} at t = {t_b}; Δp over [{t_a}, {t_b}] \
         = {dp:.4} against σ/R = {:.4} ({:+.2} %); peak |v| {vpeak:.3e}",
        sigma / r_eq,
        100.0 * err
    );
    assert!(m4_0 < -0.4, "the start is a square: m4 {m4_0}");
    assert!(m4_end.abs() < 0.01, "m4 {m4_end} at the end");
    assert!(
        (0.017..0.057).contains(&err),
        "Laplace jump {dp} ({err:+e})"
    );
}
