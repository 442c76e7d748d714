//! The scene's passes in the order they run. A pass joins a scene's pipeline when its
//! `wanted(&Physics)` says so; adding a pass to jetsph is one line of [`pipeline!`] below.

use super::conductivity::Conductivity;
use super::density_gradient::DensityGradient;
use super::force::Force;
use super::gradient::Gradient;
use super::multiphase::Multiphase;
use super::pass::{Col, Cols, Pass};
use super::sharp::NumberDensity;
use super::summation::Summation;
use super::surface_tension::{CapillaryForce, ColourGradient};
use super::Physics;
use crate::integrate::limits::{LimitInput, LocalLimits};

/// Calls a generic function on a pass of the pipeline (the pair loop is generic over the lane
/// and the pair precision, so passes are an enum, not trait objects).
pub trait Visit {
    /// Result.
    type Out;
    /// Visit pass `p`.
    fn visit<P: Pass>(self, p: &P) -> Self::Out;
}

macro_rules! pipeline {
    ($($name:ident: $ty:ident),* $(,)?) => {
        /// One pass of a pipeline.
        pub enum AnyPass<'a> {
            $(
                #[allow(missing_docs)]
                $name($ty<'a>),
            )*
        }

        impl AnyPass<'_> {
            /// Calls `v` with the pass.
            pub fn visit<V: Visit>(&self, v: V) -> V::Out {
                match self {
                    $(AnyPass::$name(p) => v.visit(p),)*
                }
            }
        }

        impl<'a> Pipeline<'a> {
            /// The passes `phys` needs, in order.
            pub fn new(phys: &'a Physics) -> Self {
                let mut passes = Vec::new();
                $(
                    if let Some(p) = $ty::wanted(phys) {
                        passes.push(AnyPass::$name(p));
                    }
                )*
                Pipeline {
                    passes,
                    build: Cols::of(&[Col::X]).with(Col::H, phys.h_const.is_none()),
                }
            }
        }
    };
}

// The order passes run in: each one may read what the passes above it wrote at neighbours.
pipeline! {
    Multiphase: Multiphase,
    NumberDensity: NumberDensity,
    Summation: Summation,
    Gradient: Gradient,
    DensityGradient: DensityGradient,
    ColourGradient: ColourGradient,
    Force: Force,
    Conductivity: Conductivity,
    CapillaryForce: CapillaryForce,
}

/// The passes of a scene, in order.
pub struct Pipeline<'a> {
    /// The passes.
    pub passes: Vec<AnyPass<'a>>,
    /// What the pair build reads (positions, and H where it varies).
    pub build: Cols,
}

struct Limits<'i, 'o>(&'i LimitInput<'i>, &'o mut LocalLimits);
impl Visit for Limits<'_, '_> {
    type Out = ();
    fn visit<P: Pass>(self, p: &P) {
        p.step_limits(self.0, self.1)
    }
}

struct Name;
impl Visit for Name {
    type Out = &'static str;
    fn visit<P: Pass>(self, p: &P) -> &'static str {
        p.name()
    }
}

struct Columns;
impl Visit for Columns {
    type Out = (Cols, Cols, bool);
    fn visit<P: Pass>(self, p: &P) -> (Cols, Cols, bool) {
        (p.reads(), p.writes(), p.has_ghosts())
    }
}

impl AnyPass<'_> {
    /// The pass's name.
    pub fn name(&self) -> &'static str {
        self.visit(Name)
    }
    /// Columns read, columns written, whether ghosts copy its results.
    pub fn columns(&self) -> (Cols, Cols, bool) {
        self.visit(Columns)
    }
}

impl Pipeline<'_> {
    /// The step limits of every pass over this rank's particles.
    pub fn step_limits(&self, inp: &LimitInput) -> LocalLimits {
        let mut out = LocalLimits::default();
        for p in &self.passes {
            p.visit(Limits(inp, &mut out));
        }
        out
    }
    /// The frame columns the sweep fills: what the pair build and every pass read (a pass
    /// writes a column only where the frame has it).
    pub fn columns(&self) -> Cols {
        self.passes
            .iter()
            .fold(self.build, |c, p| c.union(p.columns().0))
    }
    /// Neighbour passes chained in one right-hand side: an owned particle's derivatives depend
    /// on particles up to this many support radii away (the depth of a decomposed run's halo).
    /// A pass that reads what an earlier one wrote adds one link to that pass's chain.
    pub fn depth(&self) -> usize {
        let cols: Vec<(Cols, Cols, bool)> = self.passes.iter().map(|p| p.columns()).collect();
        let mut level = vec![1usize; cols.len()];
        for p in 0..cols.len() {
            for q in 0..p {
                if cols[q].1.meets(cols[p].0) {
                    level[p] = level[p].max(level[q] + 1);
                }
            }
        }
        level.into_iter().max().unwrap_or(0)
    }
}
