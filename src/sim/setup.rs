//! Setting a simulation up from a scene: the regions' lattices and perturbations, the nozzle
//! buffers (`super::nozzle`), the physics and the evaluator, the particle columns, and the
//! mass calibration of summed densities.

use super::nozzle::{self, Kind};
use super::seeds::{self, Seeds, Share};
use super::{Simulation, Totals};
use crate::boundary::Boundaries;
use crate::config::{BoundaryKind, DensityMethod, LoadedScene, Perturbation, Smoothing};
use crate::domain::{Comm, Decomp};
use crate::error::Result;
use crate::integrate::limits::Limiter;
use crate::integrate::Tableau;
use crate::kernel::Kernel;
use crate::neighbours::Geometry;
use crate::particles::{Field, ParticleStore};
use crate::physics::Physics;
use crate::sweep::{Evaluator, LaneKind};
use std::sync::Arc;

/// The density of the region each particle was made in (ids number particles region by region).
fn target_rho_of(sim: &Simulation) -> Vec<f64> {
    let mut bounds = Vec::new();
    let mut start = 0u64;
    for (r, count) in sim
        .scene
        .regions
        .iter()
        .zip(super::seeds::region_sizes(&sim.scene))
    {
        // an acoustic wave's density, ρ0 (1 + A sin kx), is the target of its particles
        let wave = match r.perturbation {
            Some(Perturbation::AcousticWave { amplitude }) => amplitude,
            _ => 0.0,
        };
        bounds.push((start, start + count, r.rho, wave));
        start += count;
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

impl Simulation {
    /// Set up particles and physics from a validated scene (one process: every particle).
    pub fn new(loaded: &LoadedScene) -> Result<Self> {
        Self::set_up(loaded, None, true)
    }

    /// Set up on the ranks of `comm` (collective): each rank creates only the particles of its
    /// slab, with the ids and values of the serial set-up, the cuts first at the quantiles of
    /// the particle count along x ([`Share::initial`]: no rank holds the whole state) and then,
    /// after the set-up's right-hand sides, at those of the measured work. Summed densities,
    /// the mass calibration and the initial totals are computed decomposed (halo exchange,
    /// reductions). One rank sets up as [`Simulation::new`].
    pub fn new_decomposed(
        loaded: &LoadedScene,
        comm: Arc<dyn Comm>,
        balance_interval: u64,
    ) -> Result<Self> {
        if comm.size() == 1 {
            let mut sim = Self::new(loaded)?;
            sim.attach(comm, balance_interval)?;
            return Ok(sim);
        }
        let s = &loaded.scene;
        let grid = crate::domain::resolve_grid(s.run.rank_grid.as_deref(), comm.size(), s.dim())
            .map_err(|why| crate::Error::config(&loaded.file, "run.rank_grid", why))?;
        Self::set_up(
            loaded,
            Some(Decomp::new(comm, balance_interval, grid)),
            true,
        )
    }

    /// The physics of a scene with no particles: a resume fills the store from a checkpoint
    /// (each rank its own part), so no rank sets up the whole initial state.
    pub fn without_particles(loaded: &LoadedScene) -> Result<Self> {
        Self::set_up(loaded, None, false)
    }

    fn set_up(loaded: &LoadedScene, par: Option<Decomp>, particles: bool) -> Result<Self> {
        let s = loaded.scene.clone();
        let file = loaded.file.clone();
        let dim = s.dim();
        let eos = loaded.materials[0].clone();
        let nf = s.fluids.len();
        // particles: this rank's share of the regions' lattices, then of the nozzle inflow
        // buffers (layers behind the lower-x wall moving at the prescribed velocity, deep
        // enough (2H) that the first layer has a full neighbourhood)
        let share = match &par {
            Some(dc) => Share::initial(&s, dc.cuts.grid, dc.comm.rank()),
            None => Share::all(),
        };
        let lbox: Vec<f64> = (0..dim)
            .map(|a| s.domain.max[a] - s.domain.min[a])
            .collect();
        let mut seeds = Seeds::default();
        // without particles (a resume) the checkpoint sets the ids and slots
        let (in_regions, slots) = if particles {
            let in_regions = seeds::region_particles(&s, loaded, &lbox, &share, &mut seeds);
            seeds.kind_of = vec![Kind::Free.code(); seeds.pos.len()];
            let slots = nozzle::buffers(&s, loaded, &share, in_regions, &mut seeds);
            (in_regions, slots)
        } else {
            (0, 0)
        };
        let Seeds {
            id,
            pos,
            vel,
            mass,
            rho0,
            u0,
            fluid_of,
            kind_of,
        } = seeds;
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
            hydro: s.hydro.clone(),
            sigma: crate::physics::surface_tension::SigmaTable::new(
                s.hydro.surface_tension.as_deref(),
                &s.fluids.iter().map(|f| f.name.as_str()).collect::<Vec<_>>(),
                s.hydro.capillary_pair,
            ),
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
            store.col_mut(Field::Id).u64_mut()[i] = id[i];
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
        drop((id, pos, vel, mass, rho0, u0, fluid_of, kind_of));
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
            rim: Default::default(),
        };
        if dim == 3
            && matches!(
                s.domain.boundary[0],
                BoundaryKind::Wall | BoundaryKind::NoSlipWall
            )
        {
            let reach = 2.0 * s.max_support();
            for nz in &s.nozzles {
                let sites = nozzle::rim_sites(&s, nz, reach);
                if sites.is_empty() {
                    continue;
                }
                for st in sites {
                    bounds
                        .rim
                        .of_column
                        .entry((st.column[0].to_bits(), st.column[1].to_bits()))
                        .or_default()
                        .push([st.site[0], st.site[1], st.gap]);
                }
                bounds
                    .rim
                    .openings
                    .push(([nz.center[0], nz.center[1]], nz.radius));
            }
        }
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
        eval.arithmetic = match s.run.pair_arithmetic {
            crate::config::PairArithmeticChoice::F64 => crate::sweep::PairArithmetic::F64,
            crate::config::PairArithmeticChoice::F32 => crate::sweep::PairArithmetic::F32,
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
            last_limiter: Limiter::Cfl,
            injected_mass: 0.0,
            next_id: in_regions + slots,
            par: None,
            sorted: false,
            nozzle_slots: slots,
            budget: Default::default(),
            budget_known: true,
            stage_flux: Vec::new(),
            mem: Default::default(),
            created: n,
        };
        let decomposed = par.is_some();
        if let Some(mut dc) = par {
            dc.cuts = share.cuts;
            sim.par = Some(dc);
        }
        if !particles {
            return Ok(sim);
        }
        sim.sort();
        sim.refresh_derived();
        if sim.scene.hydro.calibrate_masses && sim.scene.hydro.density.needs_summation() {
            sim.calibrate_masses(&target_rho_of(&sim));
        }
        if decomposed {
            // the last right-hand side measured each particle's work: cut on it
            sim.balance();
            sim.migrate();
        }
        sim.initial = sim.totals();
        Ok(sim)
    }

    /// Scale masses so the summed density matches `target` (per particle, store order):
    /// m ← m ρ_target/ρ_summed, three passes (exact in one for a uniform region, a fixed-point
    /// iteration near interfaces). Nozzle buffer particles take m = ρ_nozzle / Σ_lattice W
    /// (`Kernel::lattice_sum`): the summed density of a full neighbourhood on their lattice,
    /// the same for every slot, because the buffer's back and rim lack neighbours and each
    /// released particle's replacement carries its mass to the back of its streamline.
    pub fn calibrate_masses(&mut self, target: &[f64]) {
        let frozen: Vec<bool> = if self.store.has(Field::Kind) {
            self.store
                .col(Field::Kind)
                .u64()
                .iter()
                .map(|&k| k != Kind::Free.code())
                .collect()
        } else {
            vec![false; target.len()]
        };
        if frozen.iter().any(|&f| f) {
            self.calibrate_buffers();
        }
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

    /// Buffer masses m = ρ_nozzle / Σ_lattice W(H) (see [`Self::calibrate_masses`]); with a
    /// variable support H = η (m/ρ)^{1/d} depends on m, so the pair is iterated to a fixed
    /// point (the sum changes by O(ΔH/H · lattice error) per step: a few iterations).
    fn calibrate_buffers(&mut self) {
        let phys = &self.eval.phys;
        // one mass per nozzle: its buffer is one lattice of one state, every slot alike
        let masses: Vec<f64> = self
            .scene
            .nozzles
            .iter()
            .map(|nz| {
                let lat = super::nozzle::lattice(&self.scene, nz);
                let mut m = nz.rho * lat.d[0] * lat.d[1] * lat.d[2];
                for _ in 0..8 {
                    let h = phys.h_const.unwrap_or_else(|| phys.h_of(m, nz.rho));
                    m = nz.rho / phys.kernel.lattice_sum(h, lat.d);
                }
                m
            })
            .collect();
        let dim = self.dim();
        for i in 0..self.store.len() {
            if self.store.col(Field::Kind).u64()[i] == Kind::Free.code() {
                continue;
            }
            let y = self.store.get(Field::Y)[i];
            let z = if dim == 3 {
                self.store.get(Field::Z)[i]
            } else {
                0.0
            };
            let k = super::nozzle::nozzle_at(&self.scene, y, z);
            let (m, rho) = (masses[k], self.scene.nozzles[k].rho);
            self.store.get_mut(Field::M)[i] = m;
            if self.store.has(Field::H) {
                let h = self.eval.phys.h_of(m, rho);
                self.store.get_mut(Field::H)[i] = h;
            }
            if self.store.has(Field::Vol) {
                self.store.get_mut(Field::Vol)[i] = m / rho;
            }
        }
    }
}
