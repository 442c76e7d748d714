//! Resuming a per-rank set on another rank count (or serially): the set is decomposed anew
//! from its pieces, each rank reading only the pieces that hold some of its particles, in
//! bounded memory.
//!
//! 1. **Cuts.** The x range is the manifest's (every piece's x extent). Rank r streams the
//!    x and pair-count columns of pieces r, r + P, r + 2P, … (P ranks now) into the balancing
//!    histogram ([`crate::domain::cuts_of_weights`]: weight = the piece's pair count of the
//!    last right-hand side plus [`crate::domain::WORK_OVERHEAD`]), summed over ranks: the
//!    cuts a balancing pass would set. A rank grid (`run.rank_grid`) streams the positions
//!    once more per cut axis ([`crate::domain::grid_cuts`]).
//! 2. **Rows.** Each rank reads, of every piece whose x extent meets its block's, the
//!    positions to count its particles, allocates its store once, and then copies its rows,
//!    column by column, in chunks of [`CHUNK_ROWS`].
//! 3. **Sums.** The running sums (injected mass, budget) of the old ranks, from the manifest,
//!    are added in rank order on rank 0 (the others start from zero, as in a fresh run); the
//!    next id is their maximum.
//!
//! Memory per rank: its own particles (the store it continues with, allocated once) and its
//! pair counts (4 B each), plus fixed buffers: the histogram (64 KiB), one chunk of x, one of a
//! column and the chosen row indices (≤ 3 × 8 B × [`CHUNK_ROWS`] = 768 KiB), and the
//! checksum buffer ([`super::piece::STREAM_BYTES`], 1 MiB). Nothing is mapped. Every piece a
//! rank touches is checked in full (length, CRC-32, header) against the manifest first, so
//! a piece is read about twice per rank that needs it.

use super::piece::PieceFile;
use super::restore::{agree, apply_header, check_columns, nozzle_slots};
use super::source::SetSource;
use crate::config::LoadedScene;
use crate::domain::{grid_cuts, Comm, Decomp, SerialComm, WORK_OVERHEAD};
use crate::error::Result;
use crate::particles::{ElemType, Field, ParticleStore};
use crate::sim::Simulation;
use std::collections::BTreeMap;
use std::sync::Arc;

/// Rows copied at a time.
pub const CHUNK_ROWS: usize = 1 << 15;

/// The pieces this rank has opened (and checked), by index.
struct Opened<'a> {
    set: &'a SetSource,
    files: BTreeMap<usize, PieceFile>,
}

impl Opened<'_> {
    fn get(&mut self, k: usize) -> Result<&PieceFile> {
        if let Some((i, p)) = &self.set.meta_piece {
            if *i == k {
                return Ok(p);
            }
        }
        if !self.files.contains_key(&k) {
            let e = &self.set.manifest.pieces[k];
            let p = PieceFile::open(&self.set.dir.join(&e.file), e, &self.set.manifest)?;
            self.files.insert(k, p);
        }
        Ok(&self.files[&k])
    }
}

/// Call `f(first, pos, counts)` for each chunk of piece `p`'s rows: their positions along the
/// first `axes` axes and their pair counts (the piece's mean count where it has none:
/// particles released after its last right-hand side).
fn chunks(
    p: &PieceFile,
    axes: usize,
    mut f: impl FnMut(usize, &[&[f64]], &[u32]) -> Result<()>,
) -> Result<()> {
    let n = p.header.particles as usize;
    let nc = p
        .section("dec.counts")
        .map_or(0, |s| s.count as usize)
        .min(n);
    // the mean count, streamed
    let mut buf = vec![0u64; CHUNK_ROWS.min(n.max(1))];
    let mut sum = 0u64;
    let mut a = 0;
    while a < nc {
        let b = (a + CHUNK_ROWS).min(nc);
        p.words("dec.counts", a, &mut buf[..b - a])?;
        sum += buf[..b - a].iter().sum::<u64>();
        a = b;
    }
    let mean = if nc > 0 { (sum / nc as u64) as u32 } else { 0 };
    let mut x = vec![vec![0.0f64; buf.len()]; axes];
    let mut counts = vec![0u32; buf.len()];
    let mut a = 0;
    while a < n {
        let b = (a + CHUNK_ROWS).min(n);
        for (d, xd) in x.iter_mut().enumerate() {
            let name = format!("col.{}", Field::pos(d).name());
            p.words(&name, a, bytemuck::cast_slice_mut(&mut xd[..b - a]))?;
        }
        counts[..b - a].fill(mean);
        if a < nc {
            let e = b.min(nc);
            p.words("dec.counts", a, &mut buf[..e - a])?;
            for (c, &w) in counts.iter_mut().zip(&buf[..e - a]) {
                *c = w as u32;
            }
        }
        let cols: Vec<&[f64]> = x.iter().map(|c| &c[..b - a]).collect();
        f(a, &cols, &counts[..b - a])?;
        a = b;
    }
    Ok(())
}

/// Row `i` of a chunk's positions (unused axes 0).
fn point(x: &[&[f64]], i: usize) -> [f64; 3] {
    let mut p = [0.0; 3];
    for (c, col) in p.iter_mut().zip(x) {
        *c = col[i];
    }
    p
}

/// Decompose the set `set` anew over the ranks of `comm` (`None`: this process alone, which
/// then reads every piece) as the rank grid `grid`, and return this rank's simulation.
/// Collective over `comm`.
pub(super) fn restore_spread(
    loaded: &LoadedScene,
    set: &SetSource,
    comm: Option<Arc<dyn Comm>>,
    grid: [usize; 3],
) -> Result<Simulation> {
    let serial = SerialComm;
    let c: &dyn Comm = comm.as_deref().unwrap_or(&serial);
    let (me, size) = (c.rank(), c.size());
    let m = &set.manifest;
    let ranks = m.ranks as usize;
    let mut opened = Opened {
        set,
        files: BTreeMap::new(),
    };
    // 1. the cuts, from the weights of pieces me, me + size, … (collective)
    let lo = m
        .pieces
        .iter()
        .map(|p| p.x_min)
        .fold(f64::INFINITY, f64::min);
    let hi = m
        .pieces
        .iter()
        .map(|p| p.x_max)
        .fold(f64::NEG_INFINITY, f64::max);
    let mut failed = Ok(());
    // slabs read x only; a grid every axis of the scene
    let axes = if grid[1] * grid[2] == 1 {
        1
    } else {
        loaded.scene.dim()
    };
    let cuts = grid_cuts(c, grid, (lo, hi), |add| {
        for k in (me..ranks).step_by(size) {
            if m.pieces[k].particles == 0 || failed.is_err() {
                continue;
            }
            let r = opened.get(k).and_then(|p| {
                chunks(p, axes, |_, x, w| {
                    for (i, &wi) in w.iter().enumerate() {
                        add(point(x, i), wi as f64 + WORK_OVERHEAD);
                    }
                    Ok(())
                })
            });
            if r.is_err() {
                failed = r;
            }
        }
    });
    let mut dc = Decomp::new(
        comm.clone().unwrap_or_else(|| Arc::new(SerialComm)),
        0,
        grid,
    );
    dc.cuts = cuts;
    // 2. this rank's rows, from the pieces whose x extent meets its block's
    let local = failed.and_then(|()| {
        let (lo, hi) = dc.cuts.block(me)[0];
        let mine: Vec<usize> = (0..ranks)
            .filter(|&k| {
                let p = &m.pieces[k];
                p.particles > 0 && p.x_max >= lo && p.x_min < hi
            })
            .collect();
        let mut sim = Simulation::without_particles(loaded)?;
        let fields = sim.store.fields();
        let mut n = 0usize;
        for &k in &mine {
            let p = opened.get(k)?;
            check_columns(&p.path, &fields, p.sections.iter().map(|s| s.name()))?;
            chunks(p, axes, |_, x, w| {
                n += (0..w.len())
                    .filter(|&i| dc.owner(point(x, i)) == me)
                    .count();
                Ok(())
            })?;
        }
        let mut store = ParticleStore::new(n, &fields);
        let mut counts = Vec::with_capacity(n);
        let mut at = 0usize;
        let mut col = vec![0u64; CHUNK_ROWS];
        let mut sel: Vec<usize> = Vec::with_capacity(CHUNK_ROWS);
        for &k in &mine {
            let p = opened.get(k)?;
            chunks(p, axes, |a, x, w| {
                sel.clear();
                sel.extend((0..w.len()).filter(|&i| dc.owner(point(x, i)) == me));
                if sel.is_empty() {
                    return Ok(());
                }
                counts.extend(sel.iter().map(|&i| w[i]));
                for &f in &fields {
                    let buf = &mut col[..w.len()];
                    p.words(&format!("col.{}", f.name()), a, buf)?;
                    match f.info().elem {
                        ElemType::F64 => {
                            let dst = &mut store.get_mut(f)[at..at + sel.len()];
                            for (d, &i) in dst.iter_mut().zip(&sel) {
                                *d = f64::from_bits(buf[i]);
                            }
                        }
                        ElemType::U64 => {
                            let dst = &mut store.col_mut(f).u64_mut()[at..at + sel.len()];
                            for (d, &i) in dst.iter_mut().zip(&sel) {
                                *d = buf[i];
                            }
                        }
                    }
                }
                at += sel.len();
                Ok(())
            })?;
        }
        debug_assert_eq!(at, n);
        sim.store = store;
        // 3. the time-loop state (any piece's: the same in all) and the old ranks' sums
        let meta = opened.get(me % ranks)?;
        let dts = meta.f64s("dts")?;
        let budget: Option<Vec<f64>> = if m.pieces.iter().all(|p| p.budget.is_some()) {
            let mut b = vec![0.0; crate::sim::budget::BUDGET_LEN];
            if me == 0 {
                for p in &m.pieces {
                    for (s, v) in b.iter_mut().zip(p.budget.as_deref().unwrap_or(&[])) {
                        *s += v;
                    }
                }
            }
            Some(b)
        } else {
            None
        };
        let header = meta.header;
        apply_header(&mut sim, &meta.path, &header, dts, budget.as_deref())?;
        sim.injected_mass = if me == 0 {
            m.pieces.iter().fold(0.0, |s, p| s + p.injected_mass)
        } else {
            0.0
        };
        sim.next_id = m.pieces.iter().map(|p| p.next_id).max().unwrap_or(0);
        dc.counts = counts;
        Ok(sim)
    });
    let mut sim = agree(comm.as_deref(), local, &set.manifest_path)?;
    sim.nozzle_slots = nozzle_slots(comm.as_deref(), &sim.store);
    if size > 1 {
        dc.balance_interval = loaded.scene.run.balance_interval;
        sim.par = Some(dc);
    }
    Ok(sim)
}
