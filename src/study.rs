//! `jetsph study STUDY.toml`: error against run time over a grid of numerical settings.
//!
//! A study file names a base scene and its axes — resolution (the scene's `scene.resolution`
//! factor; reported as particles per unit length), neighbours per particle, kernel, integrator,
//! pair precision and CFL number — and an error measure against the scene's reference
//! solution (`[validation]`). Every combination is run (each as `--set` overrides on the base
//! scene), and the wall time, right-hand-side time, steps and error are recorded. The result is
//! written as `study.csv`, `study.md` (Markdown tables, including the resolution × neighbours
//! grid) and `error_vs_time.png` (log-log, one line per series along resolution, the Pareto
//! front of (wall time, error) marked), together with the convergence order fitted per numeric
//! axis: the least-squares slope p of ln e = c − p ln x, with x = particles per unit length,
//! neighbours, or 1/CFL (so p > 0 always means "the error falls as the setting is refined").
//! A `diagonal` axis adds (resolution, neighbours) pairs that refine both at once — the
//! paper's §2: a convergence study in SPH varies the smoothing length and the number of
//! interacting particles — and the order along them is fitted against particles per length.
//!
//! `[bounds]` in the study file states what a run must achieve (the largest error of any
//! combination, the range of each fitted order, and per `[[bounds.at]]` a tighter largest error
//! at one resolution factor such as the scene's default); `jetsph study` checks them after writing the
//! files and fails (exit code 1) when one does not hold, so `--quick` forms can run in CI.

use crate::config::{self, IntegratorKind, PairPrecisionChoice};
use crate::error::{Error, Result};
use crate::kernel::KernelKind;
use crate::particles::Field;
use crate::sim::Simulation;
use crate::validation::{self, Norm};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// A whole study file.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudyFile {
    /// `[study]`: name and base scene.
    pub study: StudyMeta,
    /// `[axes]`: the values of each setting to run (an empty or absent axis keeps the scene's).
    #[serde(default)]
    pub axes: Axes,
    /// `[quick]`: axes that replace those of `[axes]` with `--quick` (the CI form).
    #[serde(default)]
    pub quick: Axes,
    /// `[error]`: what is measured.
    pub error: ErrorSpec,
    /// `[bounds]`: what the study asserts.
    #[serde(default)]
    pub bounds: Bounds,
}

/// `[study]`
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudyMeta {
    /// Short name (default output folder `out/study_<name>`).
    pub name: String,
    /// Base scene file, relative to the study file.
    pub scene: PathBuf,
    /// Free text.
    #[serde(default)]
    pub description: String,
}

/// `[axes]` / `[quick]`: values per setting. Each is applied as a `--set` override.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Axes {
    /// `scene.resolution` factors (particle count × factor; spacing × factor^(−1/d)).
    #[serde(default)]
    pub resolution: Vec<f64>,
    /// `kernel.neighbours`: support radius over spacing, to the power d (the particle count
    /// inside the support on the lattice, up to a constant).
    #[serde(default)]
    pub neighbours: Vec<f64>,
    /// `kernel.kind`.
    #[serde(default)]
    pub kernel: Vec<KernelKind>,
    /// `time.integrator`.
    #[serde(default)]
    pub integrator: Vec<IntegratorKind>,
    /// `run.pair_precision`.
    #[serde(default)]
    pub pair_precision: Vec<PairPrecisionChoice>,
    /// `time.cfl`.
    #[serde(default)]
    pub cfl: Vec<f64>,
    /// `[resolution, neighbours]` pairs run as one more series (for every kernel, integrator,
    /// precision and CFL of the other axes) in which the neighbour count grows with the
    /// resolution: the paper's §2 point that SPH converges only when the smoothing length
    /// falls *and* the number of interacting particles N grows. At a fixed N the error keeps a
    /// discretisation part that does not fall with resolution; along such a diagonal (e.g.
    /// N ∝ (particles per length)^{d/2}, so H ∝ Δx^{1/2}) both parts vanish. Its order is
    /// fitted along particles per length as the axis `diagonal`. A pair that is already a
    /// point of the resolution × neighbours grid is run once.
    #[serde(default)]
    pub diagonal: Vec<[f64; 2]>,
}

/// What is measured at the end time.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Measure {
    /// Mean |f − f_exact| over the reference's error region.
    L1,
    /// Root mean square of f − f_exact.
    L2,
    /// Largest |f − f_exact|.
    Linf,
    /// Relative error of the shock radius, |r_s / r_s,exact − 1| (Sedov; half-height of the
    /// binned density profile, [`validation::sedov::measured_shock_radius`]).
    ShockRadius,
    /// Relative error of the kinetic-energy decay rate, |λ/λ_exact − 1| with
    /// λ = ln(KE(0)/KE(t))/t and λ_exact = 4νk² (Taylor–Green, [`validation::smooth`]).
    DecayRate,
}

/// Field a norm is taken of.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FieldName {
    /// Density.
    Rho,
    /// Pressure.
    P,
    /// x-velocity.
    Vx,
    /// Specific internal energy.
    U,
    /// Azimuthal velocity about the reference's centre (Gresho–Chan vortex).
    VPhi,
}

impl FieldName {
    fn name(self) -> &'static str {
        match self {
            FieldName::Rho => "rho",
            FieldName::P => "p",
            FieldName::Vx => "vx",
            FieldName::U => "u",
            FieldName::VPhi => "v_phi",
        }
    }
}

/// `[error]`
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ErrorSpec {
    /// Norm.
    pub measure: Measure,
    /// Field.
    #[serde(default = "default_field")]
    pub field: FieldName,
}

fn default_field() -> FieldName {
    FieldName::Rho
}

impl ErrorSpec {
    /// Label such as `L1(rho)`.
    pub fn label(&self) -> String {
        let n = match self.measure {
            Measure::L1 => "L1",
            Measure::L2 => "L2",
            Measure::Linf => "Linf",
            Measure::ShockRadius => return "|r_s/r_exact - 1|".into(),
            Measure::DecayRate => return "|rate/4nu k^2 - 1|".into(),
        };
        format!("{n}({})", self.field.name())
    }
}

/// `[bounds]`
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Bounds {
    /// Every run's error must be at most this.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_error: Option<f64>,
    /// Per axis name (`resolution`, `neighbours`, `cfl`, `diagonal`): [lo, hi] for every
    /// fitted order.
    #[serde(default)]
    pub order: BTreeMap<String, [f64; 2]>,
    /// Only series whose label contains this text are held to `order` (e.g. `"nb 4,"`: the
    /// scene's own support); all series when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub order_series: Option<String>,
    /// `[[bounds.at]]`: a tighter error bound for the runs at one resolution factor (e.g. the
    /// scene's default), where `max_error` must hold for the coarsest run too.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub at: Vec<PointBound>,
}

/// One `[[bounds.at]]` entry: every run at `resolution` (and at `neighbours`, where given) has
/// an error of at most `max_error`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointBound {
    /// Resolution factor of the runs held.
    pub resolution: f64,
    /// Neighbour count of the runs held (all when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub neighbours: Option<f64>,
    /// Largest error allowed there.
    pub max_error: f64,
}

/// How to run a study.
#[derive(Clone, Debug)]
pub struct StudyOptions {
    /// Use the `[quick]` axes.
    pub quick: bool,
    /// Output folder.
    pub out: PathBuf,
    /// Threads (None: the scene's `run.threads`).
    pub threads: Option<usize>,
    /// Progress bar / log lines.
    pub progress: bool,
}

/// One combination of settings (each `None` keeps the scene's value).
#[derive(Clone, Debug, Default)]
pub struct Combo {
    /// Resolution factor.
    pub resolution: Option<f64>,
    /// Neighbours.
    pub neighbours: Option<f64>,
    /// Kernel.
    pub kernel: Option<KernelKind>,
    /// Integrator.
    pub integrator: Option<IntegratorKind>,
    /// Pair precision.
    pub pair_precision: Option<PairPrecisionChoice>,
    /// CFL number.
    pub cfl: Option<f64>,
}

fn name_of<T: Serialize>(v: &T) -> String {
    match toml::Value::try_from(v) {
        Ok(toml::Value::String(s)) => s,
        Ok(other) => other.to_string(),
        Err(_) => "?".into(),
    }
}

impl Combo {
    /// The `--set` overrides of this combination, with the study key each comes from.
    pub fn overrides(&self) -> Vec<(String, String)> {
        let mut o = Vec::new();
        if let Some(r) = self.resolution {
            o.push(("resolution".into(), format!("scene.resolution={r}")));
        }
        if let Some(n) = self.neighbours {
            o.push(("neighbours".into(), format!("kernel.neighbours={n}")));
        }
        if let Some(k) = &self.kernel {
            o.push(("kernel".into(), format!("kernel.kind=\"{}\"", name_of(k))));
        }
        if let Some(i) = &self.integrator {
            o.push((
                "integrator".into(),
                format!("time.integrator=\"{}\"", name_of(i)),
            ));
        }
        if let Some(p) = &self.pair_precision {
            o.push((
                "pair_precision".into(),
                format!("run.pair_precision=\"{}\"", name_of(p)),
            ));
        }
        if let Some(c) = self.cfl {
            o.push(("cfl".into(), format!("time.cfl={c}")));
        }
        o
    }
}

/// All combinations of `axes`, resolution varying fastest (so a series is contiguous), then
/// the `diagonal` pairs not already in the grid. With only `diagonal` given (no resolution or
/// neighbours axis) the grid is left out.
pub fn combinations(axes: &Axes) -> Vec<Combo> {
    let grid =
        !(axes.resolution.is_empty() && axes.neighbours.is_empty() && !axes.diagonal.is_empty());
    fn opt<T: Clone>(v: &[T]) -> Vec<Option<T>> {
        if v.is_empty() {
            vec![None]
        } else {
            v.iter().cloned().map(Some).collect()
        }
    }
    let mut out = Vec::new();
    for cfl in opt(&axes.cfl) {
        for pp in opt(&axes.pair_precision) {
            for integ in opt(&axes.integrator) {
                for kernel in opt(&axes.kernel) {
                    for nb in opt(&axes.neighbours).into_iter().filter(|_| grid) {
                        for res in opt(&axes.resolution) {
                            out.push(Combo {
                                resolution: res,
                                neighbours: nb,
                                kernel,
                                integrator: integ,
                                pair_precision: pp,
                                cfl,
                            });
                        }
                    }
                    for &[res, nb] in &axes.diagonal {
                        let c = Combo {
                            resolution: Some(res),
                            neighbours: Some(nb),
                            kernel,
                            integrator: integ,
                            pair_precision: pp,
                            cfl,
                        };
                        let same = |o: &Combo| {
                            o.resolution == c.resolution
                                && o.neighbours == c.neighbours
                                && o.kernel == c.kernel
                                && o.integrator == c.integrator
                                && o.pair_precision == c.pair_precision
                                && o.cfl == c.cfl
                        };
                        if !out.iter().any(same) {
                            out.push(c);
                        }
                    }
                }
            }
        }
    }
    out
}

/// The measured result of one combination.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    /// Label of the series (all settings but resolution).
    pub series: String,
    /// Resolution factor.
    pub resolution: f64,
    /// Particles.
    pub particles: usize,
    /// Particles per unit length, (N / box volume)^(1/d).
    pub per_length: f64,
    /// Neighbours.
    pub neighbours: f64,
    /// Kernel name.
    pub kernel: String,
    /// Integrator name.
    pub integrator: String,
    /// Pair precision.
    pub pair_precision: String,
    /// CFL number.
    pub cfl: f64,
    /// Accepted steps.
    pub steps: u64,
    /// Wall time of set-up and time loop [s].
    pub wall_seconds: f64,
    /// Time inside right-hand sides [s].
    pub rhs_seconds: f64,
    /// Error measure.
    pub error: f64,
    /// On the Pareto front of (wall time, error).
    pub pareto: bool,
}

/// A fitted convergence order.
#[derive(Clone, Debug, Serialize)]
pub struct Order {
    /// Axis name.
    pub axis: String,
    /// The other settings of the series.
    pub series: String,
    /// Fitted order p (e ∝ x^−p).
    pub order: f64,
    /// Points in the fit.
    pub points: usize,
}

/// Everything a study measured.
#[derive(Clone, Debug)]
pub struct Report {
    /// Study name.
    pub name: String,
    /// Error label, e.g. `L1(rho)`.
    pub label: String,
    /// One row per combination, in run order.
    pub rows: Vec<Row>,
    /// Fitted orders.
    pub orders: Vec<Order>,
    /// Bound failures (empty: all hold).
    pub failures: Vec<String>,
}

/// Read and check a study file: unknown keys and bad values are reported with the file and
/// the dotted key, like scene files.
pub fn load(path: &Path) -> Result<StudyFile> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let value = toml::Value::Table(crate::config::parse_toml(&text, path)?);
    let st: StudyFile = serde_path_to_error::deserialize(value).map_err(|e| {
        let key = e.path().to_string();
        let msg = e.inner().message().trim().replace('\n', "; ");
        Error::config(path, if key == "." { "(top)".into() } else { key }, msg)
    })?;
    let bad = |k: &str, r: String| Err(Error::config(path, k, r));
    for (sec, axes) in [("axes", &st.axes), ("quick", &st.quick)] {
        for (name, vals) in [
            ("resolution", &axes.resolution),
            ("neighbours", &axes.neighbours),
            ("cfl", &axes.cfl),
        ] {
            if let Some((i, v)) = vals
                .iter()
                .enumerate()
                .find(|(_, v)| !(v.is_finite() && **v > 0.0))
            {
                return bad(
                    &format!("{sec}.{name}[{i}]"),
                    format!("must be a positive finite number, got {v}"),
                );
            }
        }
        if let Some((i, v)) = axes
            .diagonal
            .iter()
            .enumerate()
            .find(|(_, v)| !v.iter().all(|x| x.is_finite() && *x > 0.0))
        {
            return bad(
                &format!("{sec}.diagonal[{i}]"),
                format!("needs [resolution, neighbours], both positive, got {v:?}"),
            );
        }
    }
    if let Some(m) = st.bounds.max_error {
        if !(m.is_finite() && m > 0.0) {
            return bad("bounds.max_error", format!("must be positive, got {m}"));
        }
    }
    for (i, at) in st.bounds.at.iter().enumerate() {
        let ok = |x: f64| x.is_finite() && x > 0.0;
        if !(ok(at.resolution) && ok(at.max_error) && at.neighbours.is_none_or(ok)) {
            return bad(
                &format!("bounds.at[{i}]"),
                format!(
                    "resolution, max_error (and neighbours) must be positive, got {:?}",
                    at
                ),
            );
        }
    }
    for (axis, r) in &st.bounds.order {
        if !["resolution", "neighbours", "cfl", "diagonal"].contains(&axis.as_str()) {
            return bad(
                &format!("bounds.order.{axis}"),
                "unknown axis; choices: resolution, neighbours, cfl, diagonal".into(),
            );
        }
        if r[0].partial_cmp(&r[1]).is_none_or(|o| o.is_gt()) {
            return bad(
                &format!("bounds.order.{axis}"),
                format!("needs [lo, hi] with lo <= hi, got {r:?}"),
            );
        }
    }
    Ok(st)
}

/// The scene file a study names (relative to the study file).
pub fn scene_path(study_path: &Path, st: &StudyFile) -> PathBuf {
    study_path
        .parent()
        .unwrap_or_else(|| Path::new("."))
        .join(&st.study.scene)
}

/// Load the scene of one combination; a failure is reported against the study file's axis.
fn load_combo(study_path: &Path, st: &StudyFile, c: &Combo) -> Result<config::LoadedScene> {
    let scene = scene_path(study_path, st);
    let ov = c.overrides();
    let sets: Vec<String> = ov.iter().map(|o| o.1.clone()).collect();
    config::load(&scene, &sets).map_err(|e| match e {
        Error::Config { key, reason, .. } => {
            // which axis set that key (if any)
            let axis = ov
                .iter()
                .find(|(_, o)| o.split('=').next() == Some(key.as_str()))
                .map(|(a, o)| format!("axes.{a} ({o})"))
                .unwrap_or_else(|| "study.scene".into());
            Error::config(
                study_path,
                axis,
                format!("scene {}: key `{key}`: {reason}", scene.display()),
            )
        }
        Error::Io { source, .. } => Error::config(
            study_path,
            "study.scene",
            format!("cannot read {}: {source}", scene.display()),
        ),
        other => other,
    })
}

/// Whether [`measure`] can evaluate `spec` on this scene (it has a matching reference).
pub fn has_reference(scene: &config::Scene, spec: &ErrorSpec) -> bool {
    match &scene.validation {
        Some(config::Validation::Riemann { .. }) => {
            !matches!(spec.measure, Measure::ShockRadius | Measure::DecayRate)
                && spec.field != FieldName::VPhi
                && (validation::riemann_of(scene).is_some()
                    || validation::stiff_riemann_of(scene).is_some())
        }
        Some(config::Validation::Sedov { .. }) => {
            spec.measure != Measure::DecayRate
                && matches!(spec.field, FieldName::Rho | FieldName::P)
        }
        Some(config::Validation::TaylorGreen {}) => {
            spec.measure == Measure::DecayRate || spec.field == FieldName::Vx
        }
        Some(config::Validation::Gresho {}) => {
            !matches!(spec.measure, Measure::ShockRadius | Measure::DecayRate)
                && matches!(spec.field, FieldName::VPhi | FieldName::P)
        }
        Some(config::Validation::AcousticWave {}) => {
            !matches!(spec.measure, Measure::ShockRadius | Measure::DecayRate)
                && matches!(spec.field, FieldName::Rho | FieldName::Vx)
        }
        None => false,
    }
}

/// The signed shock-radius error r_s,measured / r_s,exact − 1 of a Sedov scene's state: the
/// half-height of the density profile binned at the mean spacing
/// ([`validation::sedov::measured_shock_radius`]) against the similarity solution.
pub fn sedov_shock_radius_error(sim: &Simulation) -> Result<f64> {
    let spec = ErrorSpec {
        measure: Measure::ShockRadius,
        field: FieldName::Rho,
    };
    sedov_signed(sim, &spec, None)
}

/// Sedov errors: the shock radius (relative) or a norm of ρ or p over r < 1.5 r_s.
fn sedov_measure(sim: &Simulation, spec: &ErrorSpec, norm: Option<Norm>) -> Result<f64> {
    Ok(sedov_signed(sim, spec, norm)?.abs())
}

/// [`sedov_measure`] with the shock radius's error signed (a norm is never negative).
fn sedov_signed(sim: &Simulation, spec: &ErrorSpec, norm: Option<Norm>) -> Result<f64> {
    let sc = &sim.scene;
    let Some(config::Validation::Sedov {
        center,
        energy,
        rho0,
    }) = &sc.validation
    else {
        unreachable!("sedov_measure on a scene without a sedov reference")
    };
    let gamma = match sc.fluids[0].eos {
        crate::eos::Eos::IdealGas { gamma } => gamma,
        _ => f64::NAN,
    };
    let d = sc.dim();
    let ex = validation::sedov::Sedov::new(d, gamma).map_err(Error::Other)?;
    let t = sim.t - sc.time.t_start;
    let n = sim.store.len();
    let cols = [Field::X, Field::Y, Field::Z];
    let r: Vec<f64> = (0..n)
        .map(|i| {
            (0..d)
                .map(|a| (sim.store.get(cols[a])[i] - center[a]).powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .collect();
    let rs = ex.shock_radius(*energy, *rho0, t);
    let col = if spec.field == FieldName::P {
        Field::P
    } else {
        Field::Rho
    };
    let f = sim.store.get(col);
    match norm {
        None => {
            let vol: f64 = (0..d)
                .map(|a| sc.domain.max[a] - sc.domain.min[a])
                .product();
            let bin = (vol / n as f64).powf(1.0 / d as f64);
            let m =
                validation::sedov::measured_shock_radius(&r, f, *rho0, bin).ok_or_else(|| {
                    Error::Other("Sedov: no shock found in the density profile".into())
                })?;
            Ok(m / rs - 1.0)
        }
        Some(norm) => {
            let exact = |ri: f64| {
                let (rho, _, p) = ex.at(ri, t, *energy, *rho0);
                if col == Field::P {
                    p
                } else {
                    rho
                }
            };
            Ok(validation::norm_error(&r, f, exact, [0.0, 1.5 * rs], norm))
        }
    }
}

/// Kinetic energy Σ ½ m |v|² of the particles.
pub fn kinetic_energy(sim: &Simulation) -> f64 {
    let m = sim.store.get(Field::M);
    let cols = [Field::Vx, Field::Vy, Field::Vz];
    let mut e = 0.0;
    for c in cols.iter().take(sim.scene.dim()) {
        let v = sim.store.get(*c);
        e += m.iter().zip(v).map(|(m, v)| 0.5 * m * v * v).sum::<f64>();
    }
    e
}

/// Errors against the smooth references of [`validation::smooth`] (Taylor–Green, Gresho–Chan,
/// acoustic wave); `ke0` is the kinetic energy at the start (for `decay_rate`).
fn smooth_measure(sim: &Simulation, spec: &ErrorSpec, ke0: f64) -> Result<f64> {
    use validation::smooth;
    let sc = &sim.scene;
    let t = sim.t - sc.time.t_start;
    let r0 = &sc.regions[0];
    let n = sim.store.len();
    let l: Vec<f64> = (0..sc.dim())
        .map(|a| sc.domain.max[a] - sc.domain.min[a])
        .collect();
    let x = sim.store.get(Field::X);
    let y = if sc.dim() > 1 {
        sim.store.get(Field::Y)
    } else {
        x
    };
    let norm = match spec.measure {
        Measure::L1 => Norm::L1,
        Measure::L2 => Norm::L2,
        Measure::Linf => Norm::Linf,
        Measure::ShockRadius | Measure::DecayRate => Norm::L1,
    };
    let bad = |what: &str| {
        Err(Error::config(
            &sim.file,
            "validation",
            format!("{what} is not measured against this reference"),
        ))
    };
    match (&sc.validation, &r0.perturbation) {
        (
            Some(config::Validation::TaylorGreen {}),
            Some(config::Perturbation::TaylorGreen { amplitude }),
        ) => {
            let nu = sc.fluids[0].viscosity.map(|v| v.shear).unwrap_or(0.0) / r0.rho;
            if spec.measure == Measure::DecayRate {
                let exact = smooth::taylor_green_decay_rate(nu, l[0]);
                let rate = (ke0 / kinetic_energy(sim)).ln() / t;
                return Ok((rate / exact - 1.0).abs());
            }
            if spec.field != FieldName::Vx {
                return bad(spec.field.name());
            }
            let vx = sim.store.get(Field::Vx);
            let d: Vec<f64> = (0..n)
                .map(|i| {
                    let (xi, yi) = (x[i] - sc.domain.min[0], y[i] - sc.domain.min[1]);
                    let (ex, _) = smooth::taylor_green_velocity(*amplitude, nu, l[0], xi, yi, t);
                    (vx[i] - ex).abs()
                })
                .collect();
            Ok(validation::norm_of(&d, norm))
        }
        (Some(config::Validation::Gresho {}), Some(config::Perturbation::Gresho { center })) => {
            if spec.field == FieldName::P && !sim.store.has(Field::P) {
                return bad("p (not stored by this scene)");
            }
            let (vx, vy) = (sim.store.get(Field::Vx), sim.store.get(Field::Vy));
            let p = if spec.field == FieldName::P {
                sim.store.get(Field::P)
            } else {
                vx
            };
            let d: Vec<f64> = (0..n)
                .map(|i| {
                    let (dx, dy) = (x[i] - center[0], y[i] - center[1]);
                    let r = dx.hypot(dy);
                    if spec.field == FieldName::P {
                        let ex = r0.p + smooth::gresho_p(r) - smooth::gresho_p_outside();
                        (p[i] - ex).abs()
                    } else {
                        let vphi = if r > 0.0 {
                            (dx * vy[i] - dy * vx[i]) / r
                        } else {
                            0.0
                        };
                        (vphi - smooth::gresho_v_phi(r)).abs()
                    }
                })
                .collect();
            Ok(validation::norm_of(&d, norm))
        }
        (
            Some(config::Validation::AcousticWave {}),
            Some(config::Perturbation::AcousticWave { amplitude }),
        ) => {
            let base = sim.file.parent().unwrap_or(Path::new("."));
            let mat =
                crate::eos::Material::from_eos(&sc.fluids[0].eos, base).map_err(Error::Other)?;
            let (_, c) = mat.p_cs(r0.rho, mat.u_from_p(r0.rho, r0.p));
            let (col, vel) = match spec.field {
                FieldName::Rho => (Field::Rho, false),
                FieldName::Vx => (Field::Vx, true),
                other => return bad(other.name()),
            };
            let f = sim.store.get(col);
            let d: Vec<f64> = (0..n)
                .map(|i| {
                    let rho = smooth::acoustic_rho(
                        r0.rho,
                        *amplitude,
                        c,
                        l[0],
                        x[i] - sc.domain.min[0],
                        t,
                    );
                    let ex = if vel { c * (rho / r0.rho - 1.0) } else { rho };
                    (f[i] - ex).abs()
                })
                .collect();
            Ok(validation::norm_of(&d, norm))
        }
        _ => bad(&spec.label()),
    }
}

/// The error of a finished simulation against its scene's reference; `ke0` is the kinetic
/// energy at the start (used by `decay_rate`).
pub fn measure(sim: &Simulation, spec: &ErrorSpec, ke0: f64) -> Result<f64> {
    let sc = &sim.scene;
    if matches!(
        sc.validation,
        Some(
            config::Validation::TaylorGreen {}
                | config::Validation::Gresho {}
                | config::Validation::AcousticWave {}
        )
    ) {
        return smooth_measure(sim, spec, ke0);
    }
    let norm = match spec.measure {
        Measure::L1 => Norm::L1,
        Measure::L2 => Norm::L2,
        Measure::Linf => Norm::Linf,
        Measure::ShockRadius => return sedov_measure(sim, spec, None),
        Measure::DecayRate => {
            return Err(Error::config(
                &sim.file,
                "validation",
                "decay_rate needs a taylor_green reference",
            ))
        }
    };
    if let Some(config::Validation::Sedov { .. }) = &sim.scene.validation {
        return sedov_measure(sim, spec, Some(norm));
    }
    let t = sim.t - sc.time.t_start;
    if let Some((ex, x0, range)) = validation::riemann_of(sc) {
        let gamma = match sc.fluids[0].eos {
            crate::eos::Eos::IdealGas { gamma } => gamma,
            _ => f64::NAN,
        };
        let x = sim.store.get(Field::X);
        let (col, f): (Field, Box<dyn Fn(f64) -> f64>) = match spec.field {
            FieldName::Rho => (Field::Rho, Box::new(|x| ex.at(x, t, x0).rho)),
            FieldName::P => (Field::P, Box::new(|x| ex.at(x, t, x0).p)),
            FieldName::Vx | FieldName::VPhi => (Field::Vx, Box::new(|x| ex.at(x, t, x0).u)),
            FieldName::U => (
                Field::U,
                Box::new(|x| {
                    let w = ex.at(x, t, x0);
                    w.p / ((gamma - 1.0) * w.rho)
                }),
            ),
        };
        return Ok(validation::norm_error(
            x,
            sim.store.get(col),
            f,
            range,
            norm,
        ));
    }
    if let Some((ex, x0, range)) = validation::stiff_riemann_of(sc) {
        // two materials (or a stiffened gas): ρ, p, v_x of the two-material solution; the
        // internal energy of the side's own EOS
        let x = sim.store.get(Field::X);
        let (l, r) = (
            sc.regions.iter().find(|r| r.max[0] <= x0 + 1e-12),
            sc.regions.iter().find(|r| r.min[0] >= x0 - 1e-12),
        );
        let eos_of = |reg: Option<&config::Region>| {
            reg.and_then(|reg| sc.fluids.iter().find(|f| f.name == reg.fluid))
                .map(|f| match f.eos {
                    crate::eos::Eos::IdealGas { gamma } => (gamma, 0.0),
                    crate::eos::Eos::StiffenedGas { gamma, p_inf } => (gamma, p_inf),
                    _ => (f64::NAN, f64::NAN),
                })
                .unwrap_or((f64::NAN, f64::NAN))
        };
        let (el, er) = (eos_of(l), eos_of(r));
        let f = |xi: f64| {
            let w = ex.at(xi, t, x0);
            match spec.field {
                FieldName::Rho => w.rho,
                FieldName::P => w.p,
                FieldName::Vx | FieldName::VPhi => w.u,
                FieldName::U => {
                    let (g, pi) = if w.left_material { el } else { er };
                    (w.p + g * pi) / ((g - 1.0) * w.rho)
                }
            }
        };
        let col = match spec.field {
            FieldName::Rho => Field::Rho,
            FieldName::P => Field::P,
            FieldName::Vx | FieldName::VPhi => Field::Vx,
            FieldName::U => Field::U,
        };
        return Ok(validation::norm_error(
            x,
            sim.store.get(col),
            f,
            range,
            norm,
        ));
    }
    Err(Error::config(
        &sim.file,
        "validation",
        "the study's error measure needs a reference solution: this scene has none",
    ))
}

/// Run one combination: (particles, steps, wall s, RHS s, error).
fn run_one(loaded: &config::LoadedScene, spec: &ErrorSpec) -> Result<(usize, u64, f64, f64, f64)> {
    let wall = Instant::now();
    let mut sim = Simulation::new(loaded)?;
    let ke0 = kinetic_energy(&sim);
    let t_end = loaded.scene.time.t_end;
    let max_steps = loaded.scene.time.max_steps.unwrap_or(u64::MAX);
    while sim.t < t_end && sim.step < max_steps {
        sim.advance(t_end)?;
    }
    sim.refresh_derived();
    let wall_s = wall.elapsed().as_secs_f64();
    let err = measure(&sim, spec, ke0)?;
    Ok((
        sim.store.len(),
        sim.step,
        wall_s,
        sim.eval.stats.seconds,
        err,
    ))
}

/// Least-squares slope of ln y against ln x (None with fewer than two distinct x or a
/// non-positive value).
pub fn log_slope(pts: &[(f64, f64)]) -> Option<f64> {
    if pts.len() < 2 || pts.iter().any(|p| !(p.0 > 0.0 && p.1 > 0.0)) {
        return None;
    }
    let l: Vec<(f64, f64)> = pts.iter().map(|p| (p.0.ln(), p.1.ln())).collect();
    let n = l.len() as f64;
    let mx = l.iter().map(|p| p.0).sum::<f64>() / n;
    let my = l.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = l.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = l.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    if sxx <= 0.0 || !sxy.is_finite() {
        return None;
    }
    Some(sxy / sxx)
}

/// Mark the Pareto front of (wall time, error): a row is on it when no other row is at least
/// as fast and at least as accurate and strictly better in one of the two.
pub fn mark_pareto(rows: &mut [Row]) {
    let pts: Vec<(f64, f64)> = rows.iter().map(|r| (r.wall_seconds, r.error)).collect();
    for (i, r) in rows.iter_mut().enumerate() {
        let (t, e) = pts[i];
        r.pareto = e.is_finite()
            && !pts
                .iter()
                .enumerate()
                .any(|(j, &(tj, ej))| j != i && tj <= t && ej <= e && (tj < t || ej < e));
    }
}

/// Fit the order of every numeric axis over every series along it, and along the `diagonal`
/// pairs (resolution and neighbours rising together; x = particles per length) for each
/// kernel, integrator, precision and CFL.
pub fn fit_orders(rows: &[Row], diagonal: &[[f64; 2]]) -> Vec<Order> {
    type Key = fn(&Row) -> String;
    type X = fn(&Row) -> f64;
    let axes: [(&str, X, Key); 3] = [
        ("resolution", |r| r.per_length, |r| r.series.clone()),
        (
            "neighbours",
            |r| r.neighbours,
            |r| {
                format!(
                    "res {}, {}, {}, {}, cfl {}",
                    r.resolution, r.kernel, r.integrator, r.pair_precision, r.cfl
                )
            },
        ),
        (
            "cfl",
            |r| 1.0 / r.cfl,
            |r| {
                format!(
                    "res {}, nb {}, {}, {}, {}",
                    r.resolution, r.neighbours, r.kernel, r.integrator, r.pair_precision
                )
            },
        ),
    ];
    let mut out = Vec::new();
    for (axis, x, key) in axes {
        let mut groups: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();
        for r in rows {
            groups.entry(key(r)).or_default().push((x(r), r.error));
        }
        for (series, pts) in groups {
            let mut xs: Vec<f64> = pts.iter().map(|p| p.0).collect();
            xs.sort_by(f64::total_cmp);
            xs.dedup();
            if xs.len() < 2 {
                continue;
            }
            if let Some(s) = log_slope(&pts) {
                out.push(Order {
                    axis: axis.into(),
                    series,
                    order: -s,
                    points: pts.len(),
                });
            }
        }
    }
    let mut groups: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();
    let on = |r: &Row| {
        diagonal
            .iter()
            .any(|&[res, nb]| r.resolution == res && r.neighbours == nb)
    };
    let pairs = diagonal
        .iter()
        .map(|[r, n]| format!("{r}:{n}"))
        .collect::<Vec<_>>()
        .join(" ");
    for r in rows.iter().filter(|r| on(r)) {
        let key = format!(
            "{}, nb rising (resolution:nb {pairs}), {}, {}, cfl {}",
            r.kernel, r.integrator, r.pair_precision, r.cfl
        );
        groups.entry(key).or_default().push((r.per_length, r.error));
    }
    for (series, pts) in groups {
        if pts.len() < 2 {
            continue;
        }
        if let Some(s) = log_slope(&pts) {
            out.push(Order {
                axis: "diagonal".into(),
                series,
                order: -s,
                points: pts.len(),
            });
        }
    }
    out
}

/// Check `[bounds]`: one message per failure.
pub fn check_bounds(b: &Bounds, rows: &[Row], orders: &[Order], label: &str) -> Vec<String> {
    let mut f = Vec::new();
    if let Some(m) = b.max_error {
        for r in rows {
            if r.error.partial_cmp(&m).is_none_or(|o| o.is_gt()) {
                f.push(format!(
                    "{label} = {:.4e} > bounds.max_error = {m:e} at {}, resolution {}",
                    r.error, r.series, r.resolution
                ));
            }
        }
    }
    for at in &b.at {
        let here = |r: &&Row| {
            (r.resolution / at.resolution - 1.0).abs() < 1e-9
                && at
                    .neighbours
                    .is_none_or(|n| (r.neighbours / n - 1.0).abs() < 1e-9)
        };
        for r in rows.iter().filter(here) {
            if r.error.partial_cmp(&at.max_error).is_none_or(|o| o.is_gt()) {
                f.push(format!(
                    "{label} = {:.4e} > bounds.at (resolution {}) max_error = {:e} at {}",
                    r.error, at.resolution, at.max_error, r.series
                ));
            }
        }
    }
    for (axis, [lo, hi]) in &b.order {
        let held = |o: &&Order| {
            b.order_series
                .as_ref()
                .is_none_or(|f| o.series.contains(f.as_str()))
        };
        let of: Vec<&Order> = orders
            .iter()
            .filter(|o| &o.axis == axis)
            .filter(held)
            .collect();
        if of.is_empty() {
            f.push(format!(
                "bounds.order.{axis}: no order could be fitted (fewer than two values, or no series matches bounds.order_series?)"
            ));
        }
        for o in of {
            if !(o.order >= *lo && o.order <= *hi) {
                f.push(format!(
                    "order of {label} in {axis} = {:.3} outside bounds.order.{axis} = [{lo}, {hi}] ({})",
                    o.order, o.series
                ));
            }
        }
    }
    f
}

/// Run a study: every combination, then the files and the orders. Bound failures are in
/// [`Report::failures`] (the files are written either way).
pub fn run_study(study_path: &Path, opts: &StudyOptions) -> Result<Report> {
    let st = load(study_path)?;
    let axes = if opts.quick {
        merge(&st.axes, &st.quick)
    } else {
        st.axes.clone()
    };
    let combos = combinations(&axes);
    // load every combination first: a bad axis value fails before anything runs
    let mut scenes = Vec::with_capacity(combos.len());
    for c in &combos {
        let l = load_combo(study_path, &st, c)?;
        if !has_reference(&l.scene, &st.error) {
            return Err(Error::config(
                study_path,
                "error",
                format!(
                    "scene {} has no [validation] reference solution for {}",
                    l.file.display(),
                    st.error.label()
                ),
            ));
        }
        scenes.push(l);
    }
    let threads = opts.threads.unwrap_or(scenes[0].scene.run.threads);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| Error::Other(format!("cannot start {threads} threads: {e}")))?;
    let bar = if opts.progress && std::io::stderr().is_terminal() {
        let b = indicatif::ProgressBar::new(combos.len() as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{elapsed_precise} [{bar:40}] {pos}/{len} {msg}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        Some(b)
    } else {
        None
    };
    let label = st.error.label();
    let mut rows = Vec::with_capacity(combos.len());
    for (k, l) in scenes.iter().enumerate() {
        let sc = &l.scene;
        let d = sc.dim();
        let vol: f64 = (0..d)
            .map(|a| sc.domain.max[a] - sc.domain.min[a])
            .product();
        let kernel = name_of(&sc.kernel.kind);
        let integrator = name_of(&sc.time.integrator);
        let pp = name_of(&sc.run.pair_precision);
        let nb = sc.kernel.neighbours.unwrap_or(f64::NAN);
        let series = format!("{kernel}, nb {nb}, {integrator}, {pp}, cfl {}", sc.time.cfl);
        if let Some(b) = &bar {
            b.set_message(format!(
                "{series}, resolution {}",
                combos[k].resolution.unwrap_or(1.0)
            ));
        }
        let (n, steps, wall, rhs, err) = pool.install(|| run_one(l, &st.error))?;
        let row = Row {
            series,
            resolution: combos[k].resolution.unwrap_or(1.0),
            particles: n,
            per_length: (n as f64 / vol).powf(1.0 / d as f64),
            neighbours: nb,
            kernel,
            integrator,
            pair_precision: pp,
            cfl: sc.time.cfl,
            steps,
            wall_seconds: wall,
            rhs_seconds: rhs,
            error: err,
            pareto: false,
        };
        if let Some(b) = &bar {
            b.inc(1);
        } else if opts.progress {
            eprintln!(
                "[{}/{}] {}, resolution {}: {} particles, {} steps, {:.3} s, {label} = {:.4e}",
                k + 1,
                combos.len(),
                row.series,
                row.resolution,
                n,
                steps,
                wall,
                err
            );
        }
        rows.push(row);
    }
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    mark_pareto(&mut rows);
    let orders = fit_orders(&rows, &axes.diagonal);
    let failures = check_bounds(&st.bounds, &rows, &orders, &label);
    let report = Report {
        name: st.study.name.clone(),
        label,
        rows,
        orders,
        failures,
    };
    write_outputs(&report, &opts.out, opts.quick)?;
    Ok(report)
}

/// `[quick]` axes replace the `[axes]` of the same name.
fn merge(base: &Axes, quick: &Axes) -> Axes {
    fn pick<T: Clone>(b: &[T], q: &[T]) -> Vec<T> {
        if q.is_empty() { b } else { q }.to_vec()
    }
    Axes {
        resolution: pick(&base.resolution, &quick.resolution),
        neighbours: pick(&base.neighbours, &quick.neighbours),
        kernel: pick(&base.kernel, &quick.kernel),
        integrator: pick(&base.integrator, &quick.integrator),
        pair_precision: pick(&base.pair_precision, &quick.pair_precision),
        cfl: pick(&base.cfl, &quick.cfl),
        diagonal: pick(&base.diagonal, &quick.diagonal),
    }
}

/// `study.csv`: one line per run.
pub fn csv(report: &Report) -> String {
    let mut s = String::from(
        "series,resolution,particles,per_length,neighbours,kernel,integrator,pair_precision,cfl,steps,wall_seconds,rhs_seconds,error,pareto\n",
    );
    for r in &report.rows {
        let _ = writeln!(
            s,
            "\"{}\",{},{},{:.6},{},{},{},{},{},{},{:.6},{:.6},{:.6e},{}",
            r.series,
            r.resolution,
            r.particles,
            r.per_length,
            r.neighbours,
            r.kernel,
            r.integrator,
            r.pair_precision,
            r.cfl,
            r.steps,
            r.wall_seconds,
            r.rhs_seconds,
            r.error,
            r.pareto
        );
    }
    s
}

/// `study.md`: all runs, the resolution × neighbours grid(s) and the fitted orders.
pub fn markdown(report: &Report, quick: bool) -> String {
    let l = &report.label;
    let mut s = format!(
        "# Study `{}`{}\n\n## Runs\n\n| series | resolution | particles | per length | steps | wall s | RHS s | {l} | front |\n|---|---|---|---|---|---|---|---|---|\n",
        report.name,
        if quick { " (--quick)" } else { "" }
    );
    for r in &report.rows {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {:.1} | {} | {:.3} | {:.3} | {:.3e} | {} |",
            r.series,
            r.resolution,
            r.particles,
            r.per_length,
            r.steps,
            r.wall_seconds,
            r.rhs_seconds,
            r.error,
            if r.pareto { "●" } else { "" }
        );
    }
    // resolution × neighbours grids, one per (kernel, integrator, precision, cfl)
    let mut grids: BTreeMap<String, Vec<&Row>> = BTreeMap::new();
    for r in &report.rows {
        let k = format!(
            "{}, {}, {}, cfl {}",
            r.kernel, r.integrator, r.pair_precision, r.cfl
        );
        grids.entry(k).or_default().push(r);
    }
    for (k, rs) in grids {
        let mut res: Vec<f64> = rs.iter().map(|r| r.resolution).collect();
        let mut nbs: Vec<f64> = rs.iter().map(|r| r.neighbours).collect();
        for v in [&mut res, &mut nbs] {
            v.sort_by(f64::total_cmp);
            v.dedup();
        }
        let _ = write!(
            s,
            "\n## {l}, resolution × neighbours ({k})\n\n| resolution (particles/length) |"
        );
        for n in &nbs {
            let _ = write!(s, " nb {n} |");
        }
        s.push_str("\n|---|");
        s.push_str(&"---|".repeat(nbs.len()));
        s.push('\n');
        for rv in &res {
            let pl = rs
                .iter()
                .find(|r| r.resolution == *rv)
                .map(|r| r.per_length)
                .unwrap_or(f64::NAN);
            let _ = write!(s, "| {rv} ({pl:.0}) |");
            for n in &nbs {
                match rs
                    .iter()
                    .find(|r| r.resolution == *rv && r.neighbours == *n)
                {
                    Some(r) => {
                        let _ = write!(s, " {:.3e} ({:.2} s) |", r.error, r.wall_seconds);
                    }
                    None => s.push_str(" |"),
                }
            }
            s.push('\n');
        }
    }
    s.push_str("\n## Fitted convergence orders (e ∝ x^−p; x = particles per length, neighbours, 1/CFL; diagonal: particles per length with the neighbours rising)\n\n| axis | series | p | points |\n|---|---|---|---|\n");
    for o in &report.orders {
        let _ = writeln!(
            s,
            "| {} | {} | {:.3} | {} |",
            o.axis, o.series, o.order, o.points
        );
    }
    if !report.failures.is_empty() {
        s.push_str("\n## Bound failures\n\n");
        for f in &report.failures {
            let _ = writeln!(s, "- {f}");
        }
    }
    s
}

fn write_outputs(report: &Report, out: &Path, quick: bool) -> Result<()> {
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    crate::io::write_text(&out.join("study.csv"), &csv(report))?;
    crate::io::write_text(&out.join("study.md"), &markdown(report, quick))?;
    let mut series: BTreeMap<&str, Vec<(f64, f64)>> = BTreeMap::new();
    for r in &report.rows {
        series
            .entry(&r.series)
            .or_default()
            .push((r.wall_seconds, r.error));
    }
    let lines: Vec<crate::io::picture::LogSeries<'_>> = series
        .iter()
        .map(|(k, v)| crate::io::picture::LogSeries {
            label: k,
            points: v,
        })
        .collect();
    let mut front: Vec<(f64, f64)> = report
        .rows
        .iter()
        .filter(|r| r.pareto)
        .map(|r| (r.wall_seconds, r.error))
        .collect();
    front.sort_by(|a, b| a.0.total_cmp(&b.0));
    let png = out.join("error_vs_time.png");
    crate::io::picture::loglog_png(
        &png,
        &format!("{}: {} against wall time", report.name, report.label),
        "wall time [s]",
        &report.label,
        &lines,
        Some(("Pareto front", &front)),
        (1200, 800),
    )
    .map_err(|reason| Error::Output {
        path: png.clone(),
        reason,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(series: &str, t: f64, e: f64) -> Row {
        Row {
            series: series.into(),
            resolution: 1.0,
            particles: 1,
            per_length: 1.0,
            neighbours: 4.0,
            kernel: "k".into(),
            integrator: "i".into(),
            pair_precision: "f64".into(),
            cfl: 0.2,
            steps: 1,
            wall_seconds: t,
            rhs_seconds: t,
            error: e,
            pareto: false,
        }
    }

    #[test]
    fn slope_of_a_power_law_is_recovered() {
        let pts: Vec<(f64, f64)> = [10.0, 20.0, 40.0, 80.0]
            .iter()
            .map(|&x: &f64| (x, 3.0 * x.powf(-1.7)))
            .collect();
        let s = log_slope(&pts).unwrap();
        assert!((s + 1.7).abs() < 1e-12, "{s}");
        assert!(log_slope(&pts[..1]).is_none());
        assert!(log_slope(&[(1.0, 1.0), (2.0, 0.0)]).is_none());
    }

    #[test]
    fn pareto_front_keeps_only_undominated_runs() {
        let mut rows = vec![
            row("a", 1.0, 1e-2),
            row("a", 2.0, 5e-3),
            row("b", 1.5, 2e-2), // dominated by (1, 1e-2)
            row("b", 3.0, 5e-3), // dominated by (2, 5e-3)
            row("b", 4.0, 1e-3),
        ];
        mark_pareto(&mut rows);
        let on: Vec<bool> = rows.iter().map(|r| r.pareto).collect();
        assert_eq!(on, [true, true, false, false, true]);
    }

    #[test]
    fn combinations_vary_resolution_fastest() {
        let axes = Axes {
            resolution: vec![1.0, 2.0],
            neighbours: vec![4.0, 6.0, 8.0],
            ..Default::default()
        };
        let c = combinations(&axes);
        assert_eq!(c.len(), 6);
        assert_eq!(c[0].resolution, Some(1.0));
        assert_eq!(c[1].resolution, Some(2.0));
        assert_eq!(c[1].neighbours, Some(4.0));
        assert_eq!(c[2].neighbours, Some(6.0));
        assert!(c[0].kernel.is_none());
        let o = c[5].overrides();
        assert_eq!(o[0].1, "scene.resolution=2");
        assert_eq!(o[1].1, "kernel.neighbours=8");
    }

    /// Diagonal pairs join the grid once (a pair already in the grid is not run twice), and
    /// with no grid axes only the pairs run.
    #[test]
    fn diagonal_pairs_are_added_once() {
        let axes = Axes {
            resolution: vec![1.0, 2.0],
            neighbours: vec![20.0],
            diagonal: vec![[1.0, 20.0], [2.0, 40.0], [4.0, 80.0]],
            ..Default::default()
        };
        let c = combinations(&axes);
        let pairs: Vec<(Option<f64>, Option<f64>)> =
            c.iter().map(|c| (c.resolution, c.neighbours)).collect();
        assert_eq!(
            pairs,
            [
                (Some(1.0), Some(20.0)),
                (Some(2.0), Some(20.0)),
                (Some(2.0), Some(40.0)),
                (Some(4.0), Some(80.0))
            ]
        );
        let only = Axes {
            diagonal: vec![[1.0, 20.0], [2.0, 40.0]],
            kernel: vec![KernelKind::CubicSpline, KernelKind::WendlandC4],
            ..Default::default()
        };
        assert_eq!(combinations(&only).len(), 4);
    }

    /// The diagonal order is fitted over the pair rows only (x = particles per length), one
    /// per kernel; the fixed-neighbour series beside it keep their own orders.
    #[test]
    fn diagonal_order_is_fitted_over_the_pairs() {
        let mut rows = Vec::new();
        for (res, nb, e) in [
            (1.0, 20.0, 1e-2),
            (4.0, 20.0, 9e-3),
            (4.0, 40.0, 2.5e-3),
            (16.0, 80.0, 6.25e-4),
        ] {
            let mut r = row(&format!("k, nb {nb}"), 1.0, e);
            r.resolution = res;
            r.neighbours = nb;
            r.per_length = 10.0 * f64::sqrt(res);
            rows.push(r);
        }
        let diag = [[1.0, 20.0], [4.0, 40.0], [16.0, 80.0]];
        let orders = fit_orders(&rows, &diag);
        let d: Vec<&Order> = orders.iter().filter(|o| o.axis == "diagonal").collect();
        assert_eq!(d.len(), 1, "{orders:?}");
        assert_eq!(d[0].points, 3);
        assert!((d[0].order - 2.0).abs() < 1e-12, "{}", d[0].order);
        assert!(d[0].series.contains("nb rising"), "{}", d[0].series);
        let r: Vec<&Order> = orders.iter().filter(|o| o.axis == "resolution").collect();
        assert_eq!(r.len(), 1);
        assert!((r[0].order - (1e-2f64.ln() - 9e-3f64.ln()) / 2f64.ln()).abs() < 1e-12);
        assert!(fit_orders(&rows, &[]).iter().all(|o| o.axis != "diagonal"));
    }

    #[test]
    fn order_bounds_fail_outside_the_range() {
        let mut rows: Vec<Row> = [(100.0, 1e-2), (200.0, 5e-3), (400.0, 2.5e-3)]
            .iter()
            .map(|&(n, e)| {
                let mut r = row("s", n / 100.0, e);
                r.per_length = n;
                r.resolution = n / 100.0;
                r
            })
            .collect();
        let orders = fit_orders(&rows, &[]);
        let res: Vec<&Order> = orders.iter().filter(|o| o.axis == "resolution").collect();
        assert_eq!(res.len(), 1);
        assert!((res[0].order - 1.0).abs() < 1e-12);
        let mut b = Bounds::default();
        b.order.insert("resolution".into(), [0.5, 1.5]);
        assert!(check_bounds(&b, &rows, &orders, "L1").is_empty());
        b.order.insert("resolution".into(), [1.2, 1.5]);
        assert_eq!(check_bounds(&b, &rows, &orders, "L1").len(), 1);
        b.max_error = Some(4e-3);
        rows[0].error = 1e-2;
        assert_eq!(check_bounds(&b, &rows, &orders, "L1").len(), 3);
    }

    /// `[[bounds.at]]` holds only the runs at its resolution factor.
    #[test]
    fn point_bounds_hold_only_their_resolution() {
        let rows: Vec<Row> = [(1.0, 3e-2), (2.0, 8e-3)]
            .iter()
            .map(|&(res, e)| {
                let mut r = row("s", 1.0, e);
                r.resolution = res;
                r
            })
            .collect();
        let mut b = Bounds::default();
        b.at.push(PointBound {
            resolution: 2.0,
            neighbours: None,
            max_error: 1e-2,
        });
        assert!(check_bounds(&b, &rows, &[], "L1").is_empty());
        b.at[0].max_error = 5e-3;
        let f = check_bounds(&b, &rows, &[], "L1");
        assert_eq!(f.len(), 1, "{f:?}");
        assert!(f[0].contains("resolution 2"), "{f:?}");
        b.at[0].resolution = 3.0;
        assert!(check_bounds(&b, &rows, &[], "L1").is_empty());
    }
}
