//! The stepwise sweep (paper §2.2): a right-hand side walks the slabs of the cell grid from left
//! to right. For slab s it builds the pair data of its particles (neighbour index, dx, W, F) in
//! SIMD batches **once**, runs the summation pass on it, and runs the force pass on every earlier
//! slab whose neighbourhood now has finished densities; a slab's pair data is dropped as soon as
//! its force pass has run. Pair memory is therefore a window of a few slabs, not O(N · neighbours).
//!
//! Each particle's sums run over its own contiguous, padded pair segment in a fixed order, so
//! results are bit-identical for any number of threads (rayon splits slabs into chunks).

use crate::boundary::{Boundaries, GhostSet};
use crate::config::DensityMethod;
use crate::kernel::Kernel;
use crate::neighbours::{CellGrid, Geometry, Range};
use crate::physics::{
    force_pass, gradient_pass, multiphase_pass, multiphase_state, newtonian_stress, summation_pass,
    ForceOut, Frame, Physics,
};
use crate::simd::{F64x8, Lane};
use rayon::prelude::*;
use std::time::Instant;

/// Pair segments are padded to a multiple of this many entries (the widest lane).
pub const PAD: usize = 8;

/// Particles per parallel chunk of a slab.
pub const CHUNK: usize = 256;

/// Element type of stored pair data (dx, W, F): f64, or f32 to halve the pair window and its
/// memory traffic. Arithmetic stays in the f64 lanes; values are rounded when stored.
pub trait PairReal: Copy + Default + Send + Sync + std::fmt::Debug + 'static {
    /// Name in summaries.
    const NAME: &'static str;
    /// Load `L::N` stored values as a lane.
    fn load<L: Lane>(s: &[Self]) -> L;
    /// Store a lane.
    fn store<L: Lane>(v: L, s: &mut [Self]);
    /// Left-pack the lanes selected by `mask` into the front of `s` (room for `L::N`).
    fn compress<L: Lane>(v: L, mask: u32, s: &mut [Self]);
    /// Zero.
    fn zero() -> Self;
    /// This type's pool of reusable blocks.
    fn pool(p: &mut Pools) -> &mut Vec<PairBlock<Self>>;
}

impl PairReal for f64 {
    const NAME: &'static str = "f64";
    #[inline(always)]
    fn load<L: Lane>(s: &[f64]) -> L {
        L::load(s)
    }
    #[inline(always)]
    fn store<L: Lane>(v: L, s: &mut [f64]) {
        v.store(s)
    }
    #[inline(always)]
    fn compress<L: Lane>(v: L, mask: u32, s: &mut [f64]) {
        v.compress_store(mask, s)
    }
    fn zero() -> f64 {
        0.0
    }
    fn pool(p: &mut Pools) -> &mut Vec<PairBlock<f64>> {
        &mut p.f64
    }
}

impl PairReal for f32 {
    const NAME: &'static str = "f32";
    #[inline(always)]
    fn load<L: Lane>(s: &[f32]) -> L {
        let mut a = [0.0f64; 8];
        for k in 0..L::N {
            a[k] = s[k] as f64;
        }
        L::load(&a)
    }
    #[inline(always)]
    fn store<L: Lane>(v: L, s: &mut [f32]) {
        let mut a = [0.0f64; 8];
        v.store(&mut a);
        for k in 0..L::N {
            s[k] = a[k] as f32;
        }
    }
    #[inline(always)]
    fn compress<L: Lane>(v: L, mask: u32, s: &mut [f32]) {
        let mut a = [0.0f64; 8];
        v.compress_store(mask, &mut a);
        for k in 0..L::N {
            s[k] = a[k] as f32;
        }
    }
    fn zero() -> f32 {
        0.0
    }
    fn pool(p: &mut Pools) -> &mut Vec<PairBlock<f32>> {
        &mut p.f32
    }
}

/// Reusable pair blocks of each precision.
#[derive(Default)]
pub struct Pools {
    f64: Vec<PairBlock<f64>>,
    f32: Vec<PairBlock<f32>>,
}

/// Pair data of a chunk of particles: for each particle `ids[k]`, the entries
/// `offsets[k]..offsets[k+1]` (padded with zero-weight self pairs) hold its neighbours.
/// The arrays keep their high-water length between builds; only `..used` is meaningful.
#[derive(Clone, Debug, Default)]
pub struct PairBlock<T: PairReal = f64> {
    /// Particle indices (cell order) of this block.
    pub ids: Vec<u32>,
    /// Segment offsets, `ids.len() + 1` entries.
    pub offsets: Vec<u32>,
    /// Neighbour index per entry.
    pub j: Vec<u32>,
    /// dx = x_i − x_j per axis (minimum image on periodic axes).
    pub dx: [Vec<T>; 3],
    /// W_ij.
    pub w: Vec<T>,
    /// F_ij = (1/r) dW/dr.
    pub f: Vec<T>,
    /// Per-particle scratch: r² and 1/H_ij of the current segment (not kept in the window).
    r2: Vec<f64>,
    inv_h: Vec<f64>,
    /// Entries in use (pairs and padding).
    pub used: usize,
    /// Pairs inside the support (padding excluded).
    pub pairs: usize,
}

impl<T: PairReal> PairBlock<T> {
    /// Bytes held by this block's pair arrays.
    pub fn bytes(&self) -> usize {
        let t = std::mem::size_of::<T>();
        4 * (self.ids.capacity() + self.offsets.capacity() + self.j.capacity())
            + t * (self.dx.iter().map(|d| d.capacity()).sum::<usize>()
                + self.w.capacity()
                + self.f.capacity())
            + 8 * (self.r2.capacity() + self.inv_h.capacity())
    }

    /// Make room for `n` entries in the pair arrays and `m` in the segment scratch.
    fn ensure(&mut self, n: usize, m: usize, dim: usize, var_h: bool) {
        if self.j.len() < n {
            let n = n + n / 8;
            let grow = n - self.j.len();
            self.j.reserve_exact(grow);
            self.j.resize(n, 0);
            for c in [&mut self.w, &mut self.f] {
                c.reserve_exact(grow);
                c.resize(n, T::zero());
            }
            for d in 0..dim {
                self.dx[d].reserve_exact(n - self.dx[d].len());
                self.dx[d].resize(n, T::zero());
            }
        }
        if self.r2.len() < m {
            self.r2.resize(m, 0.0);
            if var_h {
                self.inv_h.resize(m, 0.0);
            }
        }
    }

    /// Find the neighbours of `ids` and evaluate W, F in batches of lane `L`.
    ///
    /// `frame` must be in the grid's cell order (cell c holds frame indices
    /// `cell_start[c]..cell_start[c+1]`), so the candidates of a particle are a few contiguous
    /// index ranges, tested `L::N` at a time. `const_h` skips the per-pair support when every
    /// particle has the same H.
    pub fn build<L: Lane>(
        &mut self,
        ids: &[u32],
        grid: &CellGrid,
        geo: &Geometry,
        frame: &Frame,
        kernel: &Kernel,
        const_h: Option<f64>,
    ) {
        match geo.dim {
            1 => self.build_d::<L, 1>(ids, grid, geo, frame, kernel, const_h),
            2 => self.build_d::<L, 2>(ids, grid, geo, frame, kernel, const_h),
            _ => self.build_d::<L, 3>(ids, grid, geo, frame, kernel, const_h),
        }
    }

    /// [`PairBlock::build`] for dimension `D` (loops over axes unrolled at compile time).
    #[inline(never)]
    fn build_d<L: Lane, const D: usize>(
        &mut self,
        ids: &[u32],
        grid: &CellGrid,
        geo: &Geometry,
        frame: &Frame,
        kernel: &Kernel,
        const_h: Option<f64>,
    ) {
        let dim = D;
        let var_h = const_h.is_none();
        self.ids.clear();
        self.ids.extend_from_slice(ids);
        self.offsets.clear();
        self.offsets.push(0);
        self.pairs = 0;
        let mut ranges: Vec<Range> = Vec::with_capacity(27);
        let mut last_cell = u32::MAX;
        let mut cand = 0usize;
        let mut cur = 0usize;
        let inv_hc = L::splat(1.0 / const_h.unwrap_or(1.0));
        for &i in ids {
            let iu = i as usize;
            let ci = grid.cell_of[iu];
            if ci != last_cell {
                grid.neighbour_ranges(geo, grid.coords(ci as usize), &mut ranges);
                cand = ranges.iter().map(|r| (r.end - r.start) as usize).sum();
                last_cell = ci;
            }
            self.ensure(cur + cand + PAD + L::N, cand + PAD + L::N, dim, var_h);
            // local slices: the compiler keeps their addresses in registers
            let jb = self.j.as_mut_slice();
            let [dx0, dx1, dx2] = &mut self.dx;
            let dxb: [&mut [T]; 3] = [dx0.as_mut_slice(), dx1.as_mut_slice(), dx2.as_mut_slice()];
            let r2b = self.r2.as_mut_slice();
            let ihb = self.inv_h.as_mut_slice();
            let wb = self.w.as_mut_slice();
            let fb = self.f.as_mut_slice();
            let hi = const_h.unwrap_or_else(|| frame.h[iu]);
            let start = cur;
            for r in &ranges {
                let (a, b) = (r.start as usize, r.end as usize);
                // the querying particle moved by the range's periodic shift: plain differences
                let mut xi = [L::splat(0.0); 3];
                for d in 0..dim {
                    xi[d] = L::splat(frame.x[d][iu] + r.shift[d]);
                }
                let mut k = a;
                while k < b {
                    // lanes past `b` read the NaN padding of the frame (or the next cell) and are
                    // masked off
                    let mut dx = [L::splat(0.0); 3];
                    let mut r2 = L::splat(0.0);
                    for d in 0..dim {
                        let t = xi[d] - L::load(&frame.x[d][k..]);
                        dx[d] = t;
                        r2 = t.mul_add(t, r2);
                    }
                    let hij = match const_h {
                        Some(h) => L::splat(h),
                        None => L::splat(0.5) * (L::splat(hi) + L::load(&frame.h[k..])),
                    };
                    let mut bits = L::bits_lt(r2, hij * hij);
                    if b - k < L::N {
                        bits &= (1u32 << (b - k)) - 1;
                    }
                    if iu.wrapping_sub(k) < L::N {
                        bits &= !(1u32 << (iu - k));
                    }
                    // branch-free left-pack of the accepted lanes
                    L::compress_index(bits, k as u32, &mut jb[cur..]);
                    for d in 0..dim {
                        T::compress(dx[d], bits, &mut dxb[d][cur..]);
                    }
                    r2.compress_store(bits, &mut r2b[cur - start..]);
                    if var_h {
                        (L::splat(1.0) / hij).compress_store(bits, &mut ihb[cur - start..]);
                    }
                    cur += bits.count_ones() as usize;
                    k += L::N;
                }
            }
            self.pairs += cur - start;
            // padding: self pairs at q = 2 (clamped to the support edge), so W = F = 0 exactly
            while !(cur - start).is_multiple_of(PAD) {
                jb[cur] = i;
                for d in 0..dim {
                    dxb[d][cur] = T::zero();
                }
                r2b[cur - start] = 4.0 * hi * hi;
                if var_h {
                    ihb[cur - start] = 1.0 / hi;
                }
                cur += 1;
            }
            self.offsets.push(cur as u32);
            // W and F of this segment from the scratch r² and 1/H
            let mut k = 0;
            while start + k < cur {
                let r = L::load(&r2b[k..]).sqrt();
                let ih = if var_h { L::load(&ihb[k..]) } else { inv_hc };
                let (w, f) = kernel.eval_lane(r, ih);
                T::store(w, &mut wb[start + k..]);
                T::store(f, &mut fb[start + k..]);
                k += L::N;
            }
        }
        self.used = cur;
    }
}

/// Build the pair data of `slabs` (their real particles, in chunks of [`CHUNK`], all chunks in
/// one parallel batch), reusing blocks from `free`.
#[allow(clippy::too_many_arguments)]
fn build_slabs<T: PairReal>(
    slabs: &[usize],
    n: usize,
    grid: &CellGrid,
    geo: &Geometry,
    work: &Frame,
    kernel: &Kernel,
    const_h: Option<f64>,
    lane: LaneKind,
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
        .for_each(|(b, (_, ids))| match lane {
            LaneKind::Scalar => b.build::<f64>(ids, grid, geo, work, kernel, const_h),
            LaneKind::F64x4 => b.build::<wide::f64x4>(ids, grid, geo, work, kernel, const_h),
            LaneKind::F64x8 => b.build::<F64x8>(ids, grid, geo, work, kernel, const_h),
        });
    let mut out: Vec<(usize, Vec<PairBlock<T>>)> = slabs.iter().map(|&s| (s, Vec::new())).collect();
    for ((si, _), b) in tasks.iter().zip(blocks) {
        out[*si].1.push(b);
    }
    out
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

/// Inputs of one right-hand side (real particles only).
pub struct RhsInput<'a> {
    /// Positions per axis.
    pub x: [&'a [f64]; 3],
    /// Velocities per axis.
    pub v: [&'a [f64]; 3],
    /// Specific internal energy.
    pub u: &'a [f64],
    /// Masses.
    pub m: &'a [f64],
    /// Fluid index (multi-fluid scenes; empty otherwise).
    pub fluid: &'a [u64],
    /// Support radii (variable smoothing; empty with a constant support).
    pub h: &'a [f64],
    /// Density (continuity), volume (evolved volume) or unused.
    pub extra: Option<&'a [f64]>,
}

/// Outputs of one right-hand side (real particles, store order): the time derivatives and the
/// derived values the caller keeps.
#[derive(Clone, Debug, Default)]
pub struct RhsOutput {
    /// dv/dt per axis.
    pub a: [Vec<f64>; 3],
    /// du/dt.
    pub du: Vec<f64>,
    /// dρ/dt or dV/dt (empty when neither is evolved).
    pub dextra: Vec<f64>,
    /// Density.
    pub rho: Vec<f64>,
    /// Sound speed.
    pub cs: Vec<f64>,
    /// Largest artificial-viscosity μ per particle (empty without AV).
    pub mu_max: Vec<f64>,
    /// Pressure (multi-fluid scenes only: it depends on the neighbours' fluids).
    pub p: Vec<f64>,
    /// Volume fraction of fluids ≥ 1 (multi-fluid scenes only).
    pub frac: Vec<f64>,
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
        let summation = self.phys.density.needs_summation() || self.phys.multiphase.is_some();
        1 + summation as usize + self.phys.viscosity.is_some() as usize
    }

    /// Bytes held by the evaluator's per-particle buffers (work frame, grid, pair pool).
    pub fn bytes(&self) -> usize {
        let w = &self.work;
        let cols = w.x.iter().chain(&w.v).map(|c| c.capacity()).sum::<usize>()
            + [&w.m, &w.u, &w.h, &w.rho, &w.vol, &w.p, &w.cs]
                .iter()
                .map(|c| c.capacity())
                .sum::<usize>();
        8 * cols
            + 4 * (self.grid.cell_of.capacity() + self.grid.order.capacity())
            + self.pools.f64.iter().map(|b| b.bytes()).sum::<usize>()
            + self.pools.f32.iter().map(|b| b.bytes()).sum::<usize>()
    }

    /// Ghosts, cell grid, and the working copy of the particles in cell order. For evolved
    /// density/volume, ρ, V, p and c_s come from the state; with summation they are filled by
    /// the summation pass.
    fn prepare(&mut self, inp: &RhsInput, out: &mut RhsOutput) {
        let dim = self.phys.dim;
        let n = inp.m.len();
        let var_h = self.phys.h_const.is_none();
        let av = self.phys.av.is_some();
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
        if multi {
            pick(&mut w.u, inp.u, &|k| inp.u[g.of[k] as usize]);
            let fl: Vec<f64> = inp.fluid.iter().map(|&f| f as f64).collect();
            pick(&mut w.fluid, &fl, &|k| fl[g.of[k] as usize]);
        }
        let ns = dim * dim;
        for (c, col) in w.stress.iter_mut().enumerate() {
            col.clear();
            if self.phys.viscosity.is_some() && c < ns {
                col.resize(n + g.len(), 0.0);
            }
        }
        w.eta.clear();
        if let (Some(visc), crate::config::ViscousOperator::Split) =
            (&self.phys.viscosity, self.phys.viscous_op)
        {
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
            c.clear();
            c.resize(nall, 0.0);
        }
        // ρ and c_s of every particle: artificial viscosity and density diffusion read them
        let pair_rho_cs = av || self.phys.density_diffusion.is_some();
        for c in [&mut w.rho, &mut w.cs] {
            c.clear();
            if pair_rho_cs {
                c.resize(nall, 0.0);
            }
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
            for (k, &p) in perm.iter().enumerate() {
                let p = p as usize;
                let o = if p < n { p } else { g.of[p - n] as usize };
                let (rho, vol) = match self.phys.density {
                    DensityMethod::Continuity => (extra[o], inp.m[o] / extra[o]),
                    _ => (inp.m[o] / extra[o], extra[o]),
                };
                let (pr, cs) = self.phys.eos.p_cs(rho, inp.u[o]);
                w.vol[k] = vol;
                w.p[k] = pr;
                if pair_rho_cs {
                    w.rho[k] = rho;
                    w.cs[k] = cs;
                }
                if p < n {
                    out.rho[p] = rho;
                    if self.want_cs {
                        out.cs[p] = cs;
                    }
                }
            }
        }
    }

    /// All ordered pairs (i, j) inside the support found by the cell search in the last
    /// evaluation, as (store index, index) with ghosts numbered n + k: for tests against the
    /// naive search.
    pub fn last_pairs(&self) -> Vec<(u32, u32)> {
        let n = self.work.n;
        let ids: Vec<u32> = (0..self.grid.order.len() as u32)
            .filter(|&k| (self.grid.order[k as usize] as usize) < n)
            .collect();
        let mut blk = PairBlock::<f64>::default();
        blk.build::<f64>(
            &ids,
            &self.grid,
            &self.geo,
            &self.work,
            &self.phys.kernel,
            self.phys.h_const,
        );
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

    /// Evaluate the right-hand side for `inp` into `out`.
    ///
    /// The sweep advances `window` slabs per step: it builds their pair data together (one
    /// parallel batch), runs the summation pass on them, then the force pass on every slab whose
    /// neighbours all have finished densities, and drops that slab's pair data. A wider window
    /// holds more pair data and synchronises the threads less often (paper §2.2).
    pub fn eval(&mut self, inp: &RhsInput, out: &mut RhsOutput) {
        match self.precision {
            PairPrecision::F64 => self.eval_t::<f64>(inp, out),
            PairPrecision::F32 => self.eval_t::<f32>(inp, out),
        }
    }

    fn eval_t<T: PairReal>(&mut self, inp: &RhsInput, out: &mut RhsOutput) {
        let t0 = Instant::now();
        self.prepare(inp, out);
        let dim = self.phys.dim;
        let n = self.work.n;
        let av = self.phys.av.is_some();
        let evolved = matches!(
            self.phys.density,
            DensityMethod::Continuity | DensityMethod::VolumeEvolved
        );
        for d in 0..3 {
            out.a[d].clear();
            out.a[d].resize(if d < dim { n } else { 0 }, 0.0);
        }
        out.du.clear();
        out.du.resize(n, 0.0);
        out.dextra.clear();
        out.dextra.resize(if evolved { n } else { 0 }, 0.0);
        out.mu_max.clear();
        out.mu_max.resize(if av { n } else { 0 }, 0.0);
        let const_h = self.phys.h_const;
        let summation = self.phys.density.needs_summation();
        let grid = &self.grid;
        let perm = &grid.order;
        let nslab = grid.slabs();
        let width = self.window.clamp(1, nslab.max(1));
        let per = grid.n[1] * grid.n[2];
        let slab_of = |k: usize| grid.cell_of[k] as usize / per;
        // sweep order; a periodic x axis starts with the last slab so slab 0 finds its left
        // neighbour finished
        let order: Vec<usize> = if self.geo.periodic[0] && nslab > 1 {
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
        // ready[s]: sweep step after which every particle of slab s (ghosts included) has ρ, p
        let mut ready = step_of.clone();
        let mut ghosts_by_slab: Vec<Vec<(u32, u32)>> = vec![Vec::new(); nslab];
        let viscous = self.phys.viscosity.is_some();
        // (ghost, original, ghost number) by the original's slab, for the stress copies
        let mut vghosts_by_slab: Vec<Vec<(u32, u32, u32)>> = vec![Vec::new(); nslab];
        if (viscous || summation) && !self.ghosts.is_empty() {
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
                let o = inv[self.ghosts.of[g] as usize] as usize;
                let (so, sg) = (slab_of(o), slab_of(k));
                if viscous {
                    vghosts_by_slab[so].push((k as u32, o as u32, g as u32));
                }
                if summation {
                    ready[sg] = ready[sg].max(step_of[so]);
                    ghosts_by_slab[so].push((k as u32, o as u32));
                }
            }
        }
        if !summation {
            ready = vec![0; nslab];
        }
        // the latest of `base` over slab s and its two neighbours (wrapping on a periodic x)
        let periodic_x = self.geo.periodic[0];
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
        let need = over_neighbours(&step_of, &ready);
        // with viscosity: the gradient runs at need[s]; a slab's stresses (ghosts included) are
        // ready at grad_ready[s]; its force pass needs its neighbours' stresses
        let mut need_c = need.clone();
        if viscous {
            let mut grad_ready = need.clone();
            for (so, list) in vghosts_by_slab.iter().enumerate() {
                for &(g, _, _) in list {
                    let sg = slab_of(g as usize);
                    grad_ready[sg] = grad_ready[sg].max(need[so]);
                }
            }
            need_c = over_neighbours(&need, &grad_ready);
        }
        let mut pending_c: Vec<usize> = Vec::new();
        let mut grads: Vec<Vec<f64>> = Vec::new();
        let mut live: Vec<Option<Vec<PairBlock<T>>>> = (0..nslab).map(|_| None).collect();
        let mut live_bytes = 0usize;
        let mut live_pairs = 0usize;
        let mut pending: Vec<usize> = Vec::new();
        let mut total_pairs = 0usize;
        let lane = self.lane;
        let kernel = self.phys.kernel;
        let mut sums: Vec<Vec<f64>> = Vec::new();
        let mut forces: Vec<ForceOut> = Vec::new();
        for (k, group) in groups.iter().enumerate() {
            // 1. pair data of the group's slabs, one parallel batch
            let built = build_slabs(
                group,
                n,
                grid,
                &self.geo,
                &self.work,
                &kernel,
                const_h,
                lane,
                T::pool(&mut self.pools),
            );
            total_pairs += built
                .iter()
                .flat_map(|(_, b)| b.iter())
                .map(|b| b.pairs)
                .sum::<usize>();
            if let Some(pc) = &mut self.pair_counts {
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
            admit(&built, &mut live_bytes, &mut live_pairs, &mut self.stats);
            // 2. summation pass on the group, then the EOS and the ghosts' copies
            if summation {
                let mass = self.phys.density == DensityMethod::Summation;
                let nf = self.phys.fluids.len();
                let multi = self.phys.multiphase.is_some();
                let flat: Vec<&PairBlock<T>> = built.iter().flat_map(|(_, b)| b.iter()).collect();
                sums.resize_with(flat.len(), Vec::new);
                let work = &self.work;
                flat.par_iter()
                    .zip(sums.par_iter_mut())
                    .for_each(|(b, o)| match (lane, multi) {
                        (LaneKind::Scalar, false) => summation_pass::<f64, T>(b, work, mass, o),
                        (LaneKind::F64x4, false) => {
                            summation_pass::<wide::f64x4, T>(b, work, mass, o)
                        }
                        (LaneKind::F64x8, false) => summation_pass::<F64x8, T>(b, work, mass, o),
                        (LaneKind::Scalar, true) => multiphase_pass::<f64, T>(b, work, nf, o),
                        (LaneKind::F64x4, true) => {
                            multiphase_pass::<wide::f64x4, T>(b, work, nf, o)
                        }
                        (LaneKind::F64x8, true) => multiphase_pass::<F64x8, T>(b, work, nf, o),
                    });
                let w = &mut self.work;
                let mut ms = vec![0.0; 3 * nf];
                for (b, o) in flat.iter().zip(&sums) {
                    for (li, &i) in b.ids.iter().enumerate() {
                        let i = i as usize;
                        let w0 = kernel.w0(const_h.unwrap_or_else(|| w.h[i]));
                        let si = perm[i] as usize;
                        let (vol, rho, p, cs, frac) = if multi {
                            // own fluid's self term, then the multi-phase EOS
                            ms.copy_from_slice(&o[3 * nf * li..3 * nf * (li + 1)]);
                            let own = w.fluid[i] as usize;
                            ms[3 * own] += w0;
                            ms[3 * own + 1] += w.m[i] * w0;
                            ms[3 * own + 2] += w.m[i] * w.u[i] * w0;
                            let (vol, p, cs, frac) = multiphase_state(&self.phys, &ms, w.m[i]);
                            (vol, w.m[i] / vol, p, cs, frac)
                        } else {
                            let sum = o[li];
                            let rho = if mass {
                                w.m[i] * w0 + sum
                            } else {
                                w.m[i] * (w0 + sum)
                            };
                            let (p, cs) = self.phys.eos.p_cs(rho, inp.u[si]);
                            (w.m[i] / rho, rho, p, cs, 0.0)
                        };
                        w.vol[i] = vol;
                        w.p[i] = p;
                        if av {
                            w.rho[i] = rho;
                            w.cs[i] = cs;
                        }
                        out.rho[si] = rho;
                        if let Some(c) = out.cs.get_mut(si) {
                            *c = cs;
                        }
                        if multi {
                            out.p[si] = p;
                            out.frac[si] = frac;
                        }
                    }
                }
                for &s in group.iter() {
                    for &(g, o) in &ghosts_by_slab[s] {
                        let (g, o) = (g as usize, o as usize);
                        w.vol[g] = w.vol[o];
                        w.p[g] = w.p[o];
                        if av {
                            w.rho[g] = w.rho[o];
                            w.cs[g] = w.cs[o];
                        }
                    }
                }
            }
            for (s, blocks) in built {
                park(
                    s,
                    blocks,
                    need[s] > k + 1,
                    &mut live,
                    &mut live_bytes,
                    &mut live_pairs,
                    T::pool(&mut self.pools),
                );
                pending.push(s);
            }
            // 3. force pass on every slab whose neighbourhood is ready: live ones first, then
            // the ones to rebuild (after the others have released their pair data)
            let (ready_now, still): (Vec<usize>, Vec<usize>) =
                pending.iter().partition(|&&ps| need[ps] <= k);
            pending = still;
            let (have, rebuild): (Vec<usize>, Vec<usize>) =
                ready_now.into_iter().partition(|&ps| live[ps].is_some());
            // with viscosity, these slabs run the velocity-gradient pass now and keep their pair
            // data for the force pass; the force pass then takes every slab whose neighbours'
            // stresses are ready
            let mut queue: std::collections::VecDeque<(bool, Vec<usize>)> =
                [(viscous, have), (viscous, rebuild)].into();
            let mut force_queued = !viscous;
            loop {
                let Some((is_grad, batch)) = queue.pop_front() else {
                    if !force_queued {
                        // after the gradients: the force pass of every slab whose neighbours'
                        // stresses are ready (all of their pair data is live)
                        force_queued = true;
                        let (go, wait): (Vec<usize>, Vec<usize>) =
                            pending_c.iter().partition(|&&ps| need_c[ps] <= k);
                        pending_c = wait;
                        queue.push_back((false, go));
                        continue;
                    }
                    break;
                };
                if batch.is_empty() {
                    continue;
                }
                let mut sets: Vec<(usize, Vec<PairBlock<T>>)> = Vec::with_capacity(batch.len());
                let missing: Vec<usize> = batch
                    .iter()
                    .copied()
                    .filter(|&ps| live[ps].is_none())
                    .collect();
                for &ps in &batch {
                    if let Some(b) = live[ps].take() {
                        sets.push((ps, b));
                    }
                }
                if !missing.is_empty() {
                    let rebuilt = build_slabs(
                        &missing,
                        n,
                        grid,
                        &self.geo,
                        &self.work,
                        &kernel,
                        const_h,
                        lane,
                        T::pool(&mut self.pools),
                    );
                    admit(&rebuilt, &mut live_bytes, &mut live_pairs, &mut self.stats);
                    sets.extend(rebuilt);
                }
                if is_grad {
                    // velocity gradients of the real particles, the ghosts' from their
                    // originals' (G_ab → σ_a s_b G_ab), then every one's viscous tensor
                    let flat: Vec<&PairBlock<T>> =
                        sets.iter().flat_map(|(_, b)| b.iter()).collect();
                    grads.resize_with(flat.len(), Vec::new);
                    let work = &self.work;
                    let split = self.phys.viscous_op == crate::config::ViscousOperator::Split;
                    let h_lap = split.then_some(self.phys.h_const.unwrap_or(0.0));
                    flat.par_iter()
                        .zip(grads.par_iter_mut())
                        .for_each(|(b, o)| match lane {
                            LaneKind::Scalar => gradient_pass::<f64, T>(b, work, dim, h_lap, o),
                            LaneKind::F64x4 => {
                                gradient_pass::<wide::f64x4, T>(b, work, dim, h_lap, o)
                            }
                            LaneKind::F64x8 => gradient_pass::<F64x8, T>(b, work, dim, h_lap, o),
                        });
                    let visc = self.phys.viscosity.as_ref().expect("viscous scene");
                    let op = self.phys.viscous_op;
                    let w = &mut self.work;
                    let nd = dim * dim;
                    let fluid_of = |w: &Frame, i: usize| -> usize {
                        if w.fluid.is_empty() {
                            0
                        } else {
                            w.fluid[i] as usize
                        }
                    };
                    // G of the real particles into the tensor columns; with the split operator
                    // the pair Laplacian's η_i is normalised by D/M_i (lattice moment)
                    let per = nd + split as usize;
                    for (b, o) in flat.iter().zip(&grads) {
                        for (li, &i) in b.ids.iter().enumerate() {
                            for c in 0..nd {
                                w.stress[c][i as usize] = o[li * per + c];
                            }
                            if split {
                                w.eta[i as usize] *= dim as f64 / o[li * per + nd];
                            }
                        }
                    }
                    // ghosts: transformed G → tensor (their originals still hold G)
                    let (mut gg, mut sv) = ([0.0; 9], [0.0; 9]);
                    for &(ps, _) in &sets {
                        for &(g, o, gi) in &vghosts_by_slab[ps] {
                            let (s, sg) = (
                                self.ghosts.sign[gi as usize],
                                self.ghosts.vsign[gi as usize],
                            );
                            for a in 0..dim {
                                for bb in 0..dim {
                                    gg[a * dim + bb] =
                                        sg[a] * s[bb] * w.stress[a * dim + bb][o as usize];
                                }
                            }
                            let (eta, zeta) = visc[fluid_of(w, o as usize)];
                            newtonian_stress(&gg[..nd], dim, eta, zeta, op, &mut sv);
                            for c in 0..nd {
                                w.stress[c][g as usize] = sv[c];
                            }
                            if split {
                                w.eta[g as usize] = w.eta[o as usize];
                            }
                        }
                    }
                    // real particles: G → tensor
                    for b in flat.iter() {
                        for &i in b.ids.iter() {
                            let i = i as usize;
                            for c in 0..nd {
                                gg[c] = w.stress[c][i];
                            }
                            let (eta, zeta) = visc[fluid_of(w, i)];
                            newtonian_stress(&gg[..nd], dim, eta, zeta, op, &mut sv);
                            for c in 0..nd {
                                w.stress[c][i] = sv[c];
                            }
                        }
                    }
                    for (ps, blocks) in sets {
                        park(
                            ps,
                            blocks,
                            need_c[ps] > k + 1,
                            &mut live,
                            &mut live_bytes,
                            &mut live_pairs,
                            T::pool(&mut self.pools),
                        );
                        pending_c.push(ps);
                    }
                    continue;
                }
                let flat: Vec<&PairBlock<T>> = sets.iter().flat_map(|(_, b)| b.iter()).collect();
                let work = &self.work;
                let phys = &self.phys;
                forces.resize_with(flat.len(), ForceOut::default);
                flat.par_iter()
                    .zip(forces.par_iter_mut())
                    .for_each(|(b, o)| match (lane, av) {
                        (LaneKind::Scalar, false) => {
                            force_pass::<f64, T, false>(b, work, phys, dim, o)
                        }
                        (LaneKind::Scalar, true) => {
                            force_pass::<f64, T, true>(b, work, phys, dim, o)
                        }
                        (LaneKind::F64x4, false) => {
                            force_pass::<wide::f64x4, T, false>(b, work, phys, dim, o)
                        }
                        (LaneKind::F64x4, true) => {
                            force_pass::<wide::f64x4, T, true>(b, work, phys, dim, o)
                        }
                        (LaneKind::F64x8, false) => {
                            force_pass::<F64x8, T, false>(b, work, phys, dim, o)
                        }
                        (LaneKind::F64x8, true) => {
                            force_pass::<F64x8, T, true>(b, work, phys, dim, o)
                        }
                    });
                for (b, o) in flat.iter().zip(&forces) {
                    for (li, &i) in b.ids.iter().enumerate() {
                        let i = perm[i as usize] as usize;
                        for d in 0..dim {
                            out.a[d][i] = o.a[d][li];
                        }
                        out.du[i] = o.du[li];
                        if evolved {
                            out.dextra[i] = o.dstate[li];
                        }
                        if av {
                            out.mu_max[i] = o.mu_max[li];
                        }
                    }
                }
                for (_, blocks) in sets {
                    release(
                        blocks,
                        &mut live_bytes,
                        &mut live_pairs,
                        T::pool(&mut self.pools),
                    );
                }
            }
        }
        debug_assert!(pending.is_empty() && pending_c.is_empty());
        self.stats.evaluations += 1;
        self.stats.pair_interactions += total_pairs as u64;
        self.stats.last_pairs = total_pairs;
        self.stats.last_slabs = nslab;
        self.stats.window = width;
        self.stats.seconds += t0.elapsed().as_secs_f64();
    }
}
