//! Plain f64 O(N²) transcription of the equations in [`super`], written independently of the
//! pair machinery (no cells, no batches, no SIMD): the tests hold the sweep against it.

use super::{Frame, Physics};
use crate::boundary::GhostSet;
use crate::config::DensityMethod;
use crate::neighbours::Geometry;

/// The full frame (real particles, then `ghosts`) the reference works on: positions,
/// velocities, m, u, H and fluid (empty `fluid`: all 0) for everyone, and ρ, V, p, c_s from the state for evolved density or
/// volume (`extra`). Ghost scalars copy their originals.
#[allow(clippy::too_many_arguments)]
pub fn frame_for(
    phys: &Physics,
    x: [&[f64]; 3],
    v: [&[f64]; 3],
    u: &[f64],
    m: &[f64],
    h: &[f64],
    fluid: &[u64],
    extra: Option<&[f64]>,
    ghosts: &GhostSet,
) -> (Frame, Vec<u32>) {
    let n = m.len();
    let mut f = Frame {
        n,
        ..Default::default()
    };
    for d in 0..phys.dim {
        f.x[d] = x[d].iter().chain(&ghosts.x[d]).copied().collect();
        f.v[d] = v[d].iter().chain(&ghosts.v[d]).copied().collect();
    }
    let of: Vec<usize> = (0..n)
        .chain(ghosts.of.iter().map(|&o| o as usize))
        .collect();
    f.m = of.iter().map(|&o| m[o]).collect();
    f.u = of.iter().map(|&o| u[o]).collect();
    f.fluid = of
        .iter()
        .map(|&o| fluid.get(o).copied().unwrap_or(0) as f64)
        .collect();
    f.h = (0..n)
        .map(|i| h[i])
        .chain(ghosts.h.iter().copied())
        .collect();
    let nall = of.len();
    f.rho = vec![0.0; nall];
    f.vol = vec![0.0; nall];
    f.p = vec![0.0; nall];
    f.cs = vec![0.0; nall];
    let sharp = phys.multiphase == Some(crate::config::MultiPhase::Sharp);
    if let Some(e) = extra {
        for (k, &o) in of.iter().enumerate() {
            let (rho, vol) = match phys.density {
                DensityMethod::Continuity => (e[o], m[o] / e[o]),
                _ => (m[o] / e[o], e[o]),
            };
            let (p, cs) = if sharp {
                phys.fluids[f.fluid[k] as usize].p_cs(rho, u[o])
            } else {
                phys.eos.p_cs(rho, u[o])
            };
            f.rho[k] = rho;
            f.vol[k] = vol;
            f.p[k] = p;
            f.cs[k] = cs;
        }
    }
    (f, ghosts.of.clone())
}

/// Reference right-hand side: densities (when summed) and derivatives of the real particles.
#[derive(Clone, Debug, Default)]
pub struct Reference {
    /// ρ_i.
    pub rho: Vec<f64>,
    /// p_i.
    pub p: Vec<f64>,
    /// dv_i/dt per axis.
    pub a: [Vec<f64>; 3],
    /// du_i/dt.
    pub du: Vec<f64>,
    /// dρ/dt or dV/dt.
    pub dstate: Vec<f64>,
}

/// Evaluate the reference on `frame` (ghosts included in the sums; ghost scalars are copied from
/// `ghost_of` after the density step). The frame's rho/vol/p/cs are overwritten for summation.
pub fn evaluate(
    phys: &Physics,
    geo: &Geometry,
    frame: &mut Frame,
    ghost_of: &[u32],
    ghost_sign: &[[f64; 3]],
    ghost_vsign: &[[f64; 3]],
) -> Reference {
    let n = frame.n;
    let nall = frame.len_all();
    let dim = phys.dim;
    let k = phys.kernel;
    let sharp = phys.multiphase == Some(crate::config::MultiPhase::Sharp);
    let r_ij = |f: &Frame, i: usize, j: usize| -> ([f64; 3], f64) {
        let mut dx = [0.0; 3];
        let mut r2 = 0.0;
        for d in 0..dim {
            dx[d] = geo.delta(d, f.x[d][i], f.x[d][j]);
            r2 += dx[d] * dx[d];
        }
        (dx, r2.sqrt())
    };
    // the neighbours j ≠ i inside the pair's support H_ij = (H_i + H_j)/2, with dx = x_i − x_j,
    // r, H_ij and F_ij = (1/r) dW/dr
    let support = |f: &Frame, i: usize| -> Vec<(usize, [f64; 3], f64, f64, f64)> {
        (0..f.len_all())
            .filter(|&j| j != i)
            .filter_map(|j| {
                let (dx, r) = r_ij(f, i, j);
                let hij = 0.5 * (f.h[i] + f.h[j]);
                (r < hij).then(|| (j, dx, r, hij, k.eval(r, hij).1))
            })
            .collect()
    };
    if phys.density.needs_summation() {
        for i in 0..n {
            let mut s = 0.0;
            for j in 0..nall {
                let (_, r) = r_ij(frame, i, j);
                let w = k.eval(r, 0.5 * (frame.h[i] + frame.h[j])).0;
                s += if phys.density == DensityMethod::Summation {
                    frame.m[j] * w
                } else {
                    w
                };
            }
            let rho = if phys.density == DensityMethod::Summation {
                s
            } else {
                frame.m[i] * s
            };
            frame.rho[i] = rho;
        }
        for i in 0..n {
            frame.vol[i] = frame.m[i] / frame.rho[i];
            // the sharp option: each particle's own fluid's EOS at its number density
            let eos = if sharp {
                &phys.fluids[frame.fluid[i] as usize]
            } else {
                &phys.eos
            };
            let (p, cs) = eos.p_cs(frame.rho[i], frame.u[i]);
            frame.p[i] = p;
            frame.cs[i] = cs;
        }
        if let Some(mp) = phys.multiphase.filter(|_| !sharp) {
            // separate fluids (paper §1.3): partial sums per fluid over every particle
            let nf = phys.fluids.len();
            for i in 0..n {
                let mut sw = vec![0.0; nf];
                let mut rho_k = vec![0.0; nf];
                let mut mu_k = vec![0.0; nf];
                for j in 0..nall {
                    let (_, r) = r_ij(frame, i, j);
                    let w = k.eval(r, 0.5 * (frame.h[i] + frame.h[j])).0;
                    let f = frame.fluid[j] as usize;
                    sw[f] += w;
                    rho_k[f] += frame.m[j] * w;
                    mu_k[f] += frame.m[j] * frame.u[j] * w;
                }
                let vol = 1.0 / sw.iter().sum::<f64>();
                let mut p = 0.0;
                let mut stiff = 0.0;
                for f in 0..nf {
                    let a = sw[f] * vol;
                    if a <= 0.0 || rho_k[f] <= 0.0 {
                        continue;
                    }
                    let u = mu_k[f] / rho_k[f];
                    let (pf, cf) = match mp {
                        crate::config::MultiPhase::FractionWeighted => {
                            let (pf, cf) = phys.fluids[f].p_cs(rho_k[f] / a, u);
                            (a * pf, cf)
                        }
                        crate::config::MultiPhase::PartialDensity => {
                            phys.fluids[f].p_cs(rho_k[f], u)
                        }
                        crate::config::MultiPhase::Sharp => unreachable!(),
                    };
                    p += pf;
                    stiff += rho_k[f] * cf * cf;
                }
                let cs = (stiff * vol / frame.m[i]).sqrt();
                frame.vol[i] = vol;
                frame.rho[i] = frame.m[i] / vol;
                frame.p[i] = p;
                frame.cs[i] = cs;
            }
        }
        for (g, &o) in ghost_of.iter().enumerate() {
            let (gi, o) = (n + g, o as usize);
            frame.rho[gi] = frame.rho[o];
            frame.vol[gi] = frame.m[gi] / frame.rho[gi];
            frame.p[gi] = frame.p[o];
            frame.cs[gi] = frame.cs[o];
        }
    }
    // physical viscosity (Flebbe et al. 1994): velocity gradients, the ghosts' from their
    // originals' (G_ab → σ_a s_b G_ab), then each one's viscous tensor (all of S, or S − ηG
    // for the split operator, whose ηG part the pair Laplacian of Morris et al. 1997 carries)
    let mut stress = vec![[0.0f64; 9]; nall];
    let mut grad = vec![[0.0f64; 9]; nall];
    let split = phys.viscous_op == crate::config::ViscousOperator::Split;
    let mut lap_norm = vec![1.0f64; nall];
    let eta_of = |k: usize| -> f64 {
        match &phys.viscosity {
            Some(v) => {
                let fl = if frame.fluid.is_empty() {
                    0
                } else {
                    frame.fluid[k] as usize
                };
                v[fl].0
            }
            None => 0.0,
        }
    };
    if let Some(visc) = &phys.viscosity {
        for i in 0..n {
            let mut g = [0.0; 9];
            for (j, dx, _, _, f) in support(frame, i) {
                let vj = frame.m[j] / frame.rho[j];
                for a in 0..dim {
                    for b in 0..dim {
                        g[a * 3 + b] -= vj * (frame.v[a][i] - frame.v[a][j]) * f * dx[b];
                    }
                }
            }
            grad[i] = g;
            if split {
                // lattice moment M_i = −Σ_j V_j F r⁴/(r² + 0.01 h²): η_i ← η_i D/M_i
                let mut mom = 0.0;
                for (j, _, r, hij, f) in support(frame, i) {
                    let h = 0.5 * hij;
                    mom -= frame.m[j] / frame.rho[j] * f * r.powi(4) / (r * r + 0.01 * h * h);
                }
                lap_norm[i] = dim as f64 / mom;
            }
        }
        for (g, &o) in ghost_of.iter().enumerate() {
            lap_norm[n + g] = lap_norm[o as usize];
        }
        for (g, &o) in ghost_of.iter().enumerate() {
            let (s, sg) = (ghost_sign[g], ghost_vsign[g]);
            for a in 0..3 {
                for b in 0..3 {
                    grad[n + g][a * 3 + b] = sg[a] * s[b] * grad[o as usize][a * 3 + b];
                }
            }
        }
        for k in 0..nall {
            let fl = if frame.fluid.is_empty() {
                0
            } else {
                frame.fluid[k] as usize
            };
            let (eta, zeta) = visc[fl];
            let g = grad[k];
            let tr: f64 = (0..dim).map(|a| g[a * 3 + a]).sum();
            for a in 0..dim {
                for b in 0..dim {
                    let own = if split { 0.0 } else { g[a * 3 + b] };
                    let mut v = eta * (own + g[b * 3 + a]);
                    if a == b {
                        v += (zeta - 2.0 / 3.0 * eta) * tr;
                    }
                    stress[k][a * 3 + b] = v;
                }
            }
        }
    }
    // δ-SPH's renormalised density gradient (Antuono et al. 2010, eq. 6–7):
    // ⟨∇ρ⟩_i = L_i Σ_j (ρ_j − ρ_i) ∇_iW_ij V_j, L_i = [Σ_j (x_j − x_i) ⊗ ∇_iW_ij V_j]⁻¹;
    // the ghosts' mirrored from their originals'
    let mut grad_rho = vec![[0.0f64; 3]; nall];
    if crate::physics::density_gradient::on(phys) {
        for (i, gr) in grad_rho.iter_mut().enumerate().take(n) {
            let (mut g, mut l) = ([0.0f64; 3], [0.0f64; 9]);
            for (j, dx, _, _, f) in support(frame, i) {
                let vj = frame.m[j] / frame.rho[j];
                for a in 0..dim {
                    g[a] += (frame.rho[j] - frame.rho[i]) * f * dx[a] * vj;
                    for b in 0..dim {
                        l[a * dim + b] += -dx[a] * f * dx[b] * vj;
                    }
                }
            }
            *gr = crate::physics::density_gradient::solve(&l[..dim * dim], &g[..dim], dim);
        }
        for (g, &o) in ghost_of.iter().enumerate() {
            for a in 0..dim {
                grad_rho[n + g][a] = ghost_sign[g][a] * grad_rho[o as usize][a];
            }
        }
    }
    // surface tension (Hu & Adams 2006; Adami et al. 2010 eq. 15): for i of fluid k and each l
    // with σ_kl > 0, ∇c^l_i = V_i⁻¹ Σ_{j∈l} (V_i² + V_j²) c̃_ij ∇_iW_ij (c̃ = ρ_i/(ρ_i + ρ_j), or ½
    // with pair_colour = "half"), then
    // Π_i = Σ_l σ_kl (w |∇c^l|² I − ∇c^l ⊗ ∇c^l)/|∇c^l| with w = 1/d, or 1 with
    // stress = "csf"; the ghosts' mirrored (s_a s_b Π_ab)
    let mut cap = vec![[0.0f64; 9]; nall];
    if let Some(tab) = &phys.sigma {
        for i in 0..n {
            let ki = frame.fluid[i] as usize;
            for l in 0..tab.nf {
                let sigma = tab.get(ki, l);
                if sigma <= 0.0 {
                    continue;
                }
                let mut g = [0.0f64; 3];
                for (j, dx, _, _, f) in support(frame, i) {
                    if frame.fluid[j] as usize != l {
                        continue;
                    }
                    let (vi, vj) = (frame.vol[i], frame.vol[j]);
                    let ct = if tab.half(ki, l) {
                        0.5
                    } else {
                        frame.rho[i] / (frame.rho[i] + frame.rho[j])
                    };
                    for a in 0..dim {
                        g[a] += (vi * vi + vj * vj) * ct * f * dx[a] / vi;
                    }
                }
                let g2: f64 = g.iter().map(|x| x * x).sum();
                if g2 > 0.0 {
                    let w = tab.iso(ki, l, dim);
                    for a in 0..dim {
                        for b in 0..dim {
                            let iso = if a == b { g2 * w } else { 0.0 };
                            cap[i][a * 3 + b] += sigma * (iso - g[a] * g[b]) / g2.sqrt();
                        }
                    }
                }
            }
        }
        for (g, &o) in ghost_of.iter().enumerate() {
            let s = ghost_sign[g];
            for a in 0..3 {
                for b in 0..3 {
                    cap[n + g][a * 3 + b] = s[a] * s[b] * cap[o as usize][a * 3 + b];
                }
            }
        }
    }
    let mut out = Reference {
        rho: frame.rho[..n].to_vec(),
        p: frame.p[..n].to_vec(),
        ..Default::default()
    };
    for d in 0..dim {
        out.a[d] = vec![0.0; n];
    }
    out.du = vec![0.0; n];
    out.dstate = vec![0.0; n];
    for i in 0..n {
        let mut div = 0.0;
        let mut diffusion = 0.0;
        for (j, dx, r, hij, f) in support(frame, i) {
            let mut vdotx = 0.0;
            for d in 0..dim {
                vdotx += (frame.v[d][i] - frame.v[d][j]) * dx[d];
            }
            let vj = frame.m[j] / frame.rho[j];
            // Euler with symmetric pressure term, and the matching energy term; the sharp
            // option's Hu–Adams form (V_i² + V_j²) p̃_ij / m_i, p̃_ij = (ρ_j p_i + ρ_i p_j)/(ρ_i + ρ_j)
            let pterm = if sharp {
                let vi = frame.vol[i];
                let (ri, rj) = (frame.rho[i], frame.rho[j]);
                let ptilde = (rj * frame.p[i] + ri * frame.p[j]) / (ri + rj);
                // a pair of two fluids: the acoustic Riemann dissipation Z̄ β (u_L − u_R) on
                // approach (Zhang, Hu & Adams 2017, eqs. 10–11)
                let diss = if frame.fluid[i] != frame.fluid[j] && vdotx < 0.0 {
                    let (ci, cj) = (frame.cs[i], frame.cs[j]);
                    let (zi, zj) = (ri * ci, rj * cj);
                    let un = -vdotx / r;
                    let beta = (3.0 * un / (0.5 * (ci + cj))).min(1.0);
                    zi * zj / (zi + zj) * beta * un
                } else {
                    0.0
                };
                (vi * vi + vj * vj) * (ptilde + diss) * frame.rho[i] / frame.m[i]
            } else {
                vj * (frame.p[i] + frame.p[j])
            };
            let mut avterm = 0.0;
            if let Some(av) = phys.av {
                if vdotx < 0.0 {
                    let h = 0.5 * hij;
                    let mu = h * vdotx / (r * r + av.epsilon * h * h);
                    let cbar = 0.5 * (frame.cs[i] + frame.cs[j]);
                    let rhobar = 0.5 * (frame.rho[i] + frame.rho[j]);
                    avterm = frame.m[j] * (-av.alpha * cbar * mu + av.beta * mu * mu) / rhobar;
                }
            }
            for d in 0..dim {
                out.a[d][i] -= (pterm / frame.rho[i] + avterm) * f * dx[d];
            }
            out.du[i] += (0.5 * pterm / frame.rho[i] + 0.5 * avterm) * f * vdotx;
            if phys.viscosity.is_some() {
                let lap = if split {
                    let h = 0.25 * (frame.h[i] + frame.h[j]);
                    vj * (eta_of(i) * lap_norm[i] + eta_of(j) * lap_norm[j]) * f * r * r
                        / (r * r + 0.01 * h * h)
                } else {
                    0.0
                };
                for a in 0..dim {
                    let mut ta = 0.0;
                    for b in 0..dim {
                        ta += (stress[i][a * 3 + b] + stress[j][a * 3 + b]) * dx[b];
                    }
                    let vij = frame.v[a][i] - frame.v[a][j];
                    let fa = vj * f * ta + lap * vij;
                    out.a[a][i] += fa / frame.rho[i];
                    out.du[i] -= 0.5 * fa * vij / frame.rho[i];
                }
            }
            if let Some(tab) = &phys.sigma {
                // m_i dv_i/dt += Σ_j (Π_i V_i² + Π_j V_j²)·∇_iW_ij, or with the density
                // average Σ_j (V_i² + V_j²)(ρ_j Π_i + ρ_i Π_j)/(ρ_i + ρ_j)·∇_iW_ij
                let (vi2, vj2) = (frame.vol[i] * frame.vol[i], frame.vol[j] * frame.vol[j]);
                let (ri, rj) = (frame.rho[i], frame.rho[j]);
                for a in 0..dim {
                    let mut t = 0.0;
                    for b in 0..dim {
                        let (pi, pj) = (cap[i][a * 3 + b], cap[j][a * 3 + b]);
                        let pair = if tab.average {
                            (vi2 + vj2) * (rj * pi + ri * pj) / (ri + rj)
                        } else {
                            pi * vi2 + pj * vj2
                        };
                        t += pair * f * dx[b];
                    }
                    out.a[a][i] += t / frame.m[i];
                }
            }
            if let Some(ac) = phys.hydro.artificial_conductivity {
                // Price (2008): α_u m_j v_sig (u_i − u_j) (dW/dr) / ρ̄, v_sig = √(|Δp|/ρ̄)
                let rhobar = 0.5 * (frame.rho[i] + frame.rho[j]);
                let vsig = ((frame.p[i] - frame.p[j]).abs() / rhobar).sqrt();
                out.du[i] +=
                    ac.alpha_u * frame.m[j] * vsig * (frame.u[i] - frame.u[j]) * f * r / rhobar;
            }
            // the sharp option's continuity: a pair of two fluids counts in the softer
            // particle's, by k = min(2 Z_j/(Z_i + Z_j), 1), Z = ρc
            let k_ij = if sharp && frame.fluid[i] != frame.fluid[j] {
                let (zi, zj) = (frame.rho[i] * frame.cs[i], frame.rho[j] * frame.cs[j]);
                (2.0 * zj / (zi + zj)).min(1.0)
            } else {
                1.0
            };
            // the sharp option's continuity in the number-density form m_i Σ_j k F v_ij·dx
            // (ρ_i V_i = m_i); otherwise ρ_i Σ_j V_j F v_ij·dx
            div += k_ij * if sharp { frame.vol[i] } else { vj } * vdotx * f;
            // the sharp option: the liquid's own pairs only, never in a gas
            let diffuses = !sharp
                || (frame.fluid[i] == frame.fluid[j]
                    && !matches!(
                        phys.fluids[frame.fluid[i] as usize],
                        crate::eos::Material::IdealGas { .. }
                    ));
            if phys.density_diffusion.is_some() && diffuses {
                // Molteni & Colagrossi (2009): 2δ h_ij c̄_ij (ρ_i − ρ_j) F_ij V_j
                let cbar = 0.5 * (frame.cs[i] + frame.cs[j]);
                // with the renormalised gradient, ψ_ij·∇W = F [2(ρ_i − ρ_j) − (g_i + g_j)·dx]
                let mut drho = frame.rho[i] - frame.rho[j];
                for a in 0..dim {
                    drho -= 0.5 * (grad_rho[i][a] + grad_rho[j][a]) * dx[a];
                }
                diffusion += 0.5 * hij * cbar * drho * f * vj;
            }
        }
        out.dstate[i] = match phys.density {
            DensityMethod::Continuity => {
                frame.rho[i] * div + 2.0 * phys.density_diffusion.unwrap_or(0.0) * diffusion
            }
            DensityMethod::VolumeEvolved => -frame.vol[i] * div,
            _ => 0.0,
        };
    }
    out
}

/// The naive-loop baseline of the benchmarks: a plainly written cell-list SPH right-hand side,
/// as a simple code would do it. Two scalar passes over every particle's 3^d neighbour cells,
/// computing W and F afresh in each pass (no stored pairs, no batches, no SIMD). Same equations
/// as [`evaluate`], without artificial viscosity; returns (ρ, dv/dt per axis, du/dt) of the real
/// particles and the number of ordered pairs inside the support.
pub fn naive_cell_rhs(
    phys: &Physics,
    geo: &Geometry,
    frame: &mut Frame,
) -> (Vec<f64>, [Vec<f64>; 3], Vec<f64>, usize) {
    use crate::neighbours::CellGrid;
    let n = frame.n;
    let nall = frame.len_all();
    let dim = phys.dim;
    let k = phys.kernel;
    let h_max = frame.h.iter().cloned().fold(0.0, f64::max);
    let mut grid = CellGrid::default();
    {
        let pos: Vec<&[f64]> = (0..dim).map(|d| frame.x[d].as_slice()).collect();
        grid.build(geo, &pos, h_max);
    }
    let mut ranges = Vec::new();
    let neighbours = |grid: &CellGrid, i: usize, ranges: &mut Vec<crate::neighbours::Range>| {
        grid.neighbour_ranges(geo, grid.coords(grid.cell_of[i] as usize), ranges);
    };
    // pass 1: density by summation
    let mut rho = vec![0.0; nall];
    for i in 0..n {
        neighbours(&grid, i, &mut ranges);
        let mut s = frame.m[i] * k.w0(frame.h[i]);
        for r in &ranges {
            for &j in &grid.order[r.start as usize..r.end as usize] {
                let j = j as usize;
                if j == i {
                    continue;
                }
                let mut r2 = 0.0;
                for d in 0..dim {
                    let dx = geo.delta(d, frame.x[d][i], frame.x[d][j]);
                    r2 += dx * dx;
                }
                let h = 0.5 * (frame.h[i] + frame.h[j]);
                if r2 < h * h {
                    s += frame.m[j] * k.eval(r2.sqrt(), h).0;
                }
            }
        }
        rho[i] = s;
    }
    rho[n..].fill(1.0);
    let p: Vec<f64> = (0..nall)
        .map(|i| phys.eos.p_cs(rho[i], frame.u[i]).0)
        .collect();
    // pass 2: Euler and energy equations
    let mut a: [Vec<f64>; 3] =
        std::array::from_fn(|d| if d < dim { vec![0.0; n] } else { Vec::new() });
    let mut du = vec![0.0; n];
    let mut pairs = 0;
    for i in 0..n {
        neighbours(&grid, i, &mut ranges);
        for r in &ranges {
            for &j in &grid.order[r.start as usize..r.end as usize] {
                let j = j as usize;
                if j == i {
                    continue;
                }
                let mut dx = [0.0; 3];
                let mut r2 = 0.0;
                for d in 0..dim {
                    dx[d] = geo.delta(d, frame.x[d][i], frame.x[d][j]);
                    r2 += dx[d] * dx[d];
                }
                let h = 0.5 * (frame.h[i] + frame.h[j]);
                if r2 >= h * h {
                    continue;
                }
                pairs += 1;
                let f = k.eval(r2.sqrt(), h).1;
                let t = frame.m[j] / rho[j] * (p[i] + p[j]) * f;
                let mut vdotx = 0.0;
                for d in 0..dim {
                    vdotx += (frame.v[d][i] - frame.v[d][j]) * dx[d];
                    a[d][i] -= t * dx[d] / rho[i];
                }
                du[i] += 0.5 * t * vdotx / rho[i];
            }
        }
    }
    rho.truncate(n);
    (rho, a, du, pairs)
}
