//! The rank grid (issue 18, item 4): x slabs, each split along y into `py` blocks, each block
//! split along z into `pz` (3-D), every cut a weighted quantile of the work inside its slab or
//! column, so each rank carries the same estimated work. Rank r = (ix·py + iy)·pz + iz owns
//! x\[ix\] ≤ x < x\[ix+1\], y_ix\[iy\] ≤ y < y_ix\[iy+1\], z_ix,iy\[iz\] ≤ z < z_ix,iy\[iz+1\].
//! A 1 × 1 grid along y and z is the slab decomposition, with the same cuts as before.

use super::{balance_bin, cuts_of_weights, owner_of, quantile_cuts, Comm, BALANCE_BINS};

/// The cuts of a rank grid `grid` = \[px, py, pz\]: `x` has px + 1 cuts (±∞ at the ends),
/// `y` px rows of py + 1 (empty when py = 1), `z` px·py rows of pz + 1 (empty when pz = 1).
#[derive(Clone, Debug, PartialEq)]
pub struct Cuts {
    /// Blocks per axis.
    pub grid: [usize; 3],
    /// Cuts along x.
    pub x: Vec<f64>,
    /// Cuts along y per x slab, row-major (py + 1 per slab).
    pub y: Vec<f64>,
    /// Cuts along z per (x, y) column, row-major (pz + 1 per column).
    pub z: Vec<f64>,
}

/// Cuts `n + 1`, ±∞ at the ends, nothing in between yet.
fn open(n: usize) -> Vec<f64> {
    let mut c = vec![f64::NEG_INFINITY; n + 1];
    c[n] = f64::INFINITY;
    c
}

impl Cuts {
    /// `size` slabs along x, every rank owning nothing yet.
    pub fn slabs(size: usize) -> Self {
        Self::open([size, 1, 1])
    }

    /// The grid `grid` with every cut at −∞ (the last rank of each row owns everything).
    pub fn open(grid: [usize; 3]) -> Self {
        let [px, py, pz] = grid;
        Cuts {
            grid,
            x: open(px),
            y: if py > 1 {
                open(py).repeat(px)
            } else {
                Vec::new()
            },
            z: if pz > 1 {
                open(pz).repeat(px * py)
            } else {
                Vec::new()
            },
        }
    }

    /// Ranks of the grid.
    pub fn size(&self) -> usize {
        self.grid.iter().product()
    }

    /// True for x slabs only (no y or z cuts).
    pub fn is_slabs(&self) -> bool {
        self.grid[1] == 1 && self.grid[2] == 1
    }

    fn y_of(&self, ix: usize) -> &[f64] {
        let n = self.grid[1] + 1;
        &self.y[ix * n..(ix + 1) * n]
    }

    fn z_of(&self, col: usize) -> &[f64] {
        let n = self.grid[2] + 1;
        &self.z[col * n..(col + 1) * n]
    }

    /// The rank that owns position `p` (unused axes ignored).
    pub fn owner(&self, p: [f64; 3]) -> usize {
        let [_, py, pz] = self.grid;
        let ix = owner_of(&self.x, p[0]);
        let iy = if py > 1 {
            owner_of(self.y_of(ix), p[1])
        } else {
            0
        };
        let iz = if pz > 1 {
            owner_of(self.z_of(ix * py + iy), p[2])
        } else {
            0
        };
        (ix * py + iy) * pz + iz
    }

    /// Rank r's block: \[lo, hi) per axis (±∞ where the axis is not cut).
    pub fn block(&self, r: usize) -> [(f64, f64); 3] {
        let [_, py, pz] = self.grid;
        let (iz, col) = (r % pz, r / pz);
        let (iy, ix) = (col % py, col / py);
        let all = (f64::NEG_INFINITY, f64::INFINITY);
        let y = if py > 1 {
            let c = self.y_of(ix);
            (c[iy], c[iy + 1])
        } else {
            all
        };
        let z = if pz > 1 {
            let c = self.z_of(col);
            (c[iz], c[iz + 1])
        } else {
            all
        };
        [(self.x[ix], self.x[ix + 1]), y, z]
    }

    /// The ranks whose blocks meet the box \[p − h, p + h\] (in rank order; for slabs the
    /// ranks from the owner of x − h to that of x + h).
    pub fn ranks_near(&self, p: [f64; 3], h: f64, mut f: impl FnMut(usize)) {
        let [_, py, pz] = self.grid;
        let range = |c: &[f64], v: f64| owner_of(c, v - h)..=owner_of(c, v + h);
        for ix in range(&self.x, p[0]) {
            let ys = if py > 1 {
                range(self.y_of(ix), p[1])
            } else {
                0..=0
            };
            for iy in ys {
                let zs = if pz > 1 {
                    range(self.z_of(ix * py + iy), p[2])
                } else {
                    0..=0
                };
                for iz in zs {
                    f((ix * py + iy) * pz + iz);
                }
            }
        }
    }
}

/// Cuts of `grid` that split Σ w over all ranks' particles into equal parts: the x cuts as
/// for slabs ([`cuts_of_weights`] over the global x range `x_range`), then per x slab the y
/// cuts at the quantiles of that slab's weight histogram along y, then per (x, y) column the
/// z cuts, each level one summed histogram of (slabs × [`BALANCE_BINS`]) bins. `stream`
/// calls its argument with every particle's (position, weight) of this rank, the same each
/// call; it is called once per cut axis (plus once for the y/z ranges when the grid cuts y or
/// z). Collective over `comm`; every rank gets the same cuts.
pub fn grid_cuts(
    comm: &dyn Comm,
    grid: [usize; 3],
    x_range: (f64, f64),
    mut stream: impl FnMut(&mut dyn FnMut([f64; 3], f64)),
) -> Cuts {
    let [px, py, pz] = grid;
    let mut cuts = Cuts::open(grid);
    // the y and z ranges (only where they are cut)
    let mut ext = [f64::INFINITY; 4];
    if !cuts.is_slabs() {
        stream(&mut |p, _| {
            ext[0] = ext[0].min(p[1]);
            ext[1] = ext[1].min(-p[1]);
            ext[2] = ext[2].min(p[2]);
            ext[3] = ext[3].min(-p[2]);
        });
        comm.min_f64(&mut ext);
    }
    cuts.x = cuts_of_weights(comm, px, x_range, |hist, bin| {
        stream(&mut |p, w| hist[bin(p[0])] += w);
    });
    if py > 1 {
        let c = cuts.clone();
        cuts.y = level(comm, px, py, (ext[0], -ext[1]), |add| {
            stream(&mut |p, w| add(owner_of(&c.x, p[0]), p[1], w));
        });
    }
    if pz > 1 {
        let c = cuts.clone();
        cuts.z = level(comm, px * py, pz, (ext[2], -ext[3]), |add| {
            stream(&mut |p, w| {
                let ix = owner_of(&c.x, p[0]);
                let iy = if py > 1 {
                    owner_of(c.y_of(ix), p[1])
                } else {
                    0
                };
                add(ix * py + iy, p[2], w)
            });
        });
    }
    cuts
}

/// [`grid_cuts`] of this rank's particles at positions `pos` (one slice per axis of the
/// scene) with weights `w`, over the global x range (one reduction). Collective.
pub fn balanced_grid(comm: &dyn Comm, grid: [usize; 3], pos: &[&[f64]], w: &[f64]) -> Cuts {
    let mut ext = [f64::INFINITY, f64::INFINITY];
    for &xi in pos[0] {
        ext[0] = ext[0].min(xi);
        ext[1] = ext[1].min(-xi);
    }
    comm.min_f64(&mut ext);
    let at = |i: usize| -> [f64; 3] {
        let mut p = [0.0; 3];
        for (d, c) in pos.iter().enumerate() {
            p[d] = c[i];
        }
        p
    };
    grid_cuts(comm, grid, (ext[0], -ext[1]), |f| {
        for (i, &wi) in w.iter().enumerate() {
            f(at(i), wi);
        }
    })
}

/// The cuts (`parts + 1` per row, rows concatenated) of `rows` independent rows over the
/// common range `(lo, hi)`: `fill(add)` calls `add(row, coordinate, weight)` for this rank's
/// particles; one histogram of rows × [`BALANCE_BINS`] bins summed over ranks. As in
/// [`cuts_of_weights`], everything at one coordinate goes to the row's first block.
fn level(
    comm: &dyn Comm,
    rows: usize,
    parts: usize,
    (lo, hi): (f64, f64),
    fill: impl FnOnce(&mut dyn FnMut(usize, f64, f64)),
) -> Vec<f64> {
    if !lo.is_finite() || !hi.is_finite() {
        return open(parts).repeat(rows);
    }
    if hi <= lo {
        let mut c = open(parts);
        c[1..parts].fill(hi.max(lo) + 1.0);
        return c.repeat(rows);
    }
    let width = (hi - lo) / BALANCE_BINS as f64;
    let mut hist = vec![0.0; rows * BALANCE_BINS];
    fill(&mut |row, v, w| hist[row * BALANCE_BINS + balance_bin(v, lo, width)] += w);
    comm.sum_f64(&mut hist);
    hist.chunks(BALANCE_BINS)
        .flat_map(|h| quantile_cuts(parts, lo, width, h))
        .collect()
}

/// The grid of `size` ranks in `dim` dimensions from the scene's `run.rank_grid` (`None`:
/// slabs along x), or why it cannot be used: the product must be the rank count, and a grid
/// cuts only the scene's axes. One process has no grid: the key is ignored there, so a scene
/// with a grid also runs (and resumes) serially.
pub fn resolve_grid(
    rank_grid: Option<&[usize]>,
    size: usize,
    dim: usize,
) -> std::result::Result<[usize; 3], String> {
    let Some(g) = rank_grid.filter(|_| size > 1) else {
        return Ok([size, 1, 1]);
    };
    if g.is_empty() || g.len() > dim || g.contains(&0) {
        return Err(format!(
            "must be 1 to {dim} block counts >= 1 (x, y{}), got {g:?}",
            if dim == 3 { ", z" } else { "" }
        ));
    }
    let mut out = [1; 3];
    out[..g.len()].copy_from_slice(g);
    let n: usize = out.iter().product();
    if n != size {
        return Err(format!(
            "{g:?} is a grid of {n} ranks but the run has {size} (the product of the block counts must be the rank count; [{size}] or no key: {size} slabs along x)"
        ));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domain::{balanced_cuts, imbalance, SerialComm};

    /// Pseudo-random points in the unit square (cube), with 5× the work where x < 0.3 and
    /// y < 0.4.
    fn cloud(dim: usize) -> (Vec<[f64; 3]>, Vec<f64>) {
        let mut state = 7u64;
        let mut next = || {
            // SplitMix64
            state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = state;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut p, mut w) = (Vec::new(), Vec::new());
        for _ in 0..40_000 {
            let q = [next(), next(), if dim == 3 { next() } else { 0.0 }];
            w.push(if q[0] < 0.3 && q[1] < 0.4 { 5.0 } else { 1.0 });
            p.push(q);
        }
        (p, w)
    }

    fn cuts_of(grid: [usize; 3], p: &[[f64; 3]], w: &[f64]) -> Cuts {
        let lo = p.iter().map(|q| q[0]).fold(f64::INFINITY, f64::min);
        let hi = p.iter().map(|q| q[0]).fold(f64::NEG_INFINITY, f64::max);
        grid_cuts(&SerialComm, grid, (lo, hi), |f| {
            for (q, &wi) in p.iter().zip(w) {
                f(*q, wi);
            }
        })
    }

    #[test]
    fn grid_cuts_balance_the_work_on_every_block() {
        for (dim, grid) in [
            (2, [2, 2, 1]),
            (2, [3, 2, 1]),
            (3, [2, 2, 1]),
            (3, [1, 2, 2]),
            (3, [2, 1, 2]),
            (3, [2, 2, 2]),
        ] {
            let (p, w) = cloud(dim);
            let c = cuts_of(grid, &p, &w);
            let size = c.size();
            let mut load = vec![0.0; size];
            for (q, &wi) in p.iter().zip(&w) {
                let r = c.owner(*q);
                load[r] += wi;
                // the block holds the point
                let b = c.block(r);
                for d in 0..3 {
                    assert!(
                        b[d].0 <= q[d] && q[d] < b[d].1,
                        "{grid:?}: {q:?} not in {b:?}"
                    );
                }
            }
            // each cut lies inside one histogram bin of its quantile: a few points off
            assert!(imbalance(&load) < 0.01, "{grid:?}: {load:?}");
            // and so is every x slab (the blocks' rank order is x-major)
            let mut xs = vec![0.0; grid[0]];
            for (q, &wi) in p.iter().zip(&w) {
                xs[c.owner(*q) / (grid[1] * grid[2])] += wi;
            }
            assert!(imbalance(&xs) < 0.01, "{grid:?}: slabs {xs:?}");
        }
    }

    #[test]
    fn slab_grid_cuts_are_the_slab_cuts() {
        let (p, w) = cloud(2);
        let x: Vec<f64> = p.iter().map(|q| q[0]).collect();
        let c = cuts_of([3, 1, 1], &p, &w);
        assert_eq!(c.x, balanced_cuts(&SerialComm, 3, &x, &w));
        assert!(c.y.is_empty() && c.z.is_empty());
    }

    #[test]
    fn owner_block_and_ranks_near_agree() {
        let c = Cuts {
            grid: [2, 2, 1],
            x: vec![f64::NEG_INFINITY, 0.5, f64::INFINITY],
            y: vec![
                f64::NEG_INFINITY,
                0.3,
                f64::INFINITY,
                f64::NEG_INFINITY,
                0.7,
                f64::INFINITY,
            ],
            z: Vec::new(),
        };
        assert_eq!(c.owner([0.2, 0.2, 0.0]), 0);
        assert_eq!(c.owner([0.2, 0.5, 0.0]), 1);
        assert_eq!(c.owner([0.6, 0.5, 0.0]), 2);
        assert_eq!(c.owner([0.6, 0.8, 0.0]), 3);
        assert_eq!(
            c.block(3),
            [
                (0.5, f64::INFINITY),
                (0.7, f64::INFINITY),
                (f64::NEG_INFINITY, f64::INFINITY)
            ]
        );
        let mut near = Vec::new();
        c.ranks_near([0.45, 0.5, 0.0], 0.1, |r| near.push(r));
        assert_eq!(near, vec![1, 2]);
        near.clear();
        c.ranks_near([0.45, 0.25, 0.0], 0.1, |r| near.push(r));
        assert_eq!(near, vec![0, 1, 2]);
    }

    #[test]
    fn a_grid_must_match_the_rank_count_and_the_dimension() {
        assert_eq!(resolve_grid(None, 4, 2), Ok([4, 1, 1]));
        assert_eq!(resolve_grid(Some(&[2, 2]), 4, 2), Ok([2, 2, 1]));
        assert_eq!(resolve_grid(Some(&[1, 2, 2]), 4, 3), Ok([1, 2, 2]));
        assert_eq!(resolve_grid(Some(&[3]), 3, 1), Ok([3, 1, 1]));
        assert_eq!(resolve_grid(Some(&[2, 2]), 1, 2), Ok([1, 1, 1]));
        assert!(resolve_grid(Some(&[2, 2]), 3, 2)
            .unwrap_err()
            .contains("run has 3"));
        assert!(resolve_grid(Some(&[1, 2, 2]), 4, 2).is_err());
        assert!(resolve_grid(Some(&[2, 0]), 4, 2).is_err());
    }
}
