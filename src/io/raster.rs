//! The particles of a scatter picture as a pixel layer that ranks can combine: each particle
//! fills its marker square with its colour where its draw key (particle id + 1) is the largest
//! so far, so the layer is that of drawing every particle in key order, and the layers of
//! several ranks merge by the same rule (a maximum: associative and commutative) into the
//! picture of the whole state, whatever the rank count. Memory: 12 bytes per pixel on each
//! rank (10.8 MB at 1000 × 900), independent of the particle count.

/// The points of a scatter picture: `pts(i)`, i < n, drawn in the order of `key(i)` (≥ 1,
/// distinct: a later key covers an earlier one where markers overlap).
pub struct Points<'a> {
    /// Candidates.
    pub n: usize,
    /// (x, y, value) of candidate i, `None` if it is not drawn.
    pub pts: &'a dyn Fn(usize) -> Option<(f64, f64, f64)>,
    /// Draw key of candidate i.
    pub key: &'a dyn Fn(usize) -> u64,
}

/// One rank's pixels: the draw key (0: no particle) and colour of each.
pub struct Layer {
    w: usize,
    h: usize,
    key: Vec<u64>,
    rgb: Vec<u32>,
}

impl Layer {
    /// An empty layer of `w` × `h` pixels.
    pub fn new(w: u32, h: u32) -> Self {
        let (w, h) = (w as usize, h as usize);
        Layer {
            w,
            h,
            key: vec![0; w * h],
            rgb: vec![0; w * h],
        }
    }

    /// Fill the square of half-side `m` pixels centred on pixel (cx, cy), cut at the image's
    /// edges (as the bitmap backend fills a rectangle [cx − m, cx + m + 1)²), with `rgb` where
    /// `key` is larger than the key already there.
    pub fn square(&mut self, (cx, cy): (i32, i32), m: i32, key: u64, (r, g, b): (u8, u8, u8)) {
        let c = (u32::from(r) << 16) | (u32::from(g) << 8) | u32::from(b);
        let clip = |a: i32, n: usize| (a.max(0) as usize).min(n);
        let (x0, x1) = (
            clip(cx.saturating_sub(m), self.w),
            clip(cx.saturating_add(m + 1), self.w),
        );
        let (y0, y1) = (
            clip(cy.saturating_sub(m), self.h),
            clip(cy.saturating_add(m + 1), self.h),
        );
        for y in y0..y1 {
            for p in y * self.w + x0..y * self.w + x1 {
                if key > self.key[p] {
                    self.key[p] = key;
                    self.rgb[p] = c;
                }
            }
        }
    }

    /// The drawn pixels in pixel order, two words each: pixel index << 24 | colour, key.
    pub fn sparse(&self) -> Vec<u64> {
        let mut out = Vec::new();
        for (p, (&k, &c)) in self.key.iter().zip(&self.rgb).enumerate() {
            if k != 0 {
                out.extend([((p as u64) << 24) | u64::from(c), k]);
            }
        }
        out
    }
}

/// Merge the sparse layer `other` into `acc` (both in pixel order): at a pixel both draw, the
/// larger key wins. In place: `acc` grows by `other`'s length and is filled from the back
/// (the write position never passes the unread part of `acc`), so the merge holds no third
/// buffer (rank 0's picture merge peaks at the merged layer plus the received one).
pub fn merge_sparse(acc: &mut Vec<u64>, other: &[u64]) {
    let na = acc.len();
    acc.reserve_exact(other.len());
    acc.resize(na + other.len(), 0);
    let px = |w: u64| w >> 24;
    // a, b: words of acc and other not yet placed; w: the next free word from the back
    let (mut a, mut b, mut w) = (na, other.len(), na + other.len());
    while b > 0 {
        let (pa, pb) = (a.checked_sub(2).map(|i| px(acc[i])), px(other[b - 2]));
        let pair = match pa {
            Some(pa) if pa > pb => {
                a -= 2;
                [acc[a], acc[a + 1]]
            }
            Some(pa) if pa == pb => {
                a -= 2;
                b -= 2;
                if acc[a + 1] >= other[b + 1] {
                    [acc[a], acc[a + 1]]
                } else {
                    [other[b], other[b + 1]]
                }
            }
            _ => {
                b -= 2;
                [other[b], other[b + 1]]
            }
        };
        w -= 2;
        acc[w..w + 2].copy_from_slice(&pair);
    }
    // what is left of acc lies below every placed word, in place already when nothing
    // collided; otherwise close the gap of the collided pixels
    if w > a {
        acc.copy_within(w.., a);
        acc.truncate(acc.len() - (w - a));
    }
}

/// The pixels of a sparse layer of width `w`: (x, y, (r, g, b)).
pub fn pixels(sparse: &[u64], w: u32) -> impl Iterator<Item = (i32, i32, (u8, u8, u8))> + '_ {
    sparse.chunks_exact(2).map(move |p| {
        let (i, c) = (p[0] >> 24, p[0] & 0xff_ffff);
        let (x, y) = ((i % u64::from(w)) as i32, (i / u64::from(w)) as i32);
        (x, y, ((c >> 16) as u8, (c >> 8) as u8, c as u8))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_layers_merge_to_the_layer_of_all_points() {
        let mut s = 12345u64;
        let mut rnd = |n: i32| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s % n as u64) as i32 - 3
        };
        let pts: Vec<((i32, i32), u8)> = (0..3000).map(|k| ((rnd(46), rnd(36)), k as u8)).collect();
        let draw = |sel: &dyn Fn(usize) -> bool| {
            let mut l = Layer::new(40, 30);
            for (k, &(c, v)) in pts.iter().enumerate().filter(|&(k, _)| sel(k)) {
                l.square(c, 1, k as u64 + 1, (v, 0, 255 - v));
            }
            l.sparse()
        };
        let all = draw(&|_| true);
        let mut a = draw(&|k| k % 3 == 0);
        merge_sparse(&mut a, &draw(&|k| k % 3 == 1));
        let mut b = draw(&|k| k % 3 == 2);
        merge_sparse(&mut b, &a);
        assert_eq!(b, all);
        // the last point in key order wins its centre pixel
        let ((cx, cy), v) = *pts.iter().rfind(|p| p.0 .0 >= 0 && p.0 .1 >= 0).unwrap();
        let k = pts.iter().rposition(|p| p.0 == (cx, cy)).unwrap();
        let got = pixels(&all, 40)
            .find(|&(x, y, _)| (x, y) == (cx, cy))
            .unwrap();
        assert_eq!(got.2, (pts[k].1, 0, 255 - pts[k].1), "{v}");
    }

    #[test]
    fn in_place_merge_is_the_merge_of_pixel_maps() {
        use std::collections::BTreeMap;
        // layers as maps pixel -> (key, colour); the merge keeps the larger key per pixel
        let layer = |seed: u64, n: usize, span: u64| -> Vec<u64> {
            let mut s = seed;
            let mut m = BTreeMap::new();
            for _ in 0..n {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let (p, k) = ((s >> 33) % span, (s >> 13) % 1000 + 1);
                m.insert(p, ((p << 24) | (k & 0xff_ffff), k));
            }
            m.values().flat_map(|&(w, k)| [w, k]).collect()
        };
        let naive = |a: &[u64], b: &[u64]| -> Vec<u64> {
            let mut m: BTreeMap<u64, (u64, u64)> = BTreeMap::new();
            for p in a.chunks_exact(2).chain(b.chunks_exact(2)) {
                let e = m.entry(p[0] >> 24).or_insert((p[0], p[1]));
                if p[1] > e.1 {
                    *e = (p[0], p[1]);
                }
            }
            m.values().flat_map(|&(w, k)| [w, k]).collect()
        };
        for (na, nb, span) in [
            (0, 50, 100),
            (50, 0, 100),
            (0, 0, 10),
            (300, 200, 400),
            (40, 400, 90),
        ] {
            let (a, b) = (
                layer(na as u64 + 1, na, span),
                layer(nb as u64 + 7, nb, span),
            );
            let mut got = a.clone();
            merge_sparse(&mut got, &b);
            assert_eq!(got, naive(&a, &b), "{na} {nb} {span}");
        }
    }

    #[test]
    fn layer_pixels_are_the_bytes_of_filling_the_squares_in_order() {
        use plotters::prelude::*;
        let (w, h) = (60u32, 40u32);
        type Pt = ((i32, i32), (u8, u8, u8));
        let pts: Vec<Pt> = (0..400)
            .map(|k: i32| {
                let c = ((k * 37) % 70 - 5, (k * 53) % 50 - 5);
                (c, ((k * 7) as u8, (k * 13) as u8, (k * 29) as u8))
            })
            .collect();
        let mut direct = vec![255u8; (3 * w * h) as usize];
        let mut layered = direct.clone();
        {
            let bm = BitMapBackend::with_buffer(&mut direct, (w, h)).into_drawing_area();
            for &((x, y), (r, g, b)) in &pts {
                let rect = [(x - 2, y - 2), (x + 3, y + 3)];
                bm.draw(&Rectangle::new(rect, RGBColor(r, g, b).filled()))
                    .unwrap();
            }
            bm.present().unwrap();
        }
        {
            let mut l = Layer::new(w, h);
            for (k, &(c, rgb)) in pts.iter().enumerate() {
                l.square(c, 2, k as u64 + 1, rgb);
            }
            let bm = BitMapBackend::with_buffer(&mut layered, (w, h)).into_drawing_area();
            for (x, y, (r, g, b)) in pixels(&l.sparse(), w) {
                let rect = [(x, y), (x + 1, y + 1)];
                bm.draw(&Rectangle::new(rect, RGBColor(r, g, b).filled()))
                    .unwrap();
            }
            bm.present().unwrap();
        }
        assert!(direct == layered);
    }
}
