//! Continuing from a checkpoint: the simulation of the scene, with the checkpoint's particles
//! and time-loop state: the whole state from one file, or a rank's own piece of a set on the
//! writer's rank count (its decomposition in place). (Another rank count: `spread`.)

use super::format::{fault, Header, FLAG_DT_CTRL};
use super::Checkpoint;
use crate::config::LoadedScene;
use crate::domain::{Comm, Cuts, Decomp};
use crate::error::{Fault, Result};
use crate::integrate::limits::Limiter;
use crate::particles::{ElemType, Field, ParticleStore, FIELDS};
use crate::sim::{Kind, Simulation, Totals};
use std::path::Path;
use std::sync::Arc;

/// Continue from a checkpoint (`jetsph resume`): the simulation `loaded` sets up (physics, boundaries,
/// evaluator), with every particle column and every piece of time-loop state replaced by
/// the checkpoint's. The checkpoint must belong to `loaded`'s scene (same physics, same
/// columns). The right-hand-side counters restart from zero.
pub fn restore(loaded: &LoadedScene, ck: &Checkpoint) -> Result<Simulation> {
    ck.check_scene(&loaded.scene, &loaded.file)?;
    let mut sim = local_restore(loaded, ck)?;
    sim.nozzle_slots = nozzle_particles(&sim.store);
    Ok(sim)
}

/// The simulation of `loaded` without particles, with `ck`'s columns and time-loop state
/// (its own running sums and next id); no communication.
fn local_restore(loaded: &LoadedScene, ck: &Checkpoint) -> Result<Simulation> {
    let mut sim = Simulation::without_particles(loaded)?;
    let fields = sim.store.fields();
    check_columns(&ck.path, &fields, ck.sections.iter().map(|s| s.name()))?;
    let h = &ck.header;
    let n = usize::try_from(h.particles).map_err(|_| {
        fault(
            &ck.path,
            Fault::SceneMismatch(format!("{} particles", h.particles)),
        )
    })?;
    let mut store = ParticleStore::new(n, &fields);
    for &f in &fields {
        let name = format!("col.{}", f.name());
        match FIELDS[f as usize].elem {
            ElemType::F64 => store.get_mut(f).copy_from_slice(ck.f64s(&name)?),
            ElemType::U64 => store.col_mut(f).u64_mut().copy_from_slice(ck.u64s(&name)?),
        }
    }
    debug_assert!(fields.contains(&Field::Id));
    sim.store = store;
    let budget = if ck.sections.iter().any(|s| s.name() == "budget") {
        Some(ck.f64s("budget")?)
    } else {
        None
    };
    apply_header(&mut sim, &ck.path, h, ck.f64s("dts")?.to_vec(), budget)?;
    sim.injected_mass = h.injected_mass;
    sim.next_id = h.next_id;
    Ok(sim)
}

/// Rank `comm.rank()`'s own piece `ck` of a set, resumed on the writer's rank count: its
/// particles in store order, its running sums, and the decomposition it was written with
/// (cuts and pair counts), so the run continues as the uninterrupted one, balancing included.
/// Collective over `comm` (every rank fails if one does).
pub(super) fn restore_own(
    loaded: &LoadedScene,
    ck: &Checkpoint,
    comm: Option<Arc<dyn Comm>>,
) -> Result<Simulation> {
    let local = local_restore(loaded, ck).and_then(|mut sim| {
        if let Some(c) = comm.as_ref().filter(|c| c.size() > 1) {
            let cuts = piece_cuts(ck, c.size())?;
            let counts = ck.u64s("dec.counts")?;
            let mut dc = Decomp::new(c.clone(), loaded.scene.run.balance_interval, cuts.grid);
            dc.cuts = cuts;
            dc.counts = counts
                .iter()
                .take(sim.store.len())
                .map(|&k| k as u32)
                .collect();
            sim.par = Some(dc);
        }
        Ok(sim)
    });
    let mut sim = agree(comm.as_deref(), local, &ck.path)?;
    sim.nozzle_slots = nozzle_slots(comm.as_deref(), &sim.store);
    Ok(sim)
}

/// The rank grid a piece of a set was written with (`dec.grid`; slabs without it, as in the
/// sets written before the grid).
pub(super) fn piece_grid(ck: &Checkpoint, size: usize) -> [usize; 3] {
    match ck.u64s("dec.grid") {
        Ok(&[a, b, c]) => [a as usize, b as usize, c as usize],
        _ => [size, 1, 1],
    }
}

/// The cuts of the rank grid a piece of a set continues with on `size` ranks: `dec.cuts`
/// along x, and for a grid `dec.cuts_y`, `dec.cuts_z`, each checked against the grid.
fn piece_cuts(ck: &Checkpoint, size: usize) -> Result<Cuts> {
    let grid = piece_grid(ck, size);
    let [px, py, pz] = grid;
    let bad = |why: String| fault(&ck.path, Fault::Format(why));
    if px * py * pz != size {
        return Err(bad(format!(
            "section `dec.grid` is {grid:?}, not a grid of {size} ranks"
        )));
    }
    let mut cuts = Cuts::open(grid);
    for (name, want, dst) in [
        ("dec.cuts", px + 1, &mut cuts.x),
        (
            "dec.cuts_y",
            if py > 1 { px * (py + 1) } else { 0 },
            &mut cuts.y,
        ),
        (
            "dec.cuts_z",
            if pz > 1 { px * py * (pz + 1) } else { 0 },
            &mut cuts.z,
        ),
    ] {
        if want == 0 {
            continue;
        }
        let c = ck.f64s(name)?;
        if c.len() != want {
            return Err(bad(format!(
                "section `{name}` has {} cuts for the rank grid {grid:?} (want {want})",
                c.len()
            )));
        }
        *dst = c.to_vec();
    }
    Ok(cuts)
}

/// `local` on every rank if it succeeded on every rank (collective over `comm`); otherwise
/// this rank's own error, or one saying another rank failed reading the set.
pub(super) fn agree<T>(comm: Option<&dyn Comm>, local: Result<T>, path: &Path) -> Result<T> {
    let Some(c) = comm else {
        return local;
    };
    if c.any(local.is_err()) {
        local?;
        return Err(fault(
            path,
            Fault::Format("another rank could not read its part of the checkpoint set (its message names the file)".into()),
        ));
    }
    local
}

/// Fail unless the checkpoint's `col.*` sections (`names`) are exactly the scene's columns.
pub(super) fn check_columns<'a>(
    path: &Path,
    fields: &[Field],
    names: impl Iterator<Item = &'a str>,
) -> Result<()> {
    let mismatch = |r: String| fault(path, Fault::SceneMismatch(r));
    let mut have = Vec::new();
    for s in names {
        if let Some(name) = s.strip_prefix("col.") {
            if !fields.iter().any(|f| f.name() == name) {
                return Err(mismatch(format!(
                    "column `{name}` is in the checkpoint but not in the scene"
                )));
            }
            have.push(name.to_string());
        }
    }
    for f in fields {
        if !have.iter().any(|n| n == f.name()) {
            return Err(mismatch(format!(
                "the scene needs column `{}`, the checkpoint has none",
                f.name()
            )));
        }
    }
    Ok(())
}

/// The time-loop state of header `h` (step, time, step sizes, controller, initial totals,
/// last limiter) and the running budget (`None`: unknown, a checkpoint written before
/// budgets existed). The running sums of mass and the next id are the caller's.
pub(super) fn apply_header(
    sim: &mut Simulation,
    path: &Path,
    h: &Header,
    dts: Vec<f64>,
    budget: Option<&[f64]>,
) -> Result<()> {
    sim.t = h.t;
    sim.step = h.step;
    sim.rejected = h.rejected;
    sim.dts = dts;
    sim.dt_ctrl = (h.flags & FLAG_DT_CTRL != 0).then_some(h.dt_ctrl);
    let i = h.initial;
    sim.initial = Totals {
        mass: i[0],
        momentum: [i[1], i[2], i[3]],
        momentum_scale: i[4],
        energy: i[5],
        energy_scale: i[6],
    };
    match budget {
        Some(b) => {
            sim.budget = crate::sim::Budget::from_slice(b).ok_or_else(|| {
                fault(
                    path,
                    Fault::Format(format!(
                        "section `budget` has {} values, {} expected",
                        b.len(),
                        crate::sim::budget::BUDGET_LEN
                    )),
                )
            })?;
            sim.budget_known = true;
        }
        None => {
            sim.budget = Default::default();
            sim.budget_known = false;
        }
    }
    sim.last_limiter = Limiter::from_code(h.last_limiter).unwrap_or(Limiter::Cfl);
    sim.eval.stats = Default::default();
    sim.sorted = false;
    Ok(())
}

/// Nozzle buffer particles in `store`: constant over a run (each released one is replaced),
/// so the count in a checkpoint is the set-up's.
fn nozzle_particles(store: &ParticleStore) -> u64 {
    if !store.has(Field::Kind) {
        return 0;
    }
    let code = Kind::Nozzle.code();
    store
        .col(Field::Kind)
        .u64()
        .iter()
        .filter(|&&k| k == code)
        .count() as u64
}

/// [`nozzle_particles`] summed over the ranks of `comm` (collective).
pub(super) fn nozzle_slots(comm: Option<&dyn Comm>, store: &ParticleStore) -> u64 {
    let mut n = [nozzle_particles(store) as f64];
    if let Some(c) = comm {
        c.sum_f64(&mut n);
    }
    n[0] as u64
}
