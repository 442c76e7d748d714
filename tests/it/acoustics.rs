//! An acoustic pulse in the paper's Table 1 air (22.4 kg/m³, 50 bar, γ = 5/3: 610 m/s) travels
//! at the sound speed, and a tabulated isentrope of that air reproduces the ideal-gas run.

use jetsph::config::{load_str, LoadedScene};
use jetsph::particles::Field;
use jetsph::sim::Simulation;
use std::path::Path;

const RHO0: f64 = 22.4;
const P0: f64 = 5.0e6;
const GAMMA: f64 = 5.0 / 3.0;

fn tube(eos: &str) -> LoadedScene {
    let text = format!(
        r#"
[scene]
name = "pulse"
dimension = 1
[domain]
min = [0.0]
max = [1.0e-3]
boundary = ["periodic"]
[kernel]
kind = "wendland_c4"
neighbours = 8.0
[hydro]
density = "summation"
calibrate_masses = true
[[fluids]]
name = "air"
eos = {eos}
[[regions]]
fluid = "air"
min = [0.0]
max = [1.0e-3]
particles = [2000]
rho = {RHO0}
p = {P0}
perturbation = {{ kind = "pulse", amplitude = 1.0, center = [0.3e-3], width = 20.0e-6 }}
[time]
t_end = 1.0
integrator = "rk4"
cfl = 0.3
"#
    );
    load_str(&text, Path::new("pulse.toml"), &[]).expect("valid pulse scene")
}

/// Position of the right-moving pulse: the velocity maximum right of the start, refined by a
/// parabola through the three largest samples.
fn peak(sim: &Simulation) -> f64 {
    let x = sim.store.get(Field::X);
    let v = sim.store.get(Field::Vx);
    let mut idx: Vec<usize> = (0..x.len()).filter(|&i| x[i] > 0.3e-3).collect();
    idx.sort_by(|&a, &b| x[a].total_cmp(&x[b]));
    let k = (1..idx.len() - 1)
        .max_by(|&a, &b| v[idx[a]].total_cmp(&v[idx[b]]))
        .unwrap();
    let (x0, x1, x2) = (x[idx[k - 1]], x[idx[k]], x[idx[k + 1]]);
    let (y0, y1, y2) = (v[idx[k - 1]], v[idx[k]], v[idx[k + 1]]);
    let denom = (x0 - x1) * (x0 - x2) * (x1 - x2);
    let a = (x2 * (y1 - y0) + x1 * (y0 - y2) + x0 * (y2 - y1)) / denom;
    let b = (x2 * x2 * (y0 - y1) + x1 * x1 * (y2 - y0) + x0 * x0 * (y1 - y2)) / denom;
    -b / (2.0 * a)
}

fn run_to(sim: &mut Simulation, t: f64) {
    while sim.t < t {
        sim.advance(t).unwrap();
    }
}

/// The air's sound speed, from the EOS object the simulation uses at the tube's undisturbed
/// state, is the paper's Table 1 610 m/s to its last digit (|c − 610| < 0.5 m/s; √(γp/ρ) =
/// 609.94). The right-moving half of the pulse travels at that c plus a signed error of at most
/// 1.5 × the measured +0.77 % (bound 0 .. +1.15 %): ~0.1 % is the finite amplitude (a simple
/// wave's crest moves at c + (γ+1)/2 u, u = ½ m/s: +0.11 %; measured +0.68 % at amplitude 0.1),
/// the rest is the discrete pressure gradient's effective sound speed with 8 neighbours (H = 4 Δx),
/// which a finer lattice at the same neighbour number does not remove (+0.83 % with 4000
/// particles) and 12 neighbours does (+0.08 %).
#[test]
fn pulse_travels_at_610_m_per_s() {
    let l = tube(&format!("{{ kind = \"ideal_gas\", gamma = {GAMMA} }}"));
    let mut sim = Simulation::new(&l).unwrap();
    let air = &l.materials[0];
    let u0 = sim.store.get(Field::U)[0];
    let c = air.p_cs(l.scene.regions[0].rho, u0).1;
    let (t1, t2) = (1.0e-7, 5.0e-7);
    run_to(&mut sim, t1);
    let x1 = peak(&sim);
    run_to(&mut sim, t2);
    let x2 = peak(&sim);
    let speed = (x2 - x1) / (t2 - t1);
    let err = speed / c - 1.0;
    println!(
        "EOS sound speed {c:.3} m/s (paper: 610, bound ±0.5), pulse speed {speed:.2} m/s, \
         error {:+.3} % (bound 0 .. +1.15 %)",
        100.0 * err
    );
    assert!((c - 610.0).abs() < 0.5, "Table 1 air sound speed {c}");
    assert!(
        0.0 < err && err < 0.0115,
        "pulse speed {speed} m/s against c = {c} m/s: {:+.3} %",
        100.0 * err
    );
}

/// The same pulse with the air's isentrope p = K ρ^γ as a table (401 nodes, PCHIP) reproduces
/// the ideal-gas run: max |Δv| 2.07e-7 m/s (0.2 ppm of the pulse) and max |Δρ|/ρ 3.41e-10
/// measured, bounds 1.5 × that. The difference is not the table's interpolation error (the
/// same with 101 or 1601 nodes): it is the ideal-gas run leaving the isentrope, because the
/// energy equation's symmetric form (Σ V_j (p_i + p_j)/2ρ_i, for exact energy conservation)
/// is not (p_i/ρ_i²) dρ_i/dt; second order in the amplitude (measured: ÷4 at half of it).
#[test]
fn tabulated_isentrope_reproduces_the_ideal_gas_run() {
    let dir = std::env::temp_dir().join(format!("jetsph-acoustic-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("air_isentrope.csv");
    let k = P0 / RHO0.powf(GAMMA);
    let mut text = String::from(
        "# air isentrope p = K rho^gamma, gamma = 5/3, through 22.4 kg/m^3 at 50 bar\nrho,p,cs\n",
    );
    for i in 0..=400 {
        let rho = 21.9 + 1.0 * i as f64 / 400.0;
        let p = k * rho.powf(GAMMA);
        text.push_str(&format!(
            "{rho:.17e},{p:.17e},{:.17e}\n",
            (GAMMA * p / rho).sqrt()
        ));
    }
    std::fs::write(&file, text).unwrap();
    let mut ideal = Simulation::new(&tube(&format!(
        "{{ kind = \"ideal_gas\", gamma = {GAMMA} }}"
    )))
    .unwrap();
    let mut table = Simulation::new(&tube(&format!(
        "{{ kind = \"tabulated\", file = \"{}\" }}",
        file.display()
    )))
    .unwrap();
    let t = 3.0e-7;
    run_to(&mut ideal, t);
    run_to(&mut table, t);
    let sort = |s: &Simulation, f: Field| -> Vec<f64> {
        let ids = s.store.ids();
        let mut v: Vec<(u64, f64)> = ids
            .iter()
            .copied()
            .zip(s.store.get(f).iter().copied())
            .collect();
        v.sort_by_key(|a| a.0);
        v.into_iter().map(|a| a.1).collect()
    };
    let (vi, vt) = (sort(&ideal, Field::Vx), sort(&table, Field::Vx));
    let (ri, rt) = (sort(&ideal, Field::Rho), sort(&table, Field::Rho));
    let dv = vi
        .iter()
        .zip(&vt)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    let dr = ri
        .iter()
        .zip(&rt)
        .map(|(a, b)| ((a - b) / a).abs())
        .fold(0.0, f64::max);
    println!("tabulated vs ideal gas after {t:e} s: max |Δv| = {dv:.3e} m/s (pulse 1 m/s), max |Δρ|/ρ = {dr:.3e} (bounds 3.1e-7 m/s, 5.1e-10)");
    assert!(dv < 3.1e-7, "velocity differs by {dv:e} m/s");
    assert!(dr < 5.1e-10, "density differs by {dr:e}");
    let _ = std::fs::remove_dir_all(&dir);
}
