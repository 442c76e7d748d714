//! `jetsph stability`: a suite of hard scenes (strong shocks, near vacuum, large density and
//! mass ratios, stiff liquids, viscous-limited steps, the Diesel jet, a long periodic run), each
//! run to its end and judged **stable** or not, with the conservation errors, the smallest and
//! median step, rejected steps, and, by bisection over the CFL number, the largest stable CFL
//! of each integrator (RK2, SSP-RK3, RK4 and the embedded pair BS3(2)).
//!
//! A case is a scene file under `configs/stability/` with a `[stability]` section
//! ([`CaseSpec`]). A run is **stable** when it reaches its end time (or `time.max_steps`)
//! without a non-finite value, a non-positive evolved density or volume, or a step collapse
//! ([`crate::Error::NonFinite`], [`crate::Error::NonPositive`], [`crate::Error::StepCollapse`]),
//! with the mass, momentum and energy errors within the
//! case's bounds, no particle outside the domain, and, where the case bounds it, no particle
//! further than `max_penetration` support radii from every particle of its own fluid (a
//! particle that crossed an interface deeper than that). `[[stability.variants]]` rows re-run
//! the case with `--set` overrides, e.g. with a remedy switched on. A case with `max_*_change`
//! bounds (the jets) bisects on accuracy too: a probe passes only within those bounds of a
//! reference probe, RK4 at a quarter of the case's CFL ([`reference`]).

pub mod reference;

use crate::config::{self, IntegratorKind, LoadedScene};
use crate::error::{Error, Result};
use crate::particles::Field;
use crate::sim::{Kind, Simulation};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Exit code of `jetsph stability` when a case misses its expected outcome.
pub const EXIT_EXPECTATION: i32 = 5;

pub use crate::config::{CaseSpec, Expect, Variant};

/// The integrators whose largest stable CFL is bisected.
pub const INTEGRATORS: [IntegratorKind; 4] = [
    IntegratorKind::Rk2,
    IntegratorKind::SspRk3,
    IntegratorKind::Rk4,
    IntegratorKind::Bs32,
];

/// Name of an integrator as in scene files.
pub fn integrator_name(k: IntegratorKind) -> &'static str {
    match k {
        IntegratorKind::Rk2 => "rk2",
        IntegratorKind::Midpoint => "midpoint",
        IntegratorKind::SspRk3 => "ssp_rk3",
        IntegratorKind::SspRk3LowStorage => "ssp_rk3_low_storage",
        IntegratorKind::Rk4 => "rk4",
        IntegratorKind::Bs32 => "bs32",
    }
}

/// The measurements of one run.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Trial {
    /// Stable by the case's criteria.
    pub stable: bool,
    /// Why not (empty when stable): the diagnosis of the failure.
    pub reason: String,
    /// Particles at the end.
    pub particles: usize,
    /// Accepted steps.
    pub steps: u64,
    /// Rejected steps.
    pub rejected: u64,
    /// Simulated time reached [s].
    pub t: f64,
    /// Smallest accepted step [s].
    pub dt_min: f64,
    /// Median accepted step [s].
    pub dt_median: f64,
    /// Mass, momentum and energy errors (relative; see `Simulation::conservation_errors`).
    pub errors: [f64; 3],
    /// Largest distance to the nearest particle of the same fluid, in support radii
    /// (multi-fluid scenes).
    pub penetration: Option<f64>,
    /// Wall time [s].
    pub wall_s: f64,
    /// Jet tip, peak speed and liquid-floor share at the end.
    pub outcome: reference::Outcome,
}

/// Largest stable CFL number found by bisection.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CflMax {
    /// Not measured.
    NotRun,
    /// Stable at the top of the search range.
    AtLeast(f64),
    /// Unstable at the bottom of the search range.
    Below(f64),
    /// Largest stable value tested (the next tested value above it was unstable).
    Value(f64),
}

impl std::fmt::Display for CflMax {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CflMax::NotRun => write!(f, "–"),
            CflMax::AtLeast(v) => write!(f, "≥ {v:.2}"),
            CflMax::Below(v) => write!(f, "< {v:.2}"),
            CflMax::Value(v) => write!(f, "{v:.2}"),
        }
    }
}

/// One row of the table: a case or a variant of it.
#[derive(Clone, Debug)]
pub struct Row {
    /// Scene name.
    pub case: String,
    /// `as written` or the variant's name.
    pub variant: String,
    /// The case's label.
    pub label: String,
    /// Expected outcome.
    pub expect: Expect,
    /// The run at the scene's own integrator and CFL.
    pub trial: Trial,
    /// Largest stable CFL per integrator ([`INTEGRATORS`] order); with reference bounds, the
    /// largest within them.
    pub cfl: Vec<CflMax>,
    /// The reference probe of the bisection and its CFL (cases with `max_*_change` bounds).
    pub reference: Option<(f64, Trial)>,
    /// The case's tip, peak-speed, floor-share and energy-change bounds against it.
    pub spec_bounds: [Option<f64>; 4],
}

impl Row {
    /// True when the outcome is the expected one.
    pub fn as_expected(&self) -> bool {
        self.trial.stable == (self.expect == Expect::Stable)
    }
}

/// How to run the suite.
#[derive(Clone, Debug)]
pub struct Options {
    /// Folder of the case files.
    pub dir: PathBuf,
    /// Output folder for `stability.md` and `stability.csv`.
    pub out: PathBuf,
    /// Only the cases marked `quick`, with their `quick_set` overrides, no bisection.
    pub quick: bool,
    /// Bisection steps after the two ends of the CFL range.
    pub bisect_steps: usize,
    /// Only cases whose scene name contains this.
    pub filter: Option<String>,
    /// Print a line per run.
    pub progress: bool,
}

/// Bottom and top of the CFL search range.
pub const CFL_RANGE: (f64, f64) = (0.05, 1.6);

/// Run a scene with overrides to its end, judge it by `spec`, and measure it. Only an error
/// in the scene (bad file or override) is an `Err`; a failed run is an unstable [`Trial`].
pub fn trial(path: &Path, overrides: &[String], spec: &CaseSpec) -> Result<Trial> {
    let loaded = config::load(path, overrides)?;
    let wall = Instant::now();
    let mut sim = Simulation::new(&loaded)?;
    let mut tr = Trial::default();
    if let Err(e) = run_to_end(&mut sim, &loaded) {
        tr.reason = e.to_string();
    }
    tr.particles = sim.store.len();
    tr.steps = sim.step;
    tr.rejected = sim.rejected;
    tr.t = sim.t;
    let mut dts = sim.dts.clone();
    dts.sort_by(|a, b| a.total_cmp(b));
    tr.dt_min = dts.first().copied().unwrap_or(0.0);
    tr.dt_median = dts.get(dts.len() / 2).copied().unwrap_or(0.0);
    let (dm, dp, de) = sim.conservation_errors();
    tr.errors = [dm, dp, de];
    tr.penetration = penetration(&sim);
    tr.outcome = reference::outcome(&sim);
    if tr.reason.is_empty() {
        tr.reason = judge(&sim, &tr, spec);
    }
    tr.stable = tr.reason.is_empty();
    tr.wall_s = wall.elapsed().as_secs_f64();
    Ok(tr)
}

fn run_to_end(sim: &mut Simulation, loaded: &LoadedScene) -> Result<()> {
    let t_end = loaded.scene.time.t_end;
    let max_steps = loaded.scene.time.max_steps.unwrap_or(u64::MAX);
    while sim.t < t_end && sim.step < max_steps {
        sim.advance(t_end)?;
        if crate::checkpoint::stop_requested() {
            return Err(Error::TrialInterrupted {
                file: loaded.file.clone(),
                step: sim.step,
                time: sim.t,
            });
        }
    }
    Ok(())
}

/// The criteria past a run that ended: bounds, domain, penetration. Empty when all hold.
fn judge(sim: &Simulation, tr: &Trial, spec: &CaseSpec) -> String {
    let names = ["mass", "momentum", "energy"];
    let bounds = [
        spec.max_mass_error,
        spec.max_momentum_error,
        spec.max_energy_error,
    ];
    for k in 0..3 {
        if let Some(b) = bounds[k] {
            if tr.errors[k].is_nan() || tr.errors[k] > b {
                return format!(
                    "{} error {:.3e} exceeds the bound {b:e} at t = {:e}",
                    names[k], tr.errors[k], sim.t
                );
            }
        }
    }
    if let Some(msg) = outside_domain(sim) {
        return msg;
    }
    if let (Some(b), Some(p)) = (spec.max_penetration, tr.penetration) {
        if p > b {
            return format!(
                "interface penetration: a particle lies {p:.2} support radii from its own fluid (bound {b}) at t = {:e}",
                sim.t
            );
        }
    }
    String::new()
}

/// A free particle outside the domain box on a non-periodic axis: a message naming it.
fn outside_domain(sim: &Simulation) -> Option<String> {
    let dim = sim.dim();
    let d = &sim.scene.domain;
    let kind = sim
        .store
        .has(Field::Kind)
        .then(|| sim.store.col(Field::Kind).u64());
    for a in 0..dim {
        if d.boundary[a] == config::BoundaryKind::Periodic {
            continue;
        }
        let tol = 1e-9 * (d.max[a] - d.min[a]);
        let x = sim.store.get(Field::pos(a));
        for i in 0..x.len() {
            if kind.is_some_and(|k| k[i] != Kind::Free.code()) {
                continue; // nozzle buffer particles sit outside by design
            }
            if x[i].is_nan() || x[i] < d.min[a] - tol || x[i] > d.max[a] + tol {
                return Some(format!(
                    "particle id {} left the domain on axis {a}: position {:?} at t = {:e}",
                    sim.store.ids()[i],
                    sim.position_of(i),
                    sim.t
                ));
            }
        }
    }
    None
}

/// Largest distance from a free particle to the nearest particle of its own fluid, in support
/// radii (multi-fluid scenes; `None` otherwise). Particles are in sort (slab, Morton) order,
/// so the search walks outwards in index from each particle and stops at the first one of
/// its fluid within a support radius; only a particle isolated in another fluid costs O(N).
pub fn penetration(sim: &Simulation) -> Option<f64> {
    if !sim.store.has(Field::Fluid) {
        return None;
    }
    let dim = sim.dim();
    let n = sim.store.len();
    let fl = sim.store.col(Field::Fluid).u64();
    let kind = sim
        .store
        .has(Field::Kind)
        .then(|| sim.store.col(Field::Kind).u64());
    let geo = &sim.eval.geo;
    let pos: Vec<&[f64]> = (0..dim).map(|d| sim.store.get(Field::pos(d))).collect();
    let r2 = |i: usize, j: usize| -> f64 {
        (0..dim)
            .map(|d| geo.delta(d, pos[d][i], pos[d][j]).powi(2))
            .sum()
    };
    let mut worst: f64 = 0.0;
    for i in 0..n {
        if kind.is_some_and(|k| k[i] != Kind::Free.code()) {
            continue;
        }
        let h = sim.h_of(i);
        let mut best = f64::INFINITY;
        for off in 1..n {
            let mut found = false;
            for j in [i.checked_sub(off), Some(i + off).filter(|&j| j < n)]
                .into_iter()
                .flatten()
            {
                if fl[j] == fl[i] && kind.is_none_or(|k| k[j] == Kind::Free.code()) {
                    best = best.min(r2(i, j));
                    found |= best < h * h;
                }
            }
            if found {
                break;
            }
        }
        if best.is_finite() {
            worst = worst.max(best.sqrt() / h);
        }
    }
    Some(worst)
}

/// Largest stable CFL of `integrator` for a case: the top of [`CFL_RANGE`], then the bottom,
/// then `steps` geometric bisections; each probe is a full [`trial`] with `base` overrides.
/// With a `reference` run a probe passes only when it is stable and within the case's
/// `max_*_change` bounds of it ([`reference::judge_against`]).
pub fn bisect_cfl(
    path: &Path,
    base: &[String],
    spec: &CaseSpec,
    integrator: IntegratorKind,
    steps: usize,
    reference: Option<&Trial>,
) -> Result<CflMax> {
    let probe = |cfl: f64| -> Result<bool> {
        let mut o = base.to_vec();
        o.push(format!("time.cfl={cfl}"));
        o.push(format!(
            "time.integrator=\"{}\"",
            integrator_name(integrator)
        ));
        let tr = trial(path, &o, spec)?;
        Ok(tr.stable
            && reference.is_none_or(|r| self::reference::judge_against(&tr, r, spec).is_empty()))
    };
    let (mut lo, mut hi) = CFL_RANGE;
    if probe(hi)? {
        return Ok(CflMax::AtLeast(hi));
    }
    if !probe(lo)? {
        return Ok(CflMax::Below(lo));
    }
    for _ in 0..steps {
        let mid = (lo * hi).sqrt();
        if probe(mid)? {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(CflMax::Value(lo))
}

/// The case files of a folder, sorted by name.
pub fn case_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| Error::io(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    Ok(files)
}

/// Run the suite: every case (and variant) once, then the CFL bisection, and write
/// `stability.md` and `stability.csv` under `opts.out`.
pub fn run_suite(opts: &Options) -> Result<Vec<Row>> {
    let mut rows = Vec::new();
    for file in case_files(&opts.dir)? {
        let loaded = config::load(&file, &[])?;
        let Some(spec) = loaded.scene.stability.clone() else {
            continue;
        };
        let name = loaded.scene.scene.name.clone();
        if opts.quick && !spec.quick {
            continue;
        }
        if opts.filter.as_ref().is_some_and(|f| !name.contains(f)) {
            continue;
        }
        let base: Vec<String> = if opts.quick {
            spec.quick_set.clone()
        } else {
            Vec::new()
        };
        let mut runs: Vec<(String, Vec<String>, Expect, bool)> =
            vec![("as written".to_string(), base.clone(), spec.expect, true)];
        for v in &spec.variants {
            if opts.quick && !v.quick {
                continue;
            }
            let mut o = base.clone();
            o.extend(v.set.iter().cloned());
            runs.push((v.name.clone(), o, v.expect, v.bisect));
        }
        for (variant, o, expect, bisect) in runs {
            let tr = trial(&file, &o, &spec)?;
            let mut cfl = vec![CflMax::NotRun; INTEGRATORS.len()];
            let mut refp = None;
            if spec.bisect && bisect && !opts.quick {
                let mut bo = o.clone();
                bo.extend(spec.bisect_set.iter().cloned());
                if spec.has_reference_bounds() {
                    let (c, r) = reference::reference(&file, &bo, &spec)?;
                    if !r.stable {
                        return Err(Error::Config {
                            file: file.clone(),
                            key: "stability".into(),
                            reason: format!(
                                "the reference probe (rk4 at CFL {c}) is not stable: {}",
                                r.reason
                            ),
                        });
                    }
                    refp = Some((c, r));
                }
                for (k, &ig) in INTEGRATORS.iter().enumerate() {
                    let r = refp.as_ref().map(|p| &p.1);
                    cfl[k] = bisect_cfl(&file, &bo, &spec, ig, opts.bisect_steps, r)?;
                }
            }
            let row = Row {
                case: name.clone(),
                variant,
                label: spec.label.clone(),
                expect,
                trial: tr,
                cfl,
                reference: refp,
                spec_bounds: [
                    spec.max_tip_change,
                    spec.max_peak_speed_change,
                    spec.max_floor_share_change,
                    spec.max_energy_change,
                ],
            };
            if opts.progress {
                eprintln!(
                    "{} [{}]: {} ({} steps, {:.1} s){}",
                    row.case,
                    row.variant,
                    if row.trial.stable {
                        "stable"
                    } else {
                        "UNSTABLE"
                    },
                    row.trial.steps,
                    row.trial.wall_s,
                    if row.as_expected() {
                        ""
                    } else {
                        "  <-- not as expected"
                    }
                );
            }
            rows.push(row);
        }
    }
    std::fs::create_dir_all(&opts.out).map_err(|e| Error::io(&opts.out, e))?;
    crate::io::write_text(&opts.out.join("stability.csv"), &csv(&rows))?;
    crate::io::write_text(&opts.out.join("stability.md"), &markdown(&rows, opts))?;
    Ok(rows)
}

fn bound(v: Option<f64>) -> String {
    v.map(|v| v.to_string()).unwrap_or("–".into())
}

fn opt(v: Option<f64>) -> String {
    v.map(|v| format!("{v:.3}")).unwrap_or_default()
}

/// The table as CSV, one row per case or variant.
pub fn csv(rows: &[Row]) -> String {
    let mut s = String::from(
        "case,variant,expect,outcome,as_expected,particles,steps,rejected,t_end,dt_min,dt_median,mass_error,momentum_error,energy_error,penetration_H,wall_s,tip,peak_speed,floor_share",
    );
    for ig in INTEGRATORS {
        write!(s, ",cfl_max_{}", integrator_name(ig)).unwrap();
    }
    s.push_str(",reason\n");
    for r in rows {
        let t = &r.trial;
        write!(
            s,
            "{},{},{:?},{},{},{},{},{},{:e},{:e},{:e},{:e},{:e},{:e},{},{:.2}",
            r.case,
            r.variant.replace(',', ";"),
            r.expect,
            if t.stable { "stable" } else { "unstable" },
            r.as_expected(),
            t.particles,
            t.steps,
            t.rejected,
            t.t,
            t.dt_min,
            t.dt_median,
            t.errors[0],
            t.errors[1],
            t.errors[2],
            opt(t.penetration),
            t.wall_s
        )
        .unwrap();
        let o = &t.outcome;
        let e = |v: Option<f64>| v.map(|v| format!("{v:e}")).unwrap_or_default();
        write!(s, ",{},{:e},{}", e(o.tip), o.peak_speed, e(o.floor_share)).unwrap();
        for c in &r.cfl {
            write!(s, ",{c}").unwrap();
        }
        writeln!(s, ",\"{}\"", t.reason.replace('"', "'")).unwrap();
    }
    s
}

/// The table as Markdown, with the failures' diagnoses below it.
pub fn markdown(rows: &[Row], opts: &Options) -> String {
    let mut s = format!(
        "# jetsph stability{}\n\nCFL: largest stable CFL number by bisection over [{}, {}] ({} steps), per integrator; a case with `max_*_change` bounds (†): the largest stable CFL within them of its reference probe (below).\nErrors: relative mass / momentum / energy error at the end. Pen.: largest distance to the own fluid, in support radii.\n\n",
        if opts.quick { " --quick" } else { "" },
        CFL_RANGE.0,
        CFL_RANGE.1,
        opts.bisect_steps
    );
    s.push_str("| case | variant | expected | outcome | steps | rejected | dt min | dt median | mass err | mom. err | energy err | pen. |");
    for ig in INTEGRATORS {
        write!(s, " CFL {} |", integrator_name(ig)).unwrap();
    }
    s.push_str("\n|---|---|---|---|---|---|---|---|---|---|---|---|");
    for _ in INTEGRATORS {
        s.push_str("---|");
    }
    s.push('\n');
    for r in rows {
        let t = &r.trial;
        write!(
            s,
            "| {}{} | {} | {:?} | {}{} | {} | {} | {:.2e} | {:.2e} | {:.1e} | {:.1e} | {:.1e} | {} |",
            r.case,
            if r.reference.is_some() { " †" } else { "" },
            r.variant,
            r.expect,
            if t.stable { "stable" } else { "**unstable**" },
            if r.as_expected() {
                ""
            } else {
                " (not as expected)"
            },
            t.steps,
            t.rejected,
            t.dt_min,
            t.dt_median,
            t.errors[0],
            t.errors[1],
            t.errors[2],
            opt(t.penetration)
        )
        .unwrap();
        for c in &r.cfl {
            write!(s, " {c} |").unwrap();
        }
        s.push('\n');
    }
    s.push_str("\n## Cases and diagnoses\n\n");
    for r in rows {
        write!(s, "- **{}** [{}]: {}", r.case, r.variant, r.label).unwrap();
        if !r.trial.stable {
            write!(s, " — stopped: {}", r.trial.reason).unwrap();
        }
        if let Some((c, rt)) = &r.reference {
            let o = &rt.outcome;
            write!(
                s,
                " — reference rk4 at CFL {c}: tip {} mm, peak speed {:.1} m/s, floor share {}, energy change {:.3e}; bounds: tip {}, peak speed {}, floor share {}, energy change {}",
                o.tip.map(|v| format!("{:.4}", v * 1e3)).unwrap_or("–".into()),
                o.peak_speed,
                o.floor_share.map(|v| format!("{:.1} %", 100.0 * v)).unwrap_or("–".into()),
                rt.errors[2],
                bound(r.spec_bounds[0]),
                bound(r.spec_bounds[1]),
                bound(r.spec_bounds[2]),
                bound(r.spec_bounds[3]),
            )
            .unwrap();
        }
        s.push('\n');
    }
    s
}
