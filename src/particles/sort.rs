//! Space-filling order: slab along x first, Morton (Z-order) of the cell inside the slab second.
//!
//! The sweep (paper §2.2) walks slabs left to right, so particles of one slab must be
//! contiguous; inside a slab the Morton order keeps neighbours close in memory.

/// Interleave the low 21 bits of `a` and `b` (2-D Morton key).
pub fn morton2(a: u32, b: u32) -> u64 {
    fn spread(v: u32) -> u64 {
        let mut x = v as u64 & 0x1f_ffff;
        x = (x | (x << 16)) & 0x0000_ffff_0000_ffff;
        x = (x | (x << 8)) & 0x00ff_00ff_00ff_00ff;
        x = (x | (x << 4)) & 0x0f0f_0f0f_0f0f_0f0f;
        x = (x | (x << 2)) & 0x3333_3333_3333_3333;
        x = (x | (x << 1)) & 0x5555_5555_5555_5555;
        x
    }
    spread(a) | (spread(b) << 1)
}

/// Interleave the low 21 bits of `a`, `b`, `c` (3-D Morton key).
pub fn morton3(a: u32, b: u32, c: u32) -> u64 {
    fn spread(v: u32) -> u64 {
        let mut x = v as u64 & 0x1f_ffff;
        x = (x | (x << 32)) & 0x001f_0000_0000_ffff;
        x = (x | (x << 16)) & 0x001f_0000_ff00_00ff;
        x = (x | (x << 8)) & 0x100f_00f0_0f00_f00f;
        x = (x | (x << 4)) & 0x10c3_0c30_c30c_30c3;
        x = (x | (x << 2)) & 0x1249_2492_4924_9249;
        x
    }
    spread(a) | (spread(b) << 1) | (spread(c) << 2)
}

/// Geometry of the sort: origin and cell size per axis, and the number of cells.
#[derive(Clone, Debug)]
pub struct SortGrid {
    /// Lower corner.
    pub origin: [f64; 3],
    /// Cell edge per axis.
    pub cell: [f64; 3],
    /// Cells per axis.
    pub n: [usize; 3],
}

impl SortGrid {
    /// Cell coordinates of a point (clamped into the grid).
    #[inline]
    pub fn cell_of(&self, p: [f64; 3], dim: usize) -> [u32; 3] {
        let mut c = [0u32; 3];
        for d in 0..dim {
            let k = ((p[d] - self.origin[d]) / self.cell[d]).floor();
            c[d] = k.clamp(0.0, (self.n[d] - 1) as f64) as u32;
        }
        c
    }
    /// Sort key: slab (x cell) in the high bits, Morton order of (y, z) cells below.
    #[inline]
    pub fn key(&self, c: [u32; 3], dim: usize) -> u64 {
        let inner = match dim {
            1 => 0,
            2 => c[1] as u64,
            _ => morton2(c[1], c[2]),
        };
        ((c[0] as u64) << 42) | inner
    }
}

/// Permutation that orders particles by ([`SortGrid::key`], id), and the keys in the new
/// order. Ties go by particle id rather than by current index, so the order depends on the
/// particles alone: the ranks of a decomposed run, each holding part of them, order their
/// particles as a one-rank run orders the whole set ([`crate::domain`]).
pub fn sort_permutation(pos: &[&[f64]], ids: &[u64], grid: &SortGrid) -> (Vec<u32>, Vec<u64>) {
    let dim = pos.len();
    let n = pos[0].len();
    let mut keyed: Vec<(u64, u64, u32)> = (0..n)
        .map(|i| {
            let mut p = [0.0; 3];
            for d in 0..dim {
                p[d] = pos[d][i];
            }
            (grid.key(grid.cell_of(p, dim), dim), ids[i], i as u32)
        })
        .collect();
    keyed.sort_unstable();
    keyed.into_iter().map(|(k, _, i)| (i, k)).unzip()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn morton_interleaves() {
        assert_eq!(morton2(0b11, 0b00), 0b0101);
        assert_eq!(morton2(0b00, 0b11), 0b1010);
        assert_eq!(morton3(1, 0, 0), 1);
        assert_eq!(morton3(0, 1, 0), 2);
        assert_eq!(morton3(0, 0, 1), 4);
        assert_eq!(morton3(3, 3, 3), 0b111111);
    }

    #[test]
    fn slabs_are_contiguous_after_sort() {
        let grid = SortGrid {
            origin: [0.0; 3],
            cell: [0.1; 3],
            n: [10, 10, 1],
        };
        let xs: Vec<f64> = (0..1000)
            .map(|i| ((i * 7919) % 1000) as f64 / 1000.0)
            .collect();
        let ys: Vec<f64> = (0..1000)
            .map(|i| ((i * 104729) % 997) as f64 / 997.0)
            .collect();
        let ids: Vec<u64> = (0..1000).rev().collect();
        let (perm, keys) = sort_permutation(&[&xs, &ys], &ids, &grid);
        assert!(keys.windows(2).all(|w| w[0] <= w[1]));
        let slabs: Vec<u32> = perm
            .iter()
            .map(|&i| (xs[i as usize] / 0.1) as u32)
            .collect();
        assert!(slabs.windows(2).all(|w| w[0] <= w[1]));
    }
}
