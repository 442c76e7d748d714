//! Closed-form liquid equations of state: the stiffened gas and the Tait
//! equation.
//!
//! # Stiffened gas
//!
//! The stiffened-gas EOS (Harlow & Amsden, *Fluid Dynamics*, Los Alamos
//! report LA-4700, 1971; analysed by Menikoff & Plohr, *Rev. Mod. Phys.* 61,
//! 75–130, 1989) treats a liquid as an ideal gas that is already under the
//! constant pressure `p∞`:
//!
//! ```text
//! p   = (γ − 1) ρ u − γ p∞
//! c²  = γ (p + p∞) / ρ
//! ```
//!
//! where `u` is the specific internal energy (J/kg). With `p∞ = 0` it reduces
//! to the ideal gas, for example the air of the jet (γ = 5/3).
//!
//! # Tait equation
//!
//! The Tait / Murnaghan form used in weakly compressible SPH (Batchelor,
//! *An Introduction to Fluid Dynamics*, 1967; Monaghan, *J. Comput. Phys.*
//! 110, 399–406, 1994):
//!
//! ```text
//! p  = p0 + B ((ρ/ρ0)^γ − 1),   B = ρ0 c0² / γ
//! c² = dp/dρ = c0² (ρ/ρ0)^(γ − 1)
//! ```
//!
//! It is barotropic: the internal energy does not enter.

/// Pressure and sound speed of a stiffened gas.
///
/// p = (γ − 1) ρ u − γ p∞,  c² = γ (p + p∞)/ρ ;  [`stiffened_u_from_p`] is
/// the inverse in `u`.
///
/// Units are SI (`rho` kg/m³, `u` J/kg, `p_inf` and the returned pressure
/// Pa, the sound speed m/s). When `p + p∞ < 0` the state lies outside the
/// EOS's range of validity and the returned sound speed is NaN.
pub fn stiffened_p_cs(gamma: f64, p_inf: f64, rho: f64, u: f64) -> (f64, f64) {
    let p = (gamma - 1.0) * rho * u - gamma * p_inf;
    let cs = (gamma * (p + p_inf) / rho).sqrt();
    (p, cs)
}

/// Specific internal energy of a stiffened gas at density `rho` and pressure
/// `p`: u = (p + γ p∞) / ((γ − 1) ρ), the inverse of [`stiffened_p_cs`].
pub fn stiffened_u_from_p(gamma: f64, p_inf: f64, rho: f64, p: f64) -> f64 {
    (p + gamma * p_inf) / ((gamma - 1.0) * rho)
}

/// Pressure and sound speed from the Tait equation.
///
/// Tait: p = p0 + B((ρ/ρ0)^γ − 1) with B = ρ0 c0²/γ; c² = dp/dρ = c0² (ρ/ρ0)^(γ−1) (barotropic: u does not enter).
///
/// `rho0` is the reference density at which the pressure is `p0` and the
/// sound speed `c0`; `gamma` is the Tait exponent (7 for water in Monaghan's
/// weakly compressible SPH).
pub fn tait_p_cs(rho0: f64, c0: f64, gamma: f64, p0: f64, rho: f64) -> (f64, f64) {
    let b = rho0 * c0 * c0 / gamma;
    let ratio = rho / rho0;
    let p = p0 + b * (ratio.powf(gamma) - 1.0);
    let cs = c0 * ratio.powf(0.5 * (gamma - 1.0));
    (p, cs)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)
    }

    #[test]
    fn stiffened_round_trip_u_p() {
        let (mut wp, mut wc, mut wu) = (0.0_f64, 0.0_f64, 0.0_f64);
        for &(gamma, p_inf) in &[(4.4, 6.0e8), (5.0 / 3.0, 0.0), (1.4, 0.0), (6.1, 2.0e9)] {
            for &rho in &[1.0, 22.4, 772.5, 1000.0] {
                for &p in &[1.0e5, 5.0e6, 1.0e8] {
                    let u = stiffened_u_from_p(gamma, p_inf, rho, p);
                    let (p2, cs) = stiffened_p_cs(gamma, p_inf, rho, u);
                    // cancellation in (γ−1)ρu − γp∞ costs up to γp∞/p ulps
                    assert!(
                        rel(p2, p) < 3e-14,
                        "gamma {gamma} p_inf {p_inf}: {p2} vs {p}"
                    );
                    let c_expect = (gamma * (p + p_inf) / rho).sqrt();
                    assert!(rel(cs, c_expect) < 1e-15);
                    // and back again
                    let u2 = stiffened_u_from_p(gamma, p_inf, rho, p2);
                    assert!(rel(u2, u) < 1e-15);
                    wp = wp.max(rel(p2, p));
                    wc = wc.max(rel(cs, c_expect));
                    wu = wu.max(rel(u2, u));
                }
            }
        }
        println!(
            "stiffened round trip: max rel err p {wp:.1e}, c {wc:.1e}, u {wu:.1e} (bounds 3e-14, 1e-15, 1e-15)"
        );
    }

    #[test]
    fn stiffened_reduces_to_ideal_gas() {
        // Air of Table 1 of the paper: 22.4 kg/m³ at 50 bar, γ = 5/3.
        let gamma = 5.0 / 3.0;
        let u = stiffened_u_from_p(gamma, 0.0, 22.4, 5.0e6);
        assert!(rel(u, 5.0e6 / ((gamma - 1.0) * 22.4)) < 1e-14);
        let (_, cs) = stiffened_p_cs(gamma, 0.0, 22.4, u);
        // sqrt(5/3 · 5e6 / 22.4) = 609.9 m/s, the 610 m/s of Table 1.
        assert!((cs - 609.95).abs() < 0.1, "c = {cs}");
    }

    #[test]
    fn stiffened_c2_is_isentropic_dp_drho() {
        // At constant entropy du = (p/ρ²) dρ. March the isentrope a small
        // step either side (midpoint rule) and difference the pressure.
        let (gamma, p_inf) = (4.4, 6.0e8);
        let (rho, p) = (1000.0, 1.0e5);
        let u = stiffened_u_from_p(gamma, p_inf, rho, p);
        let (_, cs) = stiffened_p_cs(gamma, p_inf, rho, u);
        let h = 1e-3 * rho;
        let step = |sign: f64| {
            let n = 200;
            let dr = sign * h / n as f64;
            let (mut r, mut e) = (rho, u);
            for _ in 0..n {
                let (p0, _) = stiffened_p_cs(gamma, p_inf, r, e);
                let (rm, em) = (r + 0.5 * dr, e + 0.5 * dr * p0 / (r * r));
                let (pm, _) = stiffened_p_cs(gamma, p_inf, rm, em);
                e += dr * pm / (rm * rm);
                r += dr;
            }
            stiffened_p_cs(gamma, p_inf, r, e).0
        };
        let dp_drho = (step(1.0) - step(-1.0)) / (2.0 * h);
        // the central difference's truncation (γ−1)(γ−2)/6 (h/ρ)² = 1.36e-6 dominates
        println!(
            "stiffened (dp/drho)_s vs c^2: rel err {:.2e} (bound 2e-6)",
            rel(dp_drho, cs * cs)
        );
        assert!(rel(dp_drho, cs * cs) < 2e-6, "{dp_drho} vs {}", cs * cs);
    }

    /// Water as a stiffened gas, γ = 4.4, p∞ = 6·10⁸ Pa: the parameters of
    /// the water–air shock tube of Saurel & Abgrall, "A multiphase Godunov
    /// method for compressible multifluid and multiphase flows", J. Comput.
    /// Phys. 150 (1999) 425–467, used since in much of the diffuse-interface
    /// literature. At ρ = 1000 kg/m³ and p = 1 bar the formula gives
    /// c = sqrt(4.4 · (1e5 + 6e8) / 1000) = 1624.94 m/s.
    #[test]
    fn water_stiffened_gas_sound_speed() {
        let (gamma, p_inf, rho, p) = (4.4, 6.0e8, 1000.0, 1.0e5);
        let u = stiffened_u_from_p(gamma, p_inf, rho, p);
        let (p2, cs) = stiffened_p_cs(gamma, p_inf, rho, u);
        let by_hand = (4.4_f64 * 600.1e6 / 1000.0).sqrt();
        println!("water stiffened gas: c = {cs:.3} m/s (formula {by_hand:.3} m/s)");
        assert!(rel(p2, p) < 1e-9);
        assert!(rel(cs, by_hand) < 1e-12);
        assert!((cs - 1624.94).abs() < 0.005, "1624.94 to half a unit");
    }

    #[test]
    fn tait_reference_state() {
        let (rho0, c0, gamma, p0) = (1000.0, 50.0, 7.0, 1.0e5);
        let (p, cs) = tait_p_cs(rho0, c0, gamma, p0, rho0);
        assert_eq!(p, p0);
        assert_eq!(cs, c0);
    }

    #[test]
    fn tait_c2_is_finite_difference_dp_drho() {
        // Barotropic, so constant entropy means just along p(ρ). The central difference's
        // truncation (γ−1)(γ−2)/6 (h/ρ)² is 5e-10 for γ = 7 and 1.6e-9 for γ = 11.3.
        for &(rho0, c0, gamma, p0) in &[
            (1000.0, 1480.0, 7.0, 1.0e5),
            (1000.0, 40.0, 7.0, 0.0),
            (772.5, 1092.9, 11.3, 5.0e6),
        ] {
            for &x in &[0.95, 1.0, 1.01, 1.1] {
                let rho = x * rho0;
                let h = 1e-5 * rho;
                let (pp, _) = tait_p_cs(rho0, c0, gamma, p0, rho + h);
                let (pm, _) = tait_p_cs(rho0, c0, gamma, p0, rho - h);
                let (_, cs) = tait_p_cs(rho0, c0, gamma, p0, rho);
                let fd = (pp - pm) / (2.0 * h);
                println!(
                    "Tait rho {rho}: FD rel err {:.2e} (bound 2.5e-9)",
                    rel(fd, cs * cs)
                );
                assert!(rel(fd, cs * cs) < 2.5e-9, "rho {rho}: {fd} vs {}", cs * cs);
            }
        }
    }
}
