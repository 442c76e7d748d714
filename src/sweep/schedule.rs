//! The sweep's schedule: when each pass of the pipeline runs on each slab, and the loop that
//! runs them, keeping each slab's pair data in the window from its build to its last pass.
//!
//! Pass 0 runs on a slab at the sweep step that builds its pair data. Pass p > 0 reads what pass
//! p − 1 wrote at neighbours, so it runs on slab s once pass p − 1 has finished on s, on the
//! slabs either side, and on the originals of their wall ghosts (when pass p − 1 has ghosts).

use super::relay::{relay_points, Relay};
use super::{admit, build_slabs, park, release, Evaluator, RhsStats};
use crate::pairs::{Frame, PairBlock, PairReal};
use crate::physics::pipeline::Visit;
use crate::physics::{Cols, Pass, Pipeline, RhsInput, RhsOutput, Sink};
use crate::simd::Lane;
use rayon::prelude::*;
use std::any::Any;
use std::marker::PhantomData;
use std::time::Instant;

/// Sweep steps at which each pass runs on each slab (`run[p][s]`). `passes` holds each pass's
/// (columns read, columns written, has ghosts). A pass runs on a slab after the pass before it
/// there (pair data flows through the pipeline in order) and once every earlier pass whose
/// columns it reads has finished on the slab, its two neighbours and the originals of their
/// ghosts. With a thin halo, a pass that reads what an earlier one wrote runs on the `border`
/// slabs (those whose pass reads a halo particle) only at the last step, after the exchange of
/// the earlier passes' values, which needs them finished on every slab.
fn schedule(
    step_of: &[usize],
    passes: &[(Cols, Cols, bool)],
    ghosts_by_slab: &[Vec<(u32, u32, u32)>],
    slab_of: impl Fn(usize) -> usize,
    periodic_x: bool,
    border: Option<&[bool]>,
) -> Vec<Vec<usize>> {
    let nslab = step_of.len();
    let last = step_of.iter().copied().max().unwrap_or(0);
    // the latest of `base` over slab s and its two neighbours (wrapping on a periodic x), and
    // of `own` at s
    let over_neighbours = |own: &[usize], base: &[usize]| -> Vec<usize> {
        (0..nslab)
            .map(|s| {
                let mut m = own[s].max(base[s]);
                for o in [-1i64, 1] {
                    let t = s as i64 + o;
                    let t = if periodic_x {
                        t.rem_euclid(nslab as i64)
                    } else if t < 0 || t >= nslab as i64 {
                        continue;
                    } else {
                        t
                    };
                    m = m.max(base[t as usize]);
                }
                m
            })
            .collect()
    };
    let mut run: Vec<Vec<usize>> = vec![step_of.to_vec()];
    for p in 1..passes.len() {
        let mut next = run[p - 1].clone();
        for q in 0..p {
            if !passes[q].1.meets(passes[p].0) {
                continue;
            }
            // the step after which every particle of a slab, ghosts included, has q's values
            let mut ready = run[q].clone();
            if passes[q].2 {
                for (so, list) in ghosts_by_slab.iter().enumerate() {
                    for &(g, _, _) in list {
                        let sg = slab_of(g as usize);
                        ready[sg] = ready[sg].max(run[q][so]);
                    }
                }
            }
            for (n, w) in next.iter_mut().zip(over_neighbours(&run[q], &ready)) {
                *n = (*n).max(w);
            }
            for (n, &b) in next.iter_mut().zip(border.unwrap_or(&[])) {
                if b {
                    *n = last;
                }
            }
        }
        run.push(next);
    }
    run
}

/// The slabs whose pass reads a halo particle of `relay` (one in the slab or its two
/// neighbours, ghosts of halo particles counted; wrapping on a periodic x).
fn border_slabs(
    relay: &dyn Relay,
    perm: &[u32],
    n: usize,
    ghost_of: &[u32],
    slab_of: impl Fn(usize) -> usize,
    nslab: usize,
    periodic_x: bool,
) -> Vec<bool> {
    let mut foreign = vec![false; nslab];
    for (k, &p) in perm.iter().enumerate() {
        let p = p as usize;
        let o = if p < n { p } else { ghost_of[p - n] as usize };
        if relay.foreign(o) {
            foreign[slab_of(k)] = true;
        }
    }
    (0..nslab)
        .map(|s| {
            [-1i64, 0, 1].iter().any(|&o| {
                let t = s as i64 + o;
                let t = if periodic_x {
                    t.rem_euclid(nslab as i64)
                } else if t < 0 || t >= nslab as i64 {
                    return false;
                } else {
                    t
                };
                foreign[t as usize]
            })
        })
        .collect()
}

/// Runs one pass on a batch of slabs: the pair loop in parallel, then the per-particle hooks.
struct RunBatch<'x, 'y, L, T: PairReal> {
    sets: &'x [(usize, Vec<PairBlock<T>>)],
    sink: Sink<'y>,
    ghosts_by_slab: &'x [Vec<(u32, u32, u32)>],
    scratch: &'x mut Option<Box<dyn Any + Send>>,
    lane: PhantomData<L>,
}

impl<L: Lane, T: PairReal> Visit for RunBatch<'_, '_, L, T> {
    type Out = ();
    fn visit<P: Pass>(self, p: &P) {
        let RunBatch {
            sets,
            mut sink,
            ghosts_by_slab,
            scratch,
            ..
        } = self;
        let flat: Vec<&PairBlock<T>> = sets.iter().flat_map(|(_, b)| b.iter()).collect();
        let res = scratch
            .get_or_insert_with(|| Box::new(Vec::<P::Out>::new()))
            .downcast_mut::<Vec<P::Out>>()
            .expect("a pass's scratch keeps its type");
        res.resize_with(flat.len(), Default::default);
        let frame: &Frame = sink.frame;
        flat.par_iter()
            .zip(res.par_iter_mut())
            .for_each(|(b, o)| p.pairs::<L, T>(b, frame, o));
        for (b, o) in flat.iter().zip(res.iter()) {
            p.finish(b, o, &mut sink);
        }
        if p.has_ghosts() {
            for (s, _) in sets {
                for &(g, o, gi) in &ghosts_by_slab[*s] {
                    p.ghost(&mut sink, g as usize, o as usize, gi as usize);
                }
            }
        }
        for b in &flat {
            p.settle(b, &mut sink);
        }
    }
}

struct Begin<'o>(usize, &'o mut RhsOutput);
impl Visit for Begin<'_> {
    type Out = ();
    fn visit<P: Pass>(self, p: &P) {
        p.begin(self.0, self.1)
    }
}

impl Evaluator {
    /// [`Evaluator::eval`] for lane `L` and stored pair precision `T`.
    pub(super) fn eval_t<L: Lane, T: PairReal>(
        &mut self,
        inp: &RhsInput,
        out: &mut RhsOutput,
        mut relay: Option<&mut dyn Relay>,
    ) {
        let t0 = Instant::now();
        let cols = {
            let pipe = Pipeline::new(&self.phys);
            pipe.columns()
        };
        self.prepare(inp, out, cols);
        let Evaluator {
            phys,
            geo,
            stats,
            window,
            ghosts,
            pair_counts,
            work,
            grid,
            pools,
            arithmetic,
            ..
        } = self;
        let arith = *arithmetic;
        let pipe = Pipeline::new(phys);
        let n = work.n;
        for p in &pipe.passes {
            p.visit(Begin(n, out));
        }
        let np = pipe.passes.len();
        let const_h = phys.h_const;
        let kernel = phys.kernel;
        let grid = &*grid;
        let perm = &grid.order;
        let nslab = grid.slabs();
        let width = (*window).clamp(1, nslab.max(1));
        let per = grid.n[1] * grid.n[2];
        let slab_of = |k: usize| grid.cell_of[k] as usize / per;
        // sweep order; a periodic x axis starts with the last slab so slab 0 finds its left
        // neighbour finished
        let order: Vec<usize> = if geo.periodic[0] && nslab > 1 {
            std::iter::once(nslab - 1).chain(0..nslab - 1).collect()
        } else {
            (0..nslab).collect()
        };
        let groups: Vec<&[usize]> = order.chunks(width).collect();
        let mut step_of = vec![0usize; nslab];
        for (k, g) in groups.iter().enumerate() {
            for &s in g.iter() {
                step_of[s] = k;
            }
        }
        let passes: Vec<(Cols, Cols, bool)> = pipe.passes.iter().map(|p| p.columns()).collect();
        // (ghost, original, ghost number) in frame indices, by the original's slab
        let mut ghosts_by_slab: Vec<Vec<(u32, u32, u32)>> = vec![Vec::new(); nslab];
        if passes.iter().any(|p| p.2) && !ghosts.is_empty() {
            // work-frame position of every real particle, then each ghost's original there
            let mut inv = vec![0u32; n];
            for (k, &p) in perm.iter().enumerate() {
                if (p as usize) < n {
                    inv[p as usize] = k as u32;
                }
            }
            for (k, &p) in perm.iter().enumerate() {
                if (p as usize) < n {
                    continue;
                }
                let g = p as usize - n;
                let o = inv[ghosts.of[g] as usize] as usize;
                ghosts_by_slab[slab_of(o)].push((k as u32, o as u32, g as u32));
            }
        }
        // a thin halo's border slabs, and its exchanges: at the last step, before pass p,
        // the columns `exchange[p]`
        let border = relay
            .as_deref()
            .map(|r| border_slabs(r, perm, n, &ghosts.of, slab_of, nslab, geo.periodic[0]));
        let run = schedule(
            &step_of,
            &passes,
            &ghosts_by_slab,
            slab_of,
            geo.periodic[0],
            border.as_deref(),
        );
        let mut exchange: Vec<Option<Cols>> = vec![None; np];
        if relay.is_some() {
            for (p, c) in relay_points(&pipe) {
                exchange[p] = Some(c);
            }
        }
        let overlap = relay.as_deref().is_some_and(|r| r.overlap());
        let border = border.unwrap_or_default();
        let mut live: Vec<Option<Vec<PairBlock<T>>>> = (0..nslab).map(|_| None).collect();
        let (mut live_bytes, mut live_pairs) = (0usize, 0usize);
        let mut pending: Vec<Vec<usize>> = vec![Vec::new(); np];
        let mut scratch: Vec<Option<Box<dyn Any + Send>>> = (0..np).map(|_| None).collect();
        let mut total_pairs = 0usize;
        for (k, group) in groups.iter().enumerate() {
            // 1. pair data of the group's slabs, one parallel batch
            let built = build_slabs::<L, T>(
                group,
                n,
                grid,
                geo,
                work,
                &kernel,
                const_h,
                arith,
                T::pool(pools),
            );
            for b in built.iter().flat_map(|(_, b)| b.iter()) {
                total_pairs += b.pairs;
                stats.cell_candidates += b.cell_candidates as u64;
                stats.tested_candidates += b.tested as u64;
            }
            if let Some(pc) = pair_counts {
                pc.resize(n, 0);
                for b in built.iter().flat_map(|(_, b)| b.iter()) {
                    for (li, &i) in b.ids.iter().enumerate() {
                        let p = perm[i as usize] as usize;
                        if p < n {
                            pc[p] = b.offsets[li + 1] - b.offsets[li];
                        }
                    }
                }
            }
            admit(&built, &mut live_bytes, &mut live_pairs, stats);
            for (s, blocks) in built {
                live[s] = Some(blocks);
                pending[0].push(s);
            }
            // 2. every pass on every slab whose inputs are ready: slabs with live pair data
            // first, then the ones to rebuild (after the others have released theirs)
            for p in 0..np {
                let (ready_now, still): (Vec<usize>, Vec<usize>) =
                    pending[p].iter().partition(|&&s| run[p][s] <= k);
                pending[p] = still;
                // a relay point, at the last step: every earlier pass has run on every slab;
                // start the exchange, run the slabs that read no halo particle (with overlap
                // while it is in flight), wait for it, run the border slabs
                let relay_cols = if k + 1 == groups.len() {
                    exchange[p].take()
                } else {
                    None
                };
                if let (Some(c), Some(r)) = (relay_cols, relay.as_deref_mut()) {
                    r.start(c, work, perm, &ghosts.of);
                }
                let (inner, outer): (Vec<usize>, Vec<usize>) = if relay_cols.is_some() {
                    ready_now.into_iter().partition(|&s| !border[s])
                } else {
                    (ready_now, Vec::new())
                };
                for (phase, slabs) in [inner, outer].into_iter().enumerate() {
                    if relay_cols.is_some() && phase == usize::from(overlap) {
                        if let Some(r) = relay.as_deref_mut() {
                            r.finish(work);
                        }
                    }
                    let (have, rebuild): (Vec<usize>, Vec<usize>) =
                        slabs.into_iter().partition(|&s| live[s].is_some());
                    for batch in [have, rebuild] {
                        if batch.is_empty() {
                            continue;
                        }
                        let mut sets: Vec<(usize, Vec<PairBlock<T>>)> =
                            Vec::with_capacity(batch.len());
                        let missing: Vec<usize> = batch
                            .iter()
                            .copied()
                            .filter(|&s| live[s].is_none())
                            .collect();
                        for &s in &batch {
                            if let Some(b) = live[s].take() {
                                sets.push((s, b));
                            }
                        }
                        if !missing.is_empty() {
                            let rebuilt = build_slabs::<L, T>(
                                &missing,
                                n,
                                grid,
                                geo,
                                work,
                                &kernel,
                                const_h,
                                arith,
                                T::pool(pools),
                            );
                            admit(&rebuilt, &mut live_bytes, &mut live_pairs, stats);
                            sets.extend(rebuilt);
                        }
                        pipe.passes[p].visit(RunBatch::<L, T> {
                            sets: &sets,
                            sink: Sink {
                                frame: work,
                                out,
                                perm,
                                u: inp.u,
                                ghosts,
                            },
                            ghosts_by_slab: &ghosts_by_slab,
                            scratch: &mut scratch[p],
                            lane: PhantomData,
                        });
                        for (s, blocks) in sets {
                            if p + 1 < np {
                                park(
                                    s,
                                    blocks,
                                    run[p + 1][s] > k + 1,
                                    &mut live,
                                    &mut live_bytes,
                                    &mut live_pairs,
                                    T::pool(pools),
                                );
                                pending[p + 1].push(s);
                            } else {
                                release(blocks, &mut live_bytes, &mut live_pairs, T::pool(pools));
                            }
                        }
                    }
                }
            }
        }
        debug_assert!(pending.iter().all(|p| p.is_empty()));
        debug_assert!(exchange.iter().all(|e| e.is_none()));
        count(stats, total_pairs, nslab, width, t0);
    }
}

/// Adds one evaluation to the counters.
fn count(stats: &mut RhsStats, pairs: usize, nslab: usize, width: usize, t0: Instant) {
    stats.evaluations += 1;
    stats.pair_interactions += pairs as u64;
    stats.last_pairs = pairs;
    stats.last_slabs = nslab;
    stats.window = width;
    stats.seconds += t0.elapsed().as_secs_f64();
}
