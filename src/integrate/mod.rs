//! Explicit Runge–Kutta methods as Butcher tableaux, and the step-size rules.
//!
//! * Heun (RK2) and explicit midpoint (Hairer, Nørsett & Wanner I, §II.1);
//! * SSP-RK3 of Shu & Osher (1988), by its weights or in low-storage form;
//! * classical RK4;
//! * Bogacki–Shampine 3(2) (Bogacki & Shampine 1989), embedded, with the standard controller
//!   dt_new = dt · clamp(0.9 · err^(−1/3), 0.2, 5); a step with err > 1 is rejected and retried.
//!
//! The step is the minimum of the CFL limit dt ≤ cfl · H_i / v_sig,i with
//! v_sig,i = c_i + 0.6 (α c_i + 2 β max_j |μ_ij|) (Monaghan 1992 §10.3, written on the support
//! radius H), the force limit dt ≤ f · sqrt(H_i/|a_i|), the controller's proposal, and the next
//! output time ([`limits`]).
//!
//! The stages work on a [`System`]: a state vector in the engine's layout, positions (one
//! column per axis), velocities (one per axis), then the other evolved columns (u, and ρ or V),
//! with dx/dt = v. A stage's position derivative is its velocity, so no stage stores it:
//! [`combine`] takes it from the state, the stage values or the saved stage velocities.

pub mod limits;

use crate::config::IntegratorKind;
use crate::pairs::RhsOutput;
use limits::{Culprit, Quantity};

/// A Butcher tableau, optionally with an embedded lower-order solution.
#[derive(Clone, Debug)]
pub struct Tableau {
    /// Stage coefficients a\[s\]\[j\], j < s.
    pub a: Vec<Vec<f64>>,
    /// Weights of the solution.
    pub b: Vec<f64>,
    /// Weights of the embedded solution (error = Σ (b − b̂) k).
    pub b_hat: Option<Vec<f64>>,
    /// Order of the solution (sets the controller exponent).
    pub order: u32,
    /// Evaluated in low-storage Shu–Osher form instead of by the weights: stage s is
    /// Y_s = α_s y0 + (1 − α_s)(Y_{s−1} + dt f(Y_{s−1})) with Y_0 = y0 and α_1 = 0, the last
    /// one the solution (Shu & Osher 1988, eqs. 2.8 and 2.18; Gottlieb & Shu 1998), equal in
    /// exact arithmetic to the weights `b`. Only one stage state and one derivative live at
    /// a time, where the Butcher form keeps every derivative until the final combination.
    /// `None`: by the weights.
    pub shu_osher: Option<Vec<f64>>,
}

impl Tableau {
    /// The tableau of an integrator.
    pub fn of(kind: IntegratorKind) -> Self {
        match kind {
            IntegratorKind::Rk2 => Tableau {
                a: vec![vec![], vec![1.0]],
                b: vec![0.5, 0.5],
                b_hat: None,
                order: 2,
                shu_osher: Some(vec![0.0, 0.5]),
            },
            IntegratorKind::Midpoint => Tableau {
                a: vec![vec![], vec![0.5]],
                b: vec![0.0, 1.0],
                b_hat: None,
                order: 2,
                shu_osher: None,
            },
            IntegratorKind::SspRk3 => Tableau {
                a: vec![vec![], vec![1.0], vec![0.25, 0.25]],
                b: vec![1.0 / 6.0, 1.0 / 6.0, 2.0 / 3.0],
                b_hat: None,
                order: 3,
                shu_osher: None,
            },
            IntegratorKind::SspRk3LowStorage => Tableau {
                shu_osher: Some(vec![0.0, 0.75, 1.0 / 3.0]),
                ..Tableau::of(IntegratorKind::SspRk3)
            },
            IntegratorKind::Rk4 => Tableau {
                a: vec![vec![], vec![0.5], vec![0.0, 0.5], vec![0.0, 0.0, 1.0]],
                b: vec![1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0],
                b_hat: None,
                order: 4,
                shu_osher: None,
            },
            IntegratorKind::Bs32 => Tableau {
                a: vec![
                    vec![],
                    vec![0.5],
                    vec![0.0, 0.75],
                    vec![2.0 / 9.0, 1.0 / 3.0, 4.0 / 9.0],
                ],
                b: vec![2.0 / 9.0, 1.0 / 3.0, 4.0 / 9.0, 0.0],
                b_hat: Some(vec![7.0 / 24.0, 0.25, 1.0 / 3.0, 0.125]),
                order: 3,
                shu_osher: None,
            },
        }
    }

    /// Number of stages.
    pub fn stages(&self) -> usize {
        self.b.len()
    }

    /// Controller proposal after a step with scaled error `err` (≤ 1 accepted).
    pub fn propose(&self, dt: f64, err: f64) -> f64 {
        let fac = if err > 0.0 {
            0.9 * err.powf(-1.0 / self.order as f64)
        } else {
            5.0
        };
        dt * fac.clamp(0.2, 5.0)
    }

    /// Weights of the error estimate, b − b̂ (`None` without an embedded solution).
    pub fn error_weights(&self) -> Option<Vec<f64>> {
        let bh = self.b_hat.as_ref()?;
        Some(self.b.iter().zip(bh).map(|(b, h)| b - h).collect())
    }
}

/// A system of ODEs in the engine's layout (see the module documentation): `dim` position
/// columns, `dim` velocity columns with dx/dt = v, then the other evolved columns. The
/// right-hand side fills `a` (dv/dt per axis), `du` (the first column after the velocities)
/// and `dextra` (the one after that).
pub trait System {
    /// Axes (position and velocity columns each).
    fn dim(&self) -> usize;
    /// The state at the start of the step, every column in layout order.
    fn y0(&self) -> Vec<&[f64]>;
    /// The right-hand side at the stage state `y` (layout order) into `out`. `y` is lent
    /// mutably so that the system may change it during the evaluation (e.g. wrap periodic
    /// positions in place instead of copying them); it must leave `y` as it found it, bit for
    /// bit.
    fn eval(&mut self, y: &mut [Vec<f64>], out: &mut RhsOutput);
    /// The bytes the stages hold going into a stage's right-hand side (stage values, earlier
    /// derivatives, saved velocities): for the memory accounting; ignored by default.
    fn stage_bytes(&mut self, _bytes: usize) {}
}

/// Bytes held by stage values, saved stage velocities and derivatives (capacity × 8).
pub fn stage_bytes(ys: &[Vec<f64>], ks: &[RhsOutput], saved: &[Vec<Vec<f64>>]) -> usize {
    let v = |c: &[Vec<f64>]| c.iter().map(|v| 8 * v.capacity()).sum::<usize>();
    v(ys) + ks.iter().map(|k| k.bytes()).sum::<usize>() + saved.iter().map(|s| v(s)).sum::<usize>()
}

/// ys = y0 + dt Σ_j coef_j k_j (terms with coef_j = 0 skipped). The position part of k_j is
/// stage j's velocity: y0's for j = 0, `ys`'s own for j = `alias` (the stage whose input `ys`
/// still holds; positions are combined first, before `ys`'s velocities change), and
/// `saved[j]` otherwise; the rest of k_j is `ks[j]`'s `a`, `du` and `dextra`.
#[allow(clippy::too_many_arguments)]
pub fn combine(
    ys: &mut [Vec<f64>],
    y0: &[&[f64]],
    dim: usize,
    dt: f64,
    coef: &[f64],
    ks: &[RhsOutput],
    saved: &[Vec<Vec<f64>>],
    alias: Option<usize>,
) {
    let (xs, rest) = ys.split_at_mut(dim);
    for d in 0..dim {
        let dst = &mut xs[d];
        dst.clear();
        dst.extend_from_slice(y0[d]);
        for (j, &c) in coef.iter().enumerate() {
            if c == 0.0 {
                continue;
            }
            let s = dt * c;
            let vel: &[f64] = if j == 0 {
                y0[dim + d]
            } else if Some(j) == alias {
                &rest[d]
            } else {
                &saved[j][d]
            };
            for (a, b) in dst.iter_mut().zip(vel) {
                *a += s * b;
            }
        }
    }
    for (c, dst) in rest.iter_mut().enumerate() {
        dst.clear();
        dst.extend_from_slice(y0[dim + c]);
        for (j, &cj) in coef.iter().enumerate() {
            if cj == 0.0 {
                continue;
            }
            let k: &[f64] = if c < dim {
                &ks[j].a[c]
            } else if c == dim {
                &ks[j].du
            } else {
                &ks[j].dextra
            };
            let s = dt * cj;
            for (a, b) in dst.iter_mut().zip(k) {
                *a += s * b;
            }
        }
    }
}

/// One Shu–Osher stage in place: `ys` holds Y and becomes α y0 + (1 − α)(Y + dt k), with
/// k = f(Y); positions first, while `ys` still holds Y's velocities (dx/dt = v). For Heun
/// (α = ½) this is y1 = ½ y0 + ½ (Y1 + dt f(Y1)).
pub fn shu_osher_stage(
    ys: &mut [Vec<f64>],
    y0: &[&[f64]],
    dim: usize,
    dt: f64,
    k: &RhsOutput,
    alpha: f64,
) {
    let beta = 1.0 - alpha;
    let (xs, rest) = ys.split_at_mut(dim);
    for d in 0..dim {
        let x0 = y0[d];
        for ((x, &v), &x0) in xs[d].iter_mut().zip(&rest[d]).zip(x0) {
            *x = alpha * x0 + beta * (*x + dt * v);
        }
    }
    for (c, col) in rest.iter_mut().enumerate() {
        let y0 = y0[dim + c];
        let k: &[f64] = if c < dim {
            &k.a[c]
        } else if c == dim {
            &k.du
        } else {
            &k.dextra
        };
        for ((y, &k), &y0) in col.iter_mut().zip(k).zip(y0) {
            *y = alpha * y0 + beta * (*y + dt * k);
        }
    }
}

/// What [`stages`] left in the stage values.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stages {
    /// The stage values hold the solution already (Shu–Osher form).
    Solved,
    /// Every stage derivative is in `ks`; the solution is [`combine`] with the weights `b`
    /// and this `alias` (the stage whose input the stage values still hold).
    Combine {
        /// The stage held by the stage values.
        alias: Option<usize>,
    },
}

/// The stages of one step of size `dt` from the system's state, with `ks[0]` = f(y0) given
/// (any further entries are dropped): the other stage derivatives into `ks`, the velocities
/// of stages the stage values `ys` no longer hold into `saved` (`tab.stages()` entries). A
/// tableau in Shu–Osher form leaves the solution in `ys` (and `ks` empty).
pub fn stages<S: System + ?Sized>(
    tab: &Tableau,
    sys: &mut S,
    dt: f64,
    ks: &mut Vec<RhsOutput>,
    ys: &mut [Vec<f64>],
    saved: &mut [Vec<Vec<f64>>],
) -> Stages {
    let dim = sys.dim();
    ks.truncate(1);
    if let Some(alpha) = &tab.shu_osher {
        // low-storage Shu–Osher form (equal in exact arithmetic): Y1 = y0 + dt k0, then
        // Y_s = α_s y0 + (1 − α_s)(Y_{s−1} + dt f(Y_{s−1})) in place; each derivative is
        // dropped once its stage is formed
        combine(ys, &sys.y0(), dim, dt, &[1.0], ks, saved, None);
        ks.clear();
        for &a in &alpha[1..] {
            let mut k = RhsOutput::default();
            sys.stage_bytes(stage_bytes(ys, ks, saved));
            sys.eval(ys, &mut k);
            shu_osher_stage(ys, &sys.y0(), dim, dt, &k, a);
        }
        return Stages::Solved;
    }
    let stages = tab.stages();
    for s in 1..stages {
        // ys is about to be overwritten: keep the velocities of the stage it holds
        if s >= 2 {
            saved[s - 1] = ys[dim..2 * dim].to_vec();
        }
        combine(ys, &sys.y0(), dim, dt, &tab.a[s], ks, saved, None);
        let mut out = RhsOutput::default();
        sys.stage_bytes(stage_bytes(ys, ks, saved));
        sys.eval(ys, &mut out);
        ks.push(out);
    }
    Stages::Combine {
        alias: if stages >= 2 { Some(stages - 1) } else { None },
    }
}

/// The largest scaled error of one rank's particles and the particle that has it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ErrorEstimate {
    /// max over particles of |Δx|/H, |Δv|/(c_s + |v|) and |Δu|/max(|u|, c_s²) (not divided
    /// by the tolerance).
    pub worst: f64,
    /// Where it is (the first particle with the largest value; particle 0 and position if
    /// every error is 0).
    pub culprit: Culprit,
}

/// Error of the embedded solution over the particles of `y0`: Δ = dt Σ_j coef_j k_j
/// (positions: the stage velocities, as in [`combine`]), scaled per particle by its support
/// `h(i)` (position), c_s + |v| (velocity) and max(|u|, c_s²) (u), c_s from `ks[0].cs`. The
/// caller takes the maximum over ranks and divides by the tolerance.
#[allow(clippy::too_many_arguments)]
pub fn error_norm(
    y0: &[&[f64]],
    ys: &[Vec<f64>],
    dim: usize,
    dt: f64,
    coef: &[f64],
    ks: &[RhsOutput],
    saved: &[Vec<Vec<f64>>],
    alias: Option<usize>,
    h: impl Fn(usize) -> f64,
) -> ErrorEstimate {
    let cs = &ks[0].cs;
    let u0 = y0[2 * dim];
    let n = u0.len();
    let mut worst: f64 = 0.0;
    let mut who = (0, Quantity::Position);
    for i in 0..n {
        let mut ex = 0.0;
        let mut ev = 0.0;
        let mut vmag = 0.0;
        for d in 0..dim {
            let mut dxs = 0.0;
            let mut dvs = 0.0;
            for (j, &c) in coef.iter().enumerate() {
                let vel = if j == 0 {
                    y0[dim + d][i]
                } else if Some(j) == alias {
                    ys[dim + d][i]
                } else {
                    saved[j][d][i]
                };
                dxs += c * vel;
                dvs += c * ks[j].a[d][i];
            }
            ex += (dt * dxs).powi(2);
            ev += (dt * dvs).powi(2);
            vmag += y0[dim + d][i].powi(2);
        }
        let du: f64 = dt * coef.iter().zip(ks).map(|(c, k)| c * k.du[i]).sum::<f64>();
        // relative to u, or to c² (a specific energy) where u is 0 or small: barotropic
        // liquids (Tait, tabulated p(ρ)) start with u = 0 and need not carry any
        let eu = du.abs() / u0[i].abs().max(cs[i] * cs[i]).max(1e-300);
        let parts = [
            (ex.sqrt() / h(i), Quantity::Position),
            (
                ev.sqrt() / (cs[i] + vmag.sqrt()).max(1e-300),
                Quantity::Velocity,
            ),
            (eu, Quantity::Energy),
        ];
        for (e, what) in parts {
            if e > worst {
                worst = e;
                who = (i, what);
            }
        }
    }
    ErrorEstimate {
        worst,
        culprit: Culprit {
            particle: who.0,
            quantity: who.1,
        },
    }
}

#[cfg(test)]
mod tests;
