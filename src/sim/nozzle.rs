//! Nozzle inflow buffers: the particles behind the lower-x wall that move at the nozzle's
//! prescribed velocity ([`Kind::Nozzle`]), their release into the domain once they cross the
//! wall (each replaced one buffer depth behind), and the closed-form disc moments that size the
//! buffers so the injected mass flux is exact.

use super::seeds::{Seeds, Share};
use super::Simulation;
use crate::config::{LoadedScene, Scene};
use crate::particles::Field;

/// What a particle is: the value of its `kind` column (scenes with a nozzle only; without
/// one every particle is free).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u64)]
pub enum Kind {
    /// A particle of the fluid in the domain.
    Free = 0,
    /// A nozzle buffer particle: outside the domain, moving at the prescribed velocity with
    /// its state frozen, not counted in the totals, until it crosses the wall.
    Nozzle = 1,
}

impl Kind {
    /// The value stored in the `kind` column.
    pub const fn code(self) -> u64 {
        self as u64
    }
}

/// The nozzle inflow buffers' particles that `share` keeps, into `seeds`: per nozzle,
/// `layers` layers of particles behind the lower-x wall on the domain's own lattice, with the
/// profile's radius (and in 3-D its speed) scaled so the injected flux ρ ∫ v dA is exact;
/// marked [`Kind::Nozzle`], ids from `first_id` in the serial
/// order (nozzle, layer, transverse point). Returns the buffer particles of the whole scene.
pub(super) fn buffers(
    s: &Scene,
    loaded: &LoadedScene,
    share: &Share,
    first_id: u64,
    seeds: &mut Seeds,
) -> u64 {
    let mut id = first_id;
    for nz in &s.nozzles {
        let fk = s
            .fluids
            .iter()
            .position(|f| f.name == nz.fluid)
            .unwrap_or(0);
        let lat = lattice(s, nz);
        let reos = &loaded.materials[fk];
        for k in 0..lat.layers {
            let x = layer_x(s, &lat, k);
            for &(y, z, r) in &lat.transverse {
                id += 1;
                if !share.keeps(&[x, y, z]) {
                    continue;
                }
                seeds.id.push(id - 1);
                seeds.pos.push([x, y, z]);
                seeds.vel.push([nz.speed(r) * lat.speed_factor, 0.0, 0.0]);
                seeds.mass.push(nz.rho * lat.d[0] * lat.d[1] * lat.d[2]);
                seeds.rho0.push(nz.rho);
                seeds.u0.push(reos.u_from_p(nz.rho, nz.p));
                seeds.fluid_of.push(fk as u64);
                seeds.kind_of.push(Kind::Nozzle.code());
            }
        }
    }
    id - first_id
}

/// The x of a buffer's layer `k` (0 at the wall): half a spacing behind the wall, then a
/// spacing per layer.
pub(super) fn layer_x(s: &Scene, lat: &Lattice, k: usize) -> f64 {
    s.domain.min[0] - (k as f64 + 0.5) * lat.d[0]
}

/// One nozzle's buffer lattice: its points across the opening (y, z, and the radius at which
/// the profile is evaluated), its spacings `d` (streamwise, then across; 1 for an axis the
/// scene lacks) and its depth in layers.
pub(super) struct Lattice {
    /// Transverse points (y, z, profile radius).
    pub transverse: Vec<(f64, f64, f64)>,
    /// Spacings: streamwise, y, z.
    pub d: [f64; 3],
    /// Layers behind the wall.
    pub layers: usize,
    /// Factor on the profile's speed that makes the injected flux exact on the lattice (3-D).
    pub speed_factor: f64,
    /// The transverse lattice: first y, y spacing, first z, z spacing.
    pub grid: [f64; 4],
}

/// The buffer lattice of nozzle `nz`: `layers` layers behind the lower-x wall on the
/// cross-section's lattice, with the profile's radius (and in 3-D its speed, the staircase
/// disc's area differing from the disc's) scaled so the injected flux ρ ∫ v dA is exact.
pub(super) fn lattice(s: &Scene, nz: &crate::config::Nozzle) -> Lattice {
    let dim = s.dim();
    let (layers, spacing) = s.nozzle_layers(nz);
    let mut transverse: Vec<(f64, f64, f64)> = Vec::new();
    let axis_pts = |a: usize, c: f64| -> Vec<f64> {
        let lo = (c - nz.radius).max(s.domain.min[a]);
        let hi = (c + nz.radius).min(s.domain.max[a]);
        let cnt = (((hi - lo) / spacing).round() as usize).max(1);
        (0..cnt)
            .map(|j| lo + (j as f64 + 0.5) * (hi - lo) / cnt as f64)
            .collect()
    };
    let ys = axis_pts(1, nz.center[0]);
    let zs = if dim == 3 {
        axis_pts(2, nz.center[1])
    } else {
        vec![0.0]
    };
    let dy = if ys.len() > 1 { ys[1] - ys[0] } else { spacing };
    let dz = if dim == 3 && zs.len() > 1 {
        zs[1] - zs[0]
    } else {
        1.0
    };
    for &y in &ys {
        for &z in &zs {
            let dz = if dim == 3 { z - nz.center[1] } else { 0.0 };
            let r = (y - nz.center[0]).hypot(dz);
            if r <= nz.radius {
                transverse.push((y, z, r));
            }
        }
    }
    // a square lattice covers a disc only approximately (a few per cent at a radius of a few
    // spacings): the buffer keeps the domain's own lattice (so the released liquid and the
    // rim's lattice sites continue it exactly) and its speed is scaled by the ratio of the
    // disc's exact area (clipped by the walls) to its cells' area, so the injected mass flux
    // ρ ∫ v dA is exact; a factor within round-off of 1 (cells covering the clipped disc
    // exactly) is 1
    let mut speed_factor = 1.0;
    if dim == 3 && !transverse.is_empty() {
        let (area, _) = disc_moments_in_box(
            [nz.center[0], nz.center[1]],
            nz.radius,
            [s.domain.min[1], s.domain.min[2]],
            [s.domain.max[1], s.domain.max[2]],
        );
        let f = area / (transverse.len() as f64 * dy * dz);
        if (f - 1.0).abs() > 1e-12 {
            speed_factor = f;
        }
    }
    // the profile's radius scale: point sampling gets the mean of r² over the
    // cross-section wrong by a few per cent (and with it the mean of a parabolic
    // profile, which is linear in r²); evaluate the profile at λr with λ² = (exact mean
    // of r²) / (mean over the points), so the injected flux ρ ∫ v dA is exact
    let exact_r2 = if dim == 3 {
        let (a, m2) = disc_moments_in_box(
            [nz.center[0], nz.center[1]],
            nz.radius,
            [s.domain.min[1], s.domain.min[2]],
            [s.domain.max[1], s.domain.max[2]],
        );
        m2 / a
    } else {
        let (y0, y1) = (
            (nz.center[0] - nz.radius).max(s.domain.min[1]),
            (nz.center[0] + nz.radius).min(s.domain.max[1]),
        );
        ((y1 - nz.center[0]).powi(3) - (y0 - nz.center[0]).powi(3)) / (3.0 * (y1 - y0))
    };
    let point_r2 =
        transverse.iter().map(|t| t.2 * t.2).sum::<f64>() / transverse.len().max(1) as f64;
    let lambda = if point_r2 > 0.0 {
        (exact_r2 / point_r2).sqrt()
    } else {
        1.0
    };
    for t in &mut transverse {
        t.2 *= lambda;
    }
    Lattice {
        transverse,
        d: [spacing, dy, dz],
        layers,
        speed_factor,
        grid: [ys[0], dy, zs[0], dz],
    }
}

/// The lattice sites of a round (3-D) nozzle's channel wall: the points of the buffer's
/// transverse lattice outside the opening, inside the domain, less than `reach` beyond the
/// rim, each with its gap beyond the rim and the buffer column (y, z) whose particles it
/// images (the nearest one; ties to the first in lattice order). The boundary puts a ghost
/// of each buffer particle at each of its column's sites, so the rim rows sum a full
/// neighbourhood on one lattice (the 2-D channel's mirror ghosts, for a round channel).
pub(super) fn rim_sites(s: &Scene, nz: &crate::config::Nozzle, reach: f64) -> Vec<RimSite> {
    let lat = lattice(s, nz);
    if s.dim() != 3 || lat.transverse.is_empty() {
        return Vec::new();
    }
    let [y0, dy, z0, dz] = lat.grid;
    let (c, r) = ([nz.center[0], nz.center[1]], nz.radius);
    let steps = |lo: f64, hi: f64, o: f64, d: f64| {
        let a = ((lo - o) / d).floor() as i64 - 1;
        let b = ((hi - o) / d).ceil() as i64 + 1;
        (a..=b)
            .map(move |j| o + j as f64 * d)
            .filter(move |&p| p >= lo && p <= hi)
    };
    let (ylo, yhi) = (
        (c[0] - r - reach).max(s.domain.min[1]),
        (c[0] + r + reach).min(s.domain.max[1]),
    );
    let (zlo, zhi) = (
        (c[1] - r - reach).max(s.domain.min[2]),
        (c[1] + r + reach).min(s.domain.max[2]),
    );
    let mut out = Vec::new();
    for y in steps(ylo, yhi, y0, dy) {
        for z in steps(zlo, zhi, z0, dz) {
            let gap = (y - c[0]).hypot(z - c[1]) - r;
            if gap <= 0.0 || gap >= reach {
                continue;
            }
            let src = lat
                .transverse
                .iter()
                .min_by(|a, b| {
                    let da = (a.0 - y).hypot(a.1 - z);
                    let db = (b.0 - y).hypot(b.1 - z);
                    da.total_cmp(&db)
                })
                .map(|t| [t.0, t.1])
                .unwrap_or([y, z]);
            out.push(RimSite {
                site: [y, z],
                gap,
                column: src,
            });
        }
    }
    out
}

/// One lattice site of a round nozzle's channel wall (see [`rim_sites`]).
pub struct RimSite {
    /// Transverse position (y, z).
    pub site: [f64; 2],
    /// Distance beyond the rim.
    pub gap: f64,
    /// Transverse position of the buffer column it images.
    pub column: [f64; 2],
}

/// The nozzle whose opening holds the transverse position (y, z) (the first one otherwise).
pub(super) fn nozzle_at(s: &Scene, y: f64, z: f64) -> usize {
    let dim = s.dim();
    s.nozzles
        .iter()
        .position(|nz| {
            let dz = if dim == 3 { z - nz.center[1] } else { 0.0 };
            (y - nz.center[0]).hypot(dz) <= nz.radius
        })
        .unwrap_or(0)
}

impl Simulation {
    /// Buffer particles that crossed the lower-x wall become free fluid; each is replaced at the
    /// back of its buffer (same transverse position, one buffer depth behind), so the buffer
    /// stays full and the injected mass flux is exactly ρ v per area.
    pub(super) fn release_nozzle_particles(&mut self) {
        let x_lo = self.scene.domain.min[0];
        let kind = self.store.col(Field::Kind).u64();
        let x = self.store.get(Field::X);
        let mut crossed: Vec<usize> = (0..kind.len())
            .filter(|&i| kind[i] == Kind::Nozzle.code() && x[i] >= x_lo)
            .collect();
        // replacements are appended in id order, whichever rank holds them
        let ids = self.store.ids();
        crossed.sort_by_key(|&i| ids[i]);
        if crossed.is_empty() {
            return;
        }
        // buffer depth (layers × spacing) of the nozzle each particle came through
        let dim = self.dim();
        let depth_of = |y: f64, z: f64| -> f64 {
            let nz = &self.scene.nozzles[nozzle_at(&self.scene, y, z)];
            let (layers, spacing) = self.scene.nozzle_layers(nz);
            layers as f64 * spacing
        };
        let depths: Vec<f64> = crossed
            .iter()
            .map(|&i| {
                let y = self.store.get(Field::Y)[i];
                let z = if dim == 3 {
                    self.store.get(Field::Z)[i]
                } else {
                    0.0
                };
                depth_of(y, z)
            })
            .collect();
        // the budget: what each released particle brings (mass, momentum, kinetic + internal
        // energy), and its flow work p m/ρ for reference (see `super::budget`)
        let multi = self.store.has(Field::P);
        for &i in &crossed {
            let m = self.store.get(Field::M)[i];
            let rho = self.store.get(Field::Rho)[i];
            let u = self.store.get(Field::U)[i];
            let mut v2 = 0.0;
            for d in 0..dim {
                let v = self.store.get(Field::vel(d))[i];
                self.budget.injected[1 + d] += m * v;
                v2 += v * v;
            }
            self.budget.injected[0] += m;
            self.budget.injected[4] += m * (0.5 * v2 + u);
            let p = if multi {
                self.store.get(Field::P)[i]
            } else {
                self.eval.phys.eos.p_cs(rho, u).0
            };
            self.budget.flow_work += p * m / rho;
        }
        let n0 = self.store.len();
        self.store.resize(n0 + crossed.len());
        for (k, &i) in crossed.iter().enumerate() {
            let j = n0 + k;
            self.injected_mass += self.store.get(Field::M)[i];
            self.store.col_mut(Field::Kind).u64_mut()[i] = Kind::Free.code();
            for f in self.store.fields() {
                if f == Field::Id {
                    continue;
                }
                let c = self.store.col_mut(f);
                match c.elem() {
                    crate::particles::ElemType::F64 => {
                        let v = c.f64()[i];
                        c.f64_mut()[j] = v;
                    }
                    crate::particles::ElemType::U64 => {
                        let v = c.u64()[i];
                        c.u64_mut()[j] = v;
                    }
                }
            }
            self.store.col_mut(Field::Kind).u64_mut()[j] = Kind::Nozzle.code();
            self.store.get_mut(Field::X)[j] -= depths[k];
            // the replacement of buffer slot k takes id + slots: ids of one slot stay in one
            // residue class mod slots, so they never collide with another slot's, on any rank
            let id = self.store.ids()[i] + self.nozzle_slots;
            self.store.col_mut(Field::Id).u64_mut()[j] = id;
            self.next_id = self.next_id.max(id + 1);
        }
    }
}

/// Area A and second moment ∫ r² dA of the disc of centre `c` and radius `r` inside the
/// rectangle [lo, hi], in closed form: the chord integrals ∫ √(r² − t²) dt, ∫ t² √(r² − t²) dt
/// and ∫ (r² − t²)^{3/2} dt (elementary; Gradshteyn & Ryzhik 2.271) taken geometrically, as
/// triangles and circular sectors, exact to round-off. About the centre the rectangle
/// splits into its parts in the four quadrants; in each, mirrored to X, Y ≥ 0, the part
/// [p0, p1] × [q0, q1] of the quarter disc is Q(p0, q0) − Q(p1, q0) − Q(p0, q1) + Q(p1, q1)
/// by inclusion–exclusion over its corners, with Q(p, q) the piece {X ≥ p, Y ≥ q} of the
/// disc (`disc_corner_piece`): a right triangle plus a circular segment, all terms positive,
/// so a small piece clipped near the rim keeps its relative accuracy. A rectangle wholly
/// inside the disc is taken directly.
pub(super) fn disc_moments_in_box(c: [f64; 2], r: f64, lo: [f64; 2], hi: [f64; 2]) -> (f64, f64) {
    if r.is_nan() || r <= 0.0 {
        return (0.0, 0.0);
    }
    let (x0, x1) = (lo[0] - c[0], hi[0] - c[0]);
    let (y0, y1) = (lo[1] - c[1], hi[1] - c[1]);
    // a relative interval [a, b]'s parts on the positive and (mirrored) negative half axis,
    // clamped to [0, r]
    let halves = |a: f64, b: f64| {
        [
            (a.clamp(0.0, r), b.clamp(0.0, r)),
            ((-b).clamp(0.0, r), (-a).clamp(0.0, r)),
        ]
    };
    let (mut area, mut m2) = (0.0, 0.0);
    for (p0, p1) in halves(x0, x1) {
        for (q0, q1) in halves(y0, y1) {
            if p1 <= p0 || q1 <= q0 {
                continue;
            }
            if p1.hypot(q1) <= r {
                // the rectangle lies inside the disc
                area += (p1 - p0) * (q1 - q0);
                let cube = |a: f64, b: f64| (b - a) * (a * a + a * b + b * b);
                m2 += ((q1 - q0) * cube(p0, p1) + (p1 - p0) * cube(q0, q1)) / 3.0;
                continue;
            }
            let q00 = disc_corner_piece(r, p0, q0);
            let q10 = disc_corner_piece(r, p1, q0);
            let q01 = disc_corner_piece(r, p0, q1);
            let q11 = disc_corner_piece(r, p1, q1);
            area += (q00.0 - q10.0) - (q01.0 - q11.0);
            m2 += (q00.1 - q10.1) - (q01.1 - q11.1);
        }
    }
    (area, m2)
}

/// Area and ∫ (X² + Y²) dA of the piece {X ≥ p, Y ≥ q} of the disc X² + Y² ≤ r² (p, q ≥ 0):
/// zero with the corner P = (p, q) on or outside the circle; otherwise the right triangle of
/// P, A = (√(r² − q²), q) and B = (p, √(r² − p²)) plus the circular segment over the chord AB,
/// of central angle α = 2 asin(|AB| / 2r): area ½ r² (α − sin α), moment
/// (r⁴/12)(3α − 2 sin α − sin α cos α) = (r⁴/12)(3 (α − sin α) + sin α (1 − cos α)) (the
/// sector's α r⁴/4 less the triangle OAB's), each a sum of positive terms.
fn disc_corner_piece(r: f64, p: f64, q: f64) -> (f64, f64) {
    let rho = p.hypot(q);
    if rho >= r {
        return (0.0, 0.0);
    }
    // r² − p² − q², and the legs from P to the circle without cancellation
    let e = (r - rho) * (r + rho);
    let (xq, yp) = (((r - q) * (r + q)).sqrt(), ((r - p) * (r + p)).sqrt());
    let (dx, dy) = (e / (xq + p), e / (yp + q));
    let tri = 0.5 * dx * dy;
    let sym = |a: f64, b: f64, c: f64| a * a + b * b + c * c + a * b + a * c + b * c;
    let tri_m2 = tri / 6.0 * (sym(p, xq, p) + sym(q, q, yp));
    // the chord's half angle: sin(α/2) = s, and α − sin α
    let s = (dx.hypot(dy) / (2.0 * r)).min(1.0);
    let alpha = 2.0 * s.asin();
    let g = alpha_minus_sin(alpha);
    let seg = 0.5 * r * r * g;
    let seg_m2 = r.powi(4) / 12.0 * (3.0 * g + 4.0 * s.powi(3) * (1.0 - s * s).sqrt());
    (tri + seg, tri_m2 + seg_m2)
}

/// α − sin α without cancellation at small α: its Taylor series below 1 (nested, to 1e-18
/// relative), the difference above (where it is ≥ 0.158 α).
fn alpha_minus_sin(a: f64) -> f64 {
    if a >= 1.0 {
        return a - a.sin();
    }
    let a2 = a * a;
    // α³/3! (1 − α²/(4·5) (1 − α²/(6·7) (1 − …)))
    let mut t = 1.0;
    for k in (2..=10).rev() {
        t = 1.0 - a2 / ((2 * k * (2 * k + 1)) as f64) * t;
    }
    a2 * a / 6.0 * t
}

#[cfg(test)]
mod tests {
    use super::disc_moments_in_box;
    use crate::sim::seeds::SplitMix;
    use std::f64::consts::PI;

    /// Midpoint rule over `n` strips across the first axis, each chord clipped to the box and
    /// its ∫ (X² + Y²) dY exact: the reference the closed form replaced.
    fn quadrature(c: [f64; 2], r: f64, lo: [f64; 2], hi: [f64; 2], n: usize) -> (f64, f64) {
        let (x0, x1) = ((c[0] - r).max(lo[0]), (c[0] + r).min(hi[0]));
        if x1 <= x0 {
            return (0.0, 0.0);
        }
        let dx = (x1 - x0) / n as f64;
        let (mut a, mut m2) = (0.0, 0.0);
        for k in 0..n {
            let x = x0 + (k as f64 + 0.5) * dx - c[0];
            let h = (r * r - x * x).max(0.0).sqrt();
            let (y0, y1) = ((-h).max(lo[1] - c[1]), h.min(hi[1] - c[1]));
            if y1 > y0 {
                a += (y1 - y0) * dx;
                m2 += (x * x * (y1 - y0) + (y1.powi(3) - y0.powi(3)) / 3.0) * dx;
            }
        }
        (a, m2)
    }

    fn close(got: f64, want: f64, rel: f64, what: &str) {
        let err = (got / want - 1.0).abs();
        assert!(
            err <= rel,
            "{what}: {got:e} vs {want:e}, relative error {err:e}"
        );
    }

    // dyadic, so that the boxes' edges below are exact
    const C: [f64; 2] = [0.25, -0.5];
    const R: f64 = 1.75;
    const BIG: f64 = 10.0;

    #[test]
    fn disc_moments_of_whole_half_and_quarter_discs() {
        let (a, m2) = disc_moments_in_box(C, R, [-BIG; 2], [BIG; 2]);
        close(a, PI * R * R, 1e-15, "whole disc area");
        close(m2, PI * R.powi(4) / 2.0, 1e-15, "whole disc moment");
        let (a, m2) = disc_moments_in_box(C, R, [C[0], -BIG], [BIG; 2]);
        close(a, PI * R * R / 2.0, 1e-15, "half disc area");
        close(m2, PI * R.powi(4) / 4.0, 1e-15, "half disc moment");
        // the nozzle's case: the corner of two walls through the centre
        let (a, m2) = disc_moments_in_box(C, R, C, [BIG; 2]);
        close(a, PI * R * R / 4.0, 1e-15, "quarter disc area");
        close(m2, PI * R.powi(4) / 8.0, 1e-15, "quarter disc moment");
        let (a, m2) = disc_moments_in_box([0.0; 2], 40e-6, [0.0; 2], [0.08e-3; 2]);
        close(
            a,
            PI * 40e-6f64.powi(2) / 4.0,
            1e-15,
            "nozzle quarter disc area",
        );
        close(
            m2,
            PI * 40e-6f64.powi(4) / 8.0,
            1e-15,
            "nozzle quarter disc moment",
        );
    }

    #[test]
    fn disc_moments_of_a_segment_cut_by_one_edge() {
        // ∫ t² √(r² − t²) dt and ∫ (r² − t²)^{3/2} dt (Gradshteyn & Ryzhik 2.271): the
        // segment {X ≥ d} has moment ∫_d^r (2 X² h + ⅔ h³) dX, h = √(r² − X²)
        let fx2 = |t: f64| {
            t * (2.0 * t * t - R * R) * (R * R - t * t).sqrt() / 8.0
                + R.powi(4) * (t / R).asin() / 8.0
        };
        let f3 = |t: f64| {
            t * (5.0 * R * R - 2.0 * t * t) * (R * R - t * t).sqrt() / 8.0
                + 3.0 * R.powi(4) * (t / R).asin() / 8.0
        };
        // (these references lose digits to cancellation as d → r: 0.75 r is the last at 1e-14)
        for frac in [-0.625, -0.25, 0.0, 0.25, 0.5, 0.75] {
            let d = frac * R;
            let want_a = R * R * (d / R).acos() - d * (R * R - d * d).sqrt();
            let want_m2 = 2.0 * (fx2(R) - fx2(d)) + 2.0 / 3.0 * (f3(R) - f3(d));
            for (lo, hi) in [
                ([C[0] + d, -BIG], [BIG; 2]),
                ([-BIG; 2], [C[0] - d, BIG]),
                ([-BIG, C[1] + d], [BIG; 2]),
                ([-BIG; 2], [BIG, C[1] - d]),
            ] {
                let (a, m2) = disc_moments_in_box(C, R, lo, hi);
                close(a, want_a, 1e-14, &format!("segment area at d = {frac} r"));
                close(
                    m2,
                    want_m2,
                    1e-14,
                    &format!("segment moment at d = {frac} r"),
                );
            }
        }
    }

    #[test]
    fn disc_moments_of_a_thin_sliver() {
        // the segment at d = (1 − ε) r: area (4√2/3) r² ε^{3/2} (1 − 3ε/20 + O(ε²)) and moment
        // r² A (1 − 4ε/5 + O(ε²)), the O(ε²) under the bounds
        for (eps, rel_a, rel_m) in [
            (2f64.powi(-20), 1e-13, 1e-11),
            (2f64.powi(-30), 1e-13, 1e-13),
        ] {
            let d = (1.0 - eps) * R;
            for (lo, hi) in [([C[0] + d, -BIG], [BIG; 2]), ([-BIG; 2], [BIG, C[1] - d])] {
                let (a, m2) = disc_moments_in_box(C, R, lo, hi);
                let want = 4.0 * 2f64.sqrt() / 3.0 * R * R * eps.powf(1.5) * (1.0 - 0.15 * eps);
                close(a, want, rel_a, &format!("sliver area, ε = {eps:e}"));
                close(
                    m2,
                    R * R * a * (1.0 - 0.8 * eps),
                    rel_m,
                    &format!("sliver moment, ε = {eps:e}"),
                );
            }
        }
    }

    #[test]
    fn disc_moments_of_a_missed_box_and_a_box_inside() {
        assert_eq!(disc_moments_in_box(C, R, [2.1, -BIG], [BIG; 2]), (0.0, 0.0));
        assert_eq!(
            disc_moments_in_box(C, R, [1.5, 1.3], [3.0, 3.0]),
            (0.0, 0.0)
        );
        assert_eq!(
            disc_moments_in_box(C, R, [1.0, 1.0], [0.0, 3.0]),
            (0.0, 0.0)
        );
        // a rectangle straddling the centre, wholly inside: its own area and moment
        let (lo, hi) = ([-0.4, -0.9], [0.9, 0.5]);
        let (a, m2) = disc_moments_in_box(C, R, lo, hi);
        let (u0, u1, v0, v1) = (lo[0] - C[0], hi[0] - C[0], lo[1] - C[1], hi[1] - C[1]);
        close(a, (u1 - u0) * (v1 - v0), 1e-15, "inner box area");
        let want =
            ((v1 - v0) * (u1.powi(3) - u0.powi(3)) + (u1 - u0) * (v1.powi(3) - v0.powi(3))) / 3.0;
        close(m2, want, 1e-14, "inner box moment");
    }

    #[test]
    fn disc_moments_match_a_fine_quadrature() {
        let mut rng = SplitMix(13);
        for k in 0..50 {
            let mut u = || rng.next_f64();
            let c = [4.0 * u() - 2.0, 4.0 * u() - 2.0];
            let r = 0.2 + 2.0 * u();
            // corners within 1.2 r of the centre, so that most boxes clip the disc
            let mut corner = |ci: f64| ci + 2.4 * r * (u() - 0.5);
            let (a0, a1, b0, b1) = (corner(c[0]), corner(c[0]), corner(c[1]), corner(c[1]));
            let (lo, hi) = ([a0.min(a1), b0.min(b1)], [a0.max(a1), b0.max(b1)]);
            let (a, m2) = disc_moments_in_box(c, r, lo, hi);
            let (qa, qm2) = quadrature(c, r, lo, hi, 200_000);
            // relative to the piece, or to a hundredth of the disc for tiny pieces
            let (sa, sm) = (
                qa.max(0.01 * PI * r * r),
                qm2.max(0.01 * PI * r.powi(4) / 2.0),
            );
            assert!(
                (a - qa).abs() <= 1e-7 * sa && (m2 - qm2).abs() <= 1e-7 * sm,
                "box {k}: c {c:?} r {r} [{lo:?}, {hi:?}]: closed ({a:e}, {m2:e}) vs \
                 quadrature ({qa:e}, {qm2:e})"
            );
        }
    }
}
