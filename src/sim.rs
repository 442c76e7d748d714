//! A simulation: particles set up from a scene, the right-hand-side evaluator, and the
//! Runge–Kutta time loop with adaptive steps, rejected-step retries, a step floor and a
//! non-finite check that keeps the last good state.

use crate::boundary::Boundaries;
use crate::config::{
    BoundaryKind, DensityMethod, IntegratorKind, Lattice, LoadedScene, Perturbation, Scene,
    Smoothing,
};
use crate::error::{Error, Result};
use crate::integrate::Tableau;
use crate::kernel::Kernel;
use crate::neighbours::Geometry;
use crate::particles::{sort_permutation, Field, ParticleStore, SortGrid};
use crate::physics::Physics;
use crate::sweep::{Evaluator, LaneKind, RhsInput, RhsOutput};
use std::path::PathBuf;

/// Conserved totals: mass, momentum per axis, total energy Σ m (½ v² + u).
#[derive(Clone, Copy, Debug, Default)]
pub struct Totals {
    /// Σ m.
    pub mass: f64,
    /// Σ m v.
    pub momentum: [f64; 3],
    /// Σ m |v| (scale for the momentum error).
    pub momentum_scale: f64,
    /// Σ m (½ v² + u).
    pub energy: f64,
    /// Σ m (½ v² + |u|): the scale of the energy error when the total is zero.
    pub energy_scale: f64,
}

/// A running simulation.
pub struct Simulation {
    /// The scene.
    pub scene: Scene,
    /// The scene file.
    pub file: PathBuf,
    /// Particles (state, constants and the last derived values).
    pub store: ParticleStore,
    /// Right-hand-side evaluator.
    pub eval: Evaluator,
    /// Integrator.
    pub tableau: Tableau,
    /// Integrated columns, in state-vector order.
    pub layout: Vec<Field>,
    /// Simulated time [s].
    pub t: f64,
    /// Accepted steps.
    pub step: u64,
    /// Rejected steps.
    pub rejected: u64,
    /// Accepted step sizes.
    pub dts: Vec<f64>,
    /// Totals at the start.
    pub initial: Totals,
    pub(crate) dt_ctrl: Option<f64>,
    /// Mass released from nozzle buffers into the domain so far [kg].
    pub injected_mass: f64,
    pub(crate) next_id: u64,
    pub(crate) last_limiter: &'static str,
    /// The slab decomposition of a run on several ranks (`None`: one process).
    pub par: Option<crate::domain::Decomp>,
    /// The store is in sort order for its current positions (cleared when they move).
    pub(crate) sorted: bool,
    /// Nozzle buffer particles (constant): a released buffer particle's replacement takes its
    /// id plus this, so ids stay unique whichever rank releases it.
    pub(crate) nozzle_slots: u64,
}

/// The density of the region each particle was made in (ids number particles region by region).
fn target_rho_of(sim: &Simulation) -> Vec<f64> {
    let dim = sim.dim();
    let mut bounds = Vec::new();
    let mut start = 0u64;
    for r in &sim.scene.regions {
        let count: usize = r.counts(dim).iter().product();
        // an acoustic wave's density, ρ0 (1 + A sin kx), is the target of its particles
        let wave = match r.perturbation {
            Some(Perturbation::AcousticWave { amplitude }) => amplitude,
            _ => 0.0,
        };
        bounds.push((start, start + count as u64, r.rho, wave));
        start += count as u64;
    }
    let nozzle_rho = sim.scene.nozzles.first().map(|nz| nz.rho).unwrap_or(1.0);
    let (x0, lx) = (
        sim.scene.domain.min[0],
        sim.scene.domain.max[0] - sim.scene.domain.min[0],
    );
    let x = sim.store.get(Field::X);
    sim.store
        .ids()
        .iter()
        .zip(x)
        .map(|(&id, &xi)| {
            bounds
                .iter()
                .find(|b| id >= b.0 && id < b.1)
                .map(|b| b.2 * (1.0 + b.3 * (2.0 * std::f64::consts::PI * (xi - x0) / lx).sin()))
                .unwrap_or(nozzle_rho)
        })
        .collect()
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
fn disc_moments_in_box(c: [f64; 2], r: f64, lo: [f64; 2], hi: [f64; 2]) -> (f64, f64) {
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

/// SplitMix64: a small deterministic generator for reproducible perturbations.
struct SplitMix(u64);
impl SplitMix {
    fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Lattice points of a region: positions per axis, and the volume per particle.
fn lattice(r: &crate::config::Region, dim: usize) -> (Vec<[f64; 3]>, f64) {
    let len: Vec<f64> = (0..dim).map(|a| r.max[a] - r.min[a]).collect();
    let n = r.counts(dim);
    let hex = r.lattice == Lattice::Hex && dim == 2;
    let dx: Vec<f64> = (0..dim).map(|a| len[a] / n[a] as f64).collect();
    let mut pts = Vec::with_capacity(n.iter().product());
    let nz = if dim == 3 { n[2] } else { 1 };
    let ny = if dim >= 2 { n[1] } else { 1 };
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..n[0] {
                let shift = if hex && j % 2 == 1 { 0.5 } else { 0.0 };
                let mut p = [0.0; 3];
                p[0] = r.min[0] + ((i as f64 + 0.5 + shift) % n[0] as f64) * dx[0];
                if dim >= 2 {
                    p[1] = r.min[1] + (j as f64 + 0.5) * dx[1];
                }
                if dim == 3 {
                    p[2] = r.min[2] + (k as f64 + 0.5) * dx[2];
                }
                pts.push(p);
            }
        }
    }
    (pts, dx.iter().product())
}

impl Simulation {
    /// Set up particles and physics from a validated scene.
    pub fn new(loaded: &LoadedScene) -> Result<Self> {
        let s = loaded.scene.clone();
        let file = loaded.file.clone();
        let dim = s.dim();
        let eos = loaded.materials[0].clone();
        let nf = s.fluids.len();
        // particles
        let mut pos: Vec<[f64; 3]> = Vec::new();
        let mut vel: Vec<[f64; 3]> = Vec::new();
        let mut mass = Vec::new();
        let mut rho0 = Vec::new();
        let mut u0 = Vec::new();
        let mut fluid_of = Vec::new();
        let lbox: Vec<f64> = (0..dim)
            .map(|a| s.domain.max[a] - s.domain.min[a])
            .collect();
        for r in &s.regions {
            let (pts, vol) = lattice(r, dim);
            let fk = s.fluids.iter().position(|f| f.name == r.fluid).unwrap_or(0);
            let reos = &loaded.materials[fk];
            let mut rng = SplitMix(match r.perturbation {
                Some(Perturbation::Random { seed, .. }) => seed,
                _ => 0,
            });
            for p in pts {
                let mut v = [0.0; 3];
                let mut dp = 0.0;
                let mut rho_f = 1.0;
                for a in 0..dim {
                    v[a] = r.velocity.get(a).copied().unwrap_or(0.0);
                }
                match r.perturbation {
                    Some(Perturbation::TaylorGreen { amplitude }) => {
                        let k: Vec<f64> = (0..3)
                            .map(|a| {
                                if a < dim {
                                    2.0 * std::f64::consts::PI / lbox[a]
                                } else {
                                    0.0
                                }
                            })
                            .collect();
                        let ph: Vec<f64> = (0..3)
                            .map(|a| {
                                if a < dim {
                                    k[a] * (p[a] - s.domain.min[a])
                                } else {
                                    0.0
                                }
                            })
                            .collect();
                        if dim == 1 {
                            v[0] += amplitude * ph[0].sin();
                        } else {
                            v[0] += amplitude * ph[0].sin() * ph[1].cos() * ph[2].cos();
                            v[1] -= amplitude * ph[0].cos() * ph[1].sin() * ph[2].cos();
                        }
                        if dim == 2 {
                            // the incompressible vortex's own pressure field (square box)
                            dp = r.rho * amplitude * amplitude / 4.0
                                * ((2.0 * ph[0]).cos() + (2.0 * ph[1]).cos());
                        }
                    }
                    Some(Perturbation::Pulse {
                        amplitude,
                        ref center,
                        width,
                    }) => {
                        let r2: f64 = (0..dim).map(|a| (p[a] - center[a]).powi(2)).sum();
                        v[0] += amplitude * (-r2 / (width * width)).exp();
                    }
                    Some(Perturbation::Gresho { ref center }) => {
                        let (dx, dy) = (p[0] - center[0], p[1] - center[1]);
                        let rr = dx.hypot(dy);
                        let vphi = crate::validation::smooth::gresho_v_phi(rr);
                        if rr > 0.0 {
                            v[0] -= vphi * dy / rr;
                            v[1] += vphi * dx / rr;
                        }
                        dp = crate::validation::smooth::gresho_p(rr)
                            - crate::validation::smooth::gresho_p_outside();
                    }
                    Some(Perturbation::AcousticWave { amplitude }) => {
                        let (_, c) = reos.p_cs(r.rho, reos.u_from_p(r.rho, r.p));
                        let sn =
                            (2.0 * std::f64::consts::PI * (p[0] - s.domain.min[0]) / lbox[0]).sin();
                        rho_f = 1.0 + amplitude * sn;
                        v[0] += c * amplitude * sn;
                        dp = c * c * r.rho * amplitude * sn;
                    }
                    Some(Perturbation::Random { amplitude, .. }) => {
                        for vv in v.iter_mut().take(dim) {
                            *vv += amplitude * (2.0 * rng.next_f64() - 1.0);
                        }
                    }
                    None => {}
                }
                pos.push(p);
                vel.push(v);
                mass.push(r.rho * rho_f * vol);
                rho0.push(r.rho * rho_f);
                u0.push(reos.u_from_p(r.rho * rho_f, r.p + dp));
                fluid_of.push(fk as u64);
            }
        }
        // nozzle inflow buffers: layers of particles behind the lower-x wall, moving at the
        // prescribed velocity, deep enough (2H) that the first layer has a full neighbourhood
        let mut kind_of: Vec<u64> = vec![0; pos.len()];
        for nz in &s.nozzles {
            let fk = s
                .fluids
                .iter()
                .position(|f| f.name == nz.fluid)
                .unwrap_or(0);
            let (layers, spacing) = s.nozzle_layers(nz);
            let x_lo = s.domain.min[0];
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
            let (mut dy, mut dz) = (dy, dz);
            if dim == 3 && !transverse.is_empty() {
                // a square lattice covers a disc only approximately (a few per cent at a radius
                // of a few spacings): scale the pattern about the centre so that its N cells
                // cover the disc's exact area (clipped by the walls), so the injected mass flux
                // ρ ∫ v dA is exact for a flat profile
                let (area, _) = disc_moments_in_box(
                    [nz.center[0], nz.center[1]],
                    nz.radius,
                    [s.domain.min[1], s.domain.min[2]],
                    [s.domain.max[1], s.domain.max[2]],
                );
                let sigma = (area / (transverse.len() as f64 * dy * dz)).sqrt();
                for t in &mut transverse {
                    t.0 = (nz.center[0] + sigma * (t.0 - nz.center[0]))
                        .clamp(s.domain.min[1], s.domain.max[1]);
                    t.1 = (nz.center[1] + sigma * (t.1 - nz.center[1]))
                        .clamp(s.domain.min[2], s.domain.max[2]);
                    t.2 = (sigma * t.2).min(nz.radius);
                }
                dy *= sigma;
                dz *= sigma;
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
            let reos = &loaded.materials[fk];
            for k in 0..layers {
                for &(y, z, r) in &transverse {
                    pos.push([x_lo - (k as f64 + 0.5) * spacing, y, z]);
                    vel.push([nz.speed(r), 0.0, 0.0]);
                    mass.push(nz.rho * spacing * dy * dz);
                    rho0.push(nz.rho);
                    u0.push(reos.u_from_p(nz.rho, nz.p));
                    fluid_of.push(fk as u64);
                    kind_of.push(1);
                }
            }
        }
        let n = pos.len();
        let eta = s.eta();
        let spacing0 = s.spacing0();
        let physics = Physics {
            dim,
            kernel: Kernel::new(s.kernel.kind, dim),
            eos,
            density: s.hydro.density,
            av: s.hydro.artificial_viscosity,
            density_diffusion: s.hydro.density_diffusion.map(|d| d.delta),
            smoothing: s.kernel.smoothing,
            eta,
            h_const: None,
            fluids: loaded.materials.clone(),
            multiphase: if nf > 1 {
                Some(s.hydro.multiphase)
            } else {
                None
            },
            viscous_op: s.hydro.viscous_operator,
            viscosity: if s.fluids.iter().any(|f| f.viscosity.is_some()) {
                Some(
                    s.fluids
                        .iter()
                        .map(|f| f.viscosity.map(|v| (v.shear, v.bulk)).unwrap_or((0.0, 0.0)))
                        .collect(),
                )
            } else {
                None
            },
        };
        let h_const = eta * spacing0;
        let mut physics = physics;
        if s.kernel.smoothing == Smoothing::Constant {
            physics.h_const = Some(h_const);
        }
        let mut fields = vec![Field::Id];
        for d in 0..dim {
            fields.push(Field::pos(d));
        }
        for d in 0..dim {
            fields.push(Field::vel(d));
        }
        fields.extend([Field::U, Field::Rho, Field::M]);
        if matches!(
            s.hydro.density,
            DensityMethod::VolumeSummation | DensityMethod::VolumeEvolved
        ) {
            fields.push(Field::Vol);
        }
        if s.kernel.smoothing == Smoothing::Variable {
            fields.push(Field::H);
        }
        if nf > 1 {
            // the pressure of a multi-fluid particle depends on its neighbours' fluids: kept
            fields.extend([Field::Fluid, Field::Frac, Field::P]);
        }
        if !s.nozzles.is_empty() {
            fields.push(Field::Kind);
        }
        let mut store = ParticleStore::new(n, &fields);
        for i in 0..n {
            store.col_mut(Field::Id).u64_mut()[i] = i as u64;
            for d in 0..dim {
                store.get_mut(Field::pos(d))[i] = pos[i][d];
                store.get_mut(Field::vel(d))[i] = vel[i][d];
            }
            store.get_mut(Field::U)[i] = u0[i];
            store.get_mut(Field::Rho)[i] = rho0[i];
            store.get_mut(Field::M)[i] = mass[i];
            if nf > 1 {
                store.col_mut(Field::Fluid).u64_mut()[i] = fluid_of[i];
            }
            if store.has(Field::Kind) {
                store.col_mut(Field::Kind).u64_mut()[i] = kind_of[i];
            }
            if store.has(Field::H) {
                store.get_mut(Field::H)[i] = physics.h_of(mass[i], rho0[i]);
            }
            if store.has(Field::Vol) {
                store.get_mut(Field::Vol)[i] = mass[i] / rho0[i];
            }
        }
        // the set-up arrays are not needed past here: free them before the first RHS
        drop((pos, vel, mass, rho0, u0, fluid_of, kind_of));
        let mut geo = Geometry {
            dim,
            periodic: [false; 3],
            length: [0.0; 3],
            lo: [0.0; 3],
        };
        let mut bounds = Boundaries {
            dim,
            kind: [BoundaryKind::Open; 3],
            lo: [0.0; 3],
            hi: [0.0; 3],
            wall_velocity: {
                let mut w = [[[0.0; 3]; 2]; 3];
                for mw in &s.domain.moving_walls {
                    let side = match mw.side {
                        crate::config::Side::Min => 0,
                        crate::config::Side::Max => 1,
                    };
                    for d in 0..dim {
                        w[mw.axis][side][d] = mw.velocity[d];
                    }
                }
                w
            },
            openings: s
                .nozzles
                .iter()
                .map(|nz| {
                    (
                        [nz.center[0], nz.center.get(1).copied().unwrap_or(0.0)],
                        nz.radius,
                    )
                })
                .collect(),
        };
        for a in 0..dim {
            bounds.kind[a] = s.domain.boundary[a];
            bounds.lo[a] = s.domain.min[a];
            bounds.hi[a] = s.domain.max[a];
            if s.domain.boundary[a] == BoundaryKind::Periodic {
                geo.periodic[a] = true;
                geo.length[a] = lbox[a];
                geo.lo[a] = s.domain.min[a];
            }
        }
        let mut layout: Vec<Field> = (0..dim).map(Field::pos).collect();
        layout.extend((0..dim).map(Field::vel));
        layout.push(Field::U);
        match s.hydro.density {
            DensityMethod::Continuity => layout.push(Field::Rho),
            DensityMethod::VolumeEvolved => layout.push(Field::Vol),
            _ => {}
        }
        let tableau = Tableau::of(s.time.integrator);
        let lane = match s.run.lane {
            crate::config::LaneChoice::Scalar => LaneKind::Scalar,
            crate::config::LaneChoice::F64x4 => LaneKind::F64x4,
            crate::config::LaneChoice::F64x8 => LaneKind::F64x8,
        };
        let mut eval = Evaluator::new(physics, geo, bounds, lane);
        eval.window = s.run.window_slabs.unwrap_or(1);
        eval.precision = match s.run.pair_precision {
            crate::config::PairPrecisionChoice::F64 => crate::sweep::PairPrecision::F64,
            crate::config::PairPrecisionChoice::F32 => crate::sweep::PairPrecision::F32,
        };
        let mut sim = Simulation {
            t: s.time.t_start,
            scene: s,
            file,
            store,
            eval,
            tableau,
            layout,
            step: 0,
            rejected: 0,
            dts: Vec::new(),
            initial: Totals::default(),
            dt_ctrl: None,
            last_limiter: "cfl",
            injected_mass: 0.0,
            next_id: n as u64,
            par: None,
            sorted: false,
            nozzle_slots: 0,
        };
        if sim.store.has(Field::Kind) {
            sim.nozzle_slots = sim
                .store
                .col(Field::Kind)
                .u64()
                .iter()
                .filter(|&&k| k == 1)
                .count() as u64;
        }
        sim.sort();
        sim.refresh_derived();
        if sim.scene.hydro.calibrate_masses && sim.scene.hydro.density.needs_summation() {
            sim.calibrate_masses(&target_rho_of(&sim));
        }
        sim.initial = sim.totals();
        Ok(sim)
    }

    /// A free particle that a step carried through a wall is reflected back: position mirrored,
    /// normal velocity reversed (relative to the wall). The mirror particles push back only
    /// within the support; this keeps a particle from leaving in a violent step. Nozzle buffer
    /// particles and openings are left alone.
    fn reflect_at_walls(&mut self) {
        let dim = self.dim();
        let b = self.eval.bounds.clone();
        let n = self.store.len();
        let kind: Vec<u64> = if self.store.has(Field::Kind) {
            self.store.col(Field::Kind).u64().to_vec()
        } else {
            vec![0; n]
        };
        for a in 0..dim {
            if !matches!(b.kind[a], BoundaryKind::Wall | BoundaryKind::NoSlipWall) {
                continue;
            }
            for i in 0..n {
                if kind[i] != 0 {
                    continue;
                }
                let x = self.store.get(Field::pos(a))[i];
                let (wall, side) = if x < b.lo[a] {
                    (b.lo[a], 0)
                } else if x > b.hi[a] {
                    (b.hi[a], 1)
                } else {
                    continue;
                };
                if a == 0 && side == 0 && !b.openings.is_empty() {
                    let y = self.store.get(Field::Y)[i];
                    let z = if dim == 3 {
                        self.store.get(Field::Z)[i]
                    } else {
                        0.0
                    };
                    if b.in_opening(y, z) {
                        continue;
                    }
                }
                self.store.get_mut(Field::pos(a))[i] = 2.0 * wall - x;
                let vw = b.wall_velocity[a][side][a];
                let v = &mut self.store.get_mut(Field::vel(a))[i];
                *v = 2.0 * vw - *v;
            }
        }
    }

    /// Buffer particles that crossed the lower-x wall become free fluid; each is replaced at the
    /// back of its buffer (same transverse position, one buffer depth behind), so the buffer
    /// stays full and the injected mass flux is exactly ρ v per area.
    fn release_nozzle_particles(&mut self) {
        let x_lo = self.scene.domain.min[0];
        let kind = self.store.col(Field::Kind).u64();
        let x = self.store.get(Field::X);
        let mut crossed: Vec<usize> = (0..kind.len())
            .filter(|&i| kind[i] == 1 && x[i] >= x_lo)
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
            let nz = self
                .scene
                .nozzles
                .iter()
                .find(|nz| {
                    let dz = if dim == 3 { z - nz.center[1] } else { 0.0 };
                    (y - nz.center[0]).hypot(dz) <= nz.radius
                })
                .unwrap_or(&self.scene.nozzles[0]);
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
        let n0 = self.store.len();
        self.store.resize(n0 + crossed.len());
        for (k, &i) in crossed.iter().enumerate() {
            let j = n0 + k;
            self.injected_mass += self.store.get(Field::M)[i];
            self.store.col_mut(Field::Kind).u64_mut()[i] = 0;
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
            self.store.col_mut(Field::Kind).u64_mut()[j] = 1;
            self.store.get_mut(Field::X)[j] -= depths[k];
            // the replacement of buffer slot k takes id + slots: ids of one slot stay in one
            // residue class mod slots, so they never collide with another slot's, on any rank
            let id = self.store.ids()[i] + self.nozzle_slots;
            self.store.col_mut(Field::Id).u64_mut()[j] = id;
            self.next_id = self.next_id.max(id + 1);
        }
    }

    /// Scale masses so the summed density matches `target` (per particle, store order):
    /// m ← m ρ_target/ρ_summed, three passes (exact in one for a uniform region, a fixed-point
    /// iteration near interfaces).
    pub fn calibrate_masses(&mut self, target: &[f64]) {
        // nozzle buffer particles keep m = ρ·(cell volume): their outer layers have no
        // neighbours behind them, and their mass sets the injected flux
        let frozen: Vec<bool> = if self.store.has(Field::Kind) {
            self.store
                .col(Field::Kind)
                .u64()
                .iter()
                .map(|&k| k != 0)
                .collect()
        } else {
            vec![false; target.len()]
        };
        for _ in 0..3 {
            let rho = self.store.get(Field::Rho).to_vec();
            for (i, m) in self.store.get_mut(Field::M).iter_mut().enumerate() {
                if !frozen[i] {
                    *m *= target[i] / rho[i];
                }
            }
            self.refresh_derived();
        }
    }

    /// Dimension.
    pub fn dim(&self) -> usize {
        self.scene.dim()
    }

    /// Largest support radius now (over all ranks: collective in a decomposed run).
    pub fn h_max(&self) -> f64 {
        match self.eval.phys.h_const {
            Some(h) => h,
            None => {
                let mut m = [self.store.get(Field::H).iter().cloned().fold(0.0, f64::max)];
                self.reduce_max(&mut m);
                m[0]
            }
        }
    }

    /// Support radius of particle `i`.
    pub fn h_of(&self, i: usize) -> f64 {
        match self.eval.phys.h_const {
            Some(h) => h,
            None => self.store.get(Field::H)[i],
        }
    }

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

    /// The state vector (copies of the integrated columns, in `layout` order).
    pub fn state(&self) -> Vec<Vec<f64>> {
        self.layout
            .iter()
            .map(|&f| self.store.get(f).to_vec())
            .collect()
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
                let extents: Vec<(f64, f64)> = all.chunks(7).map(|r| (r[0], -r[3])).collect();
                crate::domain::eval_distributed(
                    &mut self.eval,
                    p,
                    self.store.ids(),
                    &inp,
                    &extents,
                    h_max,
                    out,
                );
            }
            _ => self.eval.eval(&inp, out),
        }
        // a summed density (or m/V with an evolved volume) is derived and kept; a density
        // evolved by the continuity equation is state and stays y0
        if self.scene.hydro.density != DensityMethod::Continuity {
            self.store.get_mut(Field::Rho).copy_from_slice(&out.rho);
        }
        if !self.store.has(Field::Vol) || extra_col.is_some() {
            out.rho = Vec::new(); // kept in the store; free it before the next stage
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
                if kd == 1 {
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
            let m = self.store.get(Field::M).to_vec();
            for (vo, (m, r)) in self
                .store
                .get_mut(Field::Vol)
                .iter_mut()
                .zip(m.iter().zip(&out.rho))
            {
                *vo = m / r;
            }
        }
    }

    /// Recompute derived columns (ρ, and H for variable smoothing) for the current state.
    pub fn refresh_derived(&mut self) {
        let mut out = RhsOutput::default();
        self.eval.want_cs = true;
        self.rhs(None, &mut out);
    }

    /// Pressure and sound speed of every particle from its density and energy (EOS).
    pub fn pressure_sound_speed(&self) -> (Vec<f64>, Vec<f64>) {
        let rho = self.store.get(Field::Rho);
        let u = self.store.get(Field::U);
        if self.store.has(Field::P) {
            // multi-fluid: the pressure of the last RHS (it depends on the neighbourhood)
            let f = self.store.col(Field::Fluid).u64();
            let cs = (0..rho.len())
                .map(|i| self.eval.phys.fluids[f[i] as usize].p_cs(rho[i], u[i]).1)
                .collect();
            return (self.store.get(Field::P).to_vec(), cs);
        }
        rho.iter()
            .zip(u)
            .map(|(&r, &u)| self.eval.phys.eos.p_cs(r, u))
            .unzip()
    }

    /// Stable step from a right-hand side: min over particles of the CFL and force limits;
    /// also the particle (store index) that set it and the quantity that did.
    fn stable_dt(&self, out: &RhsOutput) -> (f64, &'static str, (usize, &'static str)) {
        let tcfg = &self.scene.time;
        let (alpha, beta) = self
            .eval
            .phys
            .av
            .map(|a| (a.alpha, a.beta))
            .unwrap_or((0.0, 0.0));
        let (mut dt_c, mut dt_f) = (f64::INFINITY, f64::INFINITY);
        let (mut i_c, mut i_f, mut i_v) = (0, 0, 0);
        for i in 0..out.cs.len() {
            let h = self.h_of(i);
            let mu = out.mu_max.get(i).copied().unwrap_or(0.0);
            let vsig = out.cs[i] + 0.6 * (alpha * out.cs[i] + 2.0 * beta * mu);
            if vsig > 0.0 && tcfg.cfl * h / vsig < dt_c {
                dt_c = tcfg.cfl * h / vsig;
                i_c = i;
            }
            let mut a2 = 0.0;
            for d in 0..self.dim() {
                a2 += out.a[d][i] * out.a[d][i];
            }
            if a2 > 0.0 && tcfg.force_factor * (h / a2.sqrt()).sqrt() < dt_f {
                dt_f = tcfg.force_factor * (h / a2.sqrt()).sqrt();
                i_f = i;
            }
        }
        // viscous limit dt ≤ 0.125 h²/ν with h = H/2 (Morris, Fox & Zhu 1997)
        let mut dt_v = f64::INFINITY;
        if let Some(visc) = &self.eval.phys.viscosity {
            let rho = self.store.get(Field::Rho);
            let fluid = if self.store.has(Field::Fluid) {
                Some(self.store.col(Field::Fluid).u64())
            } else {
                None
            };
            for i in 0..out.cs.len() {
                let (eta, zeta) = visc[fluid.map(|f| f[i] as usize).unwrap_or(0)];
                let mu = eta.max(zeta);
                let h = 0.5 * self.h_of(i);
                if mu > 0.0 && 0.125 * h * h * rho[i] / mu < dt_v {
                    dt_v = 0.125 * h * h * rho[i] / mu;
                    i_v = i;
                }
            }
        }
        // over all ranks; the particle that set a limit is named only where it lives
        // (usize::MAX elsewhere)
        let local = [dt_c, dt_f, dt_v];
        let mut m = local;
        self.reduce_min(&mut m);
        let [dt_c, dt_f, dt_v] = m;
        let here = |k: usize, i: usize| if local[k] == m[k] { i } else { usize::MAX };
        if dt_v < dt_c.min(dt_f) {
            (dt_v, "viscosity", (here(2, i_v), "density/viscosity"))
        } else if dt_c <= dt_f {
            (dt_c, "cfl", (here(0, i_c), "signal speed"))
        } else {
            (dt_f, "force", (here(1, i_f), "acceleration"))
        }
    }

    /// ys = y0 + dt Σ_j coef_j k_j, with y0 the store's state. The position part of k_j is
    /// stage j's velocity: the store's for j = 0, `ys`'s own for j = `alias` (the stage whose
    /// input `ys` still holds; positions are combined first, before `ys`'s velocities change),
    /// and `saved[j]` otherwise.
    fn combine(
        &self,
        ys: &mut [Vec<f64>],
        dt: f64,
        coef: &[f64],
        ks: &[RhsOutput],
        saved: &[Vec<Vec<f64>>],
        alias: Option<usize>,
    ) {
        let dim = self.dim();
        let (xs, rest) = ys.split_at_mut(dim);
        for d in 0..dim {
            let dst = &mut xs[d];
            dst.clear();
            dst.extend_from_slice(self.store.get(Field::pos(d)));
            for (j, &c) in coef.iter().enumerate() {
                if c == 0.0 {
                    continue;
                }
                let s = dt * c;
                let vel: &[f64] = if j == 0 {
                    self.store.get(Field::vel(d))
                } else if Some(j) == alias {
                    &rest[d]
                } else {
                    &saved[j][d]
                };
                for (a, b) in dst.iter_mut().zip(vel) {
                    *a += s * b;
                }
            }
        }
        for (c, dst) in rest.iter_mut().enumerate() {
            let f = self.layout[dim + c];
            dst.clear();
            dst.extend_from_slice(self.store.get(f));
            for (j, &cj) in coef.iter().enumerate() {
                if cj == 0.0 {
                    continue;
                }
                let k: &[f64] = if c < dim {
                    &ks[j].a[c]
                } else if c == dim {
                    &ks[j].du
                } else {
                    &ks[j].dextra
                };
                let s = dt * cj;
                for (a, b) in dst.iter_mut().zip(k) {
                    *a += s * b;
                }
            }
        }
    }

    /// Advance one step, never past `t_stop`. On error the state is left at the last good step.
    pub fn advance(&mut self, t_stop: f64) -> Result<f64> {
        self.redistribute();
        self.sort();
        let mut ks: Vec<RhsOutput> = vec![RhsOutput::default()];
        self.eval.want_cs = true;
        self.rhs(None, &mut ks[0]);
        self.eval.want_cs = false;
        let (dt_stable, lim, mut culprit) = self.stable_dt(&ks[0]);
        let mut dt = dt_stable;
        self.last_limiter = lim;
        if let Some(c) = self.dt_ctrl {
            if c < dt {
                dt = c;
                self.last_limiter = "error controller";
            }
        }
        if let Some(m) = self.scene.time.dt_max {
            dt = dt.min(m);
        }
        let remaining = t_stop - self.t;
        if dt >= remaining {
            dt = remaining;
        } else if dt > 0.5 * remaining {
            dt = 0.5 * remaining; // avoid a sliver of a last step
        }
        if self.tableau.b_hat.is_none() {
            ks[0].cs = Vec::new(); // only the embedded error norm needs it past the step size
        }
        let stages = self.tableau.stages();
        let dim = self.dim();
        let mut ys: Vec<Vec<f64>> = vec![Vec::new(); self.layout.len()];
        let mut saved: Vec<Vec<Vec<f64>>> = vec![Vec::new(); stages];
        loop {
            if (dt.is_nan() || dt < self.scene.time.dt_min) && remaining > self.scene.time.dt_min {
                if culprit.0 >= self.store.len() {
                    return Err(Error::Other(format!(
                        "step {} at t = {:e}: the step collapsed to {dt:e} s (< time.dt_min = {:e}, limit: {}); the rank holding the particle that set it names it",
                        self.step + 1,
                        self.t,
                        self.scene.time.dt_min,
                        self.last_limiter
                    )));
                }
                return Err(Error::StepCollapse {
                    dt,
                    dt_min: self.scene.time.dt_min,
                    time: self.t,
                    step: self.step + 1,
                    limiter: self.last_limiter,
                    field: culprit.1,
                    id: self.store.ids()[culprit.0],
                    position: self.position_of(culprit.0),
                    neighbours: self.neighbour_ids(culprit.0),
                });
            }
            ks.truncate(1);
            if self.scene.time.integrator == IntegratorKind::Rk2 {
                // Heun in Shu–Osher form (equal in exact arithmetic): Y1 = y0 + dt k0,
                // y1 = ½ y0 + ½ (Y1 + dt f(Y1)); k0 is dropped once Y1 exists
                self.combine(&mut ys, dt, &[1.0], &ks, &saved, None);
                ks.clear();
                let mut k1 = RhsOutput::default();
                self.rhs(Some(&ys), &mut k1);
                self.heun_finish(&mut ys, dt, &k1);
                break;
            }
            for s in 1..stages {
                // ys is about to be overwritten: keep the velocities of the stage it holds
                if s >= 2 {
                    saved[s - 1] = ys[dim..2 * dim].to_vec();
                }
                let a = self.tableau.a[s].clone();
                self.combine(&mut ys, dt, &a, &ks, &saved, None);
                let mut out = RhsOutput::default();
                self.rhs(Some(&ys), &mut out);
                ks.push(out);
            }
            let alias = if stages >= 2 { Some(stages - 1) } else { None };
            if let Some(bh) = self.tableau.b_hat.clone() {
                let diff: Vec<f64> = self.tableau.b.iter().zip(&bh).map(|(b, h)| b - h).collect();
                let (err, worst) = self.error_norm(&ys, dt, &diff, &ks, &saved, alias);
                let proposal = self.tableau.propose(dt, err);
                if err > 1.0 {
                    culprit = worst;
                    self.rejected += 1;
                    dt = proposal;
                    self.last_limiter = "error controller";
                    continue;
                }
                self.dt_ctrl = Some(proposal);
            }
            let b = self.tableau.b.clone();
            self.combine(&mut ys, dt, &b, &ks, &saved, alias);
            break;
        }
        self.check_finite(&ys)?;
        for (c, &f) in self.layout.iter().enumerate() {
            self.store.get_mut(f).copy_from_slice(&ys[c]);
        }
        drop(ys);
        {
            let mut cols: Vec<Vec<f64>> = (0..dim)
                .map(|d| self.store.get(Field::pos(d)).to_vec())
                .collect();
            let mut refs: Vec<&mut [f64]> = cols.iter_mut().map(|c| c.as_mut_slice()).collect();
            self.eval.bounds.wrap(&mut refs);
            for (d, c) in cols.iter().enumerate() {
                self.store.get_mut(Field::pos(d)).copy_from_slice(c);
            }
        }
        self.reflect_at_walls();
        if self.store.has(Field::Kind) {
            self.release_nozzle_particles();
        }
        self.sorted = false;
        self.t = if dt == remaining { t_stop } else { self.t + dt };
        self.step += 1;
        self.dts.push(dt);
        Ok(dt)
    }

    /// y1 = ½ y0 + ½ (Y1 + dt f(Y1)) in place in `ys` (which holds Y1); positions first, while
    /// `ys` still holds Y1's velocities.
    fn heun_finish(&self, ys: &mut [Vec<f64>], dt: f64, k1: &RhsOutput) {
        let dim = self.dim();
        let (xs, rest) = ys.split_at_mut(dim);
        for d in 0..dim {
            let x0 = self.store.get(Field::pos(d));
            for ((x, &v), &x0) in xs[d].iter_mut().zip(&rest[d]).zip(x0) {
                *x = 0.5 * x0 + 0.5 * (*x + dt * v);
            }
        }
        for (c, col) in rest.iter_mut().enumerate() {
            let y0 = self.store.get(self.layout[dim + c]);
            let k: &[f64] = if c < dim {
                &k1.a[c]
            } else if c == dim {
                &k1.du
            } else {
                &k1.dextra
            };
            for ((y, &k), &y0) in col.iter_mut().zip(k).zip(y0) {
                *y = 0.5 * y0 + 0.5 * (*y + dt * k);
            }
        }
    }

    /// Scaled error of the embedded solution: max over particles of |Δx|/H, |Δv|/(c_s + |v|),
    /// |Δu|/u, divided by the tolerance; Δ = dt Σ_j coef_j k_j (positions: stage velocities).
    /// Also the particle with the largest error and which of the three it was.
    fn error_norm(
        &self,
        ys: &[Vec<f64>],
        dt: f64,
        coef: &[f64],
        ks: &[RhsOutput],
        saved: &[Vec<Vec<f64>>],
        alias: Option<usize>,
    ) -> (f64, (usize, &'static str)) {
        let dim = self.dim();
        let n = self.store.len();
        let cs = &ks[0].cs;
        let u0 = self.store.get(Field::U);
        let mut worst: f64 = 0.0;
        let mut who = (0, "position");
        for i in 0..n {
            let mut ex = 0.0;
            let mut ev = 0.0;
            let mut vmag = 0.0;
            for d in 0..dim {
                let mut dxs = 0.0;
                let mut dvs = 0.0;
                for (j, &c) in coef.iter().enumerate() {
                    let vel = if j == 0 {
                        self.store.get(Field::vel(d))[i]
                    } else if Some(j) == alias {
                        ys[dim + d][i]
                    } else {
                        saved[j][d][i]
                    };
                    dxs += c * vel;
                    dvs += c * ks[j].a[d][i];
                }
                ex += (dt * dxs).powi(2);
                ev += (dt * dvs).powi(2);
                vmag += self.store.get(Field::vel(d))[i].powi(2);
            }
            let du: f64 = dt * coef.iter().zip(ks).map(|(c, k)| c * k.du[i]).sum::<f64>();
            // relative to u, or to c² (a specific energy) where u is 0 or small: barotropic
            // liquids (Tait, tabulated p(ρ)) start with u = 0 and need not carry any
            let eu = du.abs() / u0[i].abs().max(cs[i] * cs[i]).max(1e-300);
            let parts = [
                (ex.sqrt() / self.h_of(i), "position"),
                (ev.sqrt() / (cs[i] + vmag.sqrt()).max(1e-300), "velocity"),
                (eu, "u"),
            ];
            for (e, what) in parts {
                if e > worst {
                    worst = e;
                    who = (i, what);
                }
            }
        }
        let mut w = [worst];
        self.reduce_max(&mut w);
        if w[0] != worst {
            who.0 = usize::MAX; // the worst particle lives on another rank
        }
        (w[0] / self.scene.time.tolerance, who)
    }

    fn check_finite(&self, y: &[Vec<f64>]) -> Result<()> {
        // non-finite anywhere, or an evolved density or volume that is not positive
        let bad = self.layout.iter().enumerate().any(|(c, f)| {
            let positive = matches!(f, Field::Rho | Field::Vol);
            y[c].iter()
                .any(|&v| !v.is_finite() || (positive && v <= 0.0))
        });
        if self.any_rank(bad) && !bad {
            return Err(Error::Other(format!(
                "step {} at t = {:e}: another rank found a non-finite value or a non-positive density (its message names the particle)",
                self.step + 1,
                self.t
            )));
        }
        for (c, &f) in self.layout.iter().enumerate() {
            if let Some(i) = y[c].iter().position(|v| !v.is_finite()) {
                let dim = self.dim();
                return Err(Error::NonFinite {
                    field: f.name().to_string(),
                    id: self.store.ids()[i],
                    position: (0..dim).map(|d| self.store.get(Field::pos(d))[i]).collect(),
                    time: self.t,
                    step: self.step + 1,
                    neighbours: self.neighbour_ids(i),
                });
            }
            // an evolved density or volume must stay positive (H and p follow from it)
            if matches!(f, Field::Rho | Field::Vol) {
                if let Some(i) = y[c].iter().position(|&v| v <= 0.0) {
                    let dim = self.dim();
                    return Err(Error::NonPositive {
                        field: f.name().to_string(),
                        value: y[c][i],
                        id: self.store.ids()[i],
                        position: (0..dim).map(|d| self.store.get(Field::pos(d))[i]).collect(),
                        time: self.t,
                        step: self.step + 1,
                        neighbours: self.neighbour_ids(i),
                    });
                }
            }
        }
        Ok(())
    }

    /// Conserved totals of the current state.
    pub fn totals(&self) -> Totals {
        let dim = self.dim();
        let m = self.store.get(Field::M);
        let u = self.store.get(Field::U);
        let mut t = Totals::default();
        let kind = if self.store.has(Field::Kind) {
            Some(self.store.col(Field::Kind).u64())
        } else {
            None
        };
        for i in 0..m.len() {
            if kind.is_some_and(|k| k[i] != 0) {
                continue; // nozzle buffer particles are not yet in the domain
            }
            let mut v2 = 0.0;
            for d in 0..dim {
                let v = self.store.get(Field::vel(d))[i];
                t.momentum[d] += m[i] * v;
                v2 += v * v;
            }
            t.mass += m[i];
            t.momentum_scale += m[i] * v2.sqrt();
            t.energy += m[i] * (0.5 * v2 + u[i]);
            t.energy_scale += m[i] * (0.5 * v2 + u[i].abs());
        }
        let mut v = [
            t.mass,
            t.momentum[0],
            t.momentum[1],
            t.momentum[2],
            t.momentum_scale,
            t.energy,
            t.energy_scale,
        ];
        self.reduce_sum(&mut v);
        Totals {
            mass: v[0],
            momentum: [v[1], v[2], v[3]],
            momentum_scale: v[4],
            energy: v[5],
            energy_scale: v[6],
        }
    }

    /// Relative errors of mass, momentum (against Σ m|v| at the start) and energy.
    pub fn conservation_errors(&self) -> (f64, f64, f64) {
        let (a, b) = (self.initial, self.totals());
        // mass counts what the nozzles injected
        let dm = (b.mass - a.mass - self.injected_mass).abs() / a.mass;
        let mut dp = 0.0;
        for d in 0..3 {
            dp += (b.momentum[d] - a.momentum[d]).powi(2);
        }
        let scale = if a.momentum_scale > 0.0 {
            a.momentum_scale
        } else {
            a.mass
        };
        // relative to the energy, or to Σ m |v|²/2 + Σ m |u| when the total is zero (barotropic
        // fluids at rest start with u = 0)
        let escale = if a.energy.abs() > 0.0 {
            a.energy.abs()
        } else {
            b.energy_scale.max(f64::MIN_POSITIVE)
        };
        let de = (b.energy - a.energy).abs() / escale;
        (dm, dp.sqrt() / scale, de)
    }

    /// Penetration of the first nozzle's jet [m]: the largest distance from the nozzle wall
    /// (domain.min[0]) of a released particle of the nozzle's fluid whose own fluid fraction is
    /// at least ½, so that single particles torn off the interface do not count. `None` without
    /// a nozzle or before any particle is released.
    pub fn jet_tip(&self) -> Option<f64> {
        let nz = self.scene.nozzles.first()?;
        let k = self.scene.fluids.iter().position(|f| f.name == nz.fluid)? as u64;
        let x = self.store.get(Field::X);
        let kind = self.store.col(Field::Kind).u64();
        let multi = self.store.has(Field::Fluid);
        let (fl, frac): (&[u64], &[f64]) = if multi {
            (
                self.store.col(Field::Fluid).u64(),
                self.store.get(Field::Frac),
            )
        } else {
            (&[], &[])
        };
        // `frac` is the fraction of the fluids after the first: for a first-fluid nozzle,
        // its own fraction is 1 − frac
        let mine = |i: usize| {
            !multi || (fl[i] == k && if k == 0 { 1.0 - frac[i] } else { frac[i] } >= 0.5)
        };
        let x0 = self.scene.domain.min[0];
        let mut tip = [(0..x.len())
            .filter(|&i| kind[i] == 0 && mine(i))
            .map(|i| x[i] - x0)
            .fold(f64::NEG_INFINITY, f64::max)];
        self.reduce_max(&mut tip);
        tip[0].is_finite().then_some(tip[0])
    }

    /// Name of the limit that set the last step.
    pub fn limiter(&self) -> &'static str {
        self.last_limiter
    }
}

#[cfg(test)]
mod tests {
    use super::{disc_moments_in_box, SplitMix};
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
