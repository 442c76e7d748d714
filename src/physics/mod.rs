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
//!   - density diffusion (δ-SPH; Molteni & Colagrossi 2009, eq. 8; Antuono et al. 2010 without
//!     the renormalised gradient), continuity only: dρ_i/dt += 2δ Σ_j h_ij c̄_ij (ρ_i − ρ_j) F_ij V_j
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
//! Each pass is written once, generic over [`Lane`]; [`reference`] is a plain O(N²) f64
//! transcription used by the tests.

pub mod reference;

use crate::config::{ArtificialViscosity, DensityMethod, Smoothing};
use crate::eos::Material;
use crate::kernel::Kernel;
use crate::simd::Lane;
use crate::sweep::{PairBlock, PairReal};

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
    /// Constant or variable support.
    pub smoothing: Smoothing,
    /// η = H/Δx for variable smoothing (H_i = η (m_i/ρ_i)^(1/d)).
    pub eta: f64,
    /// The support radius when it is constant (then no per-particle `h` column exists).
    pub h_const: Option<f64>,
}

impl Physics {
    /// Names of the passes a right-hand side runs, for the summary.
    pub fn passes(&self) -> Vec<&'static str> {
        let mut p = vec!["pairs"];
        if self.multiphase.is_some() {
            p.push("multiphase_summation");
        }
        match self.density {
            _ if self.multiphase.is_some() => {}
            DensityMethod::Summation => p.push("density_summation"),
            DensityMethod::VolumeSummation => p.push("volume_summation"),
            _ => {}
        }
        p.push("eos");
        if self.viscosity.is_some() {
            p.push("velocity_gradient");
        }
        p.push(match (self.av.is_some(), self.viscosity.is_some()) {
            (false, false) => "force",
            (true, false) => "force+artificial_viscosity",
            (false, true) => "force+viscous_stress",
            (true, true) => "force+artificial_viscosity+viscous_stress",
        });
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

/// Per-particle data the passes read, for real particles and ghosts. Columns a scene does not
/// need are empty: `h` with a constant support, `rho` and `cs` without artificial viscosity
/// or density diffusion,
/// `u` in the sweep's working copy (the EOS reads the state).
#[derive(Clone, Debug, Default)]
pub struct Frame {
    /// Real particles.
    pub n: usize,
    /// Positions.
    pub x: [Vec<f64>; 3],
    /// Velocities.
    pub v: [Vec<f64>; 3],
    /// Masses.
    pub m: Vec<f64>,
    /// Specific internal energies.
    pub u: Vec<f64>,
    /// Support radii.
    pub h: Vec<f64>,
    /// Densities.
    pub rho: Vec<f64>,
    /// Volumes m/ρ.
    pub vol: Vec<f64>,
    /// Pressures.
    pub p: Vec<f64>,
    /// Sound speeds.
    pub cs: Vec<f64>,
    /// Fluid index as f64 (multi-fluid scenes only).
    pub fluid: Vec<f64>,
    /// Viscous tensor T whose SPH divergence the force pass takes, D×D components row-major
    /// (`a * D + b`; viscous scenes only): all of S (nested operator) or S′ = S − η G (split).
    pub stress: [Vec<f64>; 9],
    /// Shear viscosity η per particle (split operator only: the pair Laplacian's η_i + η_j).
    pub eta: Vec<f64>,
}

/// Velocity-gradient pass (paper §3.4, Flebbe et al. 1994: second derivatives as two first
/// derivatives): G_i^{ab} = ∂_b v^a = Σ_j V_j (v_j − v_i)^a ∂_b W_ij = −Σ_j V_j v_ij^a F_ij dx^b,
/// D² components per particle (row-major) into `out`. With `h_lap` (the split viscous
/// operator: `Some(constant support)`, or `Some(0)` for the per-particle one) one more value
/// follows them: the lattice moment M_i = −Σ_j V_j F_ij r⁴/(r² + 0.01 h_ij²), which the exact
/// Laplacian of |x|²/2 makes equal to D; D/M_i normalises the pair Laplacian.
#[inline(never)]
pub fn gradient_pass<L: Lane, T: PairReal>(
    blk: &PairBlock<T>,
    frame: &Frame,
    dim: usize,
    h_lap: Option<f64>,
    out: &mut Vec<f64>,
) {
    out.clear();
    for li in 0..blk.ids.len() {
        let i = blk.ids[li] as usize;
        let (s, e) = (blk.offsets[li] as usize, blk.offsets[li + 1] as usize);
        let mut g = [L::splat(0.0); 9];
        let mut mom = L::splat(0.0);
        let hi_v = L::splat(match h_lap {
            Some(0.0) => frame.h[i],
            _ => 0.0,
        });
        let mut k = s;
        while k < e {
            let jj = &blk.j[k..];
            let vf = L::gather(&frame.vol, jj) * T::load::<L>(&blk.f[k..]);
            let mut dxs = [L::splat(0.0); 3];
            for b in 0..dim {
                dxs[b] = T::load(&blk.dx[b][k..]);
            }
            if let Some(hc) = h_lap {
                let hij = if hc > 0.0 {
                    L::splat(0.5 * hc)
                } else {
                    L::splat(0.25) * (hi_v + L::gather(&frame.h, jj))
                };
                let mut r2 = L::splat(0.0);
                for dx in dxs.iter().take(dim) {
                    r2 = dx.mul_add(*dx, r2);
                }
                let e2 = L::splat(0.01) * hij * hij;
                mom = (vf * r2 * r2 / (r2 + e2)) + mom;
            }
            for a in 0..dim {
                let vij = L::splat(frame.v[a][i]) - L::gather(&frame.v[a], jj);
                let w = vf * vij;
                for b in 0..dim {
                    g[a * 3 + b] = w.mul_add(dxs[b], g[a * 3 + b]);
                }
            }
            k += L::N;
        }
        for a in 0..dim {
            for b in 0..dim {
                out.push(-g[a * 3 + b].hsum());
            }
        }
        if h_lap.is_some() {
            out.push(-mom.hsum());
        }
    }
}

/// The tensor whose divergence the force pass takes, from a velocity gradient G (D×D,
/// row-major, G_ab = ∂_b v_a), for the Newtonian stress S = η (G + Gᵀ − (2/3) tr G I) + ζ tr G I
/// (the 2/3 is the 3-D deviator, as for a fluid whose third direction is homogeneous, the
/// paper's planar symmetry): S itself for the nested operator, S − η G for the split one (whose
/// η G part the pair Laplacian carries). D×D components out, row-major.
pub fn newtonian_stress(
    g: &[f64],
    dim: usize,
    eta: f64,
    zeta: f64,
    op: crate::config::ViscousOperator,
    s: &mut [f64; 9],
) {
    let tr: f64 = (0..dim).map(|a| g[a * dim + a]).sum();
    let own = match op {
        crate::config::ViscousOperator::Nested => 1.0,
        crate::config::ViscousOperator::Split => 0.0,
    };
    for a in 0..dim {
        for b in 0..dim {
            let mut v = eta * (own * g[a * dim + b] + g[b * dim + a]);
            if a == b {
                v += (zeta - 2.0 / 3.0 * eta) * tr;
            }
            s[a * dim + b] = v;
        }
    }
}

impl Frame {
    /// Number of particles including ghosts.
    pub fn len_all(&self) -> usize {
        self.m.len()
    }
    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.m.is_empty()
    }
}

/// Results of the force pass for one block's particles (block-local order).
#[derive(Clone, Debug, Default)]
pub struct ForceOut {
    /// Acceleration per axis.
    pub a: [Vec<f64>; 3],
    /// du/dt.
    pub du: Vec<f64>,
    /// dρ/dt (continuity) or dV/dt (evolved volume); zero otherwise.
    pub dstate: Vec<f64>,
    /// Largest |μ_ij| (artificial viscosity signal), 0 without AV.
    pub mu_max: Vec<f64>,
}

/// Most fluids a scene may have (the multi-phase pass keeps three sums per fluid in registers).
pub const MAX_FLUIDS: usize = 8;

/// Multi-fluid summation pass (paper §1.3): for each particle and each fluid k, the sums over
/// neighbours j of fluid k of W_ij, m_j W_ij and m_j u_j W_ij, written as
/// `out[3·(li·nf + k) + {0, 1, 2}]` (self term excluded).
#[inline(never)]
pub fn multiphase_pass<L: Lane, T: PairReal>(
    blk: &PairBlock<T>,
    frame: &Frame,
    nf: usize,
    out: &mut Vec<f64>,
) {
    out.clear();
    for li in 0..blk.ids.len() {
        let (s, e) = (blk.offsets[li] as usize, blk.offsets[li + 1] as usize);
        let mut acc = [L::splat(0.0); 3 * MAX_FLUIDS];
        let mut k = s;
        while k < e {
            let jj = &blk.j[k..];
            let w: L = T::load(&blk.w[k..]);
            let fj = L::gather(&frame.fluid, jj);
            let mw = L::gather(&frame.m, jj) * w;
            let muw = mw * L::gather(&frame.u, jj);
            for f in 0..nf {
                let d = fj - L::splat(f as f64);
                let inside = |x: L| L::select_lt(d * d, L::splat(0.25), x, L::splat(0.0));
                acc[3 * f] += inside(w);
                acc[3 * f + 1] += inside(mw);
                acc[3 * f + 2] += inside(muw);
            }
            k += L::N;
        }
        for a in acc.iter().take(3 * nf) {
            out.push(a.hsum());
        }
    }
}

/// Volume, pressure, sound speed and fraction of a particle of mass `m_own` from its
/// multi-phase sums `s` (3 per fluid, self term included), after Ott (paper §1.3):
/// V_i = 1/Σ_j W_ij (the particle's own volume, ρ_i = m_i/V_i);
/// a_k = V_i Σ_{j∈k} W_ij (volume fraction of fluid k at i, Σ_k a_k = 1);
/// ρ_k = Σ_{j∈k} m_j W_ij (partial density), ρ̂_k = ρ_k/a_k (fluid k's material density there),
/// ū_k = Σ_{j∈k} m_j u_j W_ij / ρ_k.
/// Pressure: Σ_k a_k p_k(ρ̂_k, ū_k) (fraction-weighted) or Σ_k p_k(ρ_k, ū_k) (partial density).
/// c_s = sqrt(Σ_k a_k ρ̂_k c_k² / ρ_i): the mixture's bulk modulus over the particle's own
/// density — a light particle in the band of a stiff liquid feels the liquid's stiffness, and the
/// time step must follow (without this the band is unstable).
/// Returns (V, p, c_s, fraction of fluids ≥ 1).
pub fn multiphase_state(phys: &Physics, s: &[f64], m_own: f64) -> (f64, f64, f64, f64) {
    let nf = phys.fluids.len();
    let sw: f64 = (0..nf).map(|k| s[3 * k]).sum();
    let vol = 1.0 / sw;
    let (mut p, mut k_mix, mut frac) = (0.0, 0.0, 0.0);
    for k in 0..nf {
        let a = s[3 * k] * vol;
        let rho_k = s[3 * k + 1];
        if a <= 0.0 || rho_k <= 0.0 {
            continue;
        }
        let u_k = s[3 * k + 2] / rho_k;
        let (pk, ck) = match phys.multiphase.unwrap_or_default() {
            crate::config::MultiPhase::FractionWeighted => {
                let (pk, ck) = phys.fluids[k].p_cs(rho_k / a, u_k);
                (a * pk, ck)
            }
            crate::config::MultiPhase::PartialDensity => phys.fluids[k].p_cs(rho_k, u_k),
        };
        p += pk;
        k_mix += a * (rho_k / a) * ck * ck;
        if k >= 1 {
            frac += a;
        }
    }
    (vol, p, (k_mix * vol / m_own).sqrt(), frac)
}

/// Summation pass on a block: Σ_j m_j W_ij (mass = true) or Σ_j W_ij, without the self term.
#[inline(never)]
pub fn summation_pass<L: Lane, T: PairReal>(
    blk: &PairBlock<T>,
    frame: &Frame,
    mass: bool,
    out: &mut Vec<f64>,
) {
    out.clear();
    for li in 0..blk.ids.len() {
        let (s, e) = (blk.offsets[li] as usize, blk.offsets[li + 1] as usize);
        let mut acc = L::splat(0.0);
        let mut k = s;
        while k < e {
            let w: L = T::load(&blk.w[k..]);
            acc += if mass {
                L::gather(&frame.m, &blk.j[k..]) * w
            } else {
                w
            };
            k += L::N;
        }
        out.push(acc.hsum());
    }
}

/// Force pass on a block (Euler, energy, continuity/volume, optional artificial viscosity).
pub fn force_pass<L: Lane, T: PairReal, const AV: bool>(
    blk: &PairBlock<T>,
    frame: &Frame,
    phys: &Physics,
    dim: usize,
    out: &mut ForceOut,
) {
    match (dim, phys.viscosity.is_some()) {
        (1, false) => force_pass_d::<L, T, AV, false, 1>(blk, frame, phys, out),
        (2, false) => force_pass_d::<L, T, AV, false, 2>(blk, frame, phys, out),
        (_, false) => force_pass_d::<L, T, AV, false, 3>(blk, frame, phys, out),
        (1, true) => force_pass_d::<L, T, AV, true, 1>(blk, frame, phys, out),
        (2, true) => force_pass_d::<L, T, AV, true, 2>(blk, frame, phys, out),
        (_, true) => force_pass_d::<L, T, AV, true, 3>(blk, frame, phys, out),
    }
}

/// [`force_pass`] for dimension `D` (axis loops unrolled at compile time).
#[inline(never)]
fn force_pass_d<L: Lane, T: PairReal, const AV: bool, const VISC: bool, const D: usize>(
    blk: &PairBlock<T>,
    frame: &Frame,
    phys: &Physics,
    out: &mut ForceOut,
) {
    let dim = D;
    let nb = blk.ids.len();
    for d in 0..3 {
        out.a[d].clear();
    }
    out.du.clear();
    out.dstate.clear();
    out.mu_max.clear();
    let (alpha, beta, eps) = match phys.av {
        Some(av) => (av.alpha, av.beta, av.epsilon),
        None => (0.0, 0.0, 0.0),
    };
    let dd = phys.density_diffusion.is_some() && phys.density == DensityMethod::Continuity;
    let two_delta = 2.0 * phys.density_diffusion.unwrap_or(0.0);
    for li in 0..nb {
        let i = blk.ids[li] as usize;
        let (s, e) = (blk.offsets[li] as usize, blk.offsets[li + 1] as usize);
        let pi = L::splat(frame.p[i]);
        let rhoi = frame.m[i] / frame.vol[i];
        let mut vi = [L::splat(0.0); 3];
        for d in 0..dim {
            vi[d] = L::splat(frame.v[d][i]);
        }
        let (csi, hi) = if AV {
            (
                L::splat(frame.cs[i]),
                L::splat(phys.h_const.unwrap_or_else(|| frame.h[i])),
            )
        } else {
            (L::splat(0.0), L::splat(0.0))
        };
        let mut acc_a = [L::splat(0.0); 3];
        let mut acc_u = L::splat(0.0);
        let mut acc_div = L::splat(0.0);
        let mut acc_dd = L::splat(0.0);
        let (rho_dd, cs_dd, h_dd) = if dd {
            (
                L::splat(frame.rho[i]),
                L::splat(frame.cs[i]),
                L::splat(phys.h_const.unwrap_or_else(|| frame.h[i])),
            )
        } else {
            (L::splat(0.0), L::splat(0.0), L::splat(0.0))
        };
        let mut mu_max = L::splat(0.0);
        // viscous stress of i, and the viscous momentum / heating sums
        let ns = dim * dim;
        let mut si = [L::splat(0.0); 9];
        let split = VISC && !frame.eta.is_empty();
        let etai = L::splat(if split { frame.eta[i] } else { 0.0 });
        let hi_v = L::splat(if split && phys.h_const.is_none() {
            frame.h[i]
        } else {
            0.0
        });
        if VISC {
            for c in 0..ns {
                si[c] = L::splat(frame.stress[c][i]);
            }
        }
        let mut acc_va = [L::splat(0.0); 3];
        let mut acc_vu = L::splat(0.0);
        let mut k = s;
        while k < e {
            let jj = &blk.j[k..];
            let f: L = T::load(&blk.f[k..]);
            let mut dxs = [L::splat(0.0); 3];
            let mut vdotx = L::splat(0.0);
            for d in 0..dim {
                dxs[d] = T::load(&blk.dx[d][k..]);
                let vij = vi[d] - L::gather(&frame.v[d], jj);
                vdotx = vij.mul_add(dxs[d], vdotx);
            }
            let vj = L::gather(&frame.vol, jj);
            let mut t = vj * (pi + L::gather(&frame.p, jj));
            if AV {
                let hij = match phys.h_const {
                    Some(h) => L::splat(0.5 * h),
                    None => L::splat(0.25) * (hi + L::gather(&frame.h, jj)),
                };
                let mut r2 = L::splat(0.0);
                for dx in dxs.iter().take(dim) {
                    r2 = dx.mul_add(*dx, r2);
                }
                let mu = (hij * vdotx / (L::splat(eps) * hij).mul_add(hij, r2)).min(L::splat(0.0));
                let cbar = L::splat(0.5) * (csi + L::gather(&frame.cs, jj));
                let rhobar = L::splat(0.5) * (L::splat(rhoi) + L::gather(&frame.rho, jj));
                let pi_ij = (L::splat(beta) * mu - L::splat(alpha) * cbar) * mu / rhobar;
                t += L::splat(rhoi) * L::gather(&frame.m, jj) * pi_ij;
                mu_max = mu_max.max(L::splat(0.0) - mu);
            }
            let tf = t * f;
            for d in 0..dim {
                acc_a[d] = tf.mul_add(dxs[d], acc_a[d]);
            }
            if VISC {
                // V_j (T_i + T_j) · ∇_i W_ij, plus for the split operator the pair Laplacian
                // V_j (η_i + η_j) (x_ij·∇_i W_ij)/(r² + 0.01 h²) v_ij (Morris et al. 1997 eq. 8)
                let vf = vj * f;
                let lap = if split {
                    let mut r2 = L::splat(0.0);
                    for dx in dxs.iter().take(dim) {
                        r2 = dx.mul_add(*dx, r2);
                    }
                    let hij = match phys.h_const {
                        Some(h) => L::splat(0.5 * h),
                        None => L::splat(0.25) * (hi_v + L::gather(&frame.h, jj)),
                    };
                    let e2 = L::splat(0.01) * hij * hij;
                    vf * (etai + L::gather(&frame.eta, jj)) * r2 / (r2 + e2)
                } else {
                    L::splat(0.0)
                };
                for a in 0..dim {
                    let mut ta = L::splat(0.0);
                    for b in 0..dim {
                        let c = a * dim + b;
                        ta = (si[c] + L::gather(&frame.stress[c], jj)).mul_add(dxs[b], ta);
                    }
                    let vij = vi[a] - L::gather(&frame.v[a], jj);
                    let mut fa = vf * ta;
                    if split {
                        fa = lap.mul_add(vij, fa);
                    }
                    acc_va[a] = fa + acc_va[a];
                    acc_vu = fa.mul_add(vij, acc_vu);
                }
            }
            acc_u = tf.mul_add(vdotx, acc_u);
            acc_div = (vj * f).mul_add(vdotx, acc_div);
            if dd {
                // Molteni & Colagrossi (2009): h_ij c̄_ij (ρ_i − ρ_j) F_ij V_j
                let hij = match phys.h_const {
                    Some(h) => L::splat(0.5 * h),
                    None => L::splat(0.25) * (h_dd + L::gather(&frame.h, jj)),
                };
                let cbar = L::splat(0.5) * (cs_dd + L::gather(&frame.cs, jj));
                let drho = rho_dd - L::gather(&frame.rho, jj);
                acc_dd = (vj * f * hij * cbar).mul_add(drho, acc_dd);
            }
            k += L::N;
        }
        let inv_rho = 1.0 / rhoi;
        for d in 0..dim {
            // Euler term, plus (1/ρ_i) Σ_j V_j (S_i + S_j)·∇W (zero without viscosity)
            out.a[d].push((acc_va[d].hsum() - acc_a[d].hsum()) * inv_rho);
        }
        // energy: pressure work and the viscous heating, −(1/2ρ_i) Σ_j v_ij · (the pair's
        // viscous momentum term), so that the viscous terms conserve the total energy
        out.du.push(0.5 * (acc_u.hsum() - acc_vu.hsum()) * inv_rho);
        let div = acc_div.hsum();
        out.dstate.push(match phys.density {
            DensityMethod::Continuity if dd => rhoi * div + two_delta * acc_dd.hsum(),
            DensityMethod::Continuity => rhoi * div,
            DensityMethod::VolumeEvolved => -frame.vol[i] * div,
            _ => 0.0,
        });
        out.mu_max.push(mu_max.hmax());
    }
}
