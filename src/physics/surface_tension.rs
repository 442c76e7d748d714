//! Surface tension between fluids (`[[hydro.surface_tension]]`): the capillary stress of Hu &
//! Adams (2006, J. Comput. Phys. 213, eqs. 18–20, after Lafaurie et al. 1994) on the colour
//! gradient of Adami, Hu & Adams (2010, J. Comput. Phys. 229, eqs. 14–15), in two passes.
//!
//! 1. [`ColourGradient`]: for particle i of fluid k and each fluid l with σ_kl > 0, the gradient
//!    of l's colour (c_j = 1 for j ∈ l, c_i = 0) with the pair-volume weighting and the
//!    density-weighted pair colour c̃_ij = ρ_i c_j/(ρ_i + ρ_j) (Adami et al. eq. 15), or ½ where
//!    the pair's `pair_colour = "half"`:
//!    ∇c^l_i = V_i⁻¹ Σ_{j∈l} (V_i² + V_j²) c̃_ij ∇_iW_ij. Only other-fluid neighbours
//!    enter, so the bulk gets exactly zero (Adami's one-colour sum differs by a zeroth-order
//!    lattice error). Then the stress Π_i = Σ_l σ_kl |∇c^l_i| (I/d − n̂n̂), n̂ = ∇c/|∇c|, into
//!    the frame column [`Col::Capillary`]; with the pair's `stress = "csf"`, I in place of I/d.
//! 2. [`CapillaryForce`]: m_i dv_i/dt += Σ_j (Π_i V_i² + Π_j V_j²)·∇_iW_ij, or with
//!    `hydro.capillary_pair = "density_average"` Σ_j (V_i² + V_j²)(ρ_jΠ_i + ρ_iΠ_j)/(ρ_i + ρ_j)·∇_iW_ij,
//!    the sharp option's pressure average (Adami, Hu & Adams 2013). The pair force is
//!    antisymmetric, so momentum is conserved exactly. ∇·[σ|∇c|(I − n̂n̂)] = σκ∇c with
//!    κ = −∇·n̂ (Brackbill et al. 1992's CSF force); the I/d form differs from it by the gradient
//!    ∇[(1 − 1/d)σ|∇c|], which the pressure takes up inside the interface band only, so the
//!    Laplace jump Δp = σκ between the bulk phases is the same. The `"csf"` form keeps I and
//!    so has no such band gradient: its divergence is Brackbill's force itself.
//!
//! The step limit is the capillary one, dt ≤ 0.25 √(ρ̄ h³/(2πσ)) (Brackbill et al. 1992,
//! eq. 61; Morris 2000), h = H/2 ([`capillary_limit`]).

use super::pass::{Col, Cols, Pass, Sink};
use super::Physics;
use crate::integrate::limits::{LimitInput, Limiter, LocalLimits};
use crate::pairs::{Frame, PairBlock, PairReal};
use crate::simd::Lane;

/// σ per ordered pair of fluids (row k, column l; symmetric, zero on the diagonal and where a
/// pair has no entry), from `[[hydro.surface_tension]]`.
#[derive(Clone, Debug, PartialEq)]
pub struct SigmaTable {
    /// Number of fluids.
    pub nf: usize,
    /// σ_kl, row-major nf × nf.
    pub sigma: Vec<f64>,
    /// Pair colour ½ instead of ρ_i/(ρ_i + ρ_j) for the pair (k, l), row-major nf × nf.
    pub half: Vec<bool>,
    /// The CSF stress σ|∇c|(I − n̂n̂) instead of the traceless one for the pair (k, l).
    pub csf: Vec<bool>,
    /// The force's pair stress is the density-weighted average (`hydro.capillary_pair =
    /// "density_average"`).
    pub average: bool,
}

impl SigmaTable {
    /// The table of the scene's entries, fluids by index in `names`, with the force's pair
    /// stress `pair`; `None` without entries.
    pub fn new(
        st: Option<&[crate::config::SurfaceTension]>,
        names: &[&str],
        pair: crate::config::PairStress,
    ) -> Option<Self> {
        let st = st.filter(|s| !s.is_empty())?;
        let nf = names.len();
        let mut sigma = vec![0.0; nf * nf];
        let mut half = vec![false; nf * nf];
        let mut csf = vec![false; nf * nf];
        for e in st {
            let k = names.iter().position(|n| *n == e.fluids[0])?;
            let l = names.iter().position(|n| *n == e.fluids[1])?;
            sigma[k * nf + l] = e.sigma;
            sigma[l * nf + k] = e.sigma;
            let h = e.pair_colour == crate::config::PairColour::Half;
            half[k * nf + l] = h;
            half[l * nf + k] = h;
            let c = e.stress == crate::config::CapillaryStress::Csf;
            csf[k * nf + l] = c;
            csf[l * nf + k] = c;
        }
        Some(SigmaTable {
            nf,
            sigma,
            half,
            csf,
            average: pair == crate::config::PairStress::DensityAverage,
        })
    }
    /// σ_kl.
    #[inline]
    pub fn get(&self, k: usize, l: usize) -> f64 {
        self.sigma[k * self.nf + l]
    }
    /// True when the pair (k, l) takes the pair colour ½.
    #[inline]
    pub fn half(&self, k: usize, l: usize) -> bool {
        self.half[k * self.nf + l]
    }
    /// The isotropic part's weight in the pair's stress: 1 for `stress = "csf"`, 1/d otherwise.
    #[inline]
    pub fn iso(&self, k: usize, l: usize, d: usize) -> f64 {
        if self.csf[k * self.nf + l] {
            1.0
        } else {
            1.0 / d as f64
        }
    }
}

/// The colour-gradient pass: the capillary stress Π of each particle.
pub struct ColourGradient<'a> {
    phys: &'a Physics,
    table: &'a SigmaTable,
}

impl<'a> ColourGradient<'a> {
    /// The pass, when the scene has surface tension.
    pub fn wanted(phys: &'a Physics) -> Option<Self> {
        Some(ColourGradient {
            phys,
            table: phys.sigma.as_ref()?,
        })
    }
}

/// The stress Π = σ|g|(w I − g⊗g/|g|²) of one colour gradient `g`, added to `pi` (D×D,
/// row-major), with the isotropic weight w = 1/d (traceless) or 1 (CSF); nothing where g = 0.
#[inline]
pub fn add_stress(pi: &mut [f64; 9], g: &[f64], sigma: f64, w: f64, d: usize) {
    let g2: f64 = g[..d].iter().map(|x| x * x).sum();
    if g2 > 0.0 {
        let norm = g2.sqrt();
        for a in 0..d {
            for b in 0..d {
                let iso = if a == b { g2 * w } else { 0.0 };
                pi[a * d + b] += sigma * (iso - g[a] * g[b]) / norm;
            }
        }
    }
}

/// Σ_{j∈l} (V_i² + V_j²) c̃_ij F_ij dx (c̃_ij = ρ_i/(ρ_i + ρ_j), or ½ for a `"half"` pair) for every
/// fluid l that has σ with particle i's fluid, then Π_i (D×D values per particle, block-local
/// order).
#[inline(never)]
fn colour_pass<L: Lane, T: PairReal, const D: usize>(
    blk: &PairBlock<T>,
    w: &Frame,
    table: &SigmaTable,
    out: &mut Vec<f64>,
) {
    out.clear();
    let nf = table.nf;
    for li in 0..blk.ids.len() {
        let i = blk.ids[li] as usize;
        let (s, e) = (blk.offsets[li] as usize, blk.offsets[li + 1] as usize);
        let k = w.fluid[i] as usize;
        let (vi, rhoi) = (w.vol[i], w.rho[i]);
        let mut pi = [0.0; 9];
        for l in (0..nf).filter(|&l| table.get(k, l) > 0.0) {
            let (vi2, rho_i, fl) = (L::splat(vi * vi), L::splat(rhoi), L::splat(l as f64));
            let half = table.half(k, l);
            let mut g = [L::splat(0.0); 3];
            let mut kk = s;
            while kk < e {
                let jj = &blk.j[kk..];
                let df = L::gather(&w.fluid, jj) - fl;
                let vj = L::gather(&w.vol, jj);
                let a = vj.mul_add(vj, vi2);
                let ac = if half {
                    a * L::splat(0.5)
                } else {
                    a * rho_i / (rho_i + L::gather(&w.rho, jj))
                };
                let c = ac * T::load::<L>(&blk.f[kk..]);
                // j ∈ l: the fluid indices are whole numbers
                let c = L::select_lt(df * df, L::splat(0.25), c, L::splat(0.0));
                for b in 0..D {
                    g[b] = c.mul_add(T::load(&blk.dx[b][kk..]), g[b]);
                }
                kk += L::N;
            }
            let mut gs = [0.0; 3];
            for b in 0..D {
                gs[b] = g[b].hsum() / vi;
            }
            add_stress(&mut pi, &gs, table.get(k, l), table.iso(k, l, D), D);
        }
        out.extend_from_slice(&pi[..D * D]);
    }
}

impl Pass for ColourGradient<'_> {
    type Out = Vec<f64>;
    fn name(&self) -> &'static str {
        "colour_gradient"
    }
    fn reads(&self) -> Cols {
        Cols::of(&[Col::Vol, Col::Rho, Col::Fluid])
    }
    fn writes(&self) -> Cols {
        Cols::of(&[Col::Capillary])
    }
    fn has_ghosts(&self) -> bool {
        true
    }
    fn pairs<L: Lane, T: PairReal>(&self, blk: &PairBlock<T>, frame: &Frame, out: &mut Vec<f64>) {
        match self.phys.dim {
            1 => colour_pass::<L, T, 1>(blk, frame, self.table, out),
            2 => colour_pass::<L, T, 2>(blk, frame, self.table, out),
            _ => colour_pass::<L, T, 3>(blk, frame, self.table, out),
        }
    }
    fn finish<T: PairReal>(&self, blk: &PairBlock<T>, res: &Vec<f64>, sink: &mut Sink) {
        let dd = self.phys.dim * self.phys.dim;
        for (li, &i) in blk.ids.iter().enumerate() {
            for c in 0..dd {
                sink.frame.capillary[c][i as usize] = res[li * dd + c];
            }
        }
    }
    /// A mirrored ghost's stress: Π_ab → s_a s_b Π_ab.
    fn ghost(&self, sink: &mut Sink, g: usize, o: usize, gi: usize) {
        let s = sink.ghosts.sign[gi];
        let d = self.phys.dim;
        for a in 0..d {
            for b in 0..d {
                let c = a * d + b;
                sink.frame.capillary[c][g] = s[a] * s[b] * sink.frame.capillary[c][o];
            }
        }
    }
}

/// The capillary force pass: the divergence of the stress Π, added to dv/dt.
pub struct CapillaryForce<'a> {
    phys: &'a Physics,
    table: &'a SigmaTable,
}

impl<'a> CapillaryForce<'a> {
    /// The pass, when the scene has surface tension.
    pub fn wanted(phys: &'a Physics) -> Option<Self> {
        Some(CapillaryForce {
            phys,
            table: phys.sigma.as_ref()?,
        })
    }
}

/// Σ_j (Π_i V_i² + Π_j V_j²)_ab F_ij dx_b per axis a (D values per particle); with `AVG`,
/// Σ_j (V_i² + V_j²) ((ρ_j Π_i + ρ_i Π_j)/(ρ_i + ρ_j))_ab F_ij dx_b.
#[inline(never)]
fn force_pass<L: Lane, T: PairReal, const D: usize, const AVG: bool>(
    blk: &PairBlock<T>,
    w: &Frame,
    out: &mut Vec<f64>,
) {
    out.clear();
    for li in 0..blk.ids.len() {
        let i = blk.ids[li] as usize;
        let (s, e) = (blk.offsets[li] as usize, blk.offsets[li + 1] as usize);
        let vi2 = w.vol[i] * w.vol[i];
        let rhoi = L::splat(w.rho[i]);
        let mut pii = [L::splat(0.0); 9];
        for (c, p) in pii.iter_mut().enumerate().take(D * D) {
            *p = L::splat(if AVG { 1.0 } else { vi2 } * w.capillary[c][i]);
        }
        let mut acc = [L::splat(0.0); 3];
        let mut k = s;
        while k < e {
            let jj = &blk.j[k..];
            let vj = L::gather(&w.vol, jj);
            let (vj2, f) = (vj * vj, T::load::<L>(&blk.f[k..]));
            let mut dx = [L::splat(0.0); 3];
            if AVG {
                // (V_i² + V_j²)/(ρ_i + ρ_j) into F, then ρ_j Π_i + ρ_i Π_j per component
                let rhoj = L::gather(&w.rho, jj);
                let g = f * vj.mul_add(vj, L::splat(vi2)) / (rhoi + rhoj);
                for b in 0..D {
                    dx[b] = g * T::load::<L>(&blk.dx[b][k..]);
                }
                for a in 0..D {
                    for b in 0..D {
                        let c = a * D + b;
                        let t = rhoi.mul_add(L::gather(&w.capillary[c], jj), rhoj * pii[c]);
                        acc[a] = t.mul_add(dx[b], acc[a]);
                    }
                }
            } else {
                for b in 0..D {
                    dx[b] = f * T::load::<L>(&blk.dx[b][k..]);
                }
                for a in 0..D {
                    for b in 0..D {
                        let c = a * D + b;
                        let t = vj2.mul_add(L::gather(&w.capillary[c], jj), pii[c]);
                        acc[a] = t.mul_add(dx[b], acc[a]);
                    }
                }
            }
            k += L::N;
        }
        out.extend(acc.iter().take(D).map(|v| v.hsum()));
    }
}

impl Pass for CapillaryForce<'_> {
    type Out = Vec<f64>;
    fn name(&self) -> &'static str {
        "surface_tension"
    }
    fn reads(&self) -> Cols {
        if self.table.average {
            Cols::of(&[Col::M, Col::Vol, Col::Rho, Col::Capillary])
        } else {
            Cols::of(&[Col::M, Col::Vol, Col::Capillary])
        }
    }
    fn writes(&self) -> Cols {
        Cols::NONE
    }
    fn pairs<L: Lane, T: PairReal>(&self, blk: &PairBlock<T>, frame: &Frame, out: &mut Vec<f64>) {
        match (self.phys.dim, self.table.average) {
            (1, false) => force_pass::<L, T, 1, false>(blk, frame, out),
            (2, false) => force_pass::<L, T, 2, false>(blk, frame, out),
            (_, false) => force_pass::<L, T, 3, false>(blk, frame, out),
            (1, true) => force_pass::<L, T, 1, true>(blk, frame, out),
            (2, true) => force_pass::<L, T, 2, true>(blk, frame, out),
            (_, true) => force_pass::<L, T, 3, true>(blk, frame, out),
        }
    }
    /// Adds the sum over m_i to dv/dt (after the force pass has set it).
    fn finish<T: PairReal>(&self, blk: &PairBlock<T>, res: &Vec<f64>, sink: &mut Sink) {
        let d = self.phys.dim;
        for (li, &i) in blk.ids.iter().enumerate() {
            let m = sink.frame.m[i as usize];
            let si = sink.perm[i as usize] as usize;
            for a in 0..d {
                sink.out.a[a][si] += res[li * d + a] / m;
            }
        }
    }
    fn step_limits(&self, inp: &LimitInput, out: &mut LocalLimits) {
        capillary_limit(inp, self.table, out)
    }
}

/// The capillary step limit 0.25 √(ρ̄ h³/(2πσ_kl)) with h = H_i/2 (Brackbill et al. 1992,
/// eq. 61, with Morris 2000's 0.25), over every particle i of a fluid k with σ_kl > 0, where
/// ρ̄ = (ρ_k + ρ_l)/2 from each fluid's smallest density on this rank (the pair's mean, as
/// Brackbill's; the smallest, so the limit never relaxes at a light particle).
pub fn capillary_limit(inp: &LimitInput, table: &SigmaTable, out: &mut LocalLimits) {
    let Some(c) = &inp.capillary else {
        return;
    };
    let nf = table.nf;
    let fluid = |i: usize| c.fluid.get(i).copied().unwrap_or(0) as usize;
    let mut rho_min = vec![f64::INFINITY; nf];
    for (i, &r) in c.rho.iter().enumerate() {
        let k = fluid(i);
        rho_min[k] = rho_min[k].min(r);
    }
    let (mut dt, mut who) = (f64::INFINITY, 0);
    for i in 0..c.rho.len() {
        let k = fluid(i);
        let h = 0.5 * inp.support.of(i);
        for l in 0..nf {
            let sigma = table.get(k, l);
            if sigma > 0.0 && rho_min[l].is_finite() {
                let rhobar = 0.5 * (rho_min[k] + rho_min[l]);
                let t = 0.25 * (rhobar * h * h * h / (2.0 * std::f64::consts::PI * sigma)).sqrt();
                if t < dt {
                    dt = t;
                    who = i;
                }
            }
        }
    }
    out.set(Limiter::Capillary, dt, who);
}
