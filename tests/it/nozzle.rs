//! Injection nozzle: the injected mass equals ρ · (mean velocity) · width · t, for flat and
//! parabolic profiles (edge ½: mean 5/6 of the centre speed), and mass is conserved exactly
//! counting it; in 3-D through a disc (a quarter disc at the corner of two symmetry walls):
//! flat, and parabolic with mean 3/4 of the centre speed.

use jetsph::config::load_str;
use jetsph::sim::Simulation;
use std::path::Path;

/// Run a nozzle of radius 40 µm on the symmetry axis (2-D: the half width above y = 0; 3-D: a
/// quarter disc in the corner of the symmetry walls y = 0 and z = 0) until `layers` buffer layers
/// have crossed the wall at the centre speed. Returns (injected mass, ρ v̄ A t, mass error),
/// with A the opening inside the domain (r in 2-D, πr²/4 in 3-D) and v̄ the profile's mean over
/// it (parabolic with edge e: 1 − (1 − e)/3 of the centre speed on a line, 1 − (1 − e)/2 on a
/// disc).
fn injected(dim: usize, profile: &str) -> (f64, f64, f64) {
    let (rho, v, radius) = (772.5, 400.0, 40.0e-6);
    let (dx, layers) = if dim == 2 {
        (2.5e-6, 40.0)
    } else {
        (8.0e-6, 24.0)
    };
    let vec = |x: f64| format!("[{}]", vec![format!("{x:e}"); dim].join(", "));
    let walls = format!("[{}]", vec!["\"wall\""; dim].join(", "));
    let center = format!("[{}]", vec!["0.0"; dim - 1].join(", "));
    let text = format!(
        r#"
[scene]
name = "nozzle"
dimension = {dim}
[domain]
min = {lo}
max = {hi}
boundary = {walls}
[kernel]
kind = "wendland_c2"
neighbours = 30.0
[hydro]
density = "volume_summation"
calibrate_masses = true
artificial_viscosity = {{ alpha = 1.0, beta = 2.0 }}
[[fluids]]
name = "air"
eos = {{ kind = "ideal_gas", gamma = 1.6666666666666667 }}
[[fluids]]
name = "diesel"
eos = {{ kind = "tabulated", file = "{table}", off_table = "clamp" }}
[[regions]]
fluid = "air"
min = {lo}
max = {hi}
spacing = {dx}
rho = 22.4
p = 5.0e6
[[nozzles]]
fluid = "diesel"
center = {center}
radius = {radius}
velocity = {v}
profile = {profile}
rho = {rho}
p = 5.0e6
[time]
t_end = 1.0
"#,
        lo = vec(0.0),
        hi = vec(0.08e-3),
        table = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("configs/eos/diesel_100C.csv")
            .display()
    );
    let l = load_str(&text, Path::new("nozzle.toml"), &[]).unwrap();
    let mut sim = Simulation::new(&l).unwrap();
    let t = layers * dx / v;
    while sim.t < t {
        sim.advance(t).unwrap();
    }
    let (mean_r2, area) = if dim == 2 {
        (1.0 / 3.0, radius)
    } else {
        (0.5, std::f64::consts::PI * radius * radius / 4.0)
    };
    let mean = match l.scene.nozzles[0].profile {
        jetsph::config::Profile::Flat => v,
        jetsph::config::Profile::Parabolic { edge_ratio } => {
            v * (1.0 - (1.0 - edge_ratio) * mean_r2)
        }
    };
    (
        sim.injected_mass,
        rho * mean * area * t,
        sim.conservation_errors().0,
    )
}

/// The flat profile injects ρ v A t (the buffer's cells cover the opening's area and t is a
/// whole number of layers at v): in 2-D exactly, to the round-off of adding 640 particle masses
/// one by one (measured +1.7e-14, bound ±2.5e-14); in 3-D likewise, the set-up taking the
/// quarter disc's area in closed form (`disc_moments_in_box` in src/sim.rs), to the round-off
/// of adding its ~480 particle masses (measured −9.5e-15, bound ±1.5e-14).
/// A parabolic profile's buffer carries ρ ∫ v dA too, but each streamline at distance r
/// releases whole particles, those that crossed the wall: v(r) t / Δx rounded to the nearest
/// integer (the buffer's slots sit at half spacings), an error of up to ½ particle per
/// streamline of ~33 (2-D) or ~18 (3-D) layers, which averages over the 16 (2-D) or 20 (3-D)
/// streamlines of the opening to a deterministic +0.31 % (2-D) and −0.56 % (3-D): signed
/// bounds, 1.5 × the measured. The mass counting the injection is conserved to the round-off
/// of summing ~1,700 masses whose total is 20 × the initial mass it is relative to (measured
/// ≤ 3.7e-13, bound 5.5e-13).
#[test]
fn injected_mass_matches_the_flux() {
    // (dimension, profile, signed relative error: lower and upper bound)
    for (dim, profile, lo, hi) in [
        (2, "{ kind = \"flat\" }", -2.5e-14, 2.5e-14),
        (2, "{ kind = \"parabolic\", edge_ratio = 0.5 }", 0.0, 4.7e-3),
        (3, "{ kind = \"flat\" }", -1.5e-14, 1.5e-14),
        (
            3,
            "{ kind = \"parabolic\", edge_ratio = 0.5 }",
            -8.3e-3,
            0.0,
        ),
    ] {
        let (got, want, dm) = injected(dim, profile);
        let err = got / want - 1.0;
        println!(
            "{dim}-D nozzle {profile}: injected {got:.6e}, ρ v̄ A t = {want:.6e} (kg/m in 2-D, \
             kg in 3-D), error {err:+.3e} (bounds {lo:+.2e} .. {hi:+.2e}), mass error {dm:.2e} \
             (bound 5.5e-13)"
        );
        assert!(
            lo < err && err < hi,
            "{dim}-D {profile}: injected {got} vs {want}: {err:+e}"
        );
        assert!(
            dm < 5.5e-13,
            "{dim}-D {profile}: mass not conserved counting injection: {dm:e}"
        );
    }
}
