//! The particles a process creates at set-up: the regions' lattices with their perturbations
//! and the nozzle buffers (`super::nozzle`), streamed point by point in the serial numbering
//! (region by region in lattice order, then the buffers) and kept only where this rank owns
//! them ([`Share`]), so that no rank of a decomposed run ever holds more than its slab (issue
//! 18, item 1). The initial cuts come from streaming passes that only count particles per
//! x bin, and for a rank grid per y bin of each x slab and per z bin of each column
//! ([`Share::initial`]); every rank makes the same passes and gets the same cuts, without
//! communication.

use crate::config::{Lattice, LoadedScene, Perturbation, Region, Scene};
use crate::domain::{grid_cuts, Cuts, SerialComm};

/// The particles of a scene as set up here, one entry each (the regions' first, in region
/// order, then the nozzle buffers'): the set-up arrays the store is filled from.
#[derive(Default)]
pub(super) struct Seeds {
    /// Ids: the particle's place in the serial set-up's order, whatever the rank count.
    pub id: Vec<u64>,
    /// Positions (unused axes 0).
    pub pos: Vec<[f64; 3]>,
    /// Velocities.
    pub vel: Vec<[f64; 3]>,
    /// Masses.
    pub mass: Vec<f64>,
    /// Densities.
    pub rho0: Vec<f64>,
    /// Specific internal energies.
    pub u0: Vec<f64>,
    /// Fluid index.
    pub fluid_of: Vec<u64>,
    /// [`super::Kind`] code.
    pub kind_of: Vec<u64>,
}

/// Which particles this process creates: those whose position it owns under `cuts` (rank
/// `me`); every particle for a single process.
pub(crate) struct Share {
    /// The cuts of the rank grid, as [`crate::domain::Decomp::cuts`].
    pub cuts: Cuts,
    /// This rank.
    pub me: usize,
}

impl Share {
    /// One process: every particle.
    pub fn all() -> Self {
        Share {
            cuts: Cuts::slabs(1),
            me: 0,
        }
    }

    /// True when this rank creates the particle at `p`.
    pub fn keeps(&self, p: &[f64; 3]) -> bool {
        self.cuts.owner(*p) == self.me
    }

    /// Rank `me` of the rank grid `grid`: cuts at the quantiles of the particle count along
    /// x, from a histogram of [`crate::domain::BALANCE_BINS`] bins over the scene's x range filled by one
    /// pass over every particle's position (positions only: no particle is stored), and for a
    /// grid one more pass per cut axis ([`grid_cuts`], on this process alone). The cuts
    /// equalise particle counts; the set-up moves them to the measured work once the first
    /// right-hand side has run (`Simulation::balance`).
    pub fn initial(s: &Scene, grid: [usize; 3], me: usize) -> Self {
        if grid.iter().product::<usize>() == 1 {
            return Share {
                cuts: Cuts::open(grid),
                me,
            };
        }
        // the lattices lie in [min, max) of their regions, the buffers behind the wall
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        each_pos(s, |p| {
            lo = lo.min(p[0]);
            hi = hi.max(p[0]);
        });
        let cuts = grid_cuts(&SerialComm, grid, (lo, hi), |f| each_pos(s, |p| f(p, 1.0)));
        Share { cuts, me }
    }
}

/// True when region `r` keeps its lattice point `p`: inside (or outside) its `ball` and its
/// `column`, where it has them.
fn kept(s: &Scene, r: &Region, p: &[f64; 3]) -> bool {
    let lx = s.domain.max[0] - s.domain.min[0];
    r.ball.as_ref().is_none_or(|b| b.keeps(p, s.dim()))
        && r.column
            .as_ref()
            .is_none_or(|c| c.keeps(p, s.domain.min[0], lx))
}

/// The position of every particle of the scene, in id order (regions' lattices, then the
/// buffers).
fn each_pos(s: &Scene, mut f: impl FnMut([f64; 3])) {
    let dim = s.dim();
    for (ri, r) in s.regions.iter().enumerate() {
        let dx = lattice_spacing(r, dim);
        let mut c = 0u64;
        lattice_points(r, dim, |p| {
            if kept(s, r, &p) {
                f(jittered(r, ri, &dx, c, p));
                c += 1;
            }
        });
    }
    for nz in &s.nozzles {
        let lat = super::nozzle::lattice(s, nz);
        for k in 0..lat.layers {
            let x = super::nozzle::layer_x(s, &lat, k);
            for &(y, z, _) in &lat.transverse {
                f([x, y, z]);
            }
        }
    }
}

/// SplitMix64: a small deterministic generator for reproducible perturbations. Its state after
/// n draws is the seed plus n times its increment, so any draw is reached directly
/// ([`SplitMix::after`]): a particle's draws do not depend on which particles a rank makes.
pub(super) struct SplitMix(pub(super) u64);
impl SplitMix {
    /// Weyl increment (2⁶⁴/φ).
    const GAMMA: u64 = 0x9e37_79b9_7f4a_7c15;

    /// The generator of `seed` after `draws` draws.
    pub(super) fn after(seed: u64, draws: u64) -> Self {
        SplitMix(seed.wrapping_add(draws.wrapping_mul(Self::GAMMA)))
    }

    pub(super) fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(Self::GAMMA);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Seed of the jitter's draws (`regions[k].jitter`), apart from the `random` perturbation's.
const JITTER_SEED: u64 = 0x6a69_7474_6572;

/// The `c`-th kept lattice point `p` of region `r` (index `ri`, lattice spacing `dx`)
/// displaced by its jitter: a uniform draw in ±jitter·Δx per axis, from the draws after c·dim
/// of the region's own seed (its index and `jitter_seed`), so a particle's place depends on
/// neither the rank count nor which particles a rank makes.
fn jittered(r: &Region, ri: usize, dx: &[f64], c: u64, mut p: [f64; 3]) -> [f64; 3] {
    if r.jitter == 0.0 {
        return p;
    }
    let dim = dx.len();
    let seed = JITTER_SEED
        .wrapping_add((ri as u64).wrapping_mul(0x1_0000_0001))
        .wrapping_add(r.jitter_seed.wrapping_mul(0x2545_f491_4f6c_dd1d));
    let mut g = SplitMix::after(seed, c * dim as u64);
    for a in 0..dim {
        // inside the region's box (a hex lattice's shifted row starts on its lower face)
        let q = p[a] + r.jitter * dx[a] * (2.0 * g.next_f64() - 1.0);
        p[a] = q.clamp(r.min[a], r.max[a] - 1e-9 * dx[a]);
    }
    p
}

/// The spacing of a region's lattice on each axis.
fn lattice_spacing(r: &Region, dim: usize) -> Vec<f64> {
    let n = r.counts(dim);
    (0..dim)
        .map(|a| (r.max[a] - r.min[a]) / n[a] as f64)
        .collect()
}

/// Every lattice point of a region (ball not applied), in lattice order (x fastest), to `f`.
fn lattice_points(r: &Region, dim: usize, mut f: impl FnMut([f64; 3])) {
    let n = r.counts(dim);
    let hex = r.lattice == Lattice::Hex && dim == 2;
    let dx = lattice_spacing(r, dim);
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
                f(p);
            }
        }
    }
}

/// Particles per region (its lattice, less the points its ball or column drops): one counting
/// pass where one selects, nothing stored.
pub(super) fn region_sizes(s: &Scene) -> Vec<u64> {
    let dim = s.dim();
    s.regions
        .iter()
        .map(|r| match (&r.ball, &r.column) {
            (None, None) => r.counts(dim).iter().product::<usize>() as u64,
            _ => {
                let mut c = 0u64;
                lattice_points(r, dim, |p| c += kept(s, r, &p) as u64);
                c
            }
        })
        .collect()
}

/// The particles of the scene's regions that `share` keeps: each region's lattice, with its
/// perturbation, into `seeds` (ids from 0 in the serial order; `kind_of` left alone). Returns
/// the number of region particles of the whole scene (the first buffer particle's id).
pub(super) fn region_particles(
    s: &Scene,
    loaded: &LoadedScene,
    lbox: &[f64],
    share: &Share,
    seeds: &mut Seeds,
) -> u64 {
    let dim = s.dim();
    let mut id = 0u64;
    for (ri, r) in s.regions.iter().enumerate() {
        let dx = lattice_spacing(r, dim);
        let vol: f64 = dx.iter().product(); // the volume per particle
        let fk = s.fluids.iter().position(|f| f.name == r.fluid).unwrap_or(0);
        let reos = &loaded.materials[fk];
        // the c-th kept point of the region (c from 0) draws dim numbers after c·dim draws
        let mut c = 0u64;
        lattice_points(r, dim, |p| {
            if !kept(s, r, &p) {
                return;
            }
            let (my_id, my_c) = (id, c);
            id += 1;
            c += 1;
            let p = jittered(r, ri, &dx, my_c, p);
            if !share.keeps(&p) {
                return;
            }
            let (v, rho_f, dp) = perturbed(s, r, reos, lbox, p, my_c);
            seeds.id.push(my_id);
            seeds.pos.push(p);
            seeds.vel.push(v);
            seeds.mass.push(r.rho * rho_f * vol);
            seeds.rho0.push(r.rho * rho_f);
            seeds.u0.push(reos.u_from_p(r.rho * rho_f, r.p + dp));
            seeds.fluid_of.push(fk as u64);
        });
    }
    id
}

/// A region's state at its lattice point `p` (the `c`-th kept point of the region) with its
/// perturbation: velocity, density factor ρ/ρ_region and pressure offset.
fn perturbed(
    s: &Scene,
    r: &Region,
    reos: &crate::eos::Material,
    lbox: &[f64],
    p: [f64; 3],
    c: u64,
) -> ([f64; 3], f64, f64) {
    let dim = s.dim();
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
            let (_, cs) = reos.p_cs(r.rho, reos.u_from_p(r.rho, r.p));
            let sn = (2.0 * std::f64::consts::PI * (p[0] - s.domain.min[0]) / lbox[0]).sin();
            rho_f = 1.0 + amplitude * sn;
            v[0] += cs * amplitude * sn;
            dp = cs * cs * r.rho * amplitude * sn;
        }
        Some(Perturbation::CapillaryDrop {
            amplitude,
            ref center,
            radius,
            mode,
        }) => {
            let w = crate::validation::capillary::drop_velocity(
                mode,
                amplitude,
                radius,
                p[0] - center[0],
                p[1] - center[1],
            );
            v[0] += w[0];
            v[1] += w[1];
        }
        Some(Perturbation::CapillaryWave { amplitude, y0 }) => {
            let ys = [s.domain.min[1], y0, s.domain.max[1]];
            let w = crate::validation::capillary::wave_velocity(
                amplitude,
                lbox[0],
                s.domain.min[0],
                ys,
                [p[0], p[1]],
            );
            v[0] += w[0];
            v[1] += w[1];
        }
        Some(Perturbation::RayleighPlateau {
            amplitude,
            ref center,
            radius,
        }) => {
            let w = crate::validation::rayleigh_plateau::rp_velocity(
                amplitude,
                radius,
                lbox[0],
                s.domain.min[0],
                [center[0], center[1]],
                p,
            );
            for a in 0..3 {
                v[a] += w[a];
            }
        }
        Some(Perturbation::Random { amplitude, seed }) => {
            let mut rng = SplitMix::after(seed, c * dim as u64);
            for vv in v.iter_mut().take(dim) {
                *vv += amplitude * (2.0 * rng.next_f64() - 1.0);
            }
        }
        None => {}
    }
    (v, rho_f, dp)
}

#[cfg(test)]
mod tests {
    use super::{region_particles, Seeds, Share, SplitMix};

    /// This share's particles of the scene, and the scene's particle count.
    fn make(l: &crate::config::LoadedScene, share: &Share) -> (Seeds, u64) {
        let s = &l.scene;
        let lbox: Vec<f64> = (0..s.dim())
            .map(|a| s.domain.max[a] - s.domain.min[a])
            .collect();
        let mut sd = Seeds::default();
        let nr = region_particles(s, l, &lbox, share, &mut sd);
        sd.kind_of = vec![0; sd.pos.len()];
        let nb = super::super::nozzle::buffers(s, l, share, nr, &mut sd);
        (sd, nr + nb)
    }

    /// Particle `i` of `sd` as bits: id, position, velocity, mass, density, energy, fluid, kind.
    fn row(sd: &Seeds, i: usize) -> Vec<u64> {
        let mut r = vec![sd.id[i]];
        r.extend(sd.pos[i].iter().chain(&sd.vel[i]).map(|v| v.to_bits()));
        r.extend([sd.mass[i], sd.rho0[i], sd.u0[i]].map(f64::to_bits));
        r.extend([sd.fluid_of[i], sd.kind_of[i]]);
        r
    }

    #[test]
    fn ranks_create_the_serial_particles_once_each_and_about_their_share() {
        // a nozzle's buffers, a ball on a shared lattice, a random perturbation, a jitter
        let jitter = [
            "regions.0.jitter = 0.4".to_string(),
            "regions.1.jitter = 0.2".into(),
        ];
        for (path, set) in [
            ("configs/diesel_quick.toml", &[][..]),
            ("configs/droplet_oscillation.toml", &[][..]),
            ("configs/droplet_oscillation.toml", &jitter[..]),
            ("tests/data/mpi/advect_2d.toml", &[][..]),
        ] {
            let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(path);
            let l = crate::config::load(&file, set).unwrap();
            let (all, total) = make(&l, &Share::all());
            assert_eq!(all.id, (0..total).collect::<Vec<_>>(), "{path}: serial ids");
            let serial: Vec<Vec<u64>> = (0..all.id.len()).map(|i| row(&all, i)).collect();
            // a bin of the count histogram holds at most one lattice column of every region
            // (or one buffer layer): each cut lies within one bin of its quantile
            let dim = l.scene.dim();
            let column: usize = l
                .scene
                .regions
                .iter()
                .map(|r| r.counts(dim)[1..].iter().product::<usize>())
                .sum();
            // and a y cut, one lattice row (all points of one y) of every region
            let yrow: usize = l
                .scene
                .regions
                .iter()
                .map(|r| {
                    let c = r.counts(dim);
                    c.iter().product::<usize>() / c.get(1).copied().unwrap_or(1).max(1)
                })
                .sum();
            let mut grids = vec![[2, 1, 1], [3, 1, 1], [4, 1, 1]];
            if dim >= 2 {
                grids.extend([[2, 2, 1], [1, 3, 1]]);
            }
            for grid in grids {
                let size: usize = grid.iter().product();
                let slack = 2 * column + if grid[1] > 1 { 2 * yrow } else { 0 };
                let mut rows = Vec::new();
                for me in 0..size {
                    let share = Share::initial(&l.scene, grid, me);
                    let (sd, t) = make(&l, &share);
                    assert_eq!(
                        t, total,
                        "{path}: particle count seen by rank {me} of {grid:?}"
                    );
                    assert!(sd.pos.iter().all(|p| share.keeps(p)));
                    let dev = (sd.id.len() as f64 - total as f64 / size as f64).abs();
                    assert!(
                        dev <= slack as f64,
                        "{path}: rank {me} of {grid:?} created {} of {total}",
                        sd.id.len()
                    );
                    rows.extend((0..sd.id.len()).map(|i| row(&sd, i)));
                }
                rows.sort_unstable();
                assert!(
                    rows == serial,
                    "{path}: {grid:?} ranks' particles differ from serial"
                );
            }
        }
    }

    #[test]
    fn a_jitter_moves_each_point_within_its_cell_and_leaves_the_rest() {
        let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("configs/droplet_oscillation.toml");
        let lattice = crate::config::load(&file, &[]).unwrap();
        let f = 0.3;
        let set = [format!("regions.1.jitter = {f}")];
        let jit = crate::config::load(&file, &set).unwrap();
        let ((a, na), (b, nb)) = (make(&lattice, &Share::all()), make(&jit, &Share::all()));
        assert_eq!((na, &a.id), (nb, &b.id), "the same particles");
        let r = &jit.scene.regions[1];
        let n = r.counts(2);
        let dx: Vec<f64> = (0..2)
            .map(|k| (r.max[k] - r.min[k]) / n[k] as f64)
            .collect();
        let n0 = jit.scene.regions[0].counts(2).iter().product::<usize>();
        let kept0 = a.fluid_of.iter().filter(|&&q| q == a.fluid_of[0]).count();
        assert!(
            kept0 < n0,
            "region 0 is a ball: its points are the first ones"
        );
        let (mut moved, mut sum, mut sq, mut cnt) = (0, [0.0; 2], [0.0; 2], 0.0);
        for i in 0..a.id.len() {
            assert_eq!(
                (a.mass[i], a.rho0[i], a.u0[i], a.fluid_of[i]),
                (b.mass[i], b.rho0[i], b.u0[i], b.fluid_of[i])
            );
            if i < kept0 {
                assert_eq!(a.pos[i], b.pos[i], "region 0 has no jitter");
                continue;
            }
            for k in 0..2 {
                let d = (b.pos[i][k] - a.pos[i][k]) / dx[k];
                assert!(d.abs() <= f, "particle {i} axis {k}: moved {d} Δx");
                sum[k] += d;
                sq[k] += d * d;
                moved += (d != 0.0) as usize;
            }
            cnt += 1.0;
        }
        assert_eq!(moved, 2 * (a.id.len() - kept0), "every coordinate moves");
        // a uniform draw in ±f: mean 0 (to 4 standard errors), variance f²/3 (to 5 %)
        for k in 0..2 {
            let (m, v) = (sum[k] / cnt, sq[k] / cnt);
            assert!(m.abs() < 4.0 * f / (3.0 * cnt).sqrt(), "axis {k}: mean {m}");
            assert!(
                (v / (f * f / 3.0) - 1.0).abs() < 0.05,
                "axis {k}: variance {v}"
            );
        }
        // another seed, another realisation
        let other = [set[0].clone(), "regions.1.jitter_seed = 7".into()];
        let (c, _) = make(&crate::config::load(&file, &other).unwrap(), &Share::all());
        let same = (kept0..a.id.len())
            .filter(|&i| c.pos[i] == b.pos[i])
            .count();
        assert_eq!(same, 0, "seed 7 moves every particle elsewhere than seed 0");
        // out of its cell, or negative: refused, naming the key and the range
        for bad in ["0.5", "-0.1"] {
            let e = crate::config::load(&file, &[format!("regions.1.jitter = {bad}")])
                .unwrap_err()
                .to_string();
            assert!(
                e.contains("regions[1].jitter") && e.contains("0 ≤ jitter < 0.5"),
                "{bad}: {e}"
            );
        }
    }

    #[test]
    fn a_draw_reached_directly_is_the_sequential_draw() {
        let mut seq = SplitMix(11);
        for n in 0..1000u64 {
            let direct = SplitMix::after(11, n).next_f64();
            assert_eq!(direct.to_bits(), seq.next_f64().to_bits(), "draw {n}");
        }
    }
}
