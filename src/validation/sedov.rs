//! The Sedov–Taylor point-blast similarity solution (planar, cylindrical, spherical) for an
//! ideal gas of uniform initial density ρ₀ and zero pressure.
//!
//! With the similarity variable λ = r / r_s and the shock radius
//! r_s(t) = ξ₀ (E t² / ρ₀)^{1/(ν+2)} (ν = 1, 2, 3; E the blast energy per unit area, per unit
//! length and total, respectively), the flow behind the shock is u = ṙ_s U(λ), ρ = ρ₀ R(λ),
//! p = ρ₀ ṙ_s² P(λ) with ṙ_s = a r_s/t, a = 2/(ν+2). Mass, momentum and entropy conservation
//! (Sedov 1959, ch. IV; Kamm & Timmes 2007, LA-UR-07-2849, eqs. 1–3) give the ODEs
//!
//! * (U − λ) R' + R U' + (ν − 1) U R / λ = 0,
//! * (U − λ) U' + P'/R = −(a − 1)/a · U,
//! * (U − λ) (P' − γ P R'/R) = −2 (a − 1)/a · P,
//!
//! started at the strong shock (λ = 1) from the Rankine–Hugoniot values
//! U = 2/(γ+1), R = (γ+1)/(γ−1), P = 2/(γ+1), and integrated inward to the centre with
//! classical RK4 on a fine grid in λ. The energy integral
//! E = σ_ν ρ₀ ṙ_s² r_s^ν ∫₀¹ (½ R U² + P/(γ−1)) λ^{ν−1} dλ (σ = 2, 2π, 4π: the planar blast
//! fills both sides of its plane, E is the energy of both) fixes ξ₀ = (σ_ν a² I)^{−1/(ν+2)}; Kamm & Timmes' α is
//! ξ₀^{−(ν+2)}. Rather than the closed-form solution (with its special cases), this
//! integrates the ODEs, which is accurate to ~1e-6 in ξ₀ with the grid used here and has no
//! singular parameter sets for γ > 1 and uniform density.

/// A solved Sedov problem: the similarity profiles on a grid in λ and ξ₀.
#[derive(Clone, Debug)]
pub struct Sedov {
    /// Dimension ν (1 planar, 2 cylindrical, 3 spherical).
    pub dim: usize,
    /// Ratio of specific heats.
    pub gamma: f64,
    /// The shock-radius constant ξ₀.
    pub xi0: f64,
    /// λ grid, increasing, ending at 1.
    lam: Vec<f64>,
    /// U, R, P at the grid points.
    prof: Vec<[f64; 3]>,
}

/// Steps of the inward integration (λ from 1 to 0).
const STEPS: usize = 20_000;

impl Sedov {
    /// Solve for `dim` ∈ {1, 2, 3} and `gamma` > 1; Err with the reason otherwise.
    pub fn new(dim: usize, gamma: f64) -> Result<Self, String> {
        if !(1..=3).contains(&dim) {
            return Err(format!("Sedov: dimension must be 1, 2 or 3, got {dim}"));
        }
        if !(gamma.is_finite() && gamma > 1.0) {
            return Err(format!("Sedov: gamma must be > 1, got {gamma}"));
        }
        let nu = dim as f64;
        let a = 2.0 / (nu + 2.0);
        let ca = (a - 1.0) / a;
        // d(U, R, P)/dλ from the three conservation laws (solved for the derivatives)
        let rhs = |lam: f64, y: [f64; 3]| -> [f64; 3] {
            let [u, r, p] = y;
            let w = u - lam;
            let c2 = gamma * p / r;
            let geo = (nu - 1.0) * u / lam;
            let aa = -ca * u;
            let bb = -2.0 * ca * p;
            let du = (aa * w - bb / r + c2 * geo) / (w * w - c2);
            let dr = (-geo * r - r * du) / w;
            let dp = bb / w + gamma * p * dr / r;
            [du, dr, dp]
        };
        let g1 = gamma + 1.0;
        let mut y = [2.0 / g1, g1 / (gamma - 1.0), 2.0 / g1];
        let h = 1.0 / STEPS as f64;
        let mut lam = vec![1.0];
        let mut prof = vec![y];
        // stop one step short of λ = 0 (the ODEs are singular there); the last cell
        // contributes O(h^ν) to the energy integral, below the integration error
        for k in 0..STEPS - 1 {
            let l = 1.0 - k as f64 * h;
            let add = |y: [f64; 3], d: [f64; 3], s: f64| {
                [y[0] + s * d[0], y[1] + s * d[1], y[2] + s * d[2]]
            };
            let k1 = rhs(l, y);
            let k2 = rhs(l - 0.5 * h, add(y, k1, -0.5 * h));
            let k3 = rhs(l - 0.5 * h, add(y, k2, -0.5 * h));
            let k4 = rhs(l - h, add(y, k3, -h));
            for i in 0..3 {
                y[i] -= h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
            y[1] = y[1].max(0.0);
            lam.push(l - h);
            prof.push(y);
        }
        lam.reverse();
        prof.reverse();
        // energy integral by the trapezoidal rule, plus the centre cell with R → 0 and
        // P → P(λ_min): ∫₀^{λ_min} P/(γ−1) λ^{ν−1} dλ
        let f = |k: usize| {
            let [u, r, p] = prof[k];
            (0.5 * r * u * u + p / (gamma - 1.0)) * lam[k].powi(dim as i32 - 1)
        };
        let mut int = 0.0;
        for k in 1..lam.len() {
            int += 0.5 * (f(k) + f(k - 1)) * (lam[k] - lam[k - 1]);
        }
        int += prof[0][2] / (gamma - 1.0) * lam[0].powi(dim as i32) / nu;
        let sigma = match dim {
            1 => 2.0,
            2 => 2.0 * std::f64::consts::PI,
            _ => 4.0 * std::f64::consts::PI,
        };
        let xi0 = (sigma * a * a * int).powf(-1.0 / (nu + 2.0));
        if !xi0.is_finite() {
            return Err(format!("Sedov: the energy integral failed (I = {int})"));
        }
        Ok(Sedov {
            dim,
            gamma,
            xi0,
            lam,
            prof,
        })
    }

    /// Kamm & Timmes' energy constant α, E = α ρ₀ r_s^{ν+2} / t²: ξ₀^{−(ν+2)} in 2-D and 3-D;
    /// in 1-D their E is the energy of one half-space (x > 0), so α = ξ₀^{−3} / 2 there.
    pub fn alpha(&self) -> f64 {
        let half = if self.dim == 1 { 0.5 } else { 1.0 };
        half * self.xi0.powi(-(self.dim as i32 + 2))
    }

    /// Shock radius r_s(t) = ξ₀ (E t²/ρ₀)^{1/(ν+2)}.
    pub fn shock_radius(&self, e: f64, rho0: f64, t: f64) -> f64 {
        self.xi0 * (e * t * t / rho0).powf(1.0 / (self.dim as f64 + 2.0))
    }

    /// (U, R, P) at λ = r / r_s (linear interpolation; λ ≥ 1 is the undisturbed gas with
    /// U = P = 0, R = 1).
    pub fn similarity(&self, lam: f64) -> [f64; 3] {
        if lam >= 1.0 {
            return [0.0, 1.0, 0.0];
        }
        if lam <= self.lam[0] {
            return self.prof[0];
        }
        let k = self
            .lam
            .partition_point(|&l| l <= lam)
            .min(self.lam.len() - 1);
        let (l0, l1) = (self.lam[k - 1], self.lam[k]);
        let s = (lam - l0) / (l1 - l0);
        let (a, b) = (self.prof[k - 1], self.prof[k]);
        [
            a[0] + s * (b[0] - a[0]),
            a[1] + s * (b[1] - a[1]),
            a[2] + s * (b[2] - a[2]),
        ]
    }

    /// Density, radial velocity and pressure at radius `r` and time `t` for blast energy `e`
    /// in gas of density `rho0`.
    pub fn at(&self, r: f64, t: f64, e: f64, rho0: f64) -> (f64, f64, f64) {
        let rs = self.shock_radius(e, rho0, t);
        let vs = 2.0 / (self.dim as f64 + 2.0) * rs / t;
        let [u, rr, p] = self.similarity(r / rs);
        (rho0 * rr, vs * u, rho0 * vs * vs * p)
    }
}

/// The shock radius of a particle state: the mean of `f` (density or radial velocity) in
/// radial bins of width `bin` around the blast centre, then the radius outside the profile's
/// peak where it falls to half-way between the peak and `ambient` (linear interpolation
/// between bin centres). A smeared shock of a particle method straddles the true jump, so
/// its half-height point is the usual estimate of the jump's position. `None` when the
/// profile has no such crossing.
pub fn measured_shock_radius(r: &[f64], f: &[f64], ambient: f64, bin: f64) -> Option<f64> {
    let rmax = r.iter().copied().fold(0.0, f64::max);
    let nb = (rmax / bin).floor() as usize;
    if nb < 3 {
        return None;
    }
    let (mut sum, mut cnt) = (vec![0.0; nb], vec![0usize; nb]);
    for (&ri, &fi) in r.iter().zip(f) {
        let k = (ri / bin) as usize;
        if k < nb {
            sum[k] += fi;
            cnt[k] += 1;
        }
    }
    let mean: Vec<f64> = (0..nb)
        .map(|k| {
            if cnt[k] > 0 {
                sum[k] / cnt[k] as f64
            } else {
                f64::NAN
            }
        })
        .collect();
    let peak = (0..nb)
        .filter(|&k| mean[k].is_finite())
        .max_by(|&a, &b| mean[a].total_cmp(&mean[b]))?;
    let half = 0.5 * (mean[peak] + ambient);
    (peak..nb - 1).find_map(|k| {
        let (a, b) = (mean[k], mean[k + 1]);
        (a >= half && b < half).then(|| (k as f64 + 0.5 + (a - half) / (a - b)) * bin)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ξ₀ against the published constants: Kamm & Timmes (2007) α = 0.5385, 0.9840, 0.8510
    /// for γ = 1.4 (planar, cylindrical, spherical), and the spherical γ = 5/3 value
    /// ξ₀ = 1.1517 (α = 0.4936) of the supernova-remnant literature.
    #[test]
    fn xi0_matches_published_constants() {
        for (dim, gamma, alpha) in [
            (1, 1.4, 0.5385),
            (2, 1.4, 0.9840),
            (3, 1.4, 0.8510),
            (3, 5.0 / 3.0, 0.4936),
        ] {
            let s = Sedov::new(dim, gamma).unwrap();
            let rel = (s.alpha() / alpha - 1.0).abs();
            println!(
                "dim {dim} gamma {gamma}: xi0 = {:.5}, alpha = {:.5}, relative difference {rel:.1e} (bound 7e-4)",
                s.xi0,
                s.alpha()
            );
            // the published α have four digits; the largest difference (planar, 4.5e-4) sets
            // the bound at 1.5× it
            assert!(
                rel < 7e-4,
                "dim {dim} gamma {gamma}: alpha {} vs {alpha}",
                s.alpha()
            );
        }
        let c = Sedov::new(2, 1.4).unwrap();
        // the quoted three-digit ξ₀ (1.004, 1.033) to half a unit of their last digit
        assert!((c.xi0 - 1.004).abs() < 5e-4, "cylindrical xi0 {}", c.xi0);
        let s = Sedov::new(3, 1.4).unwrap();
        assert!((s.xi0 - 1.033).abs() < 5e-4, "spherical xi0 {}", s.xi0);
        // spherical γ = 5/3: ξ₀ = 1.15167, the value of the supernova-remnant literature, to
        // half a unit of its fifth decimal
        let s = Sedov::new(3, 5.0 / 3.0).unwrap();
        assert!(
            (s.xi0 - 1.15167).abs() < 5e-6,
            "spherical 5/3 xi0 {}",
            s.xi0
        );
    }

    /// The profiles keep the shock values at λ = 1, empty the centre (R → 0), and the
    /// pressure stays finite there (the hot, evacuated core).
    #[test]
    fn profiles_have_the_known_shape() {
        for dim in [2, 3] {
            let g = 1.4;
            let s = Sedov::new(dim, g).unwrap();
            let [u, r, p] = s.similarity(1.0 - 1e-9);
            assert!((r - (g + 1.0) / (g - 1.0)).abs() < 1e-3, "{r}");
            assert!((u - 2.0 / (g + 1.0)).abs() < 1e-3 && (p - 2.0 / (g + 1.0)).abs() < 1e-3);
            let [_, r0, p0] = s.similarity(0.05);
            assert!(r0 < 1e-3, "centre density {r0}");
            assert!(p0 > 0.1 * p && p0 < p, "centre pressure {p0}");
            // density decreases monotonically inward from the shock
            let rs: Vec<f64> = (1..100)
                .map(|k| s.similarity(k as f64 / 100.0)[1])
                .collect();
            assert!(rs.windows(2).all(|w| w[1] >= w[0]), "not monotone");
        }
    }

    /// The energy of the profiles, integrated independently on a coarse grid of `at`,
    /// equals the blast energy (the definition of ξ₀), here for γ = 5/3 cylindrical.
    #[test]
    fn energy_of_the_profiles_is_the_blast_energy() {
        // the midpoint rule over 4,000 cells of the profile: measured −1.6e-7, 1.5× that
        const BOUND_PROFILE_ENERGY: f64 = 2.4e-7;
        let (e, rho0, t, g) = (2.5, 1.3, 0.7, 5.0 / 3.0);
        let s = Sedov::new(2, g).unwrap();
        let rs = s.shock_radius(e, rho0, t);
        let n = 4000;
        let mut tot = 0.0;
        for k in 0..n {
            let r = (k as f64 + 0.5) / n as f64 * rs;
            let (rho, u, p) = s.at(r, t, e, rho0);
            tot += (0.5 * rho * u * u + p / (g - 1.0)) * 2.0 * std::f64::consts::PI * r * rs
                / n as f64;
        }
        let rel = tot / e - 1.0;
        println!(
            "profile energy {tot:.8} against E = {e}: {rel:+.2e} (bound {BOUND_PROFILE_ENERGY:e})"
        );
        assert!(rel.abs() < BOUND_PROFILE_ENERGY, "energy {tot} vs {e}");
        assert!(Sedov::new(4, 1.4).is_err() && Sedov::new(2, 1.0).is_err());
    }

    /// The half-height estimator finds the shock of the exact profile, sampled on a
    /// lattice, to within a bin.
    #[test]
    fn estimator_finds_the_exact_shock() {
        let s = Sedov::new(2, 1.4).unwrap();
        let (e, rho0, t) = (1.0, 1.0, 0.08);
        let rs = s.shock_radius(e, rho0, t);
        let n = 200;
        let (mut r, mut rho) = (Vec::new(), Vec::new());
        for i in 0..n {
            for j in 0..n {
                let x = -0.5 + (i as f64 + 0.5) / n as f64;
                let y = -0.5 + (j as f64 + 0.5) / n as f64;
                let rr = x.hypot(y);
                r.push(rr);
                rho.push(s.at(rr, t, e, rho0).0);
            }
        }
        let bin = 1.0 / n as f64;
        let m = measured_shock_radius(&r, &rho, rho0, bin).unwrap();
        assert!((m - rs).abs() < bin, "measured {m}, exact {rs}");
        assert!(measured_shock_radius(&r, &vec![1.0; r.len()], 1.0, bin).is_none());
    }
}
