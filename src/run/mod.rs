//! Running a scene: output folder, snapshots at set times, progress, the final files and
//! `summary.json`.

use crate::checkpoint::{self, Source};
use crate::config::LoadedScene;
use crate::error::{Error, Result};
use crate::io;
use crate::io::fragments::FragmentLog;
use crate::io::tip::TipLog;
use crate::particles::Field;
use crate::sim::Simulation;
use crate::validation;
use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Test hook: the environment variable (read by `main` only, into
/// [`TestHooks::step_delay`]) with the milliseconds to sleep after every step (lets a test
/// signal a run mid-way).
pub const STEP_DELAY_ENV: &str = "JETSPH_TEST_STEP_DELAY_MS";

/// Test hooks of a run: delays that let the integration tests signal or kill the binary at a
/// chosen moment. Off by default; only `main` fills them, from [`STEP_DELAY_ENV`] and
/// [`checkpoint::PAUSE_ENV`] (see [`Launch::from_vars`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TestHooks {
    /// Sleep after every step.
    pub step_delay: Option<Duration>,
    /// Sleep half-way through writing each checkpoint's temporary file.
    pub checkpoint_pause: Option<Duration>,
}

/// What the process environment tells a run, read once by `main` and passed down: the library
/// reads no environment variable itself.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Launch {
    /// Test hooks.
    pub hooks: TestHooks,
    /// The rank count an MPI launcher announces (MPICH/Hydra `PMI_SIZE`, Open MPI
    /// `OMPI_COMM_WORLD_SIZE`), if any.
    pub launcher_ranks: Option<usize>,
}

impl Launch {
    /// The launch settings from the variables `var` returns (`main` passes
    /// `|k| std::env::var(k).ok()`); values that do not parse are ignored.
    pub fn from_vars(var: impl Fn(&str) -> Option<String>) -> Self {
        let ms = |k: &str| {
            var(k)
                .and_then(|v| v.parse::<u64>().ok())
                .map(Duration::from_millis)
        };
        Launch {
            hooks: TestHooks {
                step_delay: ms(STEP_DELAY_ENV),
                checkpoint_pause: ms(checkpoint::PAUSE_ENV),
            },
            launcher_ranks: ["PMI_SIZE", "OMPI_COMM_WORLD_SIZE"]
                .iter()
                .find_map(|k| var(k)?.parse().ok()),
        }
    }
}

/// How to run.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Output folder.
    pub out: PathBuf,
    /// Threads (None: the scene's `run.threads`, 0 = all cores).
    pub threads: Option<usize>,
    /// Print progress (a bar on a terminal, log lines otherwise).
    pub progress: bool,
    /// The ranks of a decomposed run (`None`: this process alone).
    pub comm: Option<std::sync::Arc<dyn crate::domain::Comm>>,
    /// Test hooks (all off in normal use).
    pub hooks: TestHooks,
}

mod summary;
pub use summary::{Candidates, LiquidState, MemoryReport, Summary};

/// Append one row per fluid of `sim`'s state at `sim.t` to the `liquid_state.csv` series
/// (`t,fluid,particles,share_below,share_above,p_min,p_median,p_max`; the shares empty for an
/// analytic fluid), writing the header into a new or empty file.
fn append_liquid_rows(path: &Path, sim: &Simulation, states: &[LiquidNow]) -> Result<()> {
    use std::io::Write;
    let fresh = std::fs::metadata(path).map_or(true, |m| m.len() == 0);
    let mut text = String::new();
    if fresh {
        text.push_str("t,fluid,particles,share_below,share_above,p_min,p_median,p_max\n");
    }
    for f in states {
        let (b, a) = match f.edges {
            Some(_) => (f.share_below().to_string(), f.share_above().to_string()),
            None => (String::new(), String::new()),
        };
        text.push_str(&format!(
            "{:e},{},{},{b},{a},{:e},{:e},{:e}\n",
            sim.t, sim.scene.fluids[f.fluid].name, f.particles, f.p_min, f.p_median, f.p_max
        ));
    }
    let mut file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .map_err(|e| Error::io(path, e))?;
    file.write_all(text.as_bytes())
        .map_err(|e| Error::io(path, e))
}

/// Run a scene to its end time, writing everything under `opts.out`.
pub fn run(loaded: &LoadedScene, opts: &RunOptions) -> Result<Summary> {
    run_from(loaded, opts, None)
}

/// Continue a run from a checkpoint (with the scene of [`Source::load_scene`]) to the
/// scene's end, writing under `opts.out`; snapshot numbering and the `.pvd` list continue.
pub fn resume(loaded: &LoadedScene, ck: &Source, opts: &RunOptions) -> Result<Summary> {
    run_from(loaded, opts, Some(ck))
}

fn run_from(loaded: &LoadedScene, opts: &RunOptions, ck: Option<&Source>) -> Result<Summary> {
    let threads = opts.threads.unwrap_or(loaded.scene.run.threads);
    let pool = thread_pool(threads)?;
    let nthreads = pool.current_num_threads();
    pool.install(|| run_inner(loaded, opts, nthreads, ck))
}

mod output;
use crate::sim::liquid::FluidState as LiquidNow;
use output::{liquid_state, note_output, record_tip, snapshot, SnapOut};

fn run_inner(
    loaded: &LoadedScene,
    opts: &RunOptions,
    nthreads: usize,
    ck: Option<&Source>,
) -> Result<Summary> {
    let wall = Instant::now();
    let out = &opts.out;
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    let snaps = out.join("snapshots");
    std::fs::create_dir_all(&snaps).map_err(|e| Error::io(&snaps, e))?;
    let resolved = loaded.scene.resolved_toml();
    let root = opts.comm.as_ref().is_none_or(|c| c.rank() == 0);
    if root {
        io::write_text(&out.join("scene.resolved.toml"), &resolved)?;
    }
    let sc = &loaded.scene;
    let (t0, t_end) = (sc.time.t_start, sc.time.t_end);
    let interval = sc.output.snapshot_interval;
    let (mut sim, mut k, mut next_out, mut pvd, mut snap_at_end);
    if let Some(ck) = ck {
        // a per-rank set comes back decomposed (each rank its part); one file whole
        let t_load = Instant::now();
        sim = ck.restore(loaded, opts.comm.clone())?;
        if opts.progress && root {
            // (a set's restore ends in a collective: rank 0's time covers the slowest rank)
            let ms = t_load.elapsed().as_secs_f64() * 1e3;
            eprintln!("checkpoint: restored {} in {ms:.0} ms", ck.path().display());
        }
        let rs = ck.run_state()?;
        k = rs.snapshot_index as usize;
        pvd = rs.pvd;
        snap_at_end = rs.snap_at_end;
        // the stored schedule, unless the resume changed the interval
        next_out = if interval <= 0.0 {
            t_end
        } else if ck.scene()?.output.snapshot_interval == interval {
            rs.next_snapshot
        } else {
            t0 + interval * (((sim.t - t0) / interval).floor() + 1.0)
        };
    } else {
        // each rank creates only its slab's particles
        sim = match &opts.comm {
            Some(c) => Simulation::new_decomposed(loaded, c.clone(), sc.run.balance_interval)?,
            None => Simulation::new(loaded)?,
        };
        pvd = Vec::new();
        k = 0;
        next_out = if interval > 0.0 { t0 + interval } else { t_end };
        snap_at_end = false;
    }
    // a whole checkpoint file loaded serially: every rank keeps its slab of it
    if let Some(c) = opts.comm.as_ref().filter(|_| sim.par.is_none()) {
        sim.attach(c.clone(), sc.run.balance_interval)?;
        if c.rank() != 0 {
            // running sums are added over ranks: a resumed run's restored totals live on
            // rank 0 only
            sim.injected_mass = 0.0;
            sim.budget = Default::default();
        }
    }
    // the set-up's peak (this rank's VmHWM so far), for summary.json
    let setup_rss = io::peak_rss_bytes().unwrap_or(0);
    let dim = sim.dim();
    let csv = sc.output.csv.unwrap_or(dim == 1);
    let vtu = sc.output.vtu;
    // the jet tip at every snapshot (scenes with a nozzle): tip.csv, and tip.png at the end
    let mut tips = (!sc.nozzles.is_empty()).then(|| match ck {
        Some(_) => TipLog::resumed(out, k),
        None => TipLog::new(),
    });
    // the liquid state at every snapshot (scenes with a tabulated fluid): liquid_state.csv
    let series_path = out.join("liquid_state.csv");
    let series = (root && sim.has_tabulated_fluid()).then_some(series_path.as_path());
    if series.is_some() {
        // a fresh run starts the series; a resume keeps the rows of the snapshots before its own
        let keep = if ck.is_some() {
            k * sim.eval.phys.fluids.len() + 1
        } else {
            0
        };
        let old = std::fs::read_to_string(&series_path).unwrap_or_default();
        let kept: String = old.lines().take(keep).map(|l| format!("{l}\n")).collect();
        std::fs::write(&series_path, kept).map_err(|e| Error::io(&series_path, e))?;
    }
    // the liquid's fragments at every snapshot (jets, or `[output.fragments]`): fragments.csv
    let frag_spec = crate::sim::fragments::Spec::of(sc);
    let mut frags = match ck {
        Some(_) if frag_spec.is_some() => FragmentLog::resumed(out, k),
        _ => FragmentLog::new(),
    };
    let so = SnapOut {
        dir: &snaps,
        out,
        csv,
        vtu,
        series,
        frag: frag_spec.as_ref(),
    };
    if ck.is_none() {
        snapshot(&mut sim, &so, k, &mut pvd, &mut frags)?;
        record_tip(&sim, tips.as_mut(), out, root)?;
        k += 1;
    }
    let mut ckpt = checkpoint::Schedule::new(out, sc, sim.t, opts.progress && root)
        .with_pause(opts.hooks.checkpoint_pause);
    let step_delay = opts.hooks.step_delay;
    let run_state =
        |k: usize, next_out: f64, snap_at_end: bool, pvd: &[(f64, String)]| checkpoint::RunState {
            snapshot_index: k as u64,
            next_snapshot: next_out,
            snap_at_end,
            pvd: pvd.to_vec(),
        };
    let progress = opts.progress && root;
    let bar = progress_bar(
        progress,
        1000,
        "{elapsed_precise} [{bar:40}] {percent}% {msg}",
    );
    let mut last_log = 0;
    let max_steps = sc.time.max_steps.unwrap_or(u64::MAX);
    while sim.t < t_end && sim.step < max_steps {
        let t_stop = next_out.min(t_end);
        if let Err(e) = sim.advance(t_stop) {
            // keep the last good state for inspection (every rank fails the same step); the
            // failure note has every rank's message (the one holding the particle names it)
            let msgs = sim.gather_text(&e.to_string()).unwrap_or_default();
            let msg = if msgs.len() > 1 {
                msgs.iter()
                    .enumerate()
                    .map(|(r, m)| format!("rank {r}: {m}\n"))
                    .collect()
            } else {
                format!("{e}\n")
            };
            let _ = sim.gathered(|s| {
                let _ = io::write_csv(&out.join("last_good.csv"), s);
                let _ = io::write_snapshot_vtu(&out.join("last_good.vtu"), s);
                io::write_text(&out.join("failure.txt"), &msg)
            });
            return Err(e);
        }
        snap_at_end = false;
        if sim.t >= t_stop && t_stop == next_out && sim.t < t_end {
            sim.refresh_derived();
            snapshot(&mut sim, &so, k, &mut pvd, &mut frags)?;
            record_tip(&sim, tips.as_mut(), out, root)?;
            if sc.output.picture {
                // the pictures at the set (snapshot) times, like the paper's figures
                output::pictures(&sim, &out.join("pictures"), &format!("snap_{k:04}.png"))?;
            }
            k += 1;
            next_out += interval;
            snap_at_end = true;
        }
        if let Some(d) = step_delay {
            std::thread::sleep(d);
        }
        // one collective for both: rank 0's clock decides the checkpoint, any rank's signal stops
        let (due, stop) = sim.step_flags(ckpt.due(&sim), checkpoint::stop_requested());
        if due {
            let rs = run_state(k, next_out, snap_at_end, &pvd);
            ckpt.write(&sim, &resolved, &rs)?;
        }
        if stop {
            let rs = run_state(k, next_out, snap_at_end, &pvd);
            let path = ckpt.write(&sim, &resolved, &rs)?;
            if let Some(b) = &bar {
                b.finish_and_clear();
            }
            return Err(Error::Interrupted {
                checkpoint: path,
                step: sim.step,
                time: sim.t,
            });
        }
        let frac = ((sim.t - t0) / (t_end - t0)).clamp(0.0, 1.0);
        if let Some(b) = &bar {
            b.set_position((frac * 1000.0) as u64);
            b.set_message(format!(
                "t = {:.4e}  step {}  dt = {:.2e} ({})",
                sim.t,
                sim.step,
                sim.dts.last().unwrap_or(&0.0),
                sim.limiter()
            ));
        } else if progress {
            let pct = (frac * 10.0) as usize;
            if pct > last_log {
                last_log = pct;
                eprintln!(
                    "[{:>3}%] t = {:.4e}  step {}  {:.1} s",
                    pct * 10,
                    sim.t,
                    sim.step,
                    wall.elapsed().as_secs_f64()
                );
            }
        }
    }
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    if ckpt.at_end() {
        // before the final refresh: the state a longer run would continue from
        let rs = run_state(k, next_out, snap_at_end, &pvd);
        ckpt.write(&sim, &resolved, &rs)?;
    }
    sim.refresh_derived();
    if !snap_at_end {
        snapshot(&mut sim, &so, k, &mut pvd, &mut frags)?;
        record_tip(&sim, tips.as_mut(), out, root)?;
    }
    if let Some(tips) = tips.as_ref().filter(|_| root && sc.output.picture) {
        tips.write_png(out, &sc.scene.name)?;
    }
    if root && sc.output.picture {
        frags.write_png(out, &sc.scene.name, dim)?;
    }
    io::write_csv_ranks(
        &out.join("final.csv"),
        &sim,
        io::ranks::Ranks::new(sim.comm()),
    )?;
    if sc.output.picture {
        output::pictures(&sim, &out.join("pictures"), "final.png")?;
    }
    // the summary's figures of the whole state: L1(ρ) of a Riemann problem, the liquid state
    // of a tabulated fluid and the two-fluid interface need it gathered (decomposed run);
    // without them the local state gives the same (empty) answers
    let states = liquid_state(&sim);
    let two_fluid = output::two_fluid_state(&sim);
    // L1(ρ) against a Riemann problem's exact solution (1-D scenes): on the gathered state
    let whole = |sim: &Simulation| Ok(l1_of(sim, sc, t0));
    let needs_whole =
        validation::riemann_of(sc).is_some() || validation::stiff_riemann_of(sc).is_some();
    let l1 = if needs_whole {
        sim.gathered(whole)?
    } else {
        whole(&sim).map(Some)?
    };
    note_output(&mut sim);

    let l1 = l1.flatten();
    let (dm, dp, de) = sim.conservation_errors();
    let closed = !sim.is_open();
    let budget = sim.budget_report();
    let st = &sim.eval.stats;
    let mut dts = sim.dts.clone();
    dts.sort_by(|a, b| a.total_cmp(b));
    let rss = io::peak_rss_bytes().unwrap_or(0);
    let wall_s = wall.elapsed().as_secs_f64();
    let (_, ranks) = sim.rank_size();
    let dstats = sim
        .par
        .as_ref()
        .map(|p| p.stats.clone())
        .unwrap_or_default();
    let wait = sim
        .par
        .as_ref()
        .map(|p| p.comm.wait_seconds())
        .unwrap_or(0.0);
    // per-rank figures: [particles, pairs, wait fraction, rss, halo, migrated, injected,
    // clamped, RHS seconds, candidates (2), memory components (5), created, set-up rss, halo
    // exchanges, halo particles received, halo wait, thin right-hand sides, evaluations, wall]
    let mine = [
        sim.store.len() as f64,
        st.pair_interactions as f64,
        wait / wall_s.max(1e-12),
        rss as f64,
        dstats.last_halo as f64,
        dstats.migrated as f64,
        sim.injected_mass,
        sim.eval
            .phys
            .fluids
            .iter()
            .map(|m| m.clamped())
            .sum::<u64>() as f64,
        st.seconds,
        st.cell_candidates as f64,
        st.tested_candidates as f64,
        sim.mem.store as f64,
        sim.mem.stages as f64,
        sim.mem.frame as f64,
        sim.mem.pair_window as f64,
        sim.mem.output as f64,
        sim.created as f64,
        setup_rss as f64,
        dstats.halo.exchanges as f64,
        dstats.halo.particles as f64,
        dstats.halo.wait_s,
        dstats.halo.thin_rhs as f64,
        st.evaluations as f64,
        wall_s,
    ];
    // then per fluid: clamped lookups, and by edge (density below, above; temperature below,
    // above)
    let fluids = &sim.eval.phys.fluids;
    let mut mine = mine.to_vec();
    let base = mine.len();
    for m in fluids {
        let e = m.edge_counts().unwrap_or_default();
        mine.extend(
            [m.clamped(), e.rho_below, e.rho_above, e.t_below, e.t_above].map(|c| c as f64),
        );
    }
    let all = match sim.par.as_ref().filter(|p| p.active()) {
        Some(p) => p.comm.allgather_f64(&mine),
        None => mine.to_vec(),
    };
    let per = |k: usize| -> Vec<f64> { all.chunks(mine.len()).map(|r| r[k]).collect() };
    let sum = |k: usize| -> f64 { per(k).iter().sum() };
    let max = |k: usize| -> f64 { per(k).iter().cloned().fold(0.0, f64::max) };
    let particles = sum(0) as usize;
    let pairs = sum(1) as u64;
    let rhs_seconds = max(8);
    let jet_tip = sim.jet_tip();
    let mut liquid_state = BTreeMap::new();
    for f in states {
        let Some((lo, hi)) = f.edges else { continue };
        let c = |j: usize| sum(base + 5 * f.fluid + j) as u64;
        let t2 = fluids[f.fluid].is_2d_table();
        liquid_state.insert(
            sc.fluids[f.fluid].name.clone(),
            LiquidState {
                lookups_clamped: c(0),
                lookups_below: c(1),
                lookups_above: c(2),
                lookups_t_below: t2.then(|| c(3)),
                lookups_t_above: t2.then(|| c(4)),
                particles: f.particles,
                share_below: f.share_below(),
                share_above: f.share_above(),
                p_table_min: lo,
                p_table_max: hi,
                p_cavitation: fluids[f.fluid].cavitation_pressure(),
                p_min: f.p_min,
                p_median: f.p_median,
                p_max: f.p_max,
            },
        );
    }
    let summary = Summary {
        scene: sc.scene.name.clone(),
        dimension: dim,
        particles,
        steps: sim.step,
        rejected_steps: sim.rejected,
        rhs_evaluations: st.evaluations,
        t_end: sim.t,
        wall_seconds: wall_s,
        rhs_seconds,
        pair_interactions: pairs,
        pips: pairs as f64 / rhs_seconds.max(1e-12),
        candidates: Candidates {
            cell_pairs: sum(9) as u64,
            tested: sum(10) as u64,
            inside: pairs,
            share_inside_cells: pairs as f64 / sum(9).max(1.0),
            share_inside_tested: pairs as f64 / sum(10).max(1.0),
        },
        passes: sim
            .eval
            .phys
            .passes()
            .iter()
            .map(|s| s.to_string())
            .collect(),
        columns: sim
            .store
            .fields()
            .iter()
            .map(|f| f.name().to_string())
            .collect(),
        threads: nthreads,
        lane: format!("{:?}", sim.eval.lane),
        mass_error: closed.then_some(dm),
        momentum_error: closed.then_some(dp),
        energy_error: closed.then_some(de),
        budget,
        dt_min: dts.first().copied().unwrap_or(0.0),
        dt_median: dts.get(dts.len() / 2).copied().unwrap_or(0.0),
        window_slabs: st.window,
        slabs: st.last_slabs,
        pair_window_peak_bytes: st.window_peak_bytes,
        pair_window_fraction: st.window_peak_pairs as f64 / st.last_pairs.max(1) as f64,
        peak_rss_bytes: sum(3) as u64,
        bytes_per_particle: sum(3) / particles.max(1) as f64,
        memory: {
            let c: Vec<u64> = (11..16).map(|k| sum(k) as u64).collect();
            let accounted: u64 = c.iter().sum();
            MemoryReport {
                store_bytes: c[0],
                stages_bytes: c[1],
                frame_bytes: c[2],
                pair_window_bytes: c[3],
                output_bytes: c[4],
                accounted_bytes: accounted,
                peak_rss_bytes: sum(3) as u64,
                other_bytes: sum(3) as i64 - accounted as i64,
            }
        },
        injected_mass: sum(6),
        jet_tip,
        fragments: frags.last().cloned(),
        eos_clamped: sum(7) as u64,
        liquid_state,
        two_fluid,
        l1_rho: l1,
        ranks,
        particles_per_rank: per(0).iter().map(|&p| p as usize).collect(),
        peak_rss_per_rank: per(3).iter().map(|&b| b as u64).collect(),
        created_per_rank: per(16).iter().map(|&c| c as u64).collect(),
        setup_peak_rss_per_rank: per(17).iter().map(|&b| b as u64).collect(),
        pairs_per_rank: per(1).iter().map(|&p| p as u64).collect(),
        comm_wait_fraction: sum(2) / ranks as f64,
        comm_wait_fraction_max: max(2),
        imbalance: crate::domain::imbalance(&per(1)),
        balance_imbalance: dstats.balance_imbalance,
        balances: dstats.balances,
        halo_particles: sum(4) / ranks as f64,
        migrated: sum(5) as u64,
        halo: (ranks > 1).then(|| summary::HaloReport::of(&(18..24).map(per).collect::<Vec<_>>())),
    };
    if root {
        let path = out.join("summary.json");
        let json = serde_json::to_string_pretty(&summary).map_err(|e| Error::Output {
            path: path.clone(),
            reason: e.to_string(),
        })?;
        io::write_text(&path, &(json + "\n"))?;
    }
    Ok(summary)
}

/// L1(ρ) of the whole state against the scene's exact solution, if it has one.
fn l1_of(sim: &Simulation, sc: &crate::config::Scene, t0: f64) -> Option<f64> {
    let l1 = validation::riemann_of(sc).map(|(ex, x0, range)| {
        validation::l1_error(
            sim.store.get(Field::X),
            sim.store.get(Field::Rho),
            |x| ex.at(x, sim.t - t0, x0).rho,
            range,
        )
    });
    // two materials / a stiffened gas: the two-material exact solution
    let l1 = l1.or_else(|| {
        validation::stiff_riemann_of(sc).map(|(ex, x0, range)| {
            validation::l1_error(
                sim.store.get(Field::X),
                sim.store.get(Field::Rho),
                |x| ex.at(x, sim.t - t0, x0).rho,
                range,
            )
        })
    });
    l1
}

/// A progress bar of `len` steps drawn with `template`, when `on` and stderr is a terminal.
pub(crate) fn progress_bar(on: bool, len: u64, template: &str) -> Option<indicatif::ProgressBar> {
    (on && std::io::stderr().is_terminal()).then(|| {
        let b = indicatif::ProgressBar::new(len);
        b.set_style(
            indicatif::ProgressStyle::with_template(template)
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    })
}

/// A pool of `threads` worker threads (0: one per core), or [`Error::Threads`] saying why not.
pub(crate) fn thread_pool(threads: usize) -> Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| Error::Threads {
            threads,
            reason: e.to_string(),
        })
}
