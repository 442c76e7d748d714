//! Decomposition into x slabs, or a rank grid of blocks, for runs on several processes (paper
//! §2.2: the code ran on workstation clusters and a Cray T3E through MPI).
//!
//! Each rank owns the particles whose x lies between two *cuts*; the cuts are weighted quantiles
//! of the particles' x, placed so every rank carries the same estimated work (see
//! [`balanced_cuts`]) and moved again every `run.balance_interval` steps. A rank grid
//! (`run.rank_grid`, [`Cuts`]) splits each slab further along y and z at the quantiles of the
//! work inside it, and the halo then reaches every rank's box on every axis ([`halo_lists`]).
//!
//! **Deep halo, one exchange per right-hand side.** An owned particle's derivatives depend on
//! the particles within P·H_max in x, where P is the number of chained neighbour passes of the
//! right-hand side (summation, viscous gradient, forces: [`crate::sweep::Evaluator::stencil_passes`]).
//! Each rank receives, once per right-hand side, every particle within that depth of its own
//! particles, evaluates the right-hand side on owned and halo particles together and keeps the
//! owned results. Halo particles deeper than one pass get wrong intermediate values, but no
//! owned particle reads them. This trades redundant work in a band of (P−1)·H on each side for
//! P−1 fewer latency-bound exchanges per right-hand side (the reference design exchanges per
//! pass).
//!
//! **Results independent of the rank count.** The evaluator's sums run over each particle's
//! neighbours in cell order, ties by input order. Every rank orders its particles (owned and
//! halo) by the same global key, (slab/Morton key on a grid from the global bounding box, id),
//! and builds its cell grid over the same global box, so each particle sees the same
//! neighbours in the same order as in a one-rank run, and every owned result is bit-identical.
//! Reductions (time step, error norm) are minima and maxima, exact in any order; sums of
//! totals differ at round-off only, and no state depends on them.

pub mod comm;
mod eval;
mod grid;
pub mod thin;

pub(crate) use eval::eval_distributed;

#[cfg(feature = "mpi")]
pub use comm::MpiComm;
pub use comm::{Comm, SerialComm};
pub use grid::{balanced_grid, grid_cuts, resolve_grid, Cuts};

use std::sync::Arc;

/// The ranks this process runs with: MPI_COMM_WORLD when built with the `mpi` feature (a
/// plain start is a world of one), `None` otherwise. A build without the feature started by
/// an MPI launcher as one of several ranks (`launcher_ranks`, the rank count the launcher
/// announces in the environment: [`crate::run::Launch::launcher_ranks`]) is an error: the ranks
/// would each run the whole scene into the same files.
pub fn world(launcher_ranks: Option<usize>) -> crate::Result<Option<Arc<dyn Comm>>> {
    #[cfg(feature = "mpi")]
    {
        let _ = launcher_ranks; // MPI itself knows the world
        Ok(comm::MpiComm::init().map(|c| Arc::new(c) as Arc<dyn Comm>))
    }
    #[cfg(not(feature = "mpi"))]
    {
        match launcher_ranks {
            Some(n) if n > 1 => Err(crate::Error::MpiNotBuilt { ranks: n }),
            _ => Ok(None),
        }
    }
}

/// Bins of the weight histogram that the cuts are placed on.
pub const BALANCE_BINS: usize = 8192;

/// Work of a particle outside the pair loops, in pair-entry units: a particle's balancing
/// weight is its pair-segment length plus this.
pub const WORK_OVERHEAD: f64 = 4.0;

/// Counters of the decomposition, for `summary.json`.
#[derive(Clone, Debug, Default)]
pub struct DecompStats {
    /// Halo particles received, summed over right-hand sides.
    pub halo_received: u64,
    /// Halo particles received by the last right-hand side.
    pub last_halo: usize,
    /// Particles that migrated away from this rank.
    pub migrated: u64,
    /// Load-balancing passes.
    pub balances: u64,
    /// Estimated-work imbalance after the last balancing, max/mean − 1.
    pub balance_imbalance: f64,
    /// Halo exchanges, their particles and waits ([`thin`]).
    pub halo: thin::HaloStats,
}

/// A rank's part of the decomposition: the communicator, the cuts, and the sort keys of its
/// particles.
pub struct Decomp {
    /// The communicator.
    pub comm: Arc<dyn Comm>,
    /// The cuts of the rank grid ([`Cuts`]; x slabs unless `run.rank_grid` says otherwise).
    pub cuts: Cuts,
    /// Steps between load-balancing passes (0: only at the start).
    pub balance_interval: u64,
    /// Global sort key of each owned particle (store order), from the last sort.
    pub keys: Vec<u64>,
    /// Pair-segment length of each owned particle in the last right-hand side (store order).
    pub counts: Vec<u32>,
    /// While the gathered whole state is swapped in on rank 0 (output), collectives are local.
    pub local_only: bool,
    /// Counters.
    pub stats: DecompStats,
}

impl Decomp {
    /// A decomposition over `comm` as the rank grid `grid` (x, y, z blocks; their product is
    /// the rank count) with every rank owning nothing yet.
    pub fn new(comm: Arc<dyn Comm>, balance_interval: u64, grid: [usize; 3]) -> Self {
        debug_assert_eq!(grid.iter().product::<usize>(), comm.size());
        Decomp {
            comm,
            cuts: Cuts::open(grid),
            balance_interval,
            keys: Vec::new(),
            counts: Vec::new(),
            local_only: false,
            stats: DecompStats::default(),
        }
    }

    /// True when collectives must talk to other ranks.
    pub fn active(&self) -> bool {
        !self.local_only && self.comm.size() > 1
    }

    /// The rank that owns position `p` (unused axes ignored).
    pub fn owner(&self, p: [f64; 3]) -> usize {
        self.cuts.owner(p)
    }
}

/// The rank that owns position x under `cuts` (`size + 1`, ±∞ at the ends): rank r owns
/// cuts\[r\] ≤ x < cuts\[r+1\].
pub fn owner_of(cuts: &[f64], x: f64) -> usize {
    let inner = &cuts[1..cuts.len() - 1];
    inner.partition_point(|&c| c <= x)
}

/// Cuts (`size + 1`, ±∞ at the ends) that split Σ w over all ranks' particles into `size`
/// equal parts along x: a histogram of w over [`BALANCE_BINS`] bins of the global x range,
/// summed over ranks, and the cumulative sum's quantiles, interpolated linearly inside a bin.
/// Collective over `comm`; every rank gets the same cuts.
pub fn balanced_cuts(comm: &dyn Comm, size: usize, x: &[f64], w: &[f64]) -> Vec<f64> {
    let mut ext = [f64::INFINITY, f64::INFINITY];
    for &xi in x {
        ext[0] = ext[0].min(xi);
        ext[1] = ext[1].min(-xi);
    }
    comm.min_f64(&mut ext);
    cuts_of_weights(comm, size, (ext[0], -ext[1]), |hist, bin| {
        for (&xi, &wi) in x.iter().zip(w) {
            hist[bin(xi)] += wi;
        }
    })
}

/// [`balanced_cuts`] over the global x range `(lo, hi)` (the same on every rank), with this
/// rank's weights added by `fill` into the [`BALANCE_BINS`] bins (`bin(x)` names x's bin); a
/// resume from per-rank checkpoints streams the weights in from its pieces. Collective.
pub fn cuts_of_weights(
    comm: &dyn Comm,
    size: usize,
    (lo, hi): (f64, f64),
    fill: impl FnOnce(&mut [f64], &dyn Fn(f64) -> usize),
) -> Vec<f64> {
    let mut cuts = vec![f64::NEG_INFINITY; size + 1];
    cuts[size] = f64::INFINITY;
    if size == 1 || !lo.is_finite() || !hi.is_finite() {
        return cuts;
    }
    if hi <= lo {
        // everything at one x: rank 0 takes it
        cuts[1..size].fill(hi.max(lo) + 1.0);
        return cuts;
    }
    let width = (hi - lo) / BALANCE_BINS as f64;
    let mut hist = vec![0.0; BALANCE_BINS];
    fill(&mut hist, &|xi: f64| balance_bin(xi, lo, width));
    comm.sum_f64(&mut hist);
    quantile_cuts(size, lo, width, &hist)
}

/// The bin of the [`BALANCE_BINS`] bins of width `width` from `lo` that x falls in (clamped).
pub fn balance_bin(x: f64, lo: f64, width: f64) -> usize {
    (((x - lo) / width) as usize).min(BALANCE_BINS - 1)
}

/// Cuts (`size + 1`, ±∞ at the ends) at the `size`-quantiles of the weight histogram `hist`
/// ([`BALANCE_BINS`] bins of width `width` from `lo`), interpolated linearly inside a bin.
pub fn quantile_cuts(size: usize, lo: f64, width: f64, hist: &[f64]) -> Vec<f64> {
    let mut cuts = vec![f64::NEG_INFINITY; size + 1];
    cuts[size] = f64::INFINITY;
    let total: f64 = hist.iter().sum();
    let (mut acc, mut b) = (0.0, 0usize);
    for r in 1..size {
        let target = total * r as f64 / size as f64;
        while b < BALANCE_BINS && acc + hist[b] < target {
            acc += hist[b];
            b += 1;
        }
        let frac = if b < BALANCE_BINS && hist[b] > 0.0 {
            ((target - acc) / hist[b]).clamp(0.0, 1.0)
        } else {
            0.0
        };
        cuts[r] = lo + (b as f64 + frac) * width;
    }
    cuts
}

/// max/mean − 1 of per-rank loads (0 for a single rank or no load).
pub fn imbalance(loads: &[f64]) -> f64 {
    let mean = loads.iter().sum::<f64>() / loads.len().max(1) as f64;
    if mean <= 0.0 {
        return 0.0;
    }
    loads.iter().cloned().fold(0.0, f64::max) / mean - 1.0
}

/// A rank's box for the halo: (lo, hi) per axis of its owned particles (lo > hi on x: no
/// particles; unused axes ignored).
pub type RankBox = [(f64, f64); 3];

/// Which of this rank's particles (positions `x`, one slice per axis of the scene) each other
/// rank needs as halo: those within `depth` of the other rank's box `boxes[r]` on every axis
/// (minimum image on an axis d with `period[d]`). A particle within the stencil's reach of an
/// owned one is within `depth` of the owner's box on each axis, so a rank grid receives the
/// same neighbourhoods as slabs, only less of what lies beyond them.
pub fn halo_lists(
    me: usize,
    x: &[&[f64]],
    boxes: &[RankBox],
    depth: f64,
    period: [Option<f64>; 3],
) -> Vec<Vec<usize>> {
    let size = boxes.len();
    let dim = x.len();
    let mut out = vec![Vec::new(); size];
    let mine = boxes[me];
    if mine[0].0 > mine[0].1 {
        return out;
    }
    let near = |xi: f64, (lo, hi): (f64, f64), d: usize| -> bool {
        let inside = |y: f64| y >= lo - depth && y <= hi + depth;
        match period[d] {
            Some(l) => inside(xi) || inside(xi - l) || inside(xi + l),
            None => inside(xi),
        }
    };
    // only ranks whose widened box meets this rank's own on every non-periodic axis
    let targets: Vec<usize> = (0..size)
        .filter(|&r| r != me && boxes[r][0].0 <= boxes[r][0].1)
        .filter(|&r| {
            (0..dim).all(|d| {
                let ((lo, hi), (mlo, mhi)) = (boxes[r][d], mine[d]);
                period[d].is_some() || (lo - depth <= mhi && hi + depth >= mlo)
            })
        })
        .collect();
    for i in 0..x.first().map_or(0, |c| c.len()) {
        for &r in &targets {
            if (0..dim).all(|d| near(x[d][i], boxes[r][d], d)) {
                out[r].push(i);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cuts_split_the_weight_equally() {
        // 3 ranks, weight crowded on the left: 900 points in [0, 0.1), 100 in [0.1, 1)
        let mut x: Vec<f64> = (0..900).map(|i| i as f64 / 9000.0).collect();
        x.extend((0..100).map(|i| 0.1 + 0.9 * i as f64 / 100.0));
        let w = vec![1.0; x.len()];
        let cuts = balanced_cuts(&SerialComm, 3, &x, &w);
        let mut count = [0.0; 3];
        for &xi in &x {
            count[owner_of(&cuts, xi)] += 1.0;
        }
        assert!(imbalance(&count) < 0.01, "{count:?}");
        assert_eq!(owner_of(&cuts, -1e9), 0);
        assert_eq!(owner_of(&cuts, 1e9), 2);
    }

    #[test]
    fn halo_takes_what_is_within_depth_with_periodic_images() {
        let x: &[f64] = &[0.05, 0.3, 0.45];
        let any = (0.0, 1.0);
        let ext = [[(0.0, 0.5), any, any], [(0.5, 1.0), any, any]];
        let open = halo_lists(0, &[x], &ext, 0.1, [None; 3]);
        assert_eq!(open[1], vec![2]);
        let per = halo_lists(0, &[x], &ext, 0.1, [Some(1.0), None, None]);
        assert_eq!(per[1], vec![0, 2]);
        assert!(per[0].is_empty());
    }

    #[test]
    fn a_grid_halo_is_within_depth_on_every_axis() {
        // 2 × 2 blocks of the unit square; rank 0 holds four points of the block [0, ½)²
        let x: &[f64] = &[0.1, 0.45, 0.45, 0.05];
        let y: &[f64] = &[0.1, 0.1, 0.45, 0.95];
        let (a, b) = ((0.0, 0.5), (0.5, 1.0));
        let ext = [[a, a, a], [a, b, a], [b, a, a], [b, b, a]];
        let open = halo_lists(0, &[x, y], &ext, 0.12, [None; 3]);
        // point 3 (y = 0.95) lies inside rank 1's box
        assert_eq!(open, vec![vec![], vec![2, 3], vec![1, 2], vec![2]]);
        // periodic y: the images of points 0 and 1 (y = 1.1) are within 0.12 of the blocks
        // above, so ranks 1 and 3 need them too; point 3's image (y = −0.05) is near rank 2's
        // block in y but x = 0.05 is not within 0.12 of x = 0.5
        let per = halo_lists(0, &[x, y], &ext, 0.12, [None, Some(1.0), None]);
        assert_eq!(per, vec![vec![], vec![0, 1, 2, 3], vec![1, 2], vec![1, 2]]);
    }
}
