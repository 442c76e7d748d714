//! The right-hand-side adapter: the store (or a Runge–Kutta stage's state) handed to the
//! evaluator in the canonical sort order, with periodic stage positions wrapped, the variable
//! support from the stage's density, the cell grid's frame over all ranks, the evaluation on
//! one rank or with a halo exchange, and the derived columns (ρ, H, fractions, pressures)
//! kept in the store.

use super::{Kind, Simulation};
use crate::config::{DensityMethod, Smoothing};
use crate::particles::{sort_permutation, Field, SortGrid};
use crate::sweep::{RhsInput, RhsOutput};

/// The bounding box of positions `x` (one slice per axis) and a support `h`, laid out for one
/// minimum-reduction over ranks: [lo per axis, −hi per axis, −h] (unused axes +∞).
fn extent(x: &[&[f64]], h: f64) -> [f64; 7] {
    let mut e = [f64::INFINITY; 7];
    for (d, col) in x.iter().enumerate() {
        for &xi in col.iter() {
            e[d] = e[d].min(xi);
            e[3 + d] = e[3 + d].min(-xi);
        }
    }
    e[6] = -h;
    e
}

impl Simulation {
    /// Order particles by slab and Morton key (one permutation for every column).
    pub fn sort(&mut self) {
        let dim = self.dim();
        let mut g = SortGrid {
            origin: [0.0; 3],
            cell: [1.0; 3],
            n: [1; 3],
        };
        // the bounding box of all ranks' particles and the largest support, in one
        // reduction: [lo..., -hi..., -H_max]
        let pos: Vec<&[f64]> = (0..dim).map(|d| self.store.get(Field::pos(d))).collect();
        let h_local = match self.eval.phys.h_const {
            Some(h) => h,
            None => self.store.get(Field::H).iter().cloned().fold(0.0, f64::max),
        };
        let mut ext = extent(&pos, h_local);
        self.reduce_min(&mut ext);
        let h_max = -ext[6];
        for d in 0..dim {
            let (lo, hi) = (ext[d], -ext[3 + d]);
            let (lo, hi) = if lo <= hi { (lo, hi) } else { (0.0, 0.0) };
            let n = (((hi - lo) / h_max).floor() as usize).clamp(1, 1 << 20);
            g.origin[d] = lo;
            g.cell[d] = ((hi - lo) / n as f64).max(f64::MIN_POSITIVE);
            g.n[d] = n;
        }
        let (perm, keys) = sort_permutation(&pos, self.store.ids(), &g);
        self.store.permute(&perm);
        if let Some(p) = &mut self.par {
            p.keys = keys;
        }
        self.sorted = true;
    }

    fn extra_col(&self) -> Option<usize> {
        match self.scene.hydro.density {
            DensityMethod::Continuity => self.layout.iter().position(|&g| g == Field::Rho),
            DensityMethod::VolumeEvolved => self.layout.iter().position(|&g| g == Field::Vol),
            _ => None,
        }
    }

    /// Evaluate the right-hand side at state `y` (`None`: the store's own state) into `out`,
    /// and keep the derived density (and, for variable smoothing, the support) in the store.
    pub fn rhs(&mut self, y: Option<&[Vec<f64>]>, out: &mut RhsOutput) {
        if y.is_none() && !self.sorted {
            // the evaluator's sums follow the input order: evaluate in the canonical order
            self.sort();
        }
        let dim = self.dim();
        let extra_col = self.extra_col();
        let col = |c: usize, f: Field| -> &[f64] {
            match y {
                Some(y) => &y[c],
                None => self.store.get(f),
            }
        };
        // variable support from the density: the state's, or the last summation's
        let h: Vec<f64> = if self.eval.phys.smoothing == Smoothing::Variable {
            let m = self.store.get(Field::M);
            let rho_of = |i: usize| -> f64 {
                match (self.scene.hydro.density, extra_col) {
                    (DensityMethod::Continuity, Some(c)) => col(c, Field::Rho)[i],
                    (DensityMethod::VolumeEvolved, Some(c)) => m[i] / col(c, Field::Vol)[i],
                    _ => self.store.get(Field::Rho)[i],
                }
            };
            (0..m.len())
                .map(|i| self.eval.phys.h_of(m[i], rho_of(i)))
                .collect()
        } else {
            Vec::new()
        };
        let empty: &[f64] = &[];
        let mut x = [empty; 3];
        let mut v = [empty; 3];
        // A Runge–Kutta stage's positions are not wrapped (the step wraps only its result), but
        // the cell grid files a particle by its periodic cell and the sweep takes plain
        // differences with that cell's image shift: a particle just outside [lo, hi) would be
        // filed one period away from its coordinate and see every neighbour at ~L. Wrap the
        // stage's positions on periodic axes first (only copies; the state is unchanged).
        let bounds = &self.eval.bounds;
        let wrapped: Vec<Option<Vec<f64>>> = (0..dim)
            .map(|d| {
                let xd = col(d, Field::pos(d));
                bounds.needs_wrap(d, xd).then(|| {
                    let mut c = xd.to_vec();
                    bounds.wrap_axis(d, &mut c);
                    c
                })
            })
            .collect();
        for d in 0..dim {
            x[d] = wrapped[d]
                .as_deref()
                .unwrap_or_else(|| col(d, Field::pos(d)));
            v[d] = col(dim + d, Field::vel(d));
        }
        let inp = RhsInput {
            x,
            v,
            u: col(2 * dim, Field::U),
            m: self.store.get(Field::M),
            fluid: if self.store.has(Field::Fluid) {
                self.store.col(Field::Fluid).u64()
            } else {
                &[]
            },
            h: &h,
            extra: extra_col.map(|c| col(c, self.layout[c])),
        };
        // the cell grid's frame: all ranks' particles, widened by H for the ghosts
        let h_local = match self.eval.phys.h_const {
            Some(hc) => hc,
            None => h.iter().cloned().fold(0.0, f64::max),
        };
        let mine = extent(&inp.x[..dim], h_local);
        let active = self.par.as_ref().is_some_and(|p| p.active());
        let all = match &self.par {
            Some(p) if active => p.comm.allgather_f64(&mine),
            _ => mine.to_vec(),
        };
        let mut g = [f64::INFINITY; 7];
        for r in all.chunks(7) {
            for k in 0..7 {
                g[k] = g[k].min(r[k]);
            }
        }
        let h_max = -g[6];
        let (mut lo, mut hi) = ([0.0; 3], [0.0; 3]);
        for d in 0..dim {
            if g[d] <= -g[3 + d] {
                lo[d] = g[d] - h_max;
                hi[d] = -g[3 + d] + h_max;
            }
        }
        self.eval.grid_frame = Some((lo, hi, h_max));
        match &mut self.par {
            Some(p) if active => {
                // every rank's box of owned particles: the halo reaches it on every axis; slabs
                // keep the x extent only (their halo, and its counters, as before the grid)
                let slabs = p.cuts.is_slabs();
                let open = (f64::NEG_INFINITY, f64::INFINITY);
                let extents: Vec<crate::domain::RankBox> = all
                    .chunks(7)
                    .map(|r| {
                        std::array::from_fn(|d| match d {
                            0 => (r[0], -r[3]),
                            _ if slabs => open,
                            _ => (r[d], -r[3 + d]),
                        })
                    })
                    .collect();
                // the auto rule weighs the x faces' bands of slabs; on a rank grid it keeps the
                // deep halo (`run.halo = "thin"` still applies there)
                let run = &self.scene.run;
                let choice = match run.halo {
                    crate::config::HaloChoice::Auto if !slabs => crate::config::HaloChoice::Deep,
                    c => c,
                };
                let xs: Vec<(f64, f64)> = extents.iter().map(|b| b[0]).collect();
                let mode = crate::domain::thin::choose(
                    choice,
                    run.halo_overlap,
                    self.eval.stencil_passes(),
                    &xs,
                    h_max,
                    self.eval.geo.periodic[0],
                );
                crate::domain::eval_distributed(
                    &mut self.eval,
                    p,
                    self.store.ids(),
                    &inp,
                    &extents,
                    h_max,
                    mode,
                    out,
                );
            }
            _ => self.eval.eval(&inp, out),
        }
        let copies = 8 * h.capacity() + super::memory::vecs_bytes(wrapped.iter().flatten());
        self.mem.raise(super::Memory {
            store: self.store.bytes(),
            stages: self.mem.held + out.bytes(),
            frame: self.eval.frame_bytes() + copies,
            pair_window: self
                .eval
                .pool_bytes()
                .max(self.eval.stats.window_peak_bytes),
            ..Default::default()
        });
        if let Some(r) = self.relaxing() {
            // a start's relaxation: −γ v on every particle (its work goes to the budget as
            // the stage's external power)
            for d in 0..dim {
                for (a, &vi) in out.a[d].iter_mut().zip(inp.v[d]) {
                    *a -= r.rate * vi;
                }
            }
        }
        // a summed density (or m/V with an evolved volume) is derived and kept; a density
        // evolved by the continuity equation is state and stays y0
        if self.scene.hydro.density != DensityMethod::Continuity {
            self.store.get_mut(Field::Rho).copy_from_slice(&out.rho);
        }
        if !h.is_empty() {
            self.store.get_mut(Field::H).copy_from_slice(&h);
        }
        if self.store.has(Field::Frac) {
            self.store.get_mut(Field::Frac).copy_from_slice(&out.frac);
            self.store.get_mut(Field::P).copy_from_slice(&out.p);
            // kept in the store; free them before the next stage
            out.frac = Vec::new();
            out.p = Vec::new();
        }
        if let Some(g) = &self.scene.hydro.body_force {
            for d in 0..dim {
                if g[d] != 0.0 {
                    out.a[d].iter_mut().for_each(|a| *a += g[d]);
                }
            }
        }
        if self.store.has(Field::Kind) {
            // nozzle buffer particles move at their prescribed velocity, state frozen
            let kind = self.store.col(Field::Kind).u64();
            for (i, &kd) in kind.iter().enumerate() {
                if kd == Kind::Nozzle.code() {
                    for d in 0..dim {
                        out.a[d][i] = 0.0;
                    }
                    out.du[i] = 0.0;
                    if let Some(x) = out.dextra.get_mut(i) {
                        *x = 0.0;
                    }
                }
            }
        }
        if self.store.has(Field::Vol) && extra_col.is_none() {
            // V = m/ρ, formed in the output's density column (no copy of m), then kept
            for (r, m) in out.rho.iter_mut().zip(self.store.get(Field::M)) {
                *r = m / *r;
            }
            self.store.get_mut(Field::Vol).copy_from_slice(&out.rho);
        }
        out.rho = Vec::new(); // kept in the store; free it before the next stage
    }

    /// `hydro.relaxation` while the step in progress starts before its end (`None` otherwise).
    pub(super) fn relaxing(&self) -> Option<crate::config::Relaxation> {
        self.scene.hydro.relaxation.filter(|r| self.t < r.until)
    }

    /// Recompute derived columns (ρ, and H for variable smoothing) for the current state.
    pub fn refresh_derived(&mut self) {
        let mut out = RhsOutput::default();
        self.eval.want_cs = true;
        self.rhs(None, &mut out);
    }
}
