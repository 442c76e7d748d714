//! Exact Riemann solver for the 1-D Euler equations with an ideal-gas EOS.
//!
//! Source: E. F. Toro, *Riemann Solvers and Numerical Methods for Fluid
//! Dynamics*, chapter 4 ("The Riemann Problem for the Euler Equations"):
//! pressure functions `f_K` and their derivatives, Newton–Raphson iteration
//! for `p*` started from the adaptive PVRS / two-rarefaction / two-shock
//! guess, the pressure positivity (vacuum) condition, star-region densities
//! behind shocks and rarefactions, and the complete sampling procedure.
//! Written from the equations in the book.

/// Primitive state of a 1-D ideal gas.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Primitive {
    /// Density.
    pub rho: f64,
    /// Velocity.
    pub u: f64,
    /// Pressure.
    pub p: f64,
}

/// Solved exact Riemann problem: initial states plus the star-region solution.
#[derive(Clone, Debug)]
pub struct ExactRiemann {
    left: Primitive,
    right: Primitive,
    gamma: f64,
    a_left: f64,
    a_right: f64,
    p_star: f64,
    u_star: f64,
    rho_star_left: f64,
    rho_star_right: f64,
}

/// Newton stops when |Δp| < TOL·p (or the residual f(p) is at round-off level).
const TOL: f64 = 1e-14;
const MAX_ITER: usize = 100;
const P_FLOOR: f64 = 1e-200;

impl ExactRiemann {
    /// Solve the problem; Err(String) with a clear reason for vacuum generation
    /// (pressure positivity condition violated, Toro eq. 4.40), non-positive
    /// density/pressure, or gamma <= 1.
    pub fn new(left: Primitive, right: Primitive, gamma: f64) -> Result<Self, String> {
        if !gamma.is_finite() || gamma <= 1.0 {
            return Err(format!("gamma must be finite and > 1, got {gamma}"));
        }
        for (side, w) in [("left", left), ("right", right)] {
            if !(w.rho.is_finite() && w.u.is_finite() && w.p.is_finite()) {
                return Err(format!("{side} state is not finite: {w:?}"));
            }
            if w.rho <= 0.0 || w.p <= 0.0 {
                return Err(format!(
                    "{side} density and pressure must be positive: {w:?}"
                ));
            }
        }
        let a_left = (gamma * left.p / left.rho).sqrt();
        let a_right = (gamma * right.p / right.rho).sqrt();
        let du = right.u - left.u;
        // Pressure positivity condition, Toro eq. 4.40.
        let du_crit = 2.0 * (a_left + a_right) / (gamma - 1.0);
        if du_crit <= du {
            return Err(format!(
                "vacuum generated: pressure positivity condition (Toro eq. 4.40) violated, \
                 2(aL+aR)/(gamma-1) = {du_crit} <= uR-uL = {du}"
            ));
        }
        let f = |p: f64| {
            let (fl, dfl) = f_k(p, &left, a_left, gamma);
            let (fr, dfr) = f_k(p, &right, a_right, gamma);
            (fl, fr, dfl + dfr)
        };
        let mut p = initial_guess(&left, &right, a_left, a_right, gamma);
        for iter in 1..=MAX_ITER {
            let (fl, fr, df) = f(p);
            let res = fl + fr + du;
            // Residual at round-off level: p cannot be resolved any further in f64.
            if res.abs() <= 4.0 * f64::EPSILON * (fl.abs() + fr.abs() + du.abs()) {
                break;
            }
            let p_new = (p - res / df).max(P_FLOOR);
            let change = (p_new - p).abs();
            p = p_new;
            if change < TOL * p {
                break;
            }
            if iter == MAX_ITER || !p.is_finite() {
                return Err(format!(
                    "Newton iteration for p* failed to converge (p = {p})"
                ));
            }
        }
        let (fl, fr, _) = f(p);
        let star_density = |w: &Primitive| {
            let (r, g6) = (p / w.p, (gamma - 1.0) / (gamma + 1.0));
            if r > 1.0 {
                w.rho * (r + g6) / (g6 * r + 1.0) // shock (Rankine–Hugoniot)
            } else {
                w.rho * r.powf(1.0 / gamma) // rarefaction (isentropic)
            }
        };
        Ok(ExactRiemann {
            left,
            right,
            gamma,
            a_left,
            a_right,
            p_star: p,
            u_star: 0.5 * (left.u + right.u) + 0.5 * (fr - fl),
            rho_star_left: star_density(&left),
            rho_star_right: star_density(&right),
        })
    }

    /// Pressure in the star region.
    pub fn p_star(&self) -> f64 {
        self.p_star
    }

    /// Velocity in the star region (contact discontinuity speed).
    pub fn u_star(&self) -> f64 {
        self.u_star
    }

    /// Density in the star region left of the contact.
    pub fn rho_star_left(&self) -> f64 {
        self.rho_star_left
    }

    /// Density in the star region right of the contact.
    pub fn rho_star_right(&self) -> f64 {
        self.rho_star_right
    }

    /// State at similarity coordinate xi = (x - x0) / t.
    pub fn sample(&self, xi: f64) -> Primitive {
        if xi <= self.u_star {
            self.sample_left(self.left, self.a_left, self.rho_star_left, self.u_star, xi)
        } else {
            // Right waves are the mirror image (x -> -x, u -> -u) of left waves.
            let w = Primitive {
                u: -self.right.u,
                ..self.right
            };
            let m = self.sample_left(w, self.a_right, self.rho_star_right, -self.u_star, -xi);
            Primitive { u: -m.u, ..m }
        }
    }

    /// Sample left of the contact.
    fn sample_left(&self, w: Primitive, a: f64, rho_star: f64, us: f64, xi: f64) -> Primitive {
        let (g, ps) = (self.gamma, self.p_star);
        let z = (g - 1.0) / (2.0 * g);
        let star = Primitive {
            rho: rho_star,
            u: us,
            p: ps,
        };
        if ps > w.p {
            // Shock with speed S_L = u_L - a_L sqrt((g+1)/(2g) p*/p_L + (g-1)/(2g)).
            let s_l = w.u - a * ((g + 1.0) / (2.0 * g) * ps / w.p + z).sqrt();
            return if xi <= s_l { w } else { star };
        }
        // Rarefaction: head u_L - a_L, tail u* - a*_L.
        if xi <= w.u - a {
            w
        } else if xi > us - a * (ps / w.p).powf(z) {
            star
        } else {
            let c = 2.0 / (g + 1.0) + (g - 1.0) / ((g + 1.0) * a) * (w.u - xi);
            Primitive {
                rho: w.rho * c.powf(2.0 / (g - 1.0)),
                u: 2.0 / (g + 1.0) * (a + 0.5 * (g - 1.0) * w.u + xi),
                p: w.p * c.powf(2.0 * g / (g - 1.0)),
            }
        }
    }

    /// Convenience: state at position x at time t > 0 for a diaphragm at x0.
    /// For t <= 0 the initial (discontinuous) data is returned.
    pub fn at(&self, x: f64, t: f64, x0: f64) -> Primitive {
        if t <= 0.0 {
            return if x < x0 { self.left } else { self.right };
        }
        self.sample((x - x0) / t)
    }

    /// Density at each x (same t, x0) — used to compute L1 errors of SPH profiles.
    pub fn density_profile(&self, xs: &[f64], t: f64, x0: f64) -> Vec<f64> {
        xs.iter().map(|&x| self.at(x, t, x0).rho).collect()
    }
}

/// Pressure function f_K(p) and its derivative, for a shock (p > p_K) or a rarefaction.
fn f_k(p: f64, w: &Primitive, a: f64, g: f64) -> (f64, f64) {
    if p > w.p {
        let ak = 2.0 / ((g + 1.0) * w.rho);
        let bk = (g - 1.0) / (g + 1.0) * w.p;
        let q = (ak / (p + bk)).sqrt();
        ((p - w.p) * q, q * (1.0 - 0.5 * (p - w.p) / (bk + p)))
    } else {
        let r = p / w.p;
        (
            2.0 * a / (g - 1.0) * ((g - 1.0) / (2.0 * g) * r.ln()).exp_m1(),
            r.powf(-(g + 1.0) / (2.0 * g)) / (w.rho * a),
        )
    }
}

/// Adaptive initial guess: PVRS, two-rarefaction or two-shock.
fn initial_guess(l: &Primitive, r: &Primitive, al: f64, ar: f64, g: f64) -> f64 {
    let du = r.u - l.u;
    let p_pv = (0.5 * (l.p + r.p) - 0.125 * du * (l.rho + r.rho) * (al + ar)).max(P_FLOOR);
    let (p_min, p_max) = (l.p.min(r.p), l.p.max(r.p));
    let guess = if p_max / p_min <= 2.0 && p_min <= p_pv && p_pv <= p_max {
        p_pv // PVRS
    } else if p_pv < p_min {
        // Two-rarefaction approximation.
        let z = (g - 1.0) / (2.0 * g);
        let num = al + ar - 0.5 * (g - 1.0) * du;
        (num / (al / l.p.powf(z) + ar / r.p.powf(z))).powf(1.0 / z)
    } else {
        // Two-shock approximation.
        let gk = |w: &Primitive| {
            (2.0 / ((g + 1.0) * w.rho) / (p_pv + (g - 1.0) / (g + 1.0) * w.p)).sqrt()
        };
        let (gl, gr) = (gk(l), gk(r));
        (gl * l.p + gr * r.p - du) / (gl + gr)
    };
    guess.max(P_FLOOR)
}

#[cfg(test)]
mod tests {
    use super::*;

    const G: f64 = 1.4;

    fn prim(rho: f64, u: f64, p: f64) -> Primitive {
        Primitive { rho, u, p }
    }

    /// Absolute-tolerance comparison against a published value.
    fn near(got: f64, published: f64, tol: f64, what: &str) {
        let e = (got - published).abs();
        assert!(
            e < tol,
            "{what}: got {got}, published {published}, err {e:e}"
        );
    }

    /// Relative-tolerance comparison against a published value.
    fn rel(got: f64, published: f64, tol: f64, what: &str) {
        near(got, published, tol * published.abs(), what);
    }

    fn sod() -> ExactRiemann {
        ExactRiemann::new(prim(1.0, 0.0, 1.0), prim(0.125, 0.0, 0.1), G).unwrap()
    }

    /// Half a unit in the last digit of a printed number: the tolerance of a comparison with a
    /// value published to those digits.
    fn half_unit(printed: &str) -> f64 {
        let decimals = printed.split('.').nth(1).map_or(0, str::len);
        0.5 * 10f64.powi(-(decimals as i32))
    }

    /// Check (p*, u*, rho*L, rho*R) against Toro's Table 4.2 (exact solutions of the tests of
    /// Table 4.1, γ = 1.4), each to half a unit in the last printed digit.
    fn check(test: u32, l: Primitive, r: Primitive, published: [&str; 4]) {
        let s = ExactRiemann::new(l, r, G).unwrap();
        let got = [
            s.p_star(),
            s.u_star(),
            s.rho_star_left(),
            s.rho_star_right(),
        ];
        for (i, name) in ["p*", "u*", "rho*L", "rho*R"].iter().enumerate() {
            let (value, tol) = (
                published[i].parse::<f64>().unwrap(),
                half_unit(published[i]),
            );
            println!(
                "Toro test {test} {name}: {:.8} vs published {} (|diff| {:.1e}, bound {tol:.0e})",
                got[i],
                published[i],
                (got[i] - value).abs()
            );
            near(got[i], value, tol, name);
        }
    }

    #[test]
    fn toro_test1_sod() {
        let published = ["0.30313", "0.92745", "0.42632", "0.26557"];
        check(1, prim(1.0, 0.0, 1.0), prim(0.125, 0.0, 0.1), published);
    }

    #[test]
    fn toro_test2_123() {
        let published = ["0.00189", "0.00000", "0.02185", "0.02185"];
        check(2, prim(1.0, -2.0, 0.4), prim(1.0, 2.0, 0.4), published);
    }

    #[test]
    fn toro_test3() {
        let (l, r) = (prim(1.0, 0.0, 1000.0), prim(1.0, 0.0, 0.01));
        check(3, l, r, ["460.894", "19.5975", "0.57506", "5.99924"]);
    }

    #[test]
    fn toro_test4() {
        let (l, r) = (prim(1.0, 0.0, 0.01), prim(1.0, 0.0, 100.0));
        check(4, l, r, ["46.0950", "-6.19633", "5.99242", "0.57511"]);
    }

    /// Test 5 is the collision of the shocks of tests 3 and 4; Table 4.1 prints its data as
    /// their star states rounded to six digits, but Table 4.2's solution is that of the
    /// unrounded states (with the rounded data p* = 1691.647, 4e-6 off the printed 1691.64, and
    /// u* = 8.68977). So the data are taken from the solver's own tests 3 and 4, themselves
    /// checked above to the printed digits.
    #[test]
    fn toro_test5() {
        let t3 = ExactRiemann::new(prim(1.0, 0.0, 1000.0), prim(1.0, 0.0, 0.01), G).unwrap();
        let t4 = ExactRiemann::new(prim(1.0, 0.0, 0.01), prim(1.0, 0.0, 100.0), G).unwrap();
        let l = prim(t3.rho_star_right(), t3.u_star(), t3.p_star());
        let r = prim(t4.rho_star_left(), t4.u_star(), t4.p_star());
        check(5, l, r, ["1691.64", "8.68975", "14.2823", "31.0426"]);
    }

    /// The data of Toro's tests 1–5 (Table 4.1).
    fn toro_tests() -> [(Primitive, Primitive); 5] {
        [
            (prim(1.0, 0.0, 1.0), prim(0.125, 0.0, 0.1)),
            (prim(1.0, -2.0, 0.4), prim(1.0, 2.0, 0.4)),
            (prim(1.0, 0.0, 1000.0), prim(1.0, 0.0, 0.01)),
            (prim(1.0, 0.0, 0.01), prim(1.0, 0.0, 100.0)),
            (
                prim(5.99924, 19.5975, 460.894),
                prim(5.99242, -6.19633, 46.0950),
            ),
        ]
    }

    /// p* is the root of Toro's Eq. (4.5), f_L(p*) + f_R(p*) + (u_R − u_L) = 0: the residual is
    /// at round-off, |res| ≤ 2 ε (|f_L| + |f_R| + |Δu|) (measured ≤ 0.5 ε) ; and the
    /// star velocity seen from the left, u_L − f_L(p*), and from the right, u_R + f_R(p*)
    /// (Toro Eqs. (4.8)–(4.9)), agree to the same round-off.
    #[test]
    fn star_pressure_is_the_root_and_both_sides_agree_on_u_star() {
        for (k, (l, r)) in toro_tests().into_iter().enumerate() {
            let s = ExactRiemann::new(l, r, G).unwrap();
            let p = s.p_star();
            let (fl, _) = f_k(p, &l, (G * l.p / l.rho).sqrt(), G);
            let (fr, _) = f_k(p, &r, (G * r.p / r.rho).sqrt(), G);
            let du = r.u - l.u;
            let scale = fl.abs() + fr.abs() + du.abs();
            let res = fl + fr + du;
            let (ul, ur) = (l.u - fl, r.u + fr);
            println!(
                "Toro test {}: residual {res:.2e} = {:.2} ε·scale, u*L − u*R = {:.2e} = {:.2} ε·scale (bounds 2)",
                k + 1,
                res.abs() / (f64::EPSILON * scale),
                ul - ur,
                (ul - ur).abs() / (f64::EPSILON * scale),
            );
            assert!(
                res.abs() <= 2.0 * f64::EPSILON * scale,
                "test {}: {res:e}",
                k + 1
            );
            assert!(
                (ul - ur).abs() <= 2.0 * f64::EPSILON * scale,
                "test {}",
                k + 1
            );
            assert!((s.u_star() - 0.5 * (ul + ur)).abs() <= 2.0 * f64::EPSILON * scale);
        }
    }

    #[test]
    fn sod_sampling_regions() {
        let (s, t, x0) = (sod(), 0.2, 0.5);
        assert_eq!(s.at(0.1, t, x0), prim(1.0, 0.0, 1.0));
        assert_eq!(s.at(0.95, t, x0), prim(0.125, 0.0, 0.1));
        let (sl, sr) = (s.at(0.6, t, x0), s.at(0.8, t, x0));
        // Toro Table 4.2, to half a unit in the printed digit
        near(sl.rho, 0.42632, 5e-6, "rho at x=0.6");
        near(sr.rho, 0.26557, 5e-6, "rho at x=0.8");
        for w in [sl, sr] {
            near(w.u, 0.92745, 5e-6, "u* in star region");
            near(w.p, 0.30313, 5e-6, "p* in star region");
        }
    }

    #[test]
    fn sod_shock_position() {
        // Published Sod shock speed S = 1.75216: half a unit in its last digit moves the shock
        // by 1e-6 at t = 0.2, so the state changes between 1.5e-6 behind and 1.5e-6 ahead.
        let (s, t, x0) = (sod(), 0.2, 0.5);
        let x_shock = x0 + 1.75216 * t;
        near(
            s.at(x_shock - 1.5e-6, t, x0).rho,
            0.26557,
            5e-6,
            "rho behind shock",
        );
        assert_eq!(s.at(x_shock + 1.5e-6, t, x0), prim(0.125, 0.0, 0.1));
    }

    #[test]
    fn sod_rarefaction_continuous_monotone() {
        let (s, t, x0) = (sod(), 0.2, 0.5);
        let a_l = 1.4f64.sqrt();
        let head = x0 - a_l * t;
        let tail = x0 + (s.u_star() - a_l * s.p_star().powf(0.4 / 2.8)) * t;
        let n = 2000;
        let xs: Vec<f64> = (0..=n)
            .map(|i| head - 0.01 + (tail - head + 0.02) * i as f64 / n as f64)
            .collect();
        let rho = s.density_profile(&xs, t, x0);
        let dx = xs[1] - xs[0];
        for w in rho.windows(2) {
            assert!(w[1] <= w[0], "density not monotone: {} -> {}", w[0], w[1]);
            // Continuity: |drho/dx| is bounded (about 2 here), so no jumps.
            assert!(w[0] - w[1] < 5.0 * dx, "jump in fan: {} -> {}", w[0], w[1]);
        }
        near(s.at(head, t, x0).rho, 1.0, 1e-12, "rho at fan head");
        rel(
            s.at(tail, t, x0).rho,
            s.rho_star_left(),
            1e-10,
            "rho at fan tail",
        );
    }

    #[test]
    fn symmetric_123_problem_mirrors() {
        // Exercises the right-rarefaction branch against the left one.
        let s = ExactRiemann::new(prim(1.0, -2.0, 0.4), prim(1.0, 2.0, 0.4), G).unwrap();
        for i in 0..=400 {
            let xi = -4.0 + 0.02 * i as f64 + 0.001;
            let (a, b) = (s.sample(xi), s.sample(-xi));
            near(a.rho, b.rho, 1e-12, "rho mirror");
            near(a.u, -b.u, 1e-12, "u mirror");
            near(a.p, b.p, 1e-12, "p mirror");
        }
    }

    #[test]
    fn converges_at_round_off_limit_and_gamma_near_one() {
        // Regressions: |dp| stalls just above 1e-14 p; gamma -> 1 cancellation in f_K.
        let l = prim(995.6331734915304, -5.994459312707006, 5427.785456052819);
        let r = prim(6.830802670298307, 7.29337654404641, 11.235049267464694);
        assert!(ExactRiemann::new(l, r, 1.6742529020758268).is_ok());
        let l = prim(12.459198662511406, -0.5885896120835596, 10.846921863427667);
        let r = prim(10.631693809933441, 1.4496311674785023, 22315.73611901992);
        assert!(ExactRiemann::new(l, r, 1.0055206255247717).is_ok());
    }

    #[test]
    fn vacuum_and_invalid_input_are_errors() {
        let msg = ExactRiemann::new(prim(1.0, -4.0, 0.4), prim(1.0, 4.0, 0.4), G).unwrap_err();
        assert!(msg.contains("vacuum"), "{msg}");
        let ok = prim(1.0, 0.0, 1.0);
        assert!(ExactRiemann::new(prim(0.0, 0.0, 1.0), ok, G).is_err());
        assert!(ExactRiemann::new(ok, prim(1.0, 0.0, -1.0), G).is_err());
        assert!(ExactRiemann::new(ok, ok, 1.0).is_err());
    }
}
