//! The thin halo's hook into the sweep (issue 18 item 5): between chained passes a decomposed
//! run replaces its halo particles' intermediate values (what the earlier passes wrote into the
//! frame) with their owners' ones, so the halo need be only one support deep (the paper's code
//! exchanged per pass). The sweep says when ([`relay_points`]) and what; the domain layer does
//! the communication ([`crate::domain`]).

use crate::pairs::Frame;
use crate::physics::{Col, Cols, Pipeline};

/// A thin halo's exchange, driven by the sweep. The sweep calls [`Relay::start`] once every
/// pass before a relay point has run on every slab, then [`Relay::finish`] before the first
/// slab that reads a foreign particle (with overlap, after the slabs that do not).
pub trait Relay {
    /// Whether the frame particle of input index `i` (< the real count) is a halo particle:
    /// its values between passes come from its owner.
    fn foreign(&self, i: usize) -> bool;
    /// Whether the pass after a relay point may run on interior slabs while the exchange is in
    /// flight.
    fn overlap(&self) -> bool;
    /// Begin the exchange of frame columns `cols` (owned particles and their wall ghosts are
    /// sent). `perm` is frame index → input index (≥ real count: ghost), `ghost_of` each
    /// ghost's original.
    fn start(&mut self, cols: Cols, frame: &Frame, perm: &[u32], ghost_of: &[u32]);
    /// Wait for the exchange begun by [`Relay::start`] and write the received values into the
    /// halo particles and their ghosts.
    fn finish(&mut self, frame: &mut Frame);
}

/// Where a thin halo exchanges: (pass index, columns) for each pass that reads at neighbours
/// what an earlier pass wrote since the last exchange. The columns are those written since the
/// last exchange and read by this pass or a later one. The same on every rank (the pipeline's
/// passes only), so empty ranks take part in the same exchanges.
pub fn relay_points(pipe: &Pipeline) -> Vec<(usize, Cols)> {
    let cols: Vec<(Cols, Cols, bool)> = pipe.passes.iter().map(|p| p.columns()).collect();
    let mut out = Vec::new();
    let mut from = 0;
    for p in 0..cols.len() {
        let dirty = cols[from..p].iter().fold(Cols::NONE, |c, q| c.union(q.1));
        if dirty.meets(cols[p].0) {
            let later = cols[p..].iter().fold(Cols::NONE, |c, q| c.union(q.0));
            out.push((p, intersect(dirty, later)));
            from = p;
        }
    }
    out
}

/// Every frame column, in a fixed order (the relay's word order).
pub const ALL_COLS: [Col; 14] = [
    Col::X,
    Col::V,
    Col::M,
    Col::U,
    Col::H,
    Col::Rho,
    Col::Vol,
    Col::P,
    Col::Cs,
    Col::Fluid,
    Col::Stress,
    Col::Eta,
    Col::GradRho,
    Col::Capillary,
];

fn intersect(a: Cols, b: Cols) -> Cols {
    ALL_COLS
        .iter()
        .fold(Cols::NONE, |c, &k| c.with(k, a.has(k) && b.has(k)))
}

/// The frame vectors of `cols` that the frame fills (non-empty), in [`ALL_COLS`] order, one per
/// component: as (column, component) for [`frame_col`] and [`frame_col_mut`].
pub fn frame_keys(frame: &Frame, cols: Cols) -> Vec<(Col, usize)> {
    let mut out = Vec::new();
    for &c in &ALL_COLS {
        if !cols.has(c) {
            continue;
        }
        for k in 0..9 {
            if let Some(v) = col_at(frame, c, k) {
                if !v.is_empty() {
                    out.push((c, k));
                }
            }
        }
    }
    out
}

fn col_at(w: &Frame, c: Col, k: usize) -> Option<&Vec<f64>> {
    let one = |v| (k == 0).then_some(v);
    match c {
        Col::X => w.x.get(k),
        Col::V => w.v.get(k),
        Col::M => one(&w.m),
        Col::U => one(&w.u),
        Col::H => one(&w.h),
        Col::Rho => one(&w.rho),
        Col::Vol => one(&w.vol),
        Col::P => one(&w.p),
        Col::Cs => one(&w.cs),
        Col::Fluid => one(&w.fluid),
        Col::Stress => w.stress.get(k),
        Col::Eta => one(&w.eta),
        Col::GradRho => w.grad_rho.get(k),
        Col::Capillary => w.capillary.get(k),
    }
}

/// The frame vector of a key from [`frame_keys`].
pub fn frame_col(w: &Frame, (c, k): (Col, usize)) -> &[f64] {
    col_at(w, c, k).expect("a key from frame_keys")
}

/// The frame vector of a key from [`frame_keys`], to write.
pub fn frame_col_mut(w: &mut Frame, (c, k): (Col, usize)) -> &mut Vec<f64> {
    match c {
        Col::X => &mut w.x[k],
        Col::V => &mut w.v[k],
        Col::M => &mut w.m,
        Col::U => &mut w.u,
        Col::H => &mut w.h,
        Col::Rho => &mut w.rho,
        Col::Vol => &mut w.vol,
        Col::P => &mut w.p,
        Col::Cs => &mut w.cs,
        Col::Fluid => &mut w.fluid,
        Col::Stress => &mut w.stress[k],
        Col::Eta => &mut w.eta,
        Col::GradRho => &mut w.grad_rho[k],
        Col::Capillary => &mut w.capillary[k],
    }
}
