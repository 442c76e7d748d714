//! Values that parse but make no sense: the valid range of each numerical parameter, stated
//! once here, next to the reason. `check` runs after the structural validation (which rejects
//! what is malformed) and after the fluids' EOS are loaded:
//!
//! * a value outside the range in which the pass or integrator that uses it works at all is
//!   **refused** ([`crate::Error::OutOfRange`]: file, key, value, range, why);
//! * a value in a doubtful band (it runs, but the result is known to degrade) is **warned**
//!   ([`Warning`], kept in [`super::LoadedScene::warnings`]; `jetsph check`, `run` and `resume`
//!   print them on stderr).
//!
//! | key | refused | warned | why |
//! |---|---|---|---|
//! | `time.cfl` | > [`CFL_LIMIT`] | > [`IntegratorKind::cfl_stable`] | stability region of the tableau |
//! | `time.dt_max` | < `time.dt_min` | | every step would collapse |
//! | `time.tolerance` | ≥ [`TOLERANCE_MAX`] | | a 100 % error accepts any step |
//! | `kernel.support` / `kernel.neighbours` | η ≤ [`ETA_MIN`]; more neighbours than particles; H wider than the box | η < [`ETA_ADVISED`] | kernel consistency |
//! | `hydro.artificial_viscosity.alpha`, `.beta` | | > [`AV_ALPHA_ADVISED`], [`AV_BETA_ADVISED`] | over-damping |
//! | `hydro.artificial_conductivity.alpha_u` | < 0 | > [`AV_ALPHA_ADVISED`] | anti-diffusion / smearing |
//! | `hydro.surface_tension[k].sigma` | ≤ 0 or not finite | | a negative σ makes the interface grow |
//! | `hydro.relaxation.rate`, `.until` | γ ≤ 0; `until` outside (t_start, t_end) | | damping amplifies / nothing left undamped |
//! | `hydro.density_diffusion.delta` | > [`DELTA_MAX`] | | no longer a correction |
//! | `output.snapshot_interval` | | > t_end − t_start | only the first and last are written |
//! | `validation.error_range` | outside the domain | | the norm is over particles |
//! | `nozzles[k].center` | opening outside the wall | | no particle enters |
//! | `run.rank_grid` | not 1 to `scene.dimension` counts ≥ 1; at the start of a decomposed run, a product other than the rank count ([`crate::domain::resolve_grid`]) | | a block per rank |
//! | `run.lane`, `run.pair_precision`, `run.pair_arithmetic` | a name not in `scalar`/`f64x4`/`f64x8`, `f64`/`f32`, `f64`/`f32` (refused when parsed) | | the lanes and precisions compiled in |
//! | `run.halo`, `run.halo_overlap` | a name not in `deep`/`thin`/`auto`, not a boolean (refused when parsed) | | the halo depths implemented (`crate::domain::thin`) |
//! | `regions[k].rho`, `nozzles[k].rho`, `fluids[k].eos.temperature` | off a tabulated EOS (`off_table = "error"`) | off the table (`"clamp"`, `"extrapolate"`) | the run stops / clamps or extrapolates |

use super::{IntegratorKind, Scene, Validation};
use crate::eos::{Eos, Material, OffTableChoice};
use crate::kernel::Kernel;

/// Largest CFL number (`time.cfl`, on the support radius) that any tableau here can take: far
/// above the measured stable range of every one of them (see [`IntegratorKind::cfl_stable`]).
pub const CFL_LIMIT: f64 = 2.0;

impl IntegratorKind {
    /// Largest CFL number at which the tableau runs stably, from measurement (`jetsph
    /// stability`'s bisection over [0.05, 1.6], README "Stability", and the long periodic
    /// runs): Heun's RK2 (and the midpoint rule, which has the same stability polynomial
    /// 1 + z + z²/2, no part of the imaginary axis) degrades above about 0.4, SSP-RK3 above
    /// about 1.3; RK4 and the error-controlled BS3(2) were stable up to the top of the
    /// measured range, 1.6. Above it `check` and `run` warn; above [`CFL_LIMIT`] they refuse.
    pub fn cfl_stable(self) -> f64 {
        match self {
            IntegratorKind::Rk2 | IntegratorKind::Midpoint => 0.4,
            IntegratorKind::SspRk3 | IntegratorKind::SspRk3LowStorage => 1.3,
            IntegratorKind::Rk4 | IntegratorKind::Bs32 => 1.6,
        }
    }
}

/// η = H/Δx at or below which the support holds no neighbour: the nearest lattice neighbours
/// sit on its edge, where W = 0, so every particle sees only itself (a summed density 4/3 of
/// the true one in 1-D with the cubic spline, 1.8 times in 2-D). Refused.
pub const ETA_MIN: f64 = 1.0;
/// η below which the kernel sum Σ_j W_ij V_j on a lattice misses 1 by more than about 2 %
/// (cubic spline: 2 % in 1-D, 5 % in 2-D at η = 1.5; 0.2 % at 1.75; exact at 2). Warned.
pub const ETA_ADVISED: f64 = 1.5;
/// Largest δ of density diffusion: the δ-SPH papers use 0.1 (Molteni & Colagrossi 2009,
/// Antuono et al. 2010); the term 2δ h c ∇²ρ adds a diffusion number of about δ·cfl·η²/2
/// per step, so above 1 it is no longer a small correction and can exceed the explicit limit.
pub const DELTA_MAX: f64 = 1.0;
/// Artificial viscosity α above which the scene is warned: three times the standard α = 1
/// (Monaghan 1992); the viscous pressure then dominates and smears every feature.
pub const AV_ALPHA_ADVISED: f64 = 3.0;
/// Artificial viscosity β above which the scene is warned: three times the standard β = 2.
pub const AV_BETA_ADVISED: f64 = 6.0;
/// Relative tolerance of the embedded pair's controller must be below this (100 %).
pub const TOLERANCE_MAX: f64 = 1.0;

/// A value that parses and runs but lies in a doubtful band: the key, its value, the advised
/// range and why.
#[derive(Clone, Debug, PartialEq)]
pub struct Warning {
    /// Dotted key path.
    pub key: String,
    /// The value (or the quantity derived from it, as the reason says).
    pub value: f64,
    /// The advised range.
    pub range: String,
    /// What goes wrong outside it.
    pub reason: String,
}

impl std::fmt::Display for Warning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "key `{}`: {} is outside the advised range {}: {}",
            self.key, self.value, self.range, self.reason
        )
    }
}

/// A value outside its valid range (becomes [`crate::Error::OutOfRange`]).
pub(super) type Refusal = Warning;

/// Neighbours inside a support of η spacings: 1-D 2η, 2-D πη², 3-D 4πη³/3.
fn neighbours_of(eta: f64, dim: usize) -> f64 {
    match dim {
        1 => 2.0 * eta,
        2 => std::f64::consts::PI * eta * eta,
        _ => 4.0 * std::f64::consts::PI * eta.powi(3) / 3.0,
    }
}

/// Σ_j W(|x_j|, H) Δx^d over a cubic lattice of unit spacing with H = η: the kernel sum a
/// particle of a uniform lattice sees (1 for a consistent kernel).
fn lattice_sum(kernel: &Kernel, eta: f64, dim: usize) -> f64 {
    debug_assert_eq!(kernel.dim, dim);
    kernel.lattice_sum(eta, [1.0; 3])
}

/// Check every range; the warnings when all values are valid, the first refusal otherwise.
/// `materials` are the fluids' loaded EOS, one per `[[fluids]]` entry.
pub(super) fn check(s: &Scene, materials: &[Material]) -> Result<Vec<Warning>, Refusal> {
    let mut warn = Vec::new();
    let item = |key: &str, value: f64, range: String, reason: String| Warning {
        key: key.to_string(),
        value,
        range,
        reason,
    };
    time(s, &mut warn, &item)?;
    kernel(s, &mut warn, &item)?;
    hydro(s, &mut warn, &item)?;
    let dur = s.time.t_end - s.time.t_start;
    let si = s.output.snapshot_interval;
    if si > dur {
        warn.push(item(
            "output.snapshot_interval",
            si,
            format!("[0, t_end − t_start = {dur:e}]"),
            "longer than the run: only the first and the last snapshot are written".into(),
        ));
    }
    places(s, &item)?;
    tables(s, materials, &mut warn, &item)?;
    Ok(warn)
}

type Item<'a> = dyn Fn(&str, f64, String, String) -> Warning + 'a;

fn time(s: &Scene, warn: &mut Vec<Warning>, item: &Item) -> Result<(), Refusal> {
    let t = &s.time;
    let stable = t.integrator.cfl_stable();
    let name = serde_name(&t.integrator);
    if t.cfl > CFL_LIMIT {
        return Err(item(
            "time.cfl",
            t.cfl,
            format!("(0, {CFL_LIMIT}]"),
            format!(
                "far beyond the stability region of every integrator (measured stable up to: rk2 and midpoint {}, ssp_rk3 {}, rk4 and bs32 {}); {name} is stable up to {stable}",
                IntegratorKind::Rk2.cfl_stable(),
                IntegratorKind::SspRk3.cfl_stable(),
                IntegratorKind::Rk4.cfl_stable()
            ),
        ));
    }
    if t.cfl > stable {
        warn.push(item(
            "time.cfl",
            t.cfl,
            format!("(0, {stable}]"),
            format!("beyond the measured stable CFL of {name}: the run may grow oscillations or stop (ssp_rk3 is stable up to {}, rk4 up to {})", IntegratorKind::SspRk3.cfl_stable(), IntegratorKind::Rk4.cfl_stable()),
        ));
    }
    if let Some(m) = t.dt_max {
        if m < t.dt_min {
            return Err(item(
                "time.dt_max",
                m,
                format!("[time.dt_min = {:e}, ∞)", t.dt_min),
                "below the step floor time.dt_min: the first step would collapse".into(),
            ));
        }
    }
    if t.tolerance >= TOLERANCE_MAX {
        return Err(item(
            "time.tolerance",
            t.tolerance,
            format!("(0, {TOLERANCE_MAX})"),
            "a relative error of 100 % or more accepts every step: the controller does nothing"
                .into(),
        ));
    }
    Ok(())
}

/// The scene-file name of a unit enum variant (`rk2`, `ssp_rk3`, ...).
fn serde_name<T: serde::Serialize>(v: &T) -> String {
    toml::Value::try_from(v)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_else(|| "?".into())
}

fn kernel(s: &Scene, warn: &mut Vec<Warning>, item: &Item) -> Result<(), Refusal> {
    let dim = s.dim();
    let dx = s.spacing0();
    let eta = s.eta();
    // the key the user set, and the support or count expressed in its units
    let (key, value, unit) = match (s.kernel.support, s.kernel.neighbours) {
        (Some(h), _) => ("kernel.support", h, dx),
        (_, nb) => ("kernel.neighbours", nb.unwrap_or(0.0), f64::NAN),
    };
    let in_units = |eta: f64| {
        if key == "kernel.support" {
            eta * unit
        } else {
            neighbours_of(eta, dim)
        }
    };
    // four significant digits, printed plainly (360, not 3.6000e2)
    let fmt = |v: f64| format!("{}", format!("{v:.3e}").parse::<f64>().unwrap_or(v));
    let nb = neighbours_of(eta, dim);
    let particles: usize = s
        .regions
        .iter()
        .map(|r| r.counts(dim).iter().product::<usize>())
        .sum();
    if eta <= ETA_MIN {
        return Err(item(
            key,
            value,
            format!("({}, ∞)", fmt(in_units(ETA_MIN))),
            format!("the support H = {:.4e} is at most the particle spacing {dx:.4e} (η = {eta:.3}): it holds no neighbour, every particle sees only itself", eta * dx),
        ));
    }
    if nb > particles as f64 {
        let eta_max = match dim {
            1 => particles as f64 / 2.0,
            2 => (particles as f64 / std::f64::consts::PI).sqrt(),
            _ => (3.0 * particles as f64 / (4.0 * std::f64::consts::PI)).cbrt(),
        };
        return Err(item(
            key,
            value,
            format!("({}, {}]", fmt(in_units(ETA_MIN)), fmt(in_units(eta_max))),
            format!(
                "the support holds {nb:.4e} neighbours but the scene has {particles} particles"
            ),
        ));
    }
    let h = s.max_support();
    for a in 0..dim {
        let len = s.domain.max[a] - s.domain.min[a];
        if h > len {
            return Err(item(
                key,
                value,
                format!(
                    "({}, {}]",
                    fmt(in_units(ETA_MIN)),
                    fmt(in_units(eta * len / h))
                ),
                format!(
                    "the support H = {h:.4e} is wider than the domain along axis {a} ({len:.4e})"
                ),
            ));
        }
    }
    if eta < ETA_ADVISED {
        let sum = lattice_sum(&Kernel::new(s.kernel.kind, dim), eta, dim);
        warn.push(item(
            key,
            value,
            format!("[{}, ∞)", fmt(in_units(ETA_ADVISED))),
            format!("η = H/Δx = {eta:.3} < {ETA_ADVISED}: too few neighbours for a consistent kernel (its sum over the initial lattice is {sum:.4} instead of 1)"),
        ));
    }
    Ok(())
}

fn hydro(s: &Scene, warn: &mut Vec<Warning>, item: &Item) -> Result<(), Refusal> {
    if let Some(av) = &s.hydro.artificial_viscosity {
        for (k, v, top, std) in [
            ("alpha", av.alpha, AV_ALPHA_ADVISED, 1.0),
            ("beta", av.beta, AV_BETA_ADVISED, 2.0),
        ] {
            if v > top {
                warn.push(item(
                    &format!("hydro.artificial_viscosity.{k}"),
                    v,
                    format!("[0, {top}]"),
                    format!("more than three times the standard {k} = {std} (Monaghan 1992): the artificial viscosity dominates the pressure force and smears every feature"),
                ));
            }
        }
    }
    if let Some(ac) = &s.hydro.artificial_conductivity {
        if ac.alpha_u < 0.0 || ac.alpha_u.is_nan() {
            return Err(item(
                "hydro.artificial_conductivity.alpha_u",
                ac.alpha_u,
                "[0, ∞)".into(),
                "a negative conductivity sharpens u instead of smoothing it".into(),
            ));
        }
        if ac.alpha_u > AV_ALPHA_ADVISED {
            warn.push(item(
                "hydro.artificial_conductivity.alpha_u",
                ac.alpha_u,
                format!("[0, {AV_ALPHA_ADVISED}]"),
                "more than three times Price's (2008) α_u = 1: the conductivity smears u far from contacts".into(),
            ));
        }
    }
    for (k, st) in s.hydro.surface_tension.iter().flatten().enumerate() {
        if !(st.sigma > 0.0 && st.sigma.is_finite()) {
            return Err(item(
                &format!("hydro.surface_tension[{k}].sigma"),
                st.sigma,
                "(0, ∞)".into(),
                "surface tension pulls an interface together only with σ > 0 (σ = 0: leave the entry out)".into(),
            ));
        }
    }
    if let Some(r) = &s.hydro.relaxation {
        if !(r.rate > 0.0 && r.rate.is_finite()) {
            return Err(item(
                "hydro.relaxation.rate",
                r.rate,
                "(0, ∞)".into(),
                "the damping −γ v relaxes only with γ > 0 (γ < 0 amplifies every motion)".into(),
            ));
        }
        let (t0, t1) = (s.time.t_start, s.time.t_end);
        if !(r.until > t0 && r.until < t1) {
            return Err(item(
                "hydro.relaxation.until",
                r.until,
                format!("(t_start, t_end) = ({t0:e}, {t1:e})"),
                "the relaxation must end inside the run, or nothing undamped is left to measure"
                    .into(),
            ));
        }
    }
    if let Some(dd) = &s.hydro.density_diffusion {
        if dd.delta > DELTA_MAX {
            return Err(item(
                "hydro.density_diffusion.delta",
                dd.delta,
                format!("(0, {DELTA_MAX}]"),
                "δ-SPH uses δ = 0.1 (Molteni & Colagrossi 2009); above 1 the diffusion 2δ h c ∇²ρ is no longer a correction and can exceed the explicit step's limit".into(),
            ));
        }
    }
    Ok(())
}

/// Places that must lie in the domain: the error range of a Riemann reference, nozzle openings.
fn places(s: &Scene, item: &Item) -> Result<(), Refusal> {
    let d = &s.domain;
    if let Some(Validation::Riemann { error_range, .. }) = &s.validation {
        for v in error_range {
            if *v < d.min[0] || *v > d.max[0] {
                return Err(item(
                    "validation.error_range",
                    *v,
                    format!(
                        "[domain.min[0] = {}, domain.max[0] = {}]",
                        d.min[0], d.max[0]
                    ),
                    "the error is measured over the particles, which stay inside the domain".into(),
                ));
            }
        }
    }
    for (k, nz) in s.nozzles.iter().enumerate() {
        for (j, c) in nz.center.iter().enumerate() {
            let a = j + 1;
            let (lo, hi) = (d.min[a] - nz.radius, d.max[a] + nz.radius);
            if *c <= lo || *c >= hi {
                return Err(item(
                    &format!("nozzles[{k}].center"),
                    *c,
                    format!("(domain.min[{a}] − radius = {lo}, domain.max[{a}] + radius = {hi})"),
                    "the opening lies outside the lower-x wall: no particle would enter".into(),
                ));
            }
        }
    }
    Ok(())
}

/// Initial states of tabulated fluids inside their tables.
fn tables(
    s: &Scene,
    materials: &[Material],
    warn: &mut Vec<Warning>,
    item: &Item,
) -> Result<(), Refusal> {
    for (k, (f, m)) in s.fluids.iter().zip(materials).enumerate() {
        let (
            Eos::Tabulated {
                off_table,
                cavitation_pressure,
                ..
            },
            Material::Tabulated { table, t },
        ) = (&f.eos, m)
        else {
            continue;
        };
        if let Some(p_cav) = *cavitation_pressure {
            let key = format!("fluids[{k}].eos.cavitation_pressure");
            if *off_table != OffTableChoice::Extrapolate {
                return Err(item(
                    &key,
                    p_cav,
                    "off_table = \"extrapolate\"".into(),
                    "a cavitation pressure floors the Tait extrapolation below the table, so it \
                     needs off_table = \"extrapolate\" (with \"clamp\" the pressure never goes \
                     below the table's edge)"
                        .into(),
                ));
            }
            let (p_lo, _) = table.edge_pressures(*t);
            if !(p_cav.is_finite() && p_cav < p_lo) {
                return Err(item(
                    &key,
                    p_cav,
                    format!("below {p_lo} Pa"),
                    format!(
                        "the cavitation pressure must lie below the pressure of fluid `{}`'s \
                         table at its low-density edge (there the table itself holds)",
                        f.name
                    ),
                ));
            }
        }
        let mut off = |key: String, v: f64, (lo, hi): (f64, f64), what: &str| {
            let w = item(
                &key,
                v,
                format!("[{lo}, {hi}]"),
                format!("off the {what} range of fluid `{}`'s EOS table", f.name),
            );
            if *off_table == OffTableChoice::Error {
                Err(Refusal {
                    reason: format!(
                        "{} (off_table = \"error\": the first lookup would stop the run)",
                        w.reason
                    ),
                    ..w
                })
            } else {
                let how = match off_table {
                    OffTableChoice::Extrapolate => "\"extrapolate\": Tait past the edge",
                    _ => "\"clamp\": evaluated at the edge",
                };
                warn.push(Warning {
                    reason: format!("{} (off_table = {how})", w.reason),
                    ..w
                });
                Ok(())
            }
        };
        let inside = |v: f64, (lo, hi): (f64, f64)| v >= lo && v <= hi;
        if let Some(tr) = table.t_range() {
            if !inside(*t, tr) {
                off(
                    format!("fluids[{k}].eos.temperature"),
                    *t,
                    tr,
                    "temperature",
                )?;
            }
        }
        let rr = table.rho_range();
        for (i, r) in s.regions.iter().enumerate() {
            if r.fluid == f.name && !inside(r.rho, rr) {
                off(format!("regions[{i}].rho"), r.rho, rr, "density")?;
            }
        }
        for (i, nz) in s.nozzles.iter().enumerate() {
            if nz.fluid == f.name && !inside(nz.rho, rr) {
                off(format!("nozzles[{i}].rho"), nz.rho, rr, "density")?;
            }
        }
    }
    Ok(())
}
