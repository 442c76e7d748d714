//! Exact Riemann solver for the 1-D Euler equations with a stiffened-gas EOS on each side,
//! p = (γ_K − 1) ρ e − γ_K p∞_K (K = L, R: two materials meeting at the contact).
//!
//! A stiffened gas is an ideal gas in the shifted pressure p̄ = p + p∞ (Harlow & Amsden 1971;
//! Menikoff & Plohr, Rev. Mod. Phys. 61, 1989): its sound speed is a² = γ p̄/ρ, its Hugoniot and
//! isentropes are those of the ideal gas in p̄. Toro's construction (*Riemann Solvers and
//! Numerical Methods for Fluid Dynamics*, ch. 4) carries over side by side (Ivings, Causon &
//! Toro, Int. J. Numer. Meth. Fluids 28, 1998), with the pressure functions
//!
//! ```text
//! shock (p > p_K):  f_K = (p − p_K) sqrt(A_K / (p + p∞_K + B_K)),
//!                   A_K = 2 / ((γ_K + 1) ρ_K),  B_K = (γ_K − 1)/(γ_K + 1) (p_K + p∞_K)
//! rarefaction:      f_K = 2 a_K/(γ_K − 1) [((p + p∞_K)/(p_K + p∞_K))^((γ_K − 1)/(2γ_K)) − 1]
//! ```
//!
//! and p* the root of f_L(p) + f_R(p) + u_R − u_L = 0 with p + p∞_K > 0 on both sides (found by
//! Newton's method kept inside a bracket). The star densities, wave speeds and the fan follow
//! Toro §4.4–4.5 with p → p̄ per side. With p∞ = 0 and one γ this is [`super::riemann`].

/// One side of the problem: primitive state and its material.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StiffState {
    /// Density.
    pub rho: f64,
    /// Velocity.
    pub u: f64,
    /// Pressure.
    pub p: f64,
    /// Ratio of specific heats γ (> 1).
    pub gamma: f64,
    /// Stiffening pressure p∞ (0 for an ideal gas).
    pub p_inf: f64,
}

impl StiffState {
    fn pbar(&self) -> f64 {
        self.p + self.p_inf
    }
    /// Sound speed a = sqrt(γ (p + p∞)/ρ).
    pub fn sound_speed(&self) -> f64 {
        (self.gamma * self.pbar() / self.rho).sqrt()
    }
    /// Specific internal energy e = (p + γ p∞)/((γ − 1) ρ).
    pub fn energy(&self) -> f64 {
        (self.p + self.gamma * self.p_inf) / ((self.gamma - 1.0) * self.rho)
    }
}

/// A sampled point of the solution: density, velocity, pressure, and whether it lies left of the
/// contact (in the left material).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StiffSample {
    /// Density.
    pub rho: f64,
    /// Velocity.
    pub u: f64,
    /// Pressure.
    pub p: f64,
    /// True in the left material (x/t < u*).
    pub left_material: bool,
}

/// The solved two-material stiffened-gas Riemann problem.
#[derive(Clone, Debug)]
pub struct StiffRiemann {
    left: StiffState,
    right: StiffState,
    p_star: f64,
    u_star: f64,
    rho_star_left: f64,
    rho_star_right: f64,
}

/// f_K(p) and f_K'(p) (Toro eqs. 4.6–4.7 in p̄ = p + p∞_K).
fn f_k(p: f64, w: &StiffState) -> (f64, f64) {
    let g = w.gamma;
    let (pb, pbk) = (p + w.p_inf, w.pbar());
    if p > w.p {
        let a = 2.0 / ((g + 1.0) * w.rho);
        let b = (g - 1.0) / (g + 1.0) * pbk;
        let q = (a / (pb + b)).sqrt();
        ((p - w.p) * q, q * (1.0 - 0.5 * (p - w.p) / (b + pb)))
    } else {
        let ak = w.sound_speed();
        let r = pb / pbk;
        (
            2.0 * ak / (g - 1.0) * ((g - 1.0) / (2.0 * g) * r.ln()).exp_m1(),
            r.powf(-(g + 1.0) / (2.0 * g)) / (w.rho * ak),
        )
    }
}

/// Density behind the wave of side K at star pressure p (shock: Toro 4.50/4.57, rarefaction:
/// 4.53/4.60, in p̄).
fn rho_star(p: f64, w: &StiffState) -> f64 {
    let g = w.gamma;
    let r = (p + w.p_inf) / w.pbar();
    if p > w.p {
        let q = (g - 1.0) / (g + 1.0);
        w.rho * (r + q) / (q * r + 1.0)
    } else {
        w.rho * r.powf(1.0 / g)
    }
}

impl StiffRiemann {
    /// Solve the problem. Err with a reason for non-physical input (ρ ≤ 0, γ ≤ 1, p + p∞ ≤ 0)
    /// or when the data generate a vacuum / cavitation (no p* with p + p∞ > 0 on both sides).
    pub fn new(left: StiffState, right: StiffState) -> Result<Self, String> {
        for (name, w) in [("left", &left), ("right", &right)] {
            if !(w.rho > 0.0 && w.gamma > 1.0 && w.pbar() > 0.0 && w.u.is_finite()) {
                return Err(format!(
                    "{name} state needs rho > 0, gamma > 1, p + p_inf > 0: {w:?}"
                ));
            }
        }
        let du = right.u - left.u;
        let f = |p: f64| {
            let (fl, dl) = f_k(p, &left);
            let (fr, dr) = f_k(p, &right);
            (fl + fr + du, dl + dr)
        };
        // bracket: f is increasing in p; below, p̄ → 0 on the stiffer side
        let p_min = (-left.p_inf).max(-right.p_inf);
        let scale = left.pbar().max(right.pbar());
        let mut lo = p_min + 1e-14 * scale;
        if f(lo).0 >= 0.0 {
            return Err("the data generate a vacuum (cavitation): no positive p + p_inf".into());
        }
        let mut hi = left.p.max(right.p).max(lo + scale);
        while f(hi).0 < 0.0 {
            hi = p_min + 2.0 * (hi - p_min);
            if !hi.is_finite() {
                return Err("no star pressure found".into());
            }
        }
        // Newton inside the bracket (bisection when a step leaves it)
        let mut p = 0.5 * (lo + hi);
        for _ in 0..200 {
            let (fp, dp) = f(p);
            if fp == 0.0 {
                break;
            }
            if fp < 0.0 {
                lo = p;
            } else {
                hi = p;
            }
            let mut next = p - fp / dp;
            if !(next > lo && next < hi) {
                next = 0.5 * (lo + hi);
            }
            let done = (next - p).abs() <= 1e-15 * (next - p_min).abs().max(1e-300);
            p = next;
            if done || hi - lo <= 4.0 * f64::EPSILON * (hi - p_min).abs() {
                break;
            }
        }
        let (fl, _) = f_k(p, &left);
        let (fr, _) = f_k(p, &right);
        let u_star = 0.5 * (left.u + right.u) + 0.5 * (fr - fl);
        Ok(StiffRiemann {
            left,
            right,
            p_star: p,
            u_star,
            rho_star_left: rho_star(p, &left),
            rho_star_right: rho_star(p, &right),
        })
    }

    /// Star-region pressure p*.
    pub fn p_star(&self) -> f64 {
        self.p_star
    }
    /// Star-region (contact) velocity u*.
    pub fn u_star(&self) -> f64 {
        self.u_star
    }
    /// Density left of the contact.
    pub fn rho_star_left(&self) -> f64 {
        self.rho_star_left
    }
    /// Density right of the contact.
    pub fn rho_star_right(&self) -> f64 {
        self.rho_star_right
    }
    /// Speed of the left wave if it is a shock (Toro 4.52 in p̄), None for a rarefaction.
    pub fn left_shock_speed(&self) -> Option<f64> {
        shock_speed(&self.left, self.p_star, -1.0)
    }
    /// Speed of the right wave if it is a shock, None for a rarefaction.
    pub fn right_shock_speed(&self) -> Option<f64> {
        shock_speed(&self.right, self.p_star, 1.0)
    }

    /// The solution at ξ = x/t (Toro §4.5 sampling, per side in p̄).
    pub fn sample(&self, xi: f64) -> StiffSample {
        if xi <= self.u_star {
            let (rho, u, p) =
                sample_side(&self.left, self.p_star, self.u_star, self.rho_star_left, xi);
            StiffSample {
                rho,
                u,
                p,
                left_material: true,
            }
        } else {
            // mirror: the right problem is the left one with x → −x, u → −u
            let mut w = self.right;
            w.u = -w.u;
            let (rho, u, p) = sample_side(&w, self.p_star, -self.u_star, self.rho_star_right, -xi);
            StiffSample {
                rho,
                u: -u,
                p,
                left_material: false,
            }
        }
    }

    /// The solution at position x and time t for a discontinuity initially at x0.
    pub fn at(&self, x: f64, t: f64, x0: f64) -> StiffSample {
        if t <= 0.0 {
            return self.sample(if x < x0 {
                f64::NEG_INFINITY
            } else {
                f64::INFINITY
            });
        }
        self.sample((x - x0) / t)
    }
}

/// Shock speed of side K (sign −1 left, +1 right) at star pressure p, None for a rarefaction.
fn shock_speed(w: &StiffState, p: f64, sign: f64) -> Option<f64> {
    if p <= w.p {
        return None;
    }
    let g = w.gamma;
    let r = (p + w.p_inf) / w.pbar();
    Some(w.u + sign * w.sound_speed() * ((g + 1.0) / (2.0 * g) * r + (g - 1.0) / (2.0 * g)).sqrt())
}

/// Sample the left side (ξ ≤ u*): (ρ, u, p).
fn sample_side(
    w: &StiffState,
    p_star: f64,
    u_star: f64,
    rho_star: f64,
    xi: f64,
) -> (f64, f64, f64) {
    let g = w.gamma;
    let a = w.sound_speed();
    if p_star > w.p {
        let s = shock_speed(w, p_star, -1.0).unwrap_or(f64::NEG_INFINITY);
        if xi <= s {
            (w.rho, w.u, w.p)
        } else {
            (rho_star, u_star, p_star)
        }
    } else {
        let head = w.u - a;
        let a_star = a * ((p_star + w.p_inf) / w.pbar()).powf((g - 1.0) / (2.0 * g));
        let tail = u_star - a_star;
        if xi <= head {
            (w.rho, w.u, w.p)
        } else if xi >= tail {
            (rho_star, u_star, p_star)
        } else {
            let c = 2.0 / (g + 1.0) + (g - 1.0) / ((g + 1.0) * a) * (w.u - xi);
            let rho = w.rho * c.powf(2.0 / (g - 1.0));
            let u = 2.0 / (g + 1.0) * (a + 0.5 * (g - 1.0) * w.u + xi);
            let p = w.pbar() * c.powf(2.0 * g / (g - 1.0)) - w.p_inf;
            (rho, u, p)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::riemann::{ExactRiemann, Primitive};
    use super::*;

    fn st(rho: f64, u: f64, p: f64, gamma: f64, p_inf: f64) -> StiffState {
        StiffState {
            rho,
            u,
            p,
            gamma,
            p_inf,
        }
    }

    /// Toro's tests 1–5 (Table 4.1, γ = 1.4) with p∞ = 0: the star state and the sampled
    /// profile at 401 points agree with the ideal-gas solver to 1e-14 relative (measured ≤ 2.3e-16;
    /// the ideal-gas solver stops its Newton iteration at |Δp| < 1e-14 p).
    #[test]
    fn reduces_to_the_ideal_gas_solver_on_toros_tests() {
        let tests = [
            ([1.0, 0.0, 1.0], [0.125, 0.0, 0.1], 0.25),
            ([1.0, -2.0, 0.4], [1.0, 2.0, 0.4], 0.15),
            ([1.0, 0.0, 1000.0], [1.0, 0.0, 0.01], 0.012),
            ([1.0, 0.0, 0.01], [1.0, 0.0, 100.0], 0.035),
            (
                [5.99924, 19.5975, 460.894],
                [5.99242, -6.19633, 46.0950],
                0.035,
            ),
        ];
        for (k, (l, r, t)) in tests.iter().enumerate() {
            let ideal = ExactRiemann::new(
                Primitive {
                    rho: l[0],
                    u: l[1],
                    p: l[2],
                },
                Primitive {
                    rho: r[0],
                    u: r[1],
                    p: r[2],
                },
                1.4,
            )
            .unwrap();
            let s = StiffRiemann::new(
                st(l[0], l[1], l[2], 1.4, 0.0),
                st(r[0], r[1], r[2], 1.4, 0.0),
            )
            .unwrap();
            let worst = std::cell::Cell::new(0.0_f64);
            let close = |a: f64, b: f64, what: &str| {
                let e = (a - b).abs() / (1.0 + b.abs());
                worst.set(worst.get().max(e));
                assert!(e <= 1e-14, "test {}: {what} {a} vs ideal {b}", k + 1);
            };
            close(s.p_star(), ideal.p_star(), "p*");
            close(s.u_star(), ideal.u_star(), "u*");
            close(s.rho_star_left(), ideal.rho_star_left(), "rho*L");
            close(s.rho_star_right(), ideal.rho_star_right(), "rho*R");
            for i in 0..=400 {
                let x = -0.5 + i as f64 / 400.0;
                let a = s.at(x, *t, 0.0);
                let b = ideal.at(x, *t, 0.0);
                // away from the discontinuities (where the two may sit on either side)
                let a2 = s.at(x + 1e-9, *t, 0.0);
                if (a.rho - a2.rho).abs() > 1e-6 * a.rho {
                    continue;
                }
                close(a.rho, b.rho, &format!("rho at x = {x}"));
                close(a.u, b.u, &format!("u at x = {x}"));
                close(a.p, b.p, &format!("p at x = {x}"));
            }
            println!(
                "Toro test {} with p_inf = 0: max |stiff − ideal|/(1 + |ideal|) {:.1e}",
                k + 1,
                worst.get()
            );
        }
    }

    /// Mass, momentum and energy fluxes balance across a shock moving at speed s:
    /// [ρ(u − s)] = 0, [ρ u (u − s) + p] = 0, [ρ E (u − s) + p u] = 0 with E = e + u²/2, to
    /// round-off: 1e-14 of each flux's scale (measured ≤ 2.4e-15).
    fn rankine_hugoniot(a: &StiffState, b_rho: f64, b_u: f64, b_p: f64, s: f64) {
        let b = StiffState {
            rho: b_rho,
            u: b_u,
            p: b_p,
            ..*a
        };
        let flux = |w: &StiffState| {
            let m = w.rho * (w.u - s);
            let en = w.energy() + 0.5 * w.u * w.u;
            [m, m * w.u + w.p, m * en + w.p * w.u]
        };
        let (fa, fb) = (flux(a), flux(&b));
        let scale = [
            a.rho * (a.u - s).abs(),
            a.rho * (a.u - s).powi(2) + a.pbar(),
            (a.rho * (a.energy() + 0.5 * a.u * a.u) * (a.u - s)).abs() + (a.pbar() * a.u).abs(),
        ];
        for i in 0..3 {
            println!(
                "Rankine-Hugoniot flux {i}: |jump|/scale {:.1e}",
                (fa[i] - fb[i]).abs() / scale[i]
            );
            assert!(
                (fa[i] - fb[i]).abs() <= 1e-14 * scale[i],
                "flux {i}: {} vs {} (scale {})",
                fa[i],
                fb[i],
                scale[i]
            );
        }
    }

    /// Water (ρ = 1000, p = 1e9 Pa, γ = 4.4, p∞ = 6e8 Pa) against air (ρ = 50, p = 1e5 Pa,
    /// γ = 1.4), the water–air shock tube of Saurel & Abgrall (1999): a rarefaction into the
    /// water and a shock into the air. Checked: one p* and u* across the contact, the
    /// Rankine–Hugoniot conditions across the air shock, the water's isentrope and its
    /// Riemann invariant u + 2a/(γ − 1) across the fan.
    #[test]
    fn water_air_shock_tube_is_consistent() {
        let water = st(1000.0, 0.0, 1e9, 4.4, 6e8);
        let air = st(50.0, 0.0, 1e5, 1.4, 0.0);
        let s = StiffRiemann::new(water, air).unwrap();
        let (ps, us) = (s.p_star(), s.u_star());
        println!(
            "water-air: p* = {ps:.6e} Pa, u* = {us:.4} m/s, rho*L = {:.3}, rho*R = {:.3}",
            s.rho_star_left(),
            s.rho_star_right()
        );
        assert!(ps > air.p && ps < water.p, "p* = {ps}");
        assert!(us > 0.0, "u* = {us}");
        assert!(s.left_shock_speed().is_none());
        let sr = s.right_shock_speed().expect("a shock into the air");
        assert!(sr > us);
        // the contact: the same p and u on both sides, the densities of the two materials
        let (l, r) = (s.sample(us - 1e-9), s.sample(us + 1e-9));
        assert!(l.left_material && !r.left_material);
        assert!((l.p - r.p).abs() <= 1e-12 * ps && (l.u - r.u).abs() <= 1e-12 * us);
        assert!((l.rho - s.rho_star_left()).abs() < 1e-12 * l.rho);
        assert!((r.rho - s.rho_star_right()).abs() < 1e-12 * r.rho);
        // Rankine–Hugoniot across the air shock
        rankine_hugoniot(&air, s.rho_star_right(), us, ps, sr);
        // the water's fan: isentropic in p̄ and a constant left Riemann invariant
        let inv = |w: &StiffState| w.u + 2.0 * w.sound_speed() / (w.gamma - 1.0);
        let ent = |w: &StiffState| w.pbar() / w.rho.powf(w.gamma);
        let star_l = st(s.rho_star_left(), us, ps, 4.4, 6e8);
        let (mut d_inv, mut d_ent, mut d_char) = (0.0_f64, 0.0_f64, 0.0_f64);
        d_inv = d_inv.max((inv(&star_l) / inv(&water) - 1.0).abs());
        d_ent = d_ent.max((ent(&star_l) / ent(&water) - 1.0).abs());
        let (head, tail) = (-water.sound_speed(), us - star_l.sound_speed());
        assert!(head < tail && tail < us);
        for i in 1..10 {
            let xi = head + (tail - head) * i as f64 / 10.0;
            let m = s.sample(xi);
            let w = st(m.rho, m.u, m.p, 4.4, 6e8);
            d_inv = d_inv.max((inv(&w) / inv(&water) - 1.0).abs());
            d_ent = d_ent.max((ent(&w) / ent(&water) - 1.0).abs());
            // inside a fan the characteristic speed u − a equals ξ
            d_char = d_char.max((w.u - w.sound_speed() - xi).abs() / water.sound_speed());
        }
        println!("water fan: max rel change of u + 2a/(γ−1) {d_inv:.1e}, of p̄/ρ^γ {d_ent:.1e}, |u − a − ξ|/a_L {d_char:.1e}");
        // round-off of ρ^γ and the sound speed: measured ≤ 4.4e-16
        assert!(
            d_inv < 1e-14 && d_ent < 1e-14 && d_char < 1e-14,
            "{d_inv:e} {d_ent:e} {d_char:e}"
        );
    }

    /// A liquid shock (both sides stiffened, shock into the right) satisfies Rankine–Hugoniot
    /// in the stiffened-gas energy, and swapping sides mirrors the solution.
    #[test]
    fn stiffened_shocks_satisfy_rankine_hugoniot_and_mirror() {
        let l = st(1100.0, 0.0, 5e8, 4.4, 6e8);
        let r = st(1000.0, 0.0, 1e5, 6.1, 2e8);
        let s = StiffRiemann::new(l, r).unwrap();
        let sr = s.right_shock_speed().unwrap();
        rankine_hugoniot(&r, s.rho_star_right(), s.u_star(), s.p_star(), sr);
        let mirrored = StiffRiemann::new(
            st(1000.0, 0.0, 1e5, 6.1, 2e8),
            st(1100.0, 0.0, 5e8, 4.4, 6e8),
        )
        .unwrap();
        assert!((mirrored.p_star() / s.p_star() - 1.0).abs() < 1e-12);
        assert!((mirrored.u_star() + s.u_star()).abs() < 1e-9 * s.u_star().abs());
        for i in 0..50 {
            let x = -1.0 + i as f64 * 0.04 + 0.013;
            let (a, b) = (s.at(x, 2e-4, 0.0), mirrored.at(-x, 2e-4, 0.0));
            assert!(
                (a.rho - b.rho).abs() < 1e-9 * a.rho
                    && (a.p - b.p).abs() < 1e-6 * a.p.abs().max(1.0)
            );
        }
        // cavitation is reported, not returned as a solution
        assert!(StiffRiemann::new(
            st(1000.0, -1500.0, 1e5, 4.4, 6e8),
            st(1000.0, 1500.0, 1e5, 4.4, 6e8)
        )
        .is_err());
    }

    /// p* is the root of f_L(p) + f_R(p) + (u_R − u_L) = 0 (Toro Eq. (4.5) in p̄ per side):
    /// the residual is at round-off, |res| ≤ 2 ε (|f_L| + |f_R| + |Δu|) (measured ≤ 0.5 ε), and the contact
    /// velocity from the left, u_L − f_L(p*), and from the right, u_R + f_R(p*), agree to the
    /// same round-off. Checked on the water–air tube of Saurel & Abgrall (1999), the liquid
    /// shock of the next test and Toro's tests 1–5 with p∞ = 0.
    #[test]
    fn star_pressure_is_the_root_and_both_sides_agree_on_u_star() {
        let mut cases = vec![
            (
                "water-air",
                st(1000.0, 0.0, 1e9, 4.4, 6e8),
                st(50.0, 0.0, 1e5, 1.4, 0.0),
            ),
            (
                "liquid shock",
                st(1100.0, 0.0, 5e8, 4.4, 6e8),
                st(1000.0, 0.0, 1e5, 6.1, 2e8),
            ),
        ];
        let toro = [
            ([1.0, 0.0, 1.0], [0.125, 0.0, 0.1]),
            ([1.0, -2.0, 0.4], [1.0, 2.0, 0.4]),
            ([1.0, 0.0, 1000.0], [1.0, 0.0, 0.01]),
            ([1.0, 0.0, 0.01], [1.0, 0.0, 100.0]),
            ([5.99924, 19.5975, 460.894], [5.99242, -6.19633, 46.0950]),
        ];
        for (k, (l, r)) in toro.iter().enumerate() {
            let name = ["Toro 1", "Toro 2", "Toro 3", "Toro 4", "Toro 5"][k];
            cases.push((
                name,
                st(l[0], l[1], l[2], 1.4, 0.0),
                st(r[0], r[1], r[2], 1.4, 0.0),
            ));
        }
        for (name, l, r) in cases {
            let s = StiffRiemann::new(l, r).unwrap();
            let p = s.p_star();
            let ((fl, _), (fr, _)) = (f_k(p, &l), f_k(p, &r));
            let du = r.u - l.u;
            let scale = fl.abs() + fr.abs() + du.abs();
            let res = fl + fr + du;
            let (ul, ur) = (l.u - fl, r.u + fr);
            println!(
                "{name}: p* = {p:.6e}, residual {res:.2e} = {:.2} ε·scale, u*L − u*R = {:.2e} = {:.2} ε·scale (bounds 2)",
                res.abs() / (f64::EPSILON * scale),
                ul - ur,
                (ul - ur).abs() / (f64::EPSILON * scale)
            );
            assert!(
                res.abs() <= 2.0 * f64::EPSILON * scale,
                "{name}: residual {res:e}"
            );
            assert!(
                (ul - ur).abs() <= 2.0 * f64::EPSILON * scale,
                "{name}: {ul} vs {ur}"
            );
            assert!((s.u_star() - 0.5 * (ul + ur)).abs() <= 2.0 * f64::EPSILON * scale);
        }
    }
}
