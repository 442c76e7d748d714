//! The viscous capillary wave's initial-value solution (Prosperetti 1981, "Motion of two
//! superposed viscous fluids", Phys. Fluids 24, 1217): the amplitude a(t) of a small
//! interface mode y = a(t) cos kx between two deep fluids of densities ρ1, ρ2 and the same
//! kinematic viscosity ν, started with amplitude a0 and interface speed u0 (irrotational start).
//! With ω0² = σk³/(ρ1 + ρ2) (no gravity), β = ρ1ρ2/(ρ1 + ρ2)² and the four roots z_i of
//!   z⁴ − 4β√(νk²) z³ + 2(1 − 6β) νk² z² + 4(1 − 3β)(νk²)^{3/2} z + (1 − 4β)ν²k⁴ + ω0² = 0,
//! a(t) = 4(1 − 4β)ν²k⁴/(8(1 − 4β)ν²k⁴ + ω0²) a0 erfc(√(νk²t))
//!      + Σ_i z_i/Z_i (ω0² a0/(z_i² − νk²) − u0) exp((z_i² − νk²)t) erfc(z_i√t),
//! Z_i = Π_{j≠i}(z_j − z_i). The complex erfc is Weideman's (1994, SIAM J. Numer. Anal. 31,
//! 1497) rational approximation of the Faddeeva function; the roots are Aberth's iteration.

use std::f64::consts::PI;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// A complex number (only what this solution needs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct C {
    /// Real part.
    pub re: f64,
    /// Imaginary part.
    pub im: f64,
}

impl C {
    /// re + i·im.
    pub const fn new(re: f64, im: f64) -> Self {
        C { re, im }
    }
    /// |z|.
    pub fn abs(self) -> f64 {
        self.re.hypot(self.im)
    }
    /// exp(z).
    pub fn exp(self) -> Self {
        let e = self.re.exp();
        C::new(e * self.im.cos(), e * self.im.sin())
    }
    /// Real multiple.
    pub fn scale(self, s: f64) -> Self {
        C::new(self.re * s, self.im * s)
    }
}

impl Add for C {
    type Output = C;
    fn add(self, o: C) -> C {
        C::new(self.re + o.re, self.im + o.im)
    }
}
impl Sub for C {
    type Output = C;
    fn sub(self, o: C) -> C {
        C::new(self.re - o.re, self.im - o.im)
    }
}
impl Mul for C {
    type Output = C;
    fn mul(self, o: C) -> C {
        C::new(
            self.re * o.re - self.im * o.im,
            self.re * o.im + self.im * o.re,
        )
    }
}
impl Div for C {
    type Output = C;
    fn div(self, o: C) -> C {
        let d = o.re * o.re + o.im * o.im;
        C::new(
            (self.re * o.re + self.im * o.im) / d,
            (self.im * o.re - self.re * o.im) / d,
        )
    }
}
impl Neg for C {
    type Output = C;
    fn neg(self) -> C {
        C::new(-self.re, -self.im)
    }
}

/// Terms of Weideman's approximation (relative error about 1e-13 in the upper half plane).
const WEIDEMAN_N: usize = 40;

/// The Faddeeva function w(z) = exp(−z²) erfc(−iz) for Im z ≥ 0 (Weideman 1994, eq. 38–40):
/// w(z) ≈ 2 Σ_{n=1}^{N} a_n Z^{n−1}/(L − iz)² + 1/(√π (L − iz)), Z = (L + iz)/(L − iz),
/// L = √(N/√2), a_n the cosine coefficients of exp(−t²)(L² + t²) at t = L tan(θ/2).
pub fn faddeeva_upper(z: C) -> C {
    static COEF: std::sync::OnceLock<(f64, Vec<f64>)> = std::sync::OnceLock::new();
    let (l, a) = COEF.get_or_init(|| {
        let n = WEIDEMAN_N;
        let m = 2 * n;
        let l = (n as f64 / 2f64.sqrt()).sqrt();
        let f = |k: i64| {
            let t = l * (k as f64 * PI / m as f64 / 2.0).tan();
            (-t * t).exp() * (l * l + t * t)
        };
        let a = (1..=n)
            .map(|j| {
                (-(m as i64) + 1..m as i64)
                    .map(|k| f(k) * (PI * k as f64 * j as f64 / m as f64).cos())
                    .sum::<f64>()
                    / (2 * m) as f64
            })
            .collect();
        (l, a)
    });
    let i_z = C::new(-z.im, z.re);
    let den = C::new(*l, 0.0) - i_z;
    let zz = (C::new(*l, 0.0) + i_z) / den;
    // Horner over a_N … a_1
    let p = a
        .iter()
        .rev()
        .fold(C::new(0.0, 0.0), |p, &a| p * zz + C::new(a, 0.0));
    p.scale(2.0) / (den * den) + C::new(1.0 / PI.sqrt(), 0.0) / den
}

/// exp(z²) erfc(z) for any z: w(iz) for Re z ≥ 0, and 2 exp(z²) − exp(z²) erfc(−z) otherwise
/// (erfc(−z) = 2 − erfc(z)).
pub fn erfcx(z: C) -> C {
    if z.re >= 0.0 {
        faddeeva_upper(C::new(-z.im, z.re))
    } else {
        (z * z).exp().scale(2.0) - erfcx(-z)
    }
}

/// The roots of the monic polynomial z⁴ + c[3] z³ + c[2] z² + c[1] z + c[0] (Aberth's
/// simultaneous iteration from points on a circle of Cauchy's root bound).
pub fn quartic_roots(c: [f64; 4]) -> [C; 4] {
    let p = |z: C| {
        let mut v = C::new(1.0, 0.0);
        for k in (0..4).rev() {
            v = v * z + C::new(c[k], 0.0);
        }
        v
    };
    let dp = |z: C| {
        let mut v = C::new(4.0, 0.0);
        for k in (1..4).rev() {
            v = v * z + C::new(k as f64 * c[k], 0.0);
        }
        v
    };
    let bound = 1.0 + c.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    let mut z: [C; 4] =
        std::array::from_fn(|k| C::new(0.0, 0.9 + 0.7 * k as f64).exp().scale(bound * 0.5));
    for _ in 0..500 {
        let mut moved = 0.0f64;
        for i in 0..4 {
            let ratio = p(z[i]) / dp(z[i]);
            let mut s = C::new(0.0, 0.0);
            for j in 0..4 {
                if j != i {
                    s = s + C::new(1.0, 0.0) / (z[i] - z[j]);
                }
            }
            let step = ratio / (C::new(1.0, 0.0) - ratio * s);
            z[i] = z[i] - step;
            moved = moved.max(step.abs() / z[i].abs().max(1e-300));
        }
        if moved < 1e-15 {
            break;
        }
    }
    z
}

/// The two-fluid capillary wave of Prosperetti (1981) (module docs): densities ρ1, ρ2, equal
/// kinematic viscosity ν, surface tension σ, wavenumber k, start a0, u0.
#[derive(Clone, Debug)]
pub struct CapillaryWave {
    nu_k2: f64,
    omega0: f64,
    /// The coefficient of a0 erfc(√(νk²t)).
    c0: f64,
    a0: f64,
    /// z_i and z_i/Z_i (ω0² a0/(z_i² − νk²) − u0).
    terms: [(C, C); 4],
}

impl CapillaryWave {
    /// The solution for the given fluids and start.
    pub fn new(rho1: f64, rho2: f64, nu: f64, sigma: f64, k: f64, a0: f64, u0: f64) -> Self {
        let beta = rho1 * rho2 / (rho1 + rho2).powi(2);
        let w2 = sigma * k.powi(3) / (rho1 + rho2);
        let q = nu * k * k;
        let z = quartic_roots([
            (1.0 - 4.0 * beta) * q * q + w2,
            4.0 * (1.0 - 3.0 * beta) * q.powf(1.5),
            2.0 * (1.0 - 6.0 * beta) * q,
            -4.0 * beta * q.sqrt(),
        ]);
        let terms = std::array::from_fn(|i| {
            let mut big_z = C::new(1.0, 0.0);
            for j in 0..4 {
                if j != i {
                    big_z = big_z * (z[j] - z[i]);
                }
            }
            let s = z[i] * z[i] - C::new(q, 0.0);
            let amp = C::new(w2 * a0, 0.0) / s - C::new(u0, 0.0);
            (z[i], z[i] / big_z * amp)
        });
        CapillaryWave {
            nu_k2: q,
            omega0: w2.sqrt(),
            c0: 4.0 * (1.0 - 4.0 * beta) * q * q / (8.0 * (1.0 - 4.0 * beta) * q * q + w2),
            a0,
            terms,
        }
    }

    /// The inviscid angular frequency ω0 = √(σk³/(ρ1 + ρ2)).
    pub fn omega0(&self) -> f64 {
        self.omega0
    }

    /// The amplitude a(t), t ≥ 0.
    pub fn amplitude(&self, t: f64) -> f64 {
        let q = self.nu_k2;
        let decay = (-q * t).exp();
        let rt = t.sqrt();
        let erfc_real = erfcx(C::new((q * t).sqrt(), 0.0)).re * decay;
        let mut a = self.c0 * self.a0 * erfc_real;
        for &(z, coef) in &self.terms {
            a += (coef * erfcx(z.scale(rt))).re * decay;
        }
        a
    }

    /// The normal mode s = z² − νk² the solution tends to (Re s: the decay −γ, Im s > 0: the
    /// viscous angular frequency): of the roots with Re z < 0, whose erfc(z√t) tends to 2; for
    /// Re z > 0, exp(z²t) erfc(z√t) falls off as 1/(z√(πt)) and leaves no exponential.
    pub fn normal_mode(&self) -> C {
        let q = self.nu_k2;
        self.terms
            .iter()
            .filter(|&&(z, _)| z.re < 0.0)
            .map(|&(z, _)| z * z - C::new(q, 0.0))
            .find(|s| s.im > 0.0)
            .expect("a root with Re z < 0 and Im z² > 0")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn faddeeva_matches_known_values() {
        // w(0) = 1; w(i) = erfcx(1); w(1) = e⁻¹ + 2i F(1)/√π (Dawson's F(1) = 0.53807950691…)
        let cases = [
            (C::new(0.0, 0.0), C::new(1.0, 0.0)),
            (C::new(0.0, 1.0), C::new(0.427_583_576_155_807, 0.0)),
            (
                C::new(1.0, 0.0),
                C::new(0.367_879_441_171_442_3, 0.607_157_705_841_393_7),
            ),
            // erfc(2) = 0.004677734981047266: w(2i) = e⁴ erfc(2)
            (
                C::new(0.0, 2.0),
                C::new(0.004_677_734_981_047_266 * 4f64.exp(), 0.0),
            ),
        ];
        for (z, want) in cases {
            let got = faddeeva_upper(z);
            assert!(
                (got - want).abs() < 1e-12,
                "w({z:?}) = {got:?}, want {want:?}"
            );
        }
        // erfcx on the left half plane by reflection: erfc(−1) = 2 − erfc(1)
        let got = erfcx(C::new(-1.0, 0.0)).re / 1f64.exp();
        assert!(
            (got - (2.0 - 0.157_299_207_050_285_1)).abs() < 1e-12,
            "{got}"
        );
    }

    #[test]
    fn quartic_roots_are_roots() {
        let c = [224.7, 3.1, -0.2, 0.9];
        for z in quartic_roots(c) {
            let mut v = C::new(1.0, 0.0);
            for k in (0..4).rev() {
                v = v * z + C::new(c[k], 0.0);
            }
            assert!(v.abs() < 1e-10 * 224.7, "p({z:?}) = {v:?}");
        }
    }

    #[test]
    fn solution_starts_as_given_and_is_inviscid_without_viscosity() {
        let (k, sigma, r1, r2) = (2.0 * PI, 1.0, 1.0, 0.1);
        for (a0, u0) in [(0.01, 0.0), (0.0, 0.5)] {
            let w = CapillaryWave::new(r1, r2, 0.005, sigma, k, a0, u0);
            let dt = 1e-6;
            assert!(
                (w.amplitude(0.0) - a0).abs() < 1e-10,
                "{}",
                w.amplitude(0.0)
            );
            let v0 = (w.amplitude(dt) - w.amplitude(0.0)) / dt;
            assert!((v0 - u0).abs() < 1e-4, "{v0} vs {u0}");
            // a vanishing viscosity: a0 cos ω0t + (u0/ω0) sin ω0t
            let inv = CapillaryWave::new(r1, r2, 1e-14, sigma, k, a0, u0);
            let om = inv.omega0();
            for t in [0.1, 0.37, 1.2] {
                let want = a0 * (om * t).cos() + u0 / om * (om * t).sin();
                let got = inv.amplitude(t);
                assert!(
                    (got - want).abs() < 1e-6 * (a0 + u0 / om),
                    "t {t}: {got} vs {want}"
                );
            }
        }
    }

    #[test]
    fn long_time_decay_is_the_normal_modes() {
        // at late times a(t) ∝ e^{Re s t} cos(Im s t + φ): the ratio of maxima a period apart
        for nu in [0.005, 0.05] {
            let w = CapillaryWave::new(1.0, 0.1, nu, 1.0, 2.0 * PI, 0.0, 0.5);
            let s = w.normal_mode();
            let period = 2.0 * PI / s.im;
            let peak = |t0: f64| {
                (0..4000)
                    .map(|j| t0 + period * j as f64 / 4000.0)
                    .map(|t| w.amplitude(t).abs())
                    .fold(0.0, f64::max)
            };
            let (t0, t1) = (3.0 * period, 4.0 * period);
            let rate = (peak(t1) / peak(t0)).ln() / (t1 - t0);
            assert!(
                (rate - s.re).abs() < 0.02 * s.re.abs(),
                "{nu}: {rate} vs {}",
                s.re
            );
        }
    }
}
