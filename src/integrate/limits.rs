//! The stable step of an explicit SPH step: the CFL limit dt ≤ cfl · H_i / v_sig,i with
//! v_sig,i = c_i + 0.6 (α c_i + 2 β max_j |μ_ij|) (Monaghan 1992 §10.3, written on the support
//! radius H), the force limit dt ≤ f · sqrt(H_i/|a_i|) and the viscous limit
//! dt ≤ 0.125 h² ρ_i/μ with h = H_i/2 (Morris, Fox & Zhu 1997), each the minimum over
//! particles; and which of them (or the error controller) set a step.
//!
//! The computation is split around the reduction over ranks: [`local_limits`] takes the minima
//! over this rank's particles, [`StepLimit::choose`] picks the limit from the minima over all
//! ranks and names the particle only on the rank that holds it.

use std::fmt;

/// Which limit set a step.
///
/// The numbers of [`Limiter::code`] are stored in checkpoint headers (`last_limiter`): they
/// never change.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Limiter {
    /// The CFL limit on the signal speed.
    #[default]
    Cfl,
    /// The force (acceleration) limit.
    Force,
    /// The viscous diffusion limit.
    Viscosity,
    /// The embedded error controller's proposal (or a rejected step).
    ErrorController,
    /// The capillary limit of surface tension.
    Capillary,
}

impl Limiter {
    /// Every limiter, in code order.
    pub const ALL: [Limiter; 5] = [
        Limiter::Cfl,
        Limiter::Force,
        Limiter::Viscosity,
        Limiter::ErrorController,
        Limiter::Capillary,
    ];

    /// The name in messages and progress lines: `cfl`, `force`, `viscosity`,
    /// `error controller`, `capillary`.
    pub fn name(self) -> &'static str {
        match self {
            Limiter::Cfl => "cfl",
            Limiter::Force => "force",
            Limiter::Viscosity => "viscosity",
            Limiter::ErrorController => "error controller",
            Limiter::Capillary => "capillary",
        }
    }

    /// The stable number stored in a checkpoint header (0 cfl, 1 force, 2 viscosity, 3 error
    /// controller, 4 capillary).
    pub fn code(self) -> u32 {
        match self {
            Limiter::Cfl => 0,
            Limiter::Force => 1,
            Limiter::Viscosity => 2,
            Limiter::ErrorController => 3,
            Limiter::Capillary => 4,
        }
    }

    /// The limiter of a stored [`Limiter::code`] (`None` for an unknown number).
    pub fn from_code(code: u32) -> Option<Limiter> {
        Limiter::ALL.into_iter().find(|l| l.code() == code)
    }
}

impl fmt::Display for Limiter {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The quantity of the particle that set a step (or the largest error of a rejected one).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Quantity {
    /// Its signal speed (CFL limit).
    SignalSpeed,
    /// Its acceleration (force limit).
    Acceleration,
    /// Its density over its fluid's viscosity (viscous limit).
    DensityViscosity,
    /// Its support and the pair's density over σ (capillary limit).
    DensityTension,
    /// Its position error (embedded error estimate).
    Position,
    /// Its velocity error.
    Velocity,
    /// Its specific-energy error.
    Energy,
}

impl Quantity {
    /// The name in messages: `signal speed`, `acceleration`, `density/viscosity`,
    /// `position`, `velocity`, `u`.
    pub fn name(self) -> &'static str {
        match self {
            Quantity::SignalSpeed => "signal speed",
            Quantity::Acceleration => "acceleration",
            Quantity::DensityViscosity => "density/viscosity",
            Quantity::DensityTension => "density h³/surface tension",
            Quantity::Position => "position",
            Quantity::Velocity => "velocity",
            Quantity::Energy => "u",
        }
    }
}

impl fmt::Display for Quantity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The particle that set a step (store index; `usize::MAX` when it lives on another rank)
/// and its quantity that did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Culprit {
    /// Store index, or `usize::MAX` on the ranks that do not hold it.
    pub particle: usize,
    /// What of it set the step.
    pub quantity: Quantity,
}

/// The support radius of every particle: one constant, or one per particle.
#[derive(Clone, Copy, Debug)]
pub enum Support<'a> {
    /// Constant smoothing: every particle's H.
    Const(f64),
    /// Variable smoothing: H per particle (store order).
    PerParticle(&'a [f64]),
}

impl Support<'_> {
    /// H of particle `i`.
    #[inline]
    pub fn of(&self, i: usize) -> f64 {
        match *self {
            Support::Const(h) => h,
            Support::PerParticle(h) => h[i],
        }
    }
}

/// What the step limits are computed from, per particle in store order.
pub struct LimitInput<'a> {
    /// Sound speed (its length is the particle count).
    pub cs: &'a [f64],
    /// Largest artificial-viscosity μ (empty without artificial viscosity: μ = 0).
    pub mu_max: &'a [f64],
    /// Acceleration per axis (one slice per axis of the scene).
    pub a: &'a [Vec<f64>],
    /// Support radius H.
    pub support: Support<'a>,
    /// Artificial-viscosity (α, β); (0, 0) without.
    pub av: (f64, f64),
    /// CFL number.
    pub cfl: f64,
    /// Force-limit factor.
    pub force_factor: f64,
    /// The viscous limit's data: the density of every particle, the fluid of every particle
    /// (`None`: all of fluid 0) and the (shear, bulk) viscosity per fluid. `None` for an
    /// inviscid scene.
    pub viscous: Option<Viscous<'a>>,
    /// The capillary limit's data (`None` without surface tension).
    pub capillary: Option<Capillary<'a>>,
}

/// The data of the capillary step limit.
pub struct Capillary<'a> {
    /// Density per particle.
    pub rho: &'a [f64],
    /// Fluid per particle (empty: one fluid).
    pub fluid: &'a [u64],
}

/// The data of the viscous step limit.
pub struct Viscous<'a> {
    /// Density per particle.
    pub rho: &'a [f64],
    /// Fluid per particle (`None`: one fluid).
    pub fluid: Option<&'a [u64]>,
    /// (shear, bulk) viscosity per fluid.
    pub viscosity: &'a [(f64, f64)],
}

/// The four limits over one rank's particles, and the particle that set each.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocalLimits {
    /// CFL, force, viscous and capillary limit \[s\] (∞ where none applies).
    pub dt: [f64; 4],
    /// Store index of the particle that set each (0 where none did).
    pub particle: [usize; 4],
}

impl Default for LocalLimits {
    /// No limit yet: every step ∞.
    fn default() -> Self {
        LocalLimits {
            dt: [f64::INFINITY; 4],
            particle: [0; 4],
        }
    }
}

impl LocalLimits {
    /// Slot of a pass's limiter (the error controller is no pass's).
    fn slot(l: Limiter) -> usize {
        match l {
            Limiter::Cfl => 0,
            Limiter::Force => 1,
            Limiter::Viscosity => 2,
            Limiter::Capillary => 3,
            Limiter::ErrorController => unreachable!("the error controller limits no pass"),
        }
    }
    /// Records `limiter`'s step over this rank and the particle that set it.
    pub fn set(&mut self, limiter: Limiter, dt: f64, particle: usize) {
        let k = Self::slot(limiter);
        self.dt[k] = dt;
        self.particle[k] = particle;
    }
}

/// The smallest CFL, force and viscous step over the particles of `inp` (the force pass's and
/// the viscous pass's limits together; a run takes them from its passes, see
/// [`crate::physics::Pass::step_limits`]).
pub fn local_limits(inp: &LimitInput) -> LocalLimits {
    let mut out = LocalLimits::default();
    cfl_and_force(inp, &mut out);
    if inp.viscous.is_some() {
        viscous(inp, &mut out);
    }
    out
}

/// The CFL limit cfl·H_i/v_sig,i with v_sig,i = c_i + 0.6 (α c_i + 2 β μ_i) and the force limit
/// f·sqrt(H_i/|a_i|), minimum over particles (the force pass's limits).
pub fn cfl_and_force(inp: &LimitInput, out: &mut LocalLimits) {
    let (alpha, beta) = inp.av;
    let (mut dt_c, mut dt_f) = (f64::INFINITY, f64::INFINITY);
    let (mut i_c, mut i_f) = (0, 0);
    for i in 0..inp.cs.len() {
        let h = inp.support.of(i);
        let mu = inp.mu_max.get(i).copied().unwrap_or(0.0);
        let vsig = inp.cs[i] + 0.6 * (alpha * inp.cs[i] + 2.0 * beta * mu);
        if vsig > 0.0 && inp.cfl * h / vsig < dt_c {
            dt_c = inp.cfl * h / vsig;
            i_c = i;
        }
        let mut a2 = 0.0;
        for d in 0..inp.a.len() {
            a2 += inp.a[d][i] * inp.a[d][i];
        }
        if a2 > 0.0 && inp.force_factor * (h / a2.sqrt()).sqrt() < dt_f {
            dt_f = inp.force_factor * (h / a2.sqrt()).sqrt();
            i_f = i;
        }
    }
    out.set(Limiter::Cfl, dt_c, i_c);
    out.set(Limiter::Force, dt_f, i_f);
}

/// The viscous limit 0.125 h² ρ_i / max(η, ζ) with h = H_i/2 (Morris, Fox & Zhu 1997), minimum
/// over particles (the velocity-gradient pass's limit); none for an inviscid `inp`.
pub fn viscous(inp: &LimitInput, out: &mut LocalLimits) {
    let Some(v) = &inp.viscous else {
        return;
    };
    let (mut dt_v, mut i_v) = (f64::INFINITY, 0);
    let (rho, fluid, visc) = (v.rho, v.fluid, v.viscosity);
    for i in 0..inp.cs.len() {
        let (eta, zeta) = visc[fluid.map(|f| f[i] as usize).unwrap_or(0)];
        let mu = eta.max(zeta);
        let h = 0.5 * inp.support.of(i);
        if mu > 0.0 && 0.125 * h * h * rho[i] / mu < dt_v {
            dt_v = 0.125 * h * h * rho[i] / mu;
            i_v = i;
        }
    }
    out.set(Limiter::Viscosity, dt_v, i_v);
}

/// The limit that sets a step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepLimit {
    /// The stable step \[s\].
    pub dt: f64,
    /// Which limit it is.
    pub limiter: Limiter,
    /// The particle that set it.
    pub culprit: Culprit,
}

impl StepLimit {
    /// The limit from this rank's minima `local` and the minima over all ranks `global` (the
    /// same on one rank): the capillary one if it is strictly the smallest, else the viscous one if it is strictly the smallest of the rest, else the CFL one if
    /// it is at most the force one, else the force one. The particle is named only on a rank
    /// whose own minimum is the global one (`usize::MAX` elsewhere).
    pub fn choose(local: &LocalLimits, global: [f64; 4]) -> StepLimit {
        let m = global;
        let [dt_c, dt_f, dt_v, dt_s] = m;
        let here = |k: usize| {
            if local.dt[k] == m[k] {
                local.particle[k]
            } else {
                usize::MAX
            }
        };
        let (dt, limiter, k, quantity) = if dt_s < dt_c.min(dt_f).min(dt_v) {
            (dt_s, Limiter::Capillary, 3, Quantity::DensityTension)
        } else if dt_v < dt_c.min(dt_f) {
            (dt_v, Limiter::Viscosity, 2, Quantity::DensityViscosity)
        } else if dt_c <= dt_f {
            (dt_c, Limiter::Cfl, 0, Quantity::SignalSpeed)
        } else {
            (dt_f, Limiter::Force, 1, Quantity::Acceleration)
        };
        StepLimit {
            dt,
            limiter,
            culprit: Culprit {
                particle: here(k),
                quantity,
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limiter_codes_and_names_are_stable() {
        // the checkpoint header stores these numbers: format version 1's order
        let want = [
            (0, "cfl"),
            (1, "force"),
            (2, "viscosity"),
            (3, "error controller"),
            (4, "capillary"),
        ];
        for (l, (code, name)) in Limiter::ALL.into_iter().zip(want) {
            assert_eq!(l.code(), code);
            assert_eq!(l.name(), name);
            assert_eq!(l.to_string(), name);
            assert_eq!(Limiter::from_code(code), Some(l));
        }
        assert_eq!(Limiter::from_code(5), None);
    }

    fn input<'a>(cs: &'a [f64], a: &'a [Vec<f64>], h: f64) -> LimitInput<'a> {
        LimitInput {
            cs,
            mu_max: &[],
            a,
            support: Support::Const(h),
            av: (0.0, 0.0),
            cfl: 0.5,
            force_factor: 0.25,
            viscous: None,
            capillary: None,
        }
    }

    #[test]
    fn cfl_force_and_viscous_limits_and_their_particles() {
        let cs = [2.0, 4.0, 1.0];
        let a = vec![vec![0.0, 16.0, 1.0]];
        let loc = local_limits(&input(&cs, &a, 1.0));
        // cfl: 0.5 · 1 / c, smallest at c = 4; force: 0.25 √(1/|a|), smallest at |a| = 16
        assert_eq!(loc.dt, [0.125, 0.0625, f64::INFINITY, f64::INFINITY]);
        assert_eq!(loc.particle, [1, 1, 0, 0]);
        let lim = StepLimit::choose(&loc, loc.dt);
        assert_eq!((lim.dt, lim.limiter), (0.0625, Limiter::Force));
        assert_eq!(lim.culprit.quantity, Quantity::Acceleration);
        // another rank's smaller force limit: named there, not here
        let lim = StepLimit::choose(&loc, [0.125, 0.01, f64::INFINITY, f64::INFINITY]);
        assert_eq!(lim.culprit.particle, usize::MAX);
        // a tie between cfl and force goes to cfl; viscosity only when strictly smaller
        let lim = StepLimit::choose(&loc, [0.0625, 0.0625, 0.0625, 0.0625]);
        assert_eq!(lim.limiter, Limiter::Cfl);
        let visc = [(1.0, 0.5), (2.0, 8.0)];
        let rho = [1.0, 1.0, 4.0];
        let fluid = [0, 1, 1];
        let mut inp = input(&cs, &a, 1.0);
        inp.viscous = Some(Viscous {
            rho: &rho,
            fluid: Some(&fluid),
            viscosity: &visc,
        });
        let loc = local_limits(&inp);
        // 0.125 (H/2)² ρ / max(η, ζ): 1/32 for particle 0, 1/256 for 1, 1/64 for 2
        assert_eq!(loc.dt[2], 0.125 * 0.25 / 8.0);
        assert_eq!(loc.particle[2], 1);
        let lim = StepLimit::choose(&loc, loc.dt);
        assert_eq!(lim.limiter, Limiter::Viscosity);
        assert_eq!(lim.culprit.quantity, Quantity::DensityViscosity);
    }
}
