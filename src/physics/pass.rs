//! The pass contract: what every neighbour pass of a right-hand side declares and provides.
//!
//! A pass is a loop over each particle's pair segment ([`Pass::pairs`], written once, generic
//! over the lane and the stored pair precision) followed by per-particle hooks in the style of
//! SWIFT's end-of-loop functions: [`Pass::finish`] on the real particles of a block (the EOS after
//! a summation, the stored velocity gradient), [`Pass::ghost`] for each wall ghost of those
//! particles, then [`Pass::settle`] (a finish that must see the raw values first, as the stress
//! from a gradient does). The columns a pass reads and writes are declared, so the sweep
//! allocates exactly the frame columns its pipeline needs and schedules each pass on a slab only
//! once the passes it reads from have finished on the neighbouring slabs.

use crate::boundary::GhostSet;
use crate::integrate::limits::{LimitInput, LocalLimits};
use crate::pairs::{Frame, PairBlock, PairReal};
pub use crate::pairs::{RhsInput, RhsOutput};
use crate::simd::Lane;

/// A column of the sweep's working [`Frame`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum Col {
    /// Positions.
    X,
    /// Velocities.
    V,
    /// Masses.
    M,
    /// Specific internal energies (the frame's copy; the EOS of a single fluid reads the input).
    U,
    /// Support radii (variable smoothing only).
    H,
    /// Densities (read by pair terms that need ρ_j).
    Rho,
    /// Volumes m/ρ.
    Vol,
    /// Pressures.
    P,
    /// Sound speeds (read by pair terms that need c_j).
    Cs,
    /// Fluid index (multi-fluid scenes).
    Fluid,
    /// Viscous tensor, D×D components.
    Stress,
    /// Shear viscosity per particle (the split viscous operator's pair Laplacian).
    Eta,
    /// Renormalised density gradient, D components (δ-SPH's density diffusion).
    GradRho,
    /// Capillary stress Π, D×D components (surface tension's colour-gradient pass).
    Capillary,
}

/// A set of frame columns.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Cols(u32);

impl Cols {
    /// No column.
    pub const NONE: Cols = Cols(0);
    /// The set of `cols`.
    pub const fn of(cols: &[Col]) -> Cols {
        let mut b = 0;
        let mut k = 0;
        while k < cols.len() {
            b |= 1 << cols[k] as u32;
            k += 1;
        }
        Cols(b)
    }
    /// `self` with `c` added when `on`.
    pub const fn with(self, c: Col, on: bool) -> Cols {
        Cols(self.0 | ((on as u32) << c as u32))
    }
    /// Union.
    pub const fn union(self, o: Cols) -> Cols {
        Cols(self.0 | o.0)
    }
    /// True when `c` is in the set.
    pub const fn has(self, c: Col) -> bool {
        self.0 & (1 << c as u32) != 0
    }
    /// True when the sets share a column.
    pub const fn meets(self, o: Cols) -> bool {
        self.0 & o.0 != 0
    }
}

/// What a pass's per-particle hooks may write: the working frame (for later passes) and the
/// right-hand side's outputs (indexed by input order through `perm`).
pub struct Sink<'a> {
    /// The working frame, cell order.
    pub frame: &'a mut Frame,
    /// Outputs, input order.
    pub out: &'a mut RhsOutput,
    /// Frame index → input index (≥ n for ghosts).
    pub perm: &'a [u32],
    /// The input's specific internal energy (input order).
    pub u: &'a [f64],
    /// The wall ghosts of this evaluation.
    pub ghosts: &'a GhostSet,
}

/// A neighbour pass of the right-hand side. See the module documentation for the order in which
/// the sweep calls the hooks.
pub trait Pass: Sync {
    /// Per-block result of the pair loop (block-local order), reused between blocks.
    type Out: Default + Send + 'static;
    /// Name in summaries.
    fn name(&self) -> &'static str;
    /// Frame columns the pair loop and the hooks read.
    fn reads(&self) -> Cols;
    /// Frame columns the hooks write (read by later passes at neighbouring particles; a later
    /// pass that reads one of them waits for this pass on the neighbouring slabs).
    fn writes(&self) -> Cols;
    /// True when wall ghosts take this pass's results from their originals ([`Pass::ghost`]):
    /// a later pass on a slab then also waits for the originals of the slab's ghosts.
    fn has_ghosts(&self) -> bool {
        false
    }
    /// The pair loop over one block.
    fn pairs<L: Lane, T: PairReal>(&self, blk: &PairBlock<T>, frame: &Frame, out: &mut Self::Out);
    /// Per-particle end of the loop, for the block's real particles.
    fn finish<T: PairReal>(&self, blk: &PairBlock<T>, res: &Self::Out, sink: &mut Sink);
    /// Ghost `g` (frame index, ghost number `gi`) from its original `o` (frame index), after the
    /// original's [`Pass::finish`].
    fn ghost(&self, _sink: &mut Sink, _g: usize, _o: usize, _gi: usize) {}
    /// Per-particle work on the block's real particles after the ghosts' [`Pass::ghost`].
    fn settle<T: PairReal>(&self, _blk: &PairBlock<T>, _sink: &mut Sink) {}
    /// Sizes the outputs this pass writes for `n` real particles, before the sweep.
    fn begin(&self, _n: usize, _out: &mut RhsOutput) {}
    /// The limits this pass puts on the step, over this rank's particles, into `out` (by
    /// [`crate::integrate::limits::Limiter`]); none by default.
    fn step_limits(&self, _inp: &LimitInput, _out: &mut LocalLimits) {}
}
