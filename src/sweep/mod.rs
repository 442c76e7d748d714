//! The stepwise sweep (paper §2.2): a right-hand side walks the slabs of the cell grid from left
//! to right. For slab s it builds the pair data of its particles (neighbour index, dx, W, F) in
//! SIMD batches **once**, runs the summation pass on it, and runs the force pass on every earlier
//! slab whose neighbourhood now has finished densities; a slab's pair data is dropped as soon as
//! its force pass has run. Pair memory is therefore a window of a few slabs, not O(N · neighbours).
//!
//! Each particle's sums run over its own contiguous, padded pair segment in a fixed order, so
//! results are bit-identical for any number of threads (rayon splits slabs into chunks).

pub mod relay;
mod schedule;

use crate::boundary::{Boundaries, GhostSet};
use crate::config::DensityMethod;
use crate::kernel::Kernel;
use crate::neighbours::{CellGrid, Geometry};
pub use crate::pairs::{PairArithmetic, PairBlock, PairReal, Pools, PAD};
use crate::physics::pass::{Col, Cols};
pub use crate::physics::{Frame, RhsInput, RhsOutput};
use crate::physics::{Physics, Pipeline};
use crate::simd::{F64x8, Lane};
use rayon::prelude::*;

/// Particles per parallel chunk of a slab.
pub const CHUNK: usize = 256;

/// Build the pair data of `slabs` (their real particles, in chunks of [`CHUNK`], all chunks in
/// one parallel batch), reusing blocks from `free`.
#[allow(clippy::too_many_arguments)]
fn build_slabs<L: Lane, T: PairReal>(
    slabs: &[usize],
    n: usize,
    grid: &CellGrid,
    geo: &Geometry,
    work: &Frame,
    kernel: &Kernel,
    const_h: Option<f64>,
    arith: PairArithmetic,
    free: &mut Vec<PairBlock<T>>,
) -> Vec<(usize, Vec<PairBlock<T>>)> {
    let perm = &grid.order;
    let ids: Vec<Vec<u32>> = slabs
        .iter()
        .map(|&s| {
            grid.slab_range(s)
                .map(|k| k as u32)
                .filter(|&k| (perm[k as usize] as usize) < n)
                .collect()
        })
        .collect();
    let mut tasks: Vec<(usize, &[u32])> = Vec::new();
    for (si, v) in ids.iter().enumerate() {
        for c in v.chunks(CHUNK) {
            tasks.push((si, c));
        }
    }
    let mut blocks: Vec<PairBlock<T>> = (0..tasks.len())
        .map(|_| free.pop().unwrap_or_default())
        .collect();
    blocks
        .par_iter_mut()
        .zip(tasks.par_iter())
        .for_each(|(b, (_, ids))| b.build::<L>(ids, grid, geo, work, kernel, const_h, arith));
    let mut out: Vec<(usize, Vec<PairBlock<T>>)> = slabs.iter().map(|&s| (s, Vec::new())).collect();
    for ((si, _), b) in tasks.iter().zip(blocks) {
        out[*si].1.push(b);
    }
    out
}

/// Make `c` hold `len` zeros, growing its capacity to exactly `len` where it must grow (the
/// frame is reused and grows by a few particles per step with a nozzle: `Vec`'s doubling
/// would hold up to twice the frame).
fn zeroed(c: &mut Vec<f64>, len: usize) {
    c.clear();
    c.reserve_exact(len);
    c.resize(len, 0.0);
}

/// Count freshly built pair data into the window and its peak (the twin of [`release`]).
fn admit<T: PairReal>(
    built: &[(usize, Vec<PairBlock<T>>)],
    bytes: &mut usize,
    pairs: &mut usize,
    stats: &mut RhsStats,
) {
    for (_, blocks) in built {
        *bytes += blocks.iter().map(|b| b.bytes()).sum::<usize>();
        *pairs += blocks.iter().map(|b| b.used).sum::<usize>();
    }
    stats.window_peak_bytes = stats.window_peak_bytes.max(*bytes);
    stats.window_peak_pairs = stats.window_peak_pairs.max(*pairs);
}

/// Return a slab's pair data to the pool and take it off the window's count.
fn release<T: PairReal>(
    blocks: Vec<PairBlock<T>>,
    bytes: &mut usize,
    pairs: &mut usize,
    pool: &mut Vec<PairBlock<T>>,
) {
    *bytes -= blocks.iter().map(|b| b.bytes()).sum::<usize>();
    *pairs -= blocks.iter().map(|b| b.used).sum::<usize>();
    pool.extend(blocks);
}

/// Keep a slab's pair data in the window for its next pass, or, when that pass waits long (the
/// last slab of a periodic x axis waits for the whole sweep), release it to be rebuilt then.
#[allow(clippy::too_many_arguments)]
fn park<T: PairReal>(
    s: usize,
    blocks: Vec<PairBlock<T>>,
    waits_long: bool,
    live: &mut [Option<Vec<PairBlock<T>>>],
    bytes: &mut usize,
    pairs: &mut usize,
    pool: &mut Vec<PairBlock<T>>,
) {
    if waits_long {
        release(blocks, bytes, pairs, pool);
    } else {
        live[s] = Some(blocks);
    }
}

/// Element type of stored pair data.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PairPrecision {
    /// f64.
    F64,
    /// f32 (half the pair memory; values rounded to single precision).
    F32,
}

/// Which lane type runs the pair arithmetic.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LaneKind {
    /// Scalar f64 reference path.
    Scalar,
    /// 4 × f64 (AVX2).
    F64x4,
    /// 8 × f64 (two AVX2 vectors).
    F64x8,
}

/// Counters of the right-hand sides evaluated so far.
#[derive(Clone, Debug, Default)]
pub struct RhsStats {
    /// Right-hand side evaluations.
    pub evaluations: u64,
    /// Ordered pairs inside the support, summed over evaluations.
    pub pair_interactions: u64,
    /// Candidate pairs of the 3^d cells around each particle, summed over evaluations (what a
    /// search without the chunk pre-filter tests).
    pub cell_candidates: u64,
    /// Candidate pairs whose distance was tested (after the pre-filter), summed.
    pub tested_candidates: u64,
    /// Wall time inside right-hand sides [s].
    pub seconds: f64,
    /// Largest pair-window size [bytes].
    pub window_peak_bytes: usize,
    /// Largest number of pairs held at once.
    pub window_peak_pairs: usize,
    /// Pairs of the last evaluation (for `pair_window_fraction`).
    pub last_pairs: usize,
    /// Slabs of the last evaluation.
    pub last_slabs: usize,
    /// Window width (slabs per sweep step) of the last evaluation.
    pub window: usize,
}

/// Evaluates right-hand sides with the sweep; owns the reusable buffers.
pub struct Evaluator {
    /// Physics of the run.
    pub phys: Physics,
    /// Periodicity.
    pub geo: Geometry,
    /// Walls.
    pub bounds: Boundaries,
    /// Lane used for pair arithmetic.
    pub lane: LaneKind,
    /// Counters.
    pub stats: RhsStats,
    /// Fill [`RhsOutput::cs`] (the time-step control needs it once per step, not per stage).
    pub want_cs: bool,
    /// Slabs per sweep step (the pair window's width); `usize::MAX` stores everything.
    pub window: usize,
    /// Element type of the stored pair data.
    pub precision: PairPrecision,
    /// Precision of the pair geometry's kernel stage (r, W, F).
    pub arithmetic: PairArithmetic,
    /// The last evaluation's ghosts.
    pub ghosts: GhostSet,
    /// Frame of the cell grid: lower and upper corner on the non-periodic axes and the largest
    /// support radius, shared by all ranks of a decomposed run (`None`: this evaluation's own
    /// bounding box and largest support).
    pub grid_frame: Option<([f64; 3], [f64; 3], f64)>,
    /// When `Some`, each evaluation fills it with every input particle's pair-segment length
    /// (neighbours plus SIMD padding): the measured work that load balancing equalises.
    pub pair_counts: Option<Vec<u32>>,
    /// Particles (real and ghosts) in cell order: what the passes read.
    work: Frame,
    grid: CellGrid,
    pools: Pools,
}

impl Evaluator {
    /// An evaluator for a run.
    pub fn new(phys: Physics, geo: Geometry, bounds: Boundaries, lane: LaneKind) -> Self {
        Evaluator {
            phys,
            geo,
            bounds,
            lane,
            stats: RhsStats::default(),
            want_cs: true,
            window: 1,
            precision: PairPrecision::F64,
            arithmetic: PairArithmetic::F64,
            ghosts: GhostSet::default(),
            grid_frame: None,
            pair_counts: None,
            work: Frame::default(),
            grid: CellGrid::default(),
            pools: Pools::default(),
        }
    }

    /// Neighbour passes chained in one right-hand side: an owned particle's derivatives depend
    /// on particles up to this many support radii away (summation or fraction pass, viscous
    /// gradient pass, force pass). The depth of a decomposed run's halo ([`crate::domain`]).
    pub fn stencil_passes(&self) -> usize {
        Pipeline::new(&self.phys).depth()
    }

    /// Bytes held by the evaluator's per-particle buffers (work frame, grid, ghosts, pair pool).
    pub fn bytes(&self) -> usize {
        self.frame_bytes() + self.pool_bytes()
    }

    /// Bytes of the working frame, the cell grid and the ghosts (capacity × element size):
    /// kept between right-hand sides and reused.
    pub fn frame_bytes(&self) -> usize {
        self.work.bytes() + self.grid.bytes() + self.ghosts.bytes()
    }

    /// Bytes of the pair blocks kept for reuse: the pair window's high-water mark (the
    /// window's blocks return to this pool after each pass).
    pub fn pool_bytes(&self) -> usize {
        self.pools.f64.iter().map(|b| b.bytes()).sum::<usize>()
            + self.pools.f32.iter().map(|b| b.bytes()).sum::<usize>()
    }

    /// Ghosts, cell grid, and the working copy of the particles in cell order. For evolved
    /// density/volume, ρ, V, p and c_s come from the state; with summation they are filled by
    /// the summation pass.
    /// `cols` are the frame columns the pipeline reads or writes: only these are filled.
    fn prepare(&mut self, inp: &RhsInput, out: &mut RhsOutput, cols: Cols) {
        let dim = self.phys.dim;
        let n = inp.m.len();
        let var_h = self.phys.h_const.is_none();
        let hc = self.phys.h_const.unwrap_or(0.0);
        let hvec: Vec<f64>;
        let h: &[f64] = if var_h {
            inp.h
        } else {
            hvec = vec![hc; if self.bounds.has_walls() { n } else { 0 }];
            &hvec
        };
        self.bounds.make_ghosts(inp.x, inp.v, h, &mut self.ghosts);
        let g = &self.ghosts;
        let ng = g.len();
        let h_max = match self.grid_frame {
            Some((_, _, h)) => h,
            None if var_h => inp.h.iter().chain(&g.h).cloned().fold(0.0, f64::max),
            None => hc,
        };
        self.grid.build_in(
            &self.geo,
            n + ng,
            |d, i| if i < n { inp.x[d][i] } else { g.x[d][i - n] },
            h_max,
            self.grid_frame.map(|(lo, hi, _)| (lo, hi)),
        );
        self.grid.into_cell_order();
        let perm = &self.grid.order;
        let w = &mut self.work;
        w.n = n;
        let pick = |dst: &mut Vec<f64>, real: &[f64], ghost: &dyn Fn(usize) -> f64| {
            dst.clear();
            // room for the NaN padding too: extending a full vector would double it
            dst.reserve_exact(perm.len() + PAD);
            dst.extend(perm.iter().map(|&p| {
                let p = p as usize;
                if p < n {
                    real[p]
                } else {
                    ghost(p - n)
                }
            }));
        };
        for d in 0..3 {
            if d < dim {
                pick(&mut w.x[d], inp.x[d], &|k| g.x[d][k]);
                pick(&mut w.v[d], inp.v[d], &|k| g.v[d][k]);
            } else {
                w.x[d].clear();
                w.v[d].clear();
            }
        }
        pick(&mut w.m, inp.m, &|k| inp.m[g.of[k] as usize]);
        if var_h {
            pick(&mut w.h, inp.h, &|k| g.h[k]);
        } else {
            w.h.clear();
        }
        // NaN padding: the pair search reads whole lanes past the last particle; NaN compares
        // false, so those lanes never become pairs
        for d in 0..dim {
            w.x[d].extend([f64::NAN; PAD]);
        }
        if var_h {
            w.h.extend([f64::NAN; PAD]);
        }
        let nall = n + ng;
        w.u.clear();
        w.fluid.clear();
        let multi = self.phys.multiphase.is_some();
        if cols.has(Col::U) {
            pick(&mut w.u, inp.u, &|k| inp.u[g.of[k] as usize]);
        }
        if cols.has(Col::Fluid) {
            let fl: Vec<f64> = inp.fluid.iter().map(|&f| f as f64).collect();
            pick(&mut w.fluid, &fl, &|k| fl[g.of[k] as usize]);
        }
        let ns = dim * dim;
        for (c, col) in w.stress.iter_mut().enumerate() {
            zeroed(
                col,
                if cols.has(Col::Stress) && c < ns {
                    nall
                } else {
                    0
                },
            );
        }
        for (d, col) in w.grad_rho.iter_mut().enumerate() {
            zeroed(
                col,
                if cols.has(Col::GradRho) && d < dim {
                    nall
                } else {
                    0
                },
            );
        }
        for (c, col) in w.capillary.iter_mut().enumerate() {
            zeroed(
                col,
                if cols.has(Col::Capillary) && c < ns {
                    nall
                } else {
                    0
                },
            );
        }
        w.eta.clear();
        if let (Some(visc), true) = (&self.phys.viscosity, cols.has(Col::Eta)) {
            let eta_of = |k: usize| -> f64 {
                let o = if k < n { k } else { g.of[k - n] as usize };
                visc[inp.fluid.get(o).copied().unwrap_or(0) as usize].0
            };
            let eta: Vec<f64> = (0..n).map(eta_of).collect();
            pick(&mut w.eta, &eta, &|k| eta_of(n + k));
        }
        out.p.clear();
        out.frac.clear();
        if multi {
            out.p.resize(n, 0.0);
            out.frac.resize(n, 0.0);
        }
        for c in [&mut w.vol, &mut w.p] {
            zeroed(c, nall);
        }
        // ρ and c_s of every particle, where a pair term reads them (artificial viscosity,
        // density diffusion)
        let pair_rho_cs = cols.has(Col::Rho);
        for c in [&mut w.rho, &mut w.cs] {
            zeroed(c, if pair_rho_cs { nall } else { 0 });
        }
        out.rho.clear();
        out.rho.resize(n, 0.0);
        out.cs.clear();
        if self.want_cs {
            out.cs.resize(n, 0.0);
        }
        if !self.phys.density.needs_summation() {
            let extra = inp
                .extra
                .expect("evolved density/volume needs its state column");
            let sharp = crate::physics::sharp::on(&self.phys);
            for (k, &p) in perm.iter().enumerate() {
                let p = p as usize;
                let o = if p < n { p } else { g.of[p - n] as usize };
                let (rho, vol) = match self.phys.density {
                    DensityMethod::Continuity => (extra[o], inp.m[o] / extra[o]),
                    _ => (inp.m[o] / extra[o], extra[o]),
                };
                // the sharp option: each particle's own fluid's EOS; otherwise the scene's one
                let fl = inp.fluid.get(o).map_or(0, |&f| f as usize);
                let (pr, cs) = if sharp {
                    crate::physics::sharp::own_state(&self.phys, fl, rho, inp.u[o])
                } else {
                    self.phys.eos.p_cs(rho, inp.u[o])
                };
                w.vol[k] = vol;
                w.p[k] = pr;
                if pair_rho_cs {
                    w.rho[k] = rho;
                    w.cs[k] = cs;
                }
                if p < n && sharp {
                    let v = std::array::from_fn(|d| if d < dim { inp.v[d][p] } else { 0.0 });
                    crate::physics::sharp::write_outputs(out, p, fl, rho, pr, cs, v);
                } else if p < n {
                    out.rho[p] = rho;
                    if self.want_cs {
                        out.cs[p] = cs;
                    }
                }
            }
        }
        // the pair search's pre-filter, over the frame's positions in cell order
        self.grid.boxes.build(dim, &self.work.x, &self.work.h);
    }

    /// All ordered pairs (i, j) inside the support found by the cell search in the last
    /// evaluation, as (store index, index) with ghosts numbered n + k: for tests against the
    /// naive search.
    pub fn last_pairs(&self) -> Vec<(u32, u32)> {
        let blk = self.rebuild_pairs(LaneKind::Scalar, true);
        let mut out = Vec::with_capacity(blk.pairs);
        for (li, &i) in blk.ids.iter().enumerate() {
            for k in blk.offsets[li] as usize..blk.offsets[li + 1] as usize {
                if blk.j[k] != i {
                    out.push((
                        self.grid.order[i as usize],
                        self.grid.order[blk.j[k] as usize],
                    ));
                }
            }
        }
        out
    }

    /// The f64 pair data of every real particle of the last evaluation in one block (cell
    /// order), built with `lane`, and with the chunk pre-filter or without it (every candidate
    /// of the 3^d cells tested, the plain cell search), with the evaluator's pair arithmetic: for
    /// tests of the search and the kernel stage.
    pub fn rebuild_pairs(&self, lane: LaneKind, prefilter: bool) -> PairBlock<f64> {
        let n = self.work.n;
        let ids: Vec<u32> = (0..self.grid.order.len() as u32)
            .filter(|&k| (self.grid.order[k as usize] as usize) < n)
            .collect();
        let plain;
        let grid = if prefilter {
            &self.grid
        } else {
            let mut g = self.grid.clone();
            g.boxes.clear();
            plain = g;
            &plain
        };
        let mut blk = PairBlock::<f64>::default();
        let (geo, k, h) = (&self.geo, &self.phys.kernel, self.phys.h_const);
        let (w, a) = (&self.work, self.arithmetic);
        match lane {
            LaneKind::Scalar => blk.build::<f64>(&ids, grid, geo, w, k, h, a),
            LaneKind::F64x4 => blk.build::<wide::f64x4>(&ids, grid, geo, w, k, h, a),
            LaneKind::F64x8 => blk.build::<F64x8>(&ids, grid, geo, w, k, h, a),
        }
        blk
    }

    /// Evaluate the right-hand side for `inp` into `out`.
    ///
    /// The sweep advances `window` slabs per step: it builds their pair data together (one
    /// parallel batch), runs the summation pass on them, then the force pass on every slab whose
    /// neighbours all have finished densities, and drops that slab's pair data. A wider window
    /// holds more pair data and synchronises the threads less often (paper §2.2).
    pub fn eval(&mut self, inp: &RhsInput, out: &mut RhsOutput) {
        self.eval_relayed(inp, out, None)
    }

    /// [`Evaluator::eval`] with a thin halo's exchange between chained passes (`relay`; see
    /// [`relay`]): each pass that reads what an earlier one wrote waits for it on every slab.
    pub fn eval_relayed(
        &mut self,
        inp: &RhsInput,
        out: &mut RhsOutput,
        relay: Option<&mut dyn relay::Relay>,
    ) {
        // lane × precision, matched once: everything below is generic over both
        let r = relay;
        match (self.lane, self.precision) {
            (LaneKind::Scalar, PairPrecision::F64) => self.eval_t::<f64, f64>(inp, out, r),
            (LaneKind::Scalar, PairPrecision::F32) => self.eval_t::<f64, f32>(inp, out, r),
            (LaneKind::F64x4, PairPrecision::F64) => self.eval_t::<wide::f64x4, f64>(inp, out, r),
            (LaneKind::F64x4, PairPrecision::F32) => self.eval_t::<wide::f64x4, f32>(inp, out, r),
            (LaneKind::F64x8, PairPrecision::F64) => self.eval_t::<F64x8, f64>(inp, out, r),
            (LaneKind::F64x8, PairPrecision::F32) => self.eval_t::<F64x8, f32>(inp, out, r),
        }
    }
}
