//! The step: [`Simulation::advance`] drives one Runge–Kutta step (the stages, the combination
//! and the embedded error control from [`crate::integrate`], the step limits from
//! [`crate::integrate::limits`]), checks the result, and applies walls, periodic wrapping and
//! nozzle releases to the accepted state; each accepted step's boundary force and power, and
//! each wall reflection, go to the budget (`super::budget`).

use super::{Kind, Simulation};
use crate::config::BoundaryKind;
use crate::error::{Error, Result};
use crate::integrate::limits::{
    Capillary, Culprit, LimitInput, Limiter, StepLimit, Support, Viscous,
};
use crate::integrate::{self, Stages, System};
use crate::particles::Field;
use crate::physics::Pipeline;
use crate::sweep::RhsOutput;

/// A simulation seen as the integrator's [`System`]: its state is the store's integrated
/// columns (in `layout` order), its right-hand side [`Simulation::rhs`].
struct Stepper<'a>(&'a mut Simulation);

impl System for Stepper<'_> {
    fn dim(&self) -> usize {
        self.0.dim()
    }
    fn y0(&self) -> Vec<&[f64]> {
        self.0.columns()
    }
    fn eval(&mut self, y: &mut [Vec<f64>], out: &mut RhsOutput) {
        // periodic stage positions wrapped in place for the evaluation (the sweep needs them in
        // [lo, hi)) and put back bit for bit after it: no copy of the position columns
        let dim = self.0.dim();
        let bounds = &self.0.eval.bounds;
        let mut undo: Vec<(usize, usize, f64)> = Vec::new();
        for (d, col) in y.iter_mut().enumerate().take(dim) {
            if bounds.kind[d] != BoundaryKind::Periodic {
                continue;
            }
            for (i, x) in col.iter_mut().enumerate() {
                let mut w = [*x];
                bounds.wrap_axis(d, &mut w);
                if w[0].to_bits() != x.to_bits() {
                    undo.push((d, i, *x));
                    *x = w[0];
                }
            }
        }
        self.0.rhs(Some(y), out);
        for (d, i, x) in undo {
            y[d][i] = x;
        }
        // the stage's force and power on the released particles, for the budget
        let v: Vec<&[f64]> = (0..dim).map(|d| y[dim + d].as_slice()).collect();
        let f = super::budget::stage_flux(self.0, &v, out);
        self.0.stage_flux.push(f);
    }
    fn stage_bytes(&mut self, bytes: usize) {
        self.0.mem.held = bytes;
    }
}

impl Simulation {
    /// The store's integrated columns, in `layout` order (no copy).
    fn columns(&self) -> Vec<&[f64]> {
        self.layout.iter().map(|&f| self.store.get(f)).collect()
    }

    /// Stable step from a right-hand side: min over all ranks' particles of the CFL, force and
    /// viscous limits; also the particle (store index) that set it and the quantity that did.
    fn stable_dt(&self, out: &RhsOutput) -> StepLimit {
        let tcfg = &self.scene.time;
        let av = self
            .eval
            .phys
            .av
            .map(|a| (a.alpha, a.beta))
            .unwrap_or((0.0, 0.0));
        let support = match self.eval.phys.h_const {
            Some(h) => Support::Const(h),
            None => Support::PerParticle(self.store.get(Field::H)),
        };
        let viscous = self.eval.phys.viscosity.as_deref().map(|visc| Viscous {
            rho: self.store.get(Field::Rho),
            fluid: if self.store.has(Field::Fluid) {
                Some(self.store.col(Field::Fluid).u64())
            } else {
                None
            },
            viscosity: visc,
        });
        let local = Pipeline::new(&self.eval.phys).step_limits(&LimitInput {
            cs: &out.cs,
            mu_max: &out.mu_max,
            a: &out.a[..self.dim()],
            support,
            av,
            cfl: tcfg.cfl,
            force_factor: tcfg.force_factor,
            viscous,
            capillary: self.eval.phys.sigma.as_ref().map(|_| Capillary {
                rho: self.store.get(Field::Rho),
                fluid: if self.store.has(Field::Fluid) {
                    self.store.col(Field::Fluid).u64()
                } else {
                    &[]
                },
            }),
        });
        // over all ranks; the particle that set a limit is named only where it lives
        // (usize::MAX elsewhere)
        let mut m = local.dt;
        self.reduce_min(&mut m);
        StepLimit::choose(&local, m)
    }

    /// Scaled error of the embedded solution ([`integrate::error_norm`]) over all ranks,
    /// divided by the tolerance; also the particle with the largest error (`usize::MAX` on
    /// the ranks that do not hold it) and which part it was.
    fn error_norm(
        &self,
        ys: &[Vec<f64>],
        dt: f64,
        coef: &[f64],
        ks: &[RhsOutput],
        saved: &[Vec<Vec<f64>>],
        alias: Option<usize>,
    ) -> (f64, Culprit) {
        let est = integrate::error_norm(
            &self.columns(),
            ys,
            self.dim(),
            dt,
            coef,
            ks,
            saved,
            alias,
            |i| self.h_of(i),
        );
        let worst = est.worst;
        let mut who = est.culprit;
        let mut w = [worst];
        self.reduce_max(&mut w);
        if w[0] != worst {
            who.particle = usize::MAX; // the worst particle lives on another rank
        }
        (w[0] / self.scene.time.tolerance, who)
    }

    /// Advance one step, never past `t_stop`. On error the state is left at the last good step.
    pub fn advance(&mut self, t_stop: f64) -> Result<f64> {
        self.redistribute();
        self.sort();
        let mut ks: Vec<RhsOutput> = vec![RhsOutput::default()];
        self.eval.want_cs = true;
        self.rhs(None, &mut ks[0]);
        self.eval.want_cs = false;
        let v0: Vec<&[f64]> = (0..self.dim())
            .map(|d| self.store.get(Field::vel(d)))
            .collect();
        let f0 = super::budget::stage_flux(self, &v0, &ks[0]);
        self.stage_flux.clear();
        self.stage_flux.push(f0);
        let limit = self.stable_dt(&ks[0]);
        let mut culprit = limit.culprit;
        let mut dt = limit.dt;
        self.last_limiter = limit.limiter;
        if let Some(c) = self.dt_ctrl {
            if c < dt {
                dt = c;
                self.last_limiter = Limiter::ErrorController;
            }
        }
        if let Some(m) = self.scene.time.dt_max {
            dt = dt.min(m);
        }
        let mut t_stop = t_stop;
        if let Some(r) = self.relaxing() {
            // the damping's own stability (γ dt ≤ 2 for Heun and SSP-RK3), with a margin; and
            // a relaxation's end is a stop: the damped steps end there
            dt = dt.min(1.0 / r.rate);
            t_stop = t_stop.min(r.until);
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
        let tab = self.tableau.clone();
        let stages = tab.stages();
        let dim = self.dim();
        let mut ys: Vec<Vec<f64>> = vec![Vec::new(); self.layout.len()];
        let mut saved: Vec<Vec<Vec<f64>>> = vec![Vec::new(); stages];
        loop {
            if (dt.is_nan() || dt < self.scene.time.dt_min) && remaining > self.scene.time.dt_min {
                if culprit.particle >= self.store.len() {
                    return Err(Error::StepCollapseElsewhere {
                        step: self.step + 1,
                        time: self.t,
                        dt,
                        dt_min: self.scene.time.dt_min,
                        limiter: self.last_limiter.name(),
                    });
                }
                return Err(Error::StepCollapse {
                    dt,
                    dt_min: self.scene.time.dt_min,
                    time: self.t,
                    step: self.step + 1,
                    limiter: self.last_limiter.name(),
                    field: culprit.quantity.name(),
                    id: self.store.ids()[culprit.particle],
                    position: self.position_of(culprit.particle),
                    neighbours: self.neighbour_ids(culprit.particle),
                });
            }
            self.stage_flux.truncate(1); // a rejected attempt's stages do not count
            let alias =
                match integrate::stages(&tab, &mut Stepper(self), dt, &mut ks, &mut ys, &mut saved)
                {
                    Stages::Solved => break,
                    Stages::Combine { alias } => alias,
                };
            if let Some(diff) = tab.error_weights() {
                let (err, worst) = self.error_norm(&ys, dt, &diff, &ks, &saved, alias);
                let proposal = tab.propose(dt, err);
                if err > 1.0 {
                    culprit = worst;
                    self.rejected += 1;
                    dt = proposal;
                    self.last_limiter = Limiter::ErrorController;
                    continue;
                }
                self.dt_ctrl = Some(proposal);
            }
            integrate::combine(
                &mut ys,
                &self.columns(),
                dim,
                dt,
                &tab.b,
                &ks,
                &saved,
                alias,
            );
            break;
        }
        let held = integrate::stage_bytes(&ys, &ks, &saved);
        self.mem.stages = self.mem.stages.max(held);
        self.mem.held = 0;
        self.check_finite(&ys)?;
        // the accepted step's stages, with its weights b (Shu–Osher Heun: ½, ½)
        self.book_step(dt, &tab.b);
        for (c, &f) in self.layout.iter().enumerate() {
            self.store.get_mut(f).copy_from_slice(&ys[c]);
        }
        drop(ys);
        for d in 0..dim {
            // in place: wrap_axis maps each coordinate on its own
            self.eval
                .bounds
                .wrap_axis(d, self.store.get_mut(Field::pos(d)));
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

    fn check_finite(&self, y: &[Vec<f64>]) -> Result<()> {
        // non-finite anywhere, or an evolved density or volume that is not positive
        let bad = self.layout.iter().enumerate().any(|(c, f)| {
            let positive = matches!(f, Field::Rho | Field::Vol);
            y[c].iter()
                .any(|&v| !v.is_finite() || (positive && v <= 0.0))
        });
        if self.any_rank(bad) && !bad {
            return Err(Error::NonFiniteElsewhere {
                step: self.step + 1,
                time: self.t,
            });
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

    /// A free particle that a step carried through a wall is reflected back: position mirrored,
    /// normal velocity reversed (relative to the wall). The mirror particles push back only
    /// within the support; this keeps a particle from leaving in a violent step. Nozzle buffer
    /// particles are left alone; a free particle carried back into a nozzle's opening rebounds
    /// off the buffer, a piston at the nozzle's speed v_n (v′ = 2 v_n − v): nothing flows up
    /// the injector against its liquid.
    fn reflect_at_walls(&mut self) {
        let dim = self.dim();
        let b = self.eval.bounds.clone();
        let n = self.store.len();
        let kind: Vec<u64> = if self.store.has(Field::Kind) {
            self.store.col(Field::Kind).u64().to_vec()
        } else {
            vec![Kind::Free.code(); n]
        };
        for a in 0..dim {
            if !matches!(b.kind[a], BoundaryKind::Wall | BoundaryKind::NoSlipWall) {
                continue;
            }
            for i in 0..n {
                if kind[i] != Kind::Free.code() {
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
                let mut vw = b.wall_velocity[a][side][a];
                if a == 0 && side == 0 && !b.openings.is_empty() {
                    let y = self.store.get(Field::Y)[i];
                    let z = if dim == 3 {
                        self.store.get(Field::Z)[i]
                    } else {
                        0.0
                    };
                    if b.in_opening(y, z) {
                        // carried back into a nozzle: the buffer is a piston moving at the
                        // profile's speed there; the particle rebounds off it as off a moving wall
                        let nz = &self.scene.nozzles[super::nozzle::nozzle_at(&self.scene, y, z)];
                        let dz = if dim == 3 { z - nz.center[1] } else { 0.0 };
                        vw = nz.speed((y - nz.center[0]).hypot(dz));
                    }
                }
                self.store.get_mut(Field::pos(a))[i] = 2.0 * wall - x;
                let v = &mut self.store.get_mut(Field::vel(a))[i];
                let old = *v;
                *v = 2.0 * vw - old;
                // the flip's impulse and kinetic energy, booked as boundary work
                let m = self.store.get(Field::M)[i];
                let vnew = 2.0 * vw - old;
                let (dp, de) = (m * (vnew - old), 0.5 * m * (vnew * vnew - old * old));
                for part in [&mut self.budget.boundary, &mut self.budget.reflected] {
                    part[1 + a] += dp;
                    part[4] += de;
                }
            }
        }
    }
}
