//! The equations, as passes over SIMD batches of pairs (paper §1.1–1.2).
//!
//! Notation: dx = x_i − x_j, v_ij = v_i − v_j, ∇_i W_ij = F_ij dx, V_j = m_j/ρ_j.
//!
//! * Summation pass: ρ_i = Σ_j m_j W_ij (self term included), or V_i = 1/Σ_j W_ij, ρ_i = m_i/V_i.
//! * Force pass:
//!   - Euler equation with the symmetric pressure term (paper eq. for dv/dt, with ∇W):
//!     dv_i/dt = −(1/ρ_i) Σ_j V_j (p_i + p_j) ∇_i W_ij,
//!   - energy equation consistent with it, so Σ m(½v² + u) is conserved exactly by the
//!     right-hand side: du_i/dt = (1/(2ρ_i)) Σ_j V_j (p_i + p_j) v_ij·∇_i W_ij,
//!   - continuity (Galilean-invariant form, paper §1.2): dρ_i/dt = −ρ_i Σ_j V_j (v_j − v_i)·∇_i W_ij,
//!   - evolved volume (paper §1.1): dV_i/dt = −V_i Σ_j V_j (v_i − v_j)·∇_i W_ij,
//!   - Monaghan–Gingold artificial viscosity (Monaghan 1992, eq. 4.1–4.2) with h = H/2:
//!     μ_ij = h_ij v_ij·dx / (r² + ε h_ij²) for v_ij·dx < 0, else 0;
//!     Π_ij = (−α c̄_ij μ_ij + β μ_ij²)/ρ̄_ij, adding −Σ_j m_j Π_ij ∇_iW_ij to dv_i/dt and
//!     ½ Σ_j m_j Π_ij v_ij·∇_iW_ij to du_i/dt.
//!   - density diffusion (δ-SPH; Molteni & Colagrossi 2009, eq. 8; Antuono et al. 2010, the
//!     renormalised gradient optional: [`density_gradient`]), continuity only: dρ_i/dt += 2δ Σ_j h_ij c̄_ij (ρ_i − ρ_j) F_ij V_j
//!     (δ h c ∇²ρ by Brookshaw's two-point Laplacian, h_ij = H_ij/2, c̄_ij = (c_i + c_j)/2). It
//!     reads only ρ and c_s of the pair, which the state gives: no extra neighbour pass.
//!   - physical viscosity (paper §3.4, Flebbe et al. 1994), after a velocity-gradient pass
//!     G_i = Σ_j V_j (v_j − v_i) ⊗ ∇_iW_ij: dv_i/dt += (1/ρ_i) Σ_j V_j (T_i + T_j)·∇_iW_ij, with
//!     T = S (the nested operator: two first derivatives) or, by default, T = S − ηG plus the
//!     pair Laplacian (1/ρ_i) Σ_j V_j (η̃_i + η̃_j) (x_ij·∇_iW_ij)/(r² + 0.01h²) v_ij for ∇·(ηG)
//!     (Brookshaw 1985; Morris, Fox & Zhu 1997 eq. 8), η̃_i = η_i D/M_i normalised by the lattice
//!     moment M_i = −Σ_j V_j F_ij r⁴/(r² + 0.01h²). The nested form cannot see the 2Δx mode
//!     (its G vanishes), so the zig-zag that no-slip walls drive in Poiseuille flow is not
//!     damped (worst particle 27 % off in `tests/it/viscosity.rs`; Couette 2.2 %): the split
//!     form's compact Laplacian damps it. Heating: −(1/2ρ_i) Σ_j v_ij·(the pair's viscous momentum term), which
//!     conserves the total energy exactly.
//!
//! ## Separate multi-phase fluids (paper §1.3, after Ott 1999)
//!
//! Each particle is one fluid. The multi-phase summation pass forms, at particle i and for every
//! fluid k, the partial density ρ_k = Σ_{j∈k} m_j W_ij, the volume fraction
//! a_k = V_i Σ_{j∈k} W_ij with V_i = 1/Σ_j W_ij (so Σ_k a_k = 1; the paper's a(x) = Σ V_j a_j W
//! with the particle's own volume), and the kernel mean ū_k of the fluid's internal energy. The
//! particle's own density is its material density ρ_i = m_i/V_i, and the pressure is the sum of
//! partial pressures, one per fluid's own EOS.
//!
//! The paper leaves open what each EOS is evaluated on. Evaluated literally on the partial
//! density ρ_k (`multiphase = "partial_density"`), an ideal gas gives Dalton's partial pressure,
//! but a liquid's EOS at half its density (inside the interface band, width 2H) gives a tension
//! of the order of its bulk modulus, and the band is far from equilibrium. Evaluated on the
//! fluid's material density ρ_k/a_k and weighted by the fraction
//! (`multiphase = "fraction_weighted"`, the default), p = Σ_k a_k p_k(ρ_k/a_k, ū_k): both fluids
//! at p0 give p0 everywhere in the band, and for ideal gases the two rules coincide
//! (a_k p_k(ρ_k/a_k) = p_k(ρ_k)). This is what keeps the static Diesel/air (34.5) and
//! liquid/gas (1000) interfaces of the tests at rest. Two findings go with it: the signal speed
//! must be the mixture's, c² = Σ_k a_k ρ̂_k c_k²/ρ_i (a light gas particle in the band feels the
//! liquid's bulk modulus; with the plain gas sound speed the band is unstable), and the fraction
//! must come from the current volumes, not the previous evaluation's (a lag of one stage in a
//! term as stiff as a liquid's pressure is unstable too).
//!
//! The sharp-interface option (`multiphase = "sharp"`, [`sharp`]) has no mixture at all: each
//! particle's own EOS at its own density, and the Hu–Adams pair pressure.
//!
//! Each pass implements the contract of [`pass`] (one file each; the force pass's terms in
//! [`force`]), written once, generic over the lane; [`pipeline`] lists them in order;
//! [`reference`] is a plain O(N²) f64 transcription used by the tests.

pub mod conductivity;
pub mod density_gradient;
pub mod force;
pub mod gradient;
pub mod multiphase;
pub mod pass;
pub mod pipeline;
pub mod reference;
pub mod sharp;
pub mod summation;
pub mod surface_tension;

pub use crate::pairs::Frame;
pub use force::ForceOut;
pub use gradient::{gradient_pass, newtonian_stress};
pub use multiphase::{multiphase_pass, multiphase_state, MAX_FLUIDS};
pub use pass::{Col, Cols, Pass, RhsInput, RhsOutput, Sink};
pub use pipeline::{AnyPass, Pipeline};
pub use summation::summation_pass;

use crate::config::{ArtificialViscosity, DensityMethod, Smoothing};
use crate::eos::Material;
use crate::kernel::Kernel;

/// Per-pair physics choices, fixed for a run.
#[derive(Clone, Debug)]
pub struct Physics {
    /// Dimension.
    pub dim: usize,
    /// Kernel.
    pub kernel: Kernel,
    /// The (first) fluid's EOS.
    pub eos: Material,
    /// Every fluid's EOS, by fluid index (one entry in single-fluid scenes).
    pub fluids: Vec<Material>,
    /// Multi-fluid pressure rule; `None` in single-fluid scenes (no multi-phase pass runs).
    pub multiphase: Option<crate::config::MultiPhase>,
    /// Shear and bulk viscosity (η, ζ) per fluid; `None` when no fluid is viscous (no viscosity
    /// pass runs).
    pub viscosity: Option<Vec<(f64, f64)>>,
    /// Discretisation of the viscous stress divergence.
    pub viscous_op: crate::config::ViscousOperator,
    /// Density method.
    pub density: DensityMethod,
    /// Artificial viscosity (None = off, no AV arithmetic runs).
    pub av: Option<ArtificialViscosity>,
    /// δ of the density-diffusion term in the continuity equation (Molteni & Colagrossi 2009;
    /// None = off, no diffusion arithmetic runs).
    pub density_diffusion: Option<f64>,
    /// The scene's `[hydro]` keys as written, for a pass to read its own options.
    pub hydro: crate::config::Hydro,
    /// σ per pair of fluids (`[[hydro.surface_tension]]`); `None` without surface tension (no
    /// colour-gradient or capillary pass runs).
    pub sigma: Option<surface_tension::SigmaTable>,
    /// Constant or variable support.
    pub smoothing: Smoothing,
    /// η = H/Δx for variable smoothing (H_i = η (m_i/ρ_i)^(1/d)).
    pub eta: f64,
    /// The support radius when it is constant (then no per-particle `h` column exists).
    pub h_const: Option<f64>,
}

impl Physics {
    /// Names of the passes a right-hand side runs, for the summary: the pair build, the
    /// pipeline's passes with the EOS after the pass that sums the density (first when the
    /// state carries it), and the force pass's optional terms.
    pub fn passes(&self) -> Vec<&'static str> {
        let pipe = Pipeline::new(self);
        let mut p = vec!["pairs"];
        let mut eos = false;
        for pass in &pipe.passes {
            let (_, writes, _) = pass.columns();
            if !writes.has(Col::P) && !eos {
                p.push("eos");
                eos = true;
            }
            p.push(pass.name());
        }
        if self.density_diffusion.is_some() {
            // a term of the force pass's continuity equation, not a pass of its own
            p.push("density_diffusion(in force)");
        }
        p
    }
    /// Support radius from density for variable smoothing.
    #[inline]
    pub fn h_of(&self, m: f64, rho: f64) -> f64 {
        let dx = m / rho;
        self.eta
            * match self.dim {
                1 => dx,
                2 => dx.sqrt(),
                _ => dx.cbrt(),
            }
    }
}
