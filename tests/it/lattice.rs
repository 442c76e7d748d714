//! Linear stability of a resting lattice (issue 13): why a jittered square lattice of gas at
//! rest does not settle, and what does.
//!
//! Linearised about a uniform lattice at rest (equal volumes V, pressure p, sound speed c), the
//! Euler term −(1/m_i) Σ_j V_i V_j (p_i + p_j) ∇W_ij is, to first order, the standard SPH one
//! (their difference (V_i − V_j)(V_i p_i − V_j p_j) is second order), and a displacement
//! ξ_j = ξ e^{ik·x_j} obeys ω² ξ = (p/ρ) [(γ − 2) V S Sᵀ + 2 (H(0) − H(k))] ξ with
//! S = Σ_j ∇W_ij sin(k·x_ij), H(k) = Σ_j ∇∇W_ij cos(k·x_ij). The second term is the background
//! pressure acting as a repulsive pair potential, 2p V² W(r): it is there at any p, and in units
//! of c/Δx the whole operator depends only on γ, the kernel and the lattice. Longitudinal
//! (sound) modes are stable for a kernel with a non-negative Fourier transform (Wendland;
//! Dehnen & Aly 2012), but transverse modes have ω² = 0 in the continuum, and the lattice sums
//! decide their sign: on the **square** lattice the shear zig-zag k = (π/Δx, 0), ξ ∥ y
//! (alternate columns sliding up and down) has ω² < 0 for every kernel and neighbour number
//! tried (Wendland C2 at 40 neighbours: −0.012 p/(ρΔx²), kinetic energy ×3.4 per band crossing
//! time 2H/c); on the **hexagonal** lattice no mode has ω² < 0. The growth rate does not depend
//! on the time step or the integrator, on walls, on the density method (summation, volume
//! summation, continuity, evolved volume: all the same to first order), nor on the fluid: it is
//! a property of the square lattice, not a bug.

use jetsph::config::load_str;
use jetsph::kernel::{Kernel, KernelKind};
use jetsph::particles::Field;
use jetsph::sim::Simulation;
use std::path::Path;

/// Smallest ω² [p/(ρΔx²)] of the linearised pressure force over the Brillouin zone (96² points)
/// of the 2-D square (`hex = false`) or hexagonal lattice of unit area per particle, with its
/// wave vector [1/Δx] and polarisation.
fn min_omega2(
    kind: KernelKind,
    neighbours: f64,
    gamma: f64,
    hex: bool,
) -> (f64, [f64; 2], [f64; 2]) {
    let ker = Kernel::new(kind, 2);
    let h = (neighbours / std::f64::consts::PI).sqrt();
    let (a1, a2) = if hex {
        let s = (2.0 / 3f64.sqrt()).sqrt();
        ([s, 0.0], [0.5 * s, 0.5 * 3f64.sqrt() * s])
    } else {
        ([1.0, 0.0], [0.0, 1.0])
    };
    let f = |r: f64| ker.eval(r, h).1;
    // neighbours: offset, F(r) (∇W = F x) and the Hessian ∇∇W = F I + (F'/r) x xᵀ (xx, xy, yy)
    let mut pts = vec![];
    let m = h.ceil() as i64 + 2;
    for i in -m..=m {
        for j in -m..=m {
            let x = [
                i as f64 * a1[0] + j as f64 * a2[0],
                i as f64 * a1[1] + j as f64 * a2[1],
            ];
            let r = x[0].hypot(x[1]);
            if (i, j) != (0, 0) && r < h {
                let e = 1e-6 * h;
                let df = (f(r + e) - f(r - e)) / (2.0 * e);
                let fr = f(r);
                let hess = [
                    fr + df / r * x[0] * x[0],
                    df / r * x[0] * x[1],
                    fr + df / r * x[1] * x[1],
                ];
                pts.push((x, fr, hess));
            }
        }
    }
    let h0 = pts.iter().fold([0.0; 3], |s, p| {
        [s[0] + p.2[0], s[1] + p.2[1], s[2] + p.2[2]]
    });
    let tp = 2.0 * std::f64::consts::PI / (a1[0] * a2[1] - a1[1] * a2[0]);
    let (b1, b2) = ([tp * a2[1], -tp * a2[0]], [-tp * a1[1], tp * a1[0]]);
    let n = 96;
    let mut worst = (f64::INFINITY, [0.0; 2], [0.0; 2]);
    for i in 0..n {
        for j in 0..n {
            let (u, v) = (i as f64 / n as f64 - 0.5, j as f64 / n as f64 - 0.5);
            let k = [u * b1[0] + v * b2[0], u * b1[1] + v * b2[1]];
            let (mut s, mut hc) = ([0.0; 2], [0.0; 3]);
            for (x, fr, hs) in &pts {
                let ph = k[0] * x[0] + k[1] * x[1];
                s[0] += fr * x[0] * ph.sin();
                s[1] += fr * x[1] * ph.sin();
                for c in 0..3 {
                    hc[c] += hs[c] * ph.cos();
                }
            }
            let mm = [
                (gamma - 2.0) * s[0] * s[0] + 2.0 * (h0[0] - hc[0]),
                (gamma - 2.0) * s[0] * s[1] + 2.0 * (h0[1] - hc[1]),
                (gamma - 2.0) * s[1] * s[1] + 2.0 * (h0[2] - hc[2]),
            ];
            let tr = mm[0] + mm[2];
            let det = mm[0] * mm[2] - mm[1] * mm[1];
            let lmin = 0.5 * tr - (0.25 * tr * tr - det).max(0.0).sqrt();
            if lmin < worst.0 {
                let e = if mm[1].abs() > 1e-14 {
                    let e = [lmin - mm[2], mm[1]];
                    let ne = e[0].hypot(e[1]);
                    [e[0] / ne, e[1] / ne]
                } else if mm[0] <= mm[2] {
                    [1.0, 0.0]
                } else {
                    [0.0, 1.0]
                };
                worst = (lmin, k, e);
            }
        }
    }
    worst
}

/// Numbers as `[1.23e-4, ...]`.
fn sci(v: &[f64]) -> String {
    let s: Vec<String> = v.iter().map(|x| format!("{x:.2e}")).collect();
    format!("[{}]", s.join(", "))
}

/// The kinetic-energy growth factor per band crossing time 2H/c of a mode with ω² < 0
/// [p/(ρΔx²)]: exp(2 σ 2H/c), σ = sqrt(−ω²/γ) c/Δx.
fn ke_factor(omega2: f64, gamma: f64, neighbours: f64) -> f64 {
    let h = (neighbours / std::f64::consts::PI).sqrt();
    (4.0 * h * (-omega2 / gamma).max(0.0).sqrt()).exp()
}

/// The square lattice's transverse zig-zag is linearly unstable for Wendland C2 and C4 and
/// the cubic spline at 20, 40 and 80 neighbours; the hexagonal lattice has no unstable mode.
/// Measured: C2/40 ω² = −0.0120 p/(ρΔx²) at k = (π, 0)/Δx, ξ ∥ y (KE ×3.36 per crossing
/// time at γ = 5/3); C4/40 −0.0076; cubic spline/40 −0.076; C2/20 −0.113; C2/80 −0.0016;
/// hexagonal: minimum 0 (at k = 0) for C2/40.
#[test]
fn square_lattice_has_an_unstable_shear_mode_hexagonal_has_none() {
    let g = 5.0 / 3.0;
    let (w, k, e) = min_omega2(KernelKind::WendlandC2, 40.0, g, false);
    println!(
        "square, Wendland C2, 40 neighbours: min ω² = {w:.4e} p/(ρΔx²) at k = {k:.3?}/Δx, ξ = {e:.2?}; KE ×{:.2} per 2H/c",
        ke_factor(w, g, 40.0)
    );
    assert!(w < -0.011 && w > -0.013, "ω² = {w}");
    assert!((k[0].abs() - std::f64::consts::PI).abs() < 1e-9 && k[1].abs() < 1e-9);
    assert!(e[1].abs() > 0.999, "transverse: ξ = {e:?}");
    for (kind, nb) in [
        (KernelKind::WendlandC2, 20.0),
        (KernelKind::WendlandC2, 80.0),
        (KernelKind::WendlandC4, 40.0),
        (KernelKind::CubicSpline, 40.0),
    ] {
        let (w, ..) = min_omega2(kind, nb, g, false);
        println!("square, {kind:?}, {nb} neighbours: min ω² = {w:.4e}");
        assert!(w < -1e-3, "{kind:?}/{nb}: ω² = {w}");
    }
    let (w, ..) = min_omega2(KernelKind::WendlandC2, 40.0, g, true);
    println!("hexagonal, Wendland C2, 40 neighbours: min ω² = {w:.3e}");
    assert!(w > -1e-12, "hexagonal: ω² = {w}");
}

/// Air alone (ideal gas γ = 5/3, 50 bar) at rest in a periodic 32 × 64 box, every particle
/// moved by up to `jitter` Δx (masses recalibrated): kinetic energy after each of `n` band
/// crossing times 2H/c, and the run's smallest particle distance / Δx.
fn air_box(lattice: &str, integrator: &str, av: bool, jitter: f64, n: usize) -> (Vec<f64>, f64) {
    let rows = if lattice == "hex" { 74 } else { 64 };
    let text = format!(
        r#"
[scene]
name = "air_box"
dimension = 2
[domain]
min = [0.0, -0.16e-3]
max = [0.16e-3, 0.16e-3]
boundary = ["periodic", "periodic"]
[kernel]
kind = "wendland_c2"
neighbours = 40.0
[hydro]
density = "volume_summation"
calibrate_masses = true
{av}
[[fluids]]
name = "air"
eos = {{ kind = "ideal_gas", gamma = 1.6666666666666667 }}
[[regions]]
fluid = "air"
min = [0.0, -0.16e-3]
max = [0.16e-3, 0.16e-3]
particles = [32, {rows}]
lattice = "{lattice}"
rho = 22.4
p = 5.0e6
[time]
t_end = 1.0
integrator = "{integrator}"
cfl = 0.2
[output]
snapshot_interval = 1.0
"#,
        av = if av {
            "artificial_viscosity = { alpha = 1.0, beta = 2.0 }"
        } else {
            ""
        }
    );
    let l = load_str(&text, Path::new("air_box.toml"), &[]).unwrap();
    let mut sim = Simulation::new(&l).unwrap();
    let dx = 5.0e-6;
    let air = &l.materials[0];
    let c = air.p_cs(22.4, air.u_from_p(22.4, 5.0e6)).1;
    if jitter > 0.0 {
        crate::util::jitter_keeping_densities(&mut sim, jitter * dx);
    }
    let tau = 2.0 * sim.h_max() / c;
    let mut ke = Vec::new();
    for k in 1..=n {
        while sim.t < k as f64 * tau {
            sim.advance(k as f64 * tau).unwrap();
        }
        let (vx, vy, m) = (
            sim.store.get(Field::Vx),
            sim.store.get(Field::Vy),
            sim.store.get(Field::M),
        );
        ke.push(
            (0..m.len())
                .map(|i| 0.5 * m[i] * (vx[i] * vx[i] + vy[i] * vy[i]))
                .sum(),
        );
    }
    let (x, y) = (sim.store.get(Field::X), sim.store.get(Field::Y));
    let mut dmin = f64::INFINITY;
    for i in 0..x.len() {
        for j in i + 1..x.len() {
            dmin = dmin.min((x[i] - x[j]).hypot(y[i] - y[j]));
        }
    }
    (ke, dmin / dx)
}

/// The jittered square lattice grows at the rate the lattice dispersion relation predicts
/// (×3.36 per crossing time): measured ×3.03 per crossing time from the 10th to the 20th (10 % below it)
/// (jitter 1e-6 Δx, RK2; RK4 and CFL 0.05 give the same to 2 digits, so it is spatial).
/// Held within 15 % of the prediction (1.5 × the measured deviation).
#[test]
fn jittered_square_lattice_grows_at_the_predicted_rate() {
    let (ke, _) = air_box("cubic", "rk2", false, 1e-6, 20);
    let rate = (ke[19] / ke[9]).powf(0.1);
    let (w, ..) = min_omega2(KernelKind::WendlandC2, 40.0, 5.0 / 3.0, false);
    let predicted = ke_factor(w, 5.0 / 3.0, 40.0);
    println!(
        "square lattice: KE ×{rate:.3} per crossing time, predicted ×{predicted:.3}; KE {}",
        sci(&ke)
    );
    assert!(
        (rate / predicted - 1.0).abs() < 0.15,
        "measured ×{rate} vs predicted ×{predicted}"
    );
}

/// The exact hexagonal lattice in a periodic box stays at rest: odd rows put a particle at
/// x = lo, which drifts below lo by round-off inside a Runge–Kutta step. Stage positions are
/// now wrapped before the pair search; before, such a particle was filed in the last cell
/// while its coordinate sat by the first, saw every neighbour a period away and the box
/// exploded within two crossing times (peak KE 1e-4 J/m, 0.28 c). Measured now: KE ≤ 1e-26
/// J/m over 20 crossing times; held below 1e-20.
#[test]
fn periodic_hexagonal_lattice_stays_at_rest() {
    let (ke, dmin) = air_box("hex", "rk2", false, 0.0, 20);
    let peak = ke.iter().cloned().fold(0.0, f64::max);
    println!("hexagonal lattice at rest: peak KE {peak:.2e} J/m, closest pair {dmin:.4} Δx");
    assert!(peak < 1e-20, "peak KE {peak:e}");
    assert!(dmin > 0.99, "closest pair {dmin} Δx");
}

/// The remedy: on the hexagonal lattice, with an integrator whose stability region covers the
/// imaginary axis at CFL 0.2 (RK4; Heun's amplification 1 + (ωΔt)⁴/4 per step of undamped
/// modes still grows the jitter ×1.5 per crossing time with RK2) and artificial viscosity
/// (α = 1, β = 2), a jittered rest state decays. Measured (jitter 1e-3 Δx, 40 crossing
/// times): without AV the kinetic energy stays at its start (last ten / first ten 0.97);
/// with AV last ten / first ten 1.43e-3 (bound 2e-3), and no pair closer than 0.999 Δx
/// (bound 0.9 Δx: no pairing). The square
/// lattice with the same remedy grows again from the 5th crossing time (×1.3 each).
#[test]
fn jittered_hexagonal_lattice_decays_with_rk4_and_artificial_viscosity() {
    let (ke, dmin) = air_box("hex", "rk4", true, 1e-3, 40);
    let first: f64 = ke[..10].iter().sum();
    let last: f64 = ke[30..].iter().sum();
    println!(
        "hexagonal, RK4, AV: KE last ten / first ten {:.3e}, closest pair {dmin:.3} Δx; KE {}",
        last / first,
        sci(&ke)
    );
    assert!(last < 2e-3 * first, "KE {first:e} -> {last:e}");
    assert!(dmin > 0.9, "closest pair {dmin} Δx");
}
