//! The scene file's schema, part 1: the scene, its box, kernel, fluids, regions, nozzles and
//! reference solution (serde; unknown keys rejected).

use super::*;
use crate::eos::Eos;
use crate::kernel::KernelKind;
use serde::{Deserialize, Serialize};

/// A whole scene, as read from a file (after `--set` overrides).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Name and dimension.
    pub scene: SceneMeta,
    /// Simulation box and boundaries.
    pub domain: Domain,
    /// Kernel family and support.
    pub kernel: KernelConfig,
    /// Which equations.
    #[serde(default)]
    pub hydro: Hydro,
    /// Fluids (materials) by name.
    pub fluids: Vec<Fluid>,
    /// Regions filled with particles at start.
    pub regions: Vec<Region>,
    /// Time integration.
    pub time: Time,
    /// What to write.
    #[serde(default)]
    pub output: Output,
    /// Execution settings.
    #[serde(default)]
    pub run: Run,
    /// Known solution to measure the error against (optional).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub validation: Option<Validation>,
    /// Injection nozzles in the lower-x wall (optional).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub nozzles: Vec<Nozzle>,
    /// When to write checkpoints (restart files) and how many to keep.
    #[serde(default)]
    pub checkpoint: CheckpointConfig,
    /// Expectations of `jetsph stability` for this scene (optional; see [`CaseSpec`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stability: Option<CaseSpec>,
}

/// `[scene]`
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneMeta {
    /// Short name, used for the default output folder.
    pub name: String,
    /// Spatial dimension: 1, 2 or 3.
    pub dimension: usize,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// Scales the particle count of every region and nozzle by this factor (spacings by
    /// factor^(−1/d), an absolute support radius with them); 1 = as written. Applied when the
    /// scene is loaded: `scene.resolved.toml` shows the scaled values and 1.
    #[serde(default = "one")]
    pub resolution: f64,
}

fn one() -> f64 {
    1.0
}

fn two() -> u32 {
    2
}

/// `[domain]`
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Domain {
    /// Lower corner [m], one entry per dimension.
    pub min: Vec<f64>,
    /// Upper corner [m].
    pub max: Vec<f64>,
    /// Boundary per axis.
    pub boundary: Vec<BoundaryKind>,
    /// Walls that move (tangentially) with a set velocity, e.g. plane Couette flow.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub moving_walls: Vec<MovingWall>,
}

/// Which end of an axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Side {
    /// The lower end.
    Min,
    /// The upper end.
    Max,
}

/// `[[domain.moving_walls]]`: the velocity of one wall.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MovingWall {
    /// Axis (0, 1, 2) of the wall's normal.
    pub axis: usize,
    /// Which end.
    pub side: Side,
    /// Wall velocity [m/s], one entry per dimension (its normal component must be 0).
    pub velocity: Vec<f64>,
}

/// Constant or variable support radius.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Smoothing {
    /// One support radius for all particles (the paper's choice).
    #[default]
    Constant,
    /// H_i = η (m_i/ρ_i)^(1/d), pairs use H_ij = (H_i + H_j)/2.
    Variable,
}

/// `[kernel]`
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KernelConfig {
    /// Kernel family.
    pub kind: KernelKind,
    /// Support radius H [m] (give this or `neighbours`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub support: Option<f64>,
    /// Wanted neighbours inside the support (1-D: 2η, 2-D: πη², 3-D: 4πη³/3 with η = H/Δx).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub neighbours: Option<f64>,
    /// Constant or variable support.
    #[serde(default)]
    pub smoothing: Smoothing,
}

/// `[[fluids]]`
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fluid {
    /// Name that regions refer to.
    pub name: String,
    /// Equation of state.
    pub eos: Eos,
    /// Physical (Navier–Stokes) viscosity; absent = inviscid (no viscosity pass runs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub viscosity: Option<Viscosity>,
}

/// Newtonian viscosity of a fluid (paper §3.4, Flebbe et al. 1994).
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Viscosity {
    /// Dynamic shear viscosity η [Pa s].
    pub shear: f64,
    /// Bulk viscosity ζ [Pa s].
    #[serde(default)]
    pub bulk: f64,
}

/// Particle lattice of a region.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Lattice {
    /// Square / cubic lattice.
    #[default]
    Cubic,
    /// Hexagonal (2-D only): rows offset by half a spacing.
    Hex,
}

/// Velocity perturbation added to a region's uniform velocity.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Perturbation {
    /// Taylor–Green-like smooth field with wavelength equal to the domain:
    /// v_x = A sin(kx) cos(ky), v_y = −A cos(kx) sin(ky) (2-D/3-D), v_x = A sin(kx) (1-D); in
    /// 2-D also the vortex's pressure p += ρA²/4 (cos 2kx + cos 2ky) (through u).
    TaylorGreen {
        /// Amplitude A [m/s].
        amplitude: f64,
    },
    /// A Gaussian bump of x-velocity, v_x += A exp(−|x − c|²/w²): in 1-D it splits into two
    /// acoustic pulses running at ±c_s.
    Pulse {
        /// Amplitude A [m/s].
        amplitude: f64,
        /// Centre c [m], one entry per dimension.
        center: Vec<f64>,
        /// Width w [m].
        width: f64,
    },
    /// The Gresho–Chan vortex about `center` (2-D; [`crate::validation::smooth::gresho_v_phi`]):
    /// v += v_φ(r) e_φ and p += p_G(r) − (3 + 4 ln 2), so the region's `p` is the pressure
    /// outside the vortex (3 + 4 ln 2 for the standard problem, ρ = 1).
    Gresho {
        /// Vortex centre [m], one entry per dimension.
        center: Vec<f64>,
    },
    /// A right-running linear acoustic wave along x with the domain's length as wavelength:
    /// ρ = ρ0 (1 + A sin kx) (through the particle masses), v_x += c A sin kx,
    /// p = p0 + c² (ρ − ρ0), with c the region's sound speed.
    AcousticWave {
        /// Relative density amplitude A.
        amplitude: f64,
    },
    /// 2-D: the potential flow that starts mode `mode` of a drop of `radius` about `center`
    /// ([`crate::validation::capillary::drop_velocity`]): radial speed A cos nθ on the circle,
    /// (r/R)^(n−1) inside and (R/r)^(n+1) outside (give it to the drop and to the fluid around).
    CapillaryDrop {
        /// Radial speed A on the interface [m/s].
        amplitude: f64,
        /// Drop centre [m], one entry per dimension.
        center: Vec<f64>,
        /// Drop radius R [m].
        radius: f64,
        /// Mode number n ≥ 2 (default 2).
        #[serde(default = "two")]
        mode: u32,
    },
    /// 2-D: the potential flow that starts a standing capillary wave on the flat interface
    /// y = `y0` between walls at the domain's y ends, wavelength the domain's x length
    /// ([`crate::validation::capillary::wave_velocity`]): vertical speed A cos(k(x − x_min)) on it.
    CapillaryWave {
        /// Vertical speed A on the interface [m/s].
        amplitude: f64,
        /// Height of the interface [m].
        y0: f64,
    },
    /// 3-D: the potential flow that starts the growing axisymmetric mode of a liquid column
    /// of `radius` along x about the axis (y, z) = `center`, wavelength the domain's x length
    /// ([`crate::validation::rayleigh_plateau::rp_velocity`]): radial speed A cos(k(x − x_min))
    /// on r = R, I₀/I₁ inside and K₀/K₁ outside (give it to the column and the fluid around).
    RayleighPlateau {
        /// Radial speed A on the interface [m/s] (ω ε R starts the pure growing mode).
        amplitude: f64,
        /// The column's axis: its (y, z) [m].
        center: Vec<f64>,
        /// Column radius R [m].
        radius: f64,
    },
    /// Uniform random velocities in [−A, A] per component (deterministic seed).
    Random {
        /// Amplitude A [m/s].
        amplitude: f64,
        /// Random seed.
        #[serde(default)]
        seed: u64,
    },
}

/// `[[regions]]`: a box filled with particles of one fluid at a uniform state.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Region {
    /// Fluid name.
    pub fluid: String,
    /// Lower corner [m].
    pub min: Vec<f64>,
    /// Upper corner [m].
    pub max: Vec<f64>,
    /// Particles per axis (give this or `spacing`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub particles: Option<Vec<usize>>,
    /// Particle spacing [m] (give this or `particles`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spacing: Option<f64>,
    /// Lattice.
    #[serde(default)]
    pub lattice: Lattice,
    /// Density [kg/m^d].
    pub rho: f64,
    /// Pressure [Pa]; sets u through the EOS.
    pub p: f64,
    /// Uniform velocity [m/s].
    #[serde(default)]
    pub velocity: Vec<f64>,
    /// Optional velocity perturbation.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub perturbation: Option<Perturbation>,
    /// Keep only the lattice points inside (or outside) a ball (a disc in 2-D): a droplet, and
    /// the fluid around it on the same lattice; absent = the whole box.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ball: Option<Ball>,
    /// 3-D: keep only the lattice points inside (or outside) a column along x of radius
    /// R(1 + ε cos(k(x − x_min))), k = 2π/(domain's x length): a perturbed liquid column, and
    /// the fluid around it on the same lattice; absent = the whole box.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub column: Option<Column>,
    /// Displace every kept lattice point by a reproducible uniform draw in ±jitter·Δx per axis
    /// (0 ≤ jitter < 0.5: each particle stays in its lattice cell): a start off the lattice,
    /// to be relaxed (`hydro.relaxation`) into a glass. Default 0: the lattice itself.
    #[serde(default, skip_serializing_if = "super::control::is_default")]
    pub jitter: f64,
    /// Seed of the jitter's draws: another seed, another realisation of the same start.
    #[serde(default, skip_serializing_if = "super::control::is_default")]
    pub jitter_seed: u64,
}

/// `regions[k].column`: a column along x, its radius perturbed by one cosine along x, that
/// selects a region's lattice points (3-D).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Column {
    /// The axis: its (y, z) [m].
    pub center: Vec<f64>,
    /// Mean radius R [m].
    pub radius: f64,
    /// Relative amplitude ε of the radius' cos(k(x − x_min)) (|ε| < 1; default 0).
    #[serde(default)]
    pub epsilon: f64,
    /// Keep the points outside the column instead of those inside.
    #[serde(default)]
    pub outside: bool,
}

impl Column {
    /// True when the region keeps the point `p`, in a domain starting at `x_min` of x length
    /// `lx`.
    pub fn keeps(&self, p: &[f64], x_min: f64, lx: f64) -> bool {
        let k = 2.0 * std::f64::consts::PI / lx;
        let r = self.radius * (1.0 + self.epsilon * (k * (p[0] - x_min)).cos());
        let r2 = (p[1] - self.center[0]).powi(2) + (p[2] - self.center[1]).powi(2);
        (r2 < r * r) != self.outside
    }
}

/// `regions[k].ball`: a ball that selects a region's lattice points.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ball {
    /// Centre [m].
    pub center: Vec<f64>,
    /// Radius [m].
    pub radius: f64,
    /// Keep the points outside the ball instead of those inside.
    #[serde(default)]
    pub outside: bool,
}

impl Ball {
    /// True when the region keeps the point `p` (its first `dim` coordinates).
    pub fn keeps(&self, p: &[f64], dim: usize) -> bool {
        let r2: f64 = (0..dim).map(|a| (p[a] - self.center[a]).powi(2)).sum();
        (r2 < self.radius * self.radius) != self.outside
    }
}

/// Velocity profile across a nozzle.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Profile {
    /// The same speed everywhere.
    #[default]
    Flat,
    /// v(r) = v_c (1 − (1 − e) (r/R)²): edge speed e·v_c (the paper uses e = ½, mean 5/6 v_c in
    /// 2-D).
    Parabolic {
        /// Edge-to-centre speed ratio e.
        edge_ratio: f64,
    },
}

/// `[[nozzles]]`: an opening in the lower-x wall through which particles of a fluid enter at a
/// set state and velocity profile (an inflow buffer of particles moving at the prescribed
/// velocity outside the wall; each becomes free when it crosses the wall, and a new one enters
/// the buffer behind it, so the injected mass flux is ρ v per area exactly).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Nozzle {
    /// Fluid injected.
    pub fluid: String,
    /// Centre of the opening in the transverse coordinates (y in 2-D; y, z in 3-D) [m].
    pub center: Vec<f64>,
    /// Half-width (2-D) or radius (3-D) of the opening [m].
    pub radius: f64,
    /// Centre speed along +x [m/s].
    pub velocity: f64,
    /// Velocity profile.
    #[serde(default)]
    pub profile: Profile,
    /// Density of the injected fluid [kg/m^d].
    pub rho: f64,
    /// Pressure of the injected fluid [Pa].
    pub p: f64,
    /// Particle spacing [m] (default: the first region's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spacing: Option<f64>,
}

impl Nozzle {
    /// Injection speed at transverse distance `r` from the centre.
    pub fn speed(&self, r: f64) -> f64 {
        match self.profile {
            Profile::Flat => self.velocity,
            Profile::Parabolic { edge_ratio } => {
                self.velocity * (1.0 - (1.0 - edge_ratio) * (r / self.radius).powi(2))
            }
        }
    }
}

/// `[validation]`: a reference solution the run's error is measured against.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Validation {
    /// 1-D shock tube: the exact Riemann solution (Toro ch. 4) for the states of the regions
    /// left and right of `x0`; L1(ρ) is measured over `error_range`. Ideal or stiffened gases,
    /// one fluid or two ([`crate::validation::stiffened_riemann`]: each side's γ, p∞).
    Riemann {
        /// Initial discontinuity [m].
        x0: f64,
        /// Interval [a, b] where L1(ρ) is measured.
        error_range: [f64; 2],
    },
    /// 2-D/3-D point blast: the Sedov–Taylor similarity solution ([`crate::validation::sedov`])
    /// for blast `energy` released at `center` in gas of density `rho0` (γ of the first fluid);
    /// `jetsph study` measures the shock radius and L1(ρ) inside it.
    Sedov {
        /// Blast centre [m], one entry per dimension.
        center: Vec<f64>,
        /// Blast energy (per unit length in 2-D) [J/m^(3−d)].
        energy: f64,
        /// Undisturbed density [kg/m^d].
        rho0: f64,
    },
    /// 2-D viscous Taylor–Green vortex ([`crate::validation::smooth`]): the kinetic energy
    /// decays as e^(−4νk²t), ν = η/ρ of the first fluid and region, k = 2π/L; the amplitude is
    /// the first region's `taylor_green` perturbation. Measures: `decay_rate`, or a norm of vx.
    TaylorGreen {},
    /// 2-D Gresho–Chan vortex ([`crate::validation::smooth`]), steady: v_φ and p of the first
    /// region's `gresho` perturbation at its centre. Measures: a norm of v_phi (or p).
    Gresho {},
    /// 1-D linear acoustic wave ([`crate::validation::smooth`]): ρ = ρ0 (1 + A sin(k(x − ct)))
    /// from the first region's `acoustic_wave` perturbation, c its sound speed. Measures: a norm
    /// of rho (or vx).
    AcousticWave {},
}
