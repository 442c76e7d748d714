//! Writing a checkpoint: the [`State`] it holds, borrowed from a simulation, and the atomic
//! write (temporary file, fsync, rename, folder fsync).

use super::format::{
    align_up, elem_code, fault, Header, Section, FLAG_DT_CTRL, FLAG_SNAP_AT_END, HEADER_BYTES,
    SECTION_BYTES,
};
use super::{
    fnv1a64, RunState, ALIGN, ENDIAN_MARK, END_MAGIC, FORMAT_VERSION, MAGIC, TRAILER_BYTES,
};
use crate::error::{Error, Fault, Result};
use crate::integrate::limits::Limiter;
use crate::particles::{ElemType, ParticleStore};
use crate::sim::{Simulation, Totals};
use bytemuck::Zeroable;
use std::io::Write;
use std::path::Path;
use std::time::Duration;

/// Everything a checkpoint holds, borrowed from a simulation (or, in benchmarks, made up).
pub struct State<'a> {
    /// Resolved scene TOML.
    pub scene_toml: &'a str,
    /// Scene file (EOS tables are found beside it).
    pub scene_file: &'a Path,
    /// The particles.
    pub store: &'a ParticleStore,
    /// Accepted steps.
    pub step: u64,
    /// Rejected steps.
    pub rejected: u64,
    /// Simulated time \[s\].
    pub t: f64,
    /// Error controller's proposal for the next step.
    pub dt_ctrl: Option<f64>,
    /// Next particle id.
    pub next_id: u64,
    /// Injected mass \[kg\].
    pub injected_mass: f64,
    /// Totals at the start.
    pub initial: Totals,
    /// The running budget (`None`: unknown, after a resume from a checkpoint without one).
    pub budget: Option<crate::sim::Budget>,
    /// What limited the last step.
    pub last_limiter: Limiter,
    /// Accepted step sizes.
    pub dts: &'a [f64],
    /// Output schedule.
    pub run: &'a RunState,
    /// In a decomposed run: this rank's part (`None`: the whole state, rank 0 of 1).
    pub piece: Option<PieceOf<'a>>,
}

/// What a rank's piece of a per-rank checkpoint set adds: its rank and the decomposition it
/// continues with (sections `dec.cuts` and `dec.counts`; a rank grid adds `dec.grid` and its
/// inner cuts `dec.cuts_y`, `dec.cuts_z`).
#[derive(Clone, Copy, Debug)]
pub struct PieceOf<'a> {
    /// This rank.
    pub rank: u32,
    /// Ranks of the run.
    pub ranks: u32,
    /// The cuts of the rank grid.
    pub cuts: &'a crate::domain::Cuts,
    /// Pair-segment length of each particle (store order, possibly fewer than the
    /// particles) in the last right-hand side: the next balancing's weights.
    pub counts: &'a [u32],
}

impl<'a> State<'a> {
    /// The state of a simulation, with the run's output schedule and its resolved scene text.
    pub fn of(sim: &'a Simulation, scene_toml: &'a str, run: &'a RunState) -> Self {
        State {
            scene_toml,
            scene_file: &sim.file,
            store: &sim.store,
            step: sim.step,
            rejected: sim.rejected,
            t: sim.t,
            dt_ctrl: sim.dt_ctrl,
            next_id: sim.next_id,
            injected_mass: sim.injected_mass,
            initial: sim.initial,
            budget: sim.budget_known.then_some(sim.budget),
            last_limiter: sim.last_limiter,
            dts: &sim.dts,
            run,
            piece: sim.par.as_ref().filter(|p| p.active()).map(|p| PieceOf {
                rank: p.comm.rank() as u32,
                ranks: p.comm.size() as u32,
                cuts: &p.cuts,
                counts: &p.counts,
            }),
        }
    }
}

fn find_nonfinite(st: &State) -> Option<String> {
    for (what, v) in [
        ("time", st.t),
        ("injected mass", st.injected_mass),
        ("controller step", st.dt_ctrl.unwrap_or(0.0)),
    ] {
        if !v.is_finite() {
            return Some(what.to_string());
        }
    }
    if let Some(b) = &st.budget {
        if b.to_array().iter().any(|v| !v.is_finite()) {
            return Some("budget".to_string());
        }
    }
    for f in st.store.fields() {
        let c = st.store.col(f);
        if c.elem() == ElemType::F64 {
            if let Some(i) = c.f64().iter().position(|v| !v.is_finite()) {
                return Some(format!("{} of particle {i}", f.name()));
            }
        }
    }
    None
}

/// Write `st` to `path` atomically: a temporary file beside it, fsynced, renamed over `path`,
/// folder fsynced. Returns the file length. Refuses a state with a non-finite value.
pub fn write(path: &Path, st: &State) -> Result<u64> {
    write_pausing(path, st, None)
}

/// [`write`], sleeping `pause` half-way through the temporary file (a test hook: it lets a
/// test kill the writer mid-write, see [`crate::run::TestHooks`]).
pub fn write_pausing(path: &Path, st: &State, pause: Option<Duration>) -> Result<u64> {
    write_file(path, st, pause).map(|(bytes, _)| bytes)
}

/// [`write_pausing`], returning the file length and its CRC-32 (the trailer's, which a set's
/// manifest lists).
pub(super) fn write_file(path: &Path, st: &State, pause: Option<Duration>) -> Result<(u64, u32)> {
    if let Some(what) = find_nonfinite(st) {
        return Err(fault(path, Fault::NonFinite { what }));
    }
    let pvd = serde_json::to_string(&st.run.pvd)
        .map_err(|e| fault(path, Fault::Format(format!("section `pvd`: {e}"))))?;
    // absolute, so a resume from another folder finds the scene's EOS tables
    let scene_file = std::fs::canonicalize(st.scene_file)
        .unwrap_or_else(|_| st.scene_file.to_path_buf())
        .to_string_lossy()
        .into_owned();
    // (name, elem, count, bytes)
    let mut secs: Vec<(String, u32, u64, &[u8])> = vec![
        (
            "scene".into(),
            0,
            st.scene_toml.len() as u64,
            st.scene_toml.as_bytes(),
        ),
        (
            "scene_file".into(),
            0,
            scene_file.len() as u64,
            scene_file.as_bytes(),
        ),
        ("pvd".into(), 0, pvd.len() as u64, pvd.as_bytes()),
        (
            "dts".into(),
            1,
            st.dts.len() as u64,
            bytemuck::cast_slice(st.dts),
        ),
    ];
    // the budget (optional: a checkpoint without it resumes with the budget unknown)
    let budget = st.budget.map(|b| b.to_array());
    if let Some(b) = &budget {
        secs.push(("budget".into(), 1, b.len() as u64, bytemuck::cast_slice(b)));
    }
    // a piece of a per-rank set: the decomposition it continues with
    let counts: Vec<u64> = st
        .piece
        .map(|p| p.counts.iter().map(|&c| c as u64).collect())
        .unwrap_or_default();
    let grid: Vec<u64> = st
        .piece
        .map(|p| p.cuts.grid.iter().map(|&g| g as u64).collect())
        .unwrap_or_default();
    if let Some(p) = &st.piece {
        secs.push((
            "dec.cuts".into(),
            1,
            p.cuts.x.len() as u64,
            bytemuck::cast_slice(&p.cuts.x),
        ));
        if !p.cuts.is_slabs() {
            // the grid and its inner cuts (slabs write none: their pieces stay as before)
            secs.push(("dec.grid".into(), 2, 3, bytemuck::cast_slice(&grid)));
            for (name, c) in [("dec.cuts_y", &p.cuts.y), ("dec.cuts_z", &p.cuts.z)] {
                if !c.is_empty() {
                    secs.push((name.into(), 1, c.len() as u64, bytemuck::cast_slice(c)));
                }
            }
        }
        secs.push((
            "dec.counts".into(),
            2,
            counts.len() as u64,
            bytemuck::cast_slice(&counts),
        ));
    }
    for f in st.store.fields() {
        let c = st.store.col(f);
        secs.push((
            format!("col.{}", f.name()),
            elem_code(c.elem()),
            c.len() as u64,
            bytemuck::cast_slice(c.words()),
        ));
    }
    let mut table: Vec<Section> = Vec::with_capacity(secs.len());
    let mut off = align_up(HEADER_BYTES + SECTION_BYTES * secs.len());
    for (name, elem, count, bytes) in &secs {
        let mut s = Section::zeroed();
        s.name[..name.len()].copy_from_slice(name.as_bytes());
        s.elem = *elem;
        s.components = 1;
        s.offset = off as u64;
        s.bytes = bytes.len() as u64;
        s.count = *count;
        table.push(s);
        off = align_up(off + bytes.len());
    }
    let file_bytes = off + TRAILER_BYTES;
    let mut h = Header::zeroed();
    h.magic = MAGIC;
    h.version = FORMAT_VERSION;
    h.endian = ENDIAN_MARK;
    h.file_bytes = file_bytes as u64;
    h.header_bytes = HEADER_BYTES as u32;
    h.section_count = secs.len() as u32;
    let v = env!("CARGO_PKG_VERSION").as_bytes();
    h.crate_version[..v.len().min(16)].copy_from_slice(&v[..v.len().min(16)]);
    (h.rank, h.ranks) = st.piece.map_or((0, 1), |p| (p.rank, p.ranks));
    h.flags = if st.dt_ctrl.is_some() {
        FLAG_DT_CTRL
    } else {
        0
    } | if st.run.snap_at_end {
        FLAG_SNAP_AT_END
    } else {
        0
    };
    h.last_limiter = st.last_limiter.code();
    h.scene_hash = fnv1a64(st.scene_toml.as_bytes());
    h.step = st.step;
    h.rejected = st.rejected;
    h.t = st.t;
    h.dt_ctrl = st.dt_ctrl.unwrap_or(0.0);
    h.particles = st.store.len() as u64;
    h.next_id = st.next_id;
    h.injected_mass = st.injected_mass;
    let i = &st.initial;
    h.initial = [
        i.mass,
        i.momentum[0],
        i.momentum[1],
        i.momentum[2],
        i.momentum_scale,
        i.energy,
        i.energy_scale,
    ];
    h.snapshot_index = st.run.snapshot_index;
    h.next_snapshot = st.run.next_snapshot;

    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "checkpoint".into());
    let tmp = path.with_file_name(format!(".{name}.tmp"));
    let io = |p: &Path| {
        let p = p.to_path_buf();
        move |e| Error::io(p, e)
    };
    let mut file = std::fs::File::create(&tmp).map_err(io(&tmp))?;
    let mut crc = crc32fast::Hasher::new();
    let mut pos = 0usize;
    let zeros = [0u8; ALIGN];
    let mut put = |file: &mut std::fs::File, b: &[u8]| -> std::io::Result<()> {
        crc.update(b);
        pos += b.len();
        file.write_all(b)
    };
    let mut head = Vec::with_capacity(table[0].offset as usize);
    head.extend_from_slice(bytemuck::bytes_of(&h));
    head.extend_from_slice(bytemuck::cast_slice(&table));
    head.resize(table[0].offset as usize, 0);
    put(&mut file, &head).map_err(io(&tmp))?;
    for (k, (_, _, _, bytes)) in secs.iter().enumerate() {
        if k == secs.len() / 2 {
            if let Some(d) = pause {
                // one write call, so an MPI launcher's merged stderr keeps the line whole
                let line = format!(
                    "checkpoint: test pause inside write of {} (pid {})\n",
                    tmp.display(),
                    std::process::id()
                );
                let _ = std::io::Write::write_all(&mut std::io::stderr(), line.as_bytes());
                std::thread::sleep(d);
            }
        }
        put(&mut file, bytes).map_err(io(&tmp))?;
        let pad = align_up(bytes.len()) - bytes.len();
        put(&mut file, &zeros[..pad]).map_err(io(&tmp))?;
    }
    debug_assert_eq!(pos, file_bytes - TRAILER_BYTES);
    let mut trailer = [0u8; TRAILER_BYTES];
    let crc = crc.finalize();
    trailer[..4].copy_from_slice(&crc.to_le_bytes());
    trailer[8..].copy_from_slice(&END_MAGIC);
    file.write_all(&trailer).map_err(io(&tmp))?;
    file.sync_all().map_err(io(&tmp))?;
    drop(file);
    std::fs::rename(&tmp, path).map_err(io(path))?;
    sync_dir(path);
    Ok((file_bytes as u64, crc))
}

/// fsync the folder holding `path` so a rename survives a power loss (best effort).
pub(super) fn sync_dir(path: &Path) {
    if let Some(d) = path.parent() {
        let d = if d.as_os_str().is_empty() {
            Path::new(".")
        } else {
            d
        };
        if let Ok(f) = std::fs::File::open(d) {
            let _ = f.sync_all();
        }
    }
}
