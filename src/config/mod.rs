//! Scene files: TOML parsed with serde (unknown keys rejected), `--set` overrides, validation,
//! and resolution of defaults. `configs/reference.toml` documents every key with unit and default.
//!
//! Every error names the file, the dotted key path and the reason (with the valid choices where
//! there is a list), and nothing here panics on bad input.

mod validate;

use crate::eos::Eos;
use crate::error::{Error, Result};
use crate::kernel::KernelKind;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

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
    /// Expectations of `jetsph stability` for this scene (optional; see [`crate::stability`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stability: Option<crate::stability::CaseSpec>,
}

/// `[checkpoint]`: restart files (see [`crate::checkpoint`]). None of these keys changes the
/// physics, so all of them may be overridden on `jetsph resume`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CheckpointConfig {
    /// Write one every this many accepted steps (0 = off).
    #[serde(default)]
    pub interval_steps: u64,
    /// Write one each time the simulated time passes a multiple of this \[s\] (0 = off).
    #[serde(default)]
    pub interval_time: f64,
    /// Write one when this much wall-clock time has passed since the last \[s\] (0 = off).
    #[serde(default)]
    pub interval_wall_s: f64,
    /// Write one when the run ends (end time or `time.max_steps`).
    #[serde(default = "yes")]
    pub at_end: bool,
    /// Keep the newest this many checkpoints written by a run; older ones are deleted.
    #[serde(default = "default_keep")]
    pub keep: usize,
    /// Folder of the checkpoints, relative to the output folder.
    #[serde(default = "default_ckpt_dir")]
    pub dir: String,
}

fn default_keep() -> usize {
    3
}
fn default_ckpt_dir() -> String {
    "checkpoints".to_string()
}

impl Default for CheckpointConfig {
    fn default() -> Self {
        CheckpointConfig {
            interval_steps: 0,
            interval_time: 0.0,
            interval_wall_s: 0.0,
            at_end: true,
            keep: default_keep(),
            dir: default_ckpt_dir(),
        }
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

/// Boundary treatment of one axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BoundaryKind {
    /// Periodic: the axis wraps around.
    Periodic,
    /// Reflecting fixed walls at `min` and `max` (mirror particles, free slip); also the
    /// paper's symmetry axis.
    Wall,
    /// No-slip walls at `min` and `max` (mirror particles with v_ghost = 2 v_wall − v).
    NoSlipWall,
    /// Nothing: particles may leave (open, no ghosts).
    Open,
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

/// How density and volume are obtained (paper §1.1–1.2).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum DensityMethod {
    /// ρ_i = Σ_j m_j W_ij, V_i = m_i/ρ_i.
    #[default]
    Summation,
    /// dρ_i/dt = −ρ_i Σ_j V_j (v_j − v_i)·∇W_ij (Galilean invariant), V_i = m_i/ρ_i.
    Continuity,
    /// V_i = 1/Σ_j W_ij, ρ_i = m_i/V_i.
    VolumeSummation,
    /// dV_i/dt = −V_i Σ_j V_j (v_i − v_j)·∇W_ij, ρ_i = m_i/V_i.
    VolumeEvolved,
}

impl DensityMethod {
    /// True when a summation pass runs before the force pass.
    pub fn needs_summation(self) -> bool {
        matches!(
            self,
            DensityMethod::Summation | DensityMethod::VolumeSummation
        )
    }
}

/// Monaghan–Gingold artificial viscosity parameters (Monaghan 1992, eq. 4.1).
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArtificialViscosity {
    /// Linear coefficient α.
    pub alpha: f64,
    /// Quadratic coefficient β.
    pub beta: f64,
    /// ε in μ_ij = h v·x/(r² + ε h²).
    #[serde(default = "default_av_eps")]
    pub epsilon: f64,
}

fn default_av_eps() -> f64 {
    0.01
}

/// Density diffusion in the continuity equation (δ-SPH; Molteni & Colagrossi 2009, eq. 8, in
/// the form of Antuono et al. 2010 without their renormalised-gradient correction):
/// dρ_i/dt += 2δ Σ_j h_ij c̄_ij (ρ_i − ρ_j) F_ij V_j, i.e. δ h c ∇²ρ by Brookshaw's (1985)
/// two-point Laplacian, with h_ij = H_ij/2, c̄_ij the pair's mean sound speed and
/// ∇_iW_ij = F_ij (x_i − x_j). Needs `density = "continuity"`.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DensityDiffusion {
    /// δ (0.1 in Molteni & Colagrossi 2009 and Antuono et al. 2010).
    #[serde(default = "default_delta")]
    pub delta: f64,
}

fn default_delta() -> f64 {
    0.1
}

/// What each fluid's EOS is evaluated on in a multi-fluid scene (paper §1.3, after Ott 1999).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum MultiPhase {
    /// p_i = Σ_k a_k,i p_k(ρ_k,i / a_k,i, ū_k,i): each EOS on its fluid's material density,
    /// weighted by the volume fraction (keeps a flat interface between a gas and a liquid in
    /// pressure equilibrium; the default).
    #[default]
    FractionWeighted,
    /// p_i = Σ_k p_k(ρ_k,i, ū_k,i): each EOS on the partial density itself (the literal reading of
    /// the paper; exact for ideal gases at one temperature (Dalton), not for liquids).
    PartialDensity,
}

/// `[hydro]`
#[derive(Clone, Debug, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct Hydro {
    /// Multi-fluid pressure (used only when a scene has more than one fluid).
    #[serde(default)]
    pub multiphase: MultiPhase,
    /// Scale the initial particle masses so that the summed density equals each region's
    /// density at t = 0 (three fixed-point passes). A lattice's kernel sum is off by a fraction
    /// of a per cent, which a stiff liquid turns into bars of spurious pressure. Summation and
    /// volume-summation scenes only.
    #[serde(default)]
    pub calibrate_masses: bool,
    /// Density / volume method.
    #[serde(default)]
    pub density: DensityMethod,
    /// Artificial viscosity; absent = off (the paper's default).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub artificial_viscosity: Option<ArtificialViscosity>,
    /// Density diffusion in the continuity equation (δ-SPH, Molteni & Colagrossi 2009);
    /// absent = off. `density = "continuity"` only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub density_diffusion: Option<DensityDiffusion>,
    /// How the divergence of the viscous stress is discretised (viscous scenes only).
    #[serde(default)]
    pub viscous_operator: ViscousOperator,
    /// Uniform body acceleration g [m/s²], one entry per dimension (gravity, or the pressure
    /// gradient that drives a Poiseuille flow in a periodic channel); absent = none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub body_force: Option<Vec<f64>>,
}

/// Discretisation of ∇·S for physical viscosity (paper §3.4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ViscousOperator {
    /// S = η G + S′ (G_ab = ∂_b v_a): ∇·(η G) = ∇·(η∇v) by the two-point Laplacian of
    /// Brookshaw (1985) / Morris, Fox & Zhu (1997), S′ = η Gᵀ + (ζ − 2η/3) tr G I by two first
    /// derivatives. The compact Laplacian damps the 2Δx velocity mode that the nested operator
    /// cannot see, which walls excite (plane Couette / Poiseuille flow).
    #[default]
    Split,
    /// All of S by two first derivatives (the paper's Flebbe et al. 1994 form): G by one SPH
    /// derivative, ∇·S by a second. Its null space holds the 2Δx zig-zag mode.
    Nested,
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
}

/// Runge–Kutta method.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum IntegratorKind {
    /// Heun's second-order method.
    #[default]
    Rk2,
    /// Midpoint second-order method.
    Midpoint,
    /// Shu–Osher strong-stability-preserving third order.
    SspRk3,
    /// Classical fourth order.
    Rk4,
    /// Bogacki–Shampine 3(2) embedded pair with error control.
    Bs32,
}

/// `[time]`
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Time {
    /// Start time [s].
    #[serde(default)]
    pub t_start: f64,
    /// End time [s].
    pub t_end: f64,
    /// Integrator.
    #[serde(default)]
    pub integrator: IntegratorKind,
    /// Courant number on the support radius: dt ≤ cfl · H_i / v_sig,i.
    #[serde(default = "default_cfl")]
    pub cfl: f64,
    /// Force limit: dt ≤ force_factor · sqrt(H_i / |a_i|).
    #[serde(default = "default_force")]
    pub force_factor: f64,
    /// Smallest step allowed before the run stops [s].
    #[serde(default = "default_dt_min")]
    pub dt_min: f64,
    /// Largest step [s] (optional).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dt_max: Option<f64>,
    /// Relative tolerance of the embedded pair's error controller.
    #[serde(default = "default_tol")]
    pub tolerance: f64,
    /// Stop after this many steps (optional).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_steps: Option<u64>,
}

fn default_cfl() -> f64 {
    0.2
}
fn default_force() -> f64 {
    0.25
}
fn default_dt_min() -> f64 {
    1e-15
}
fn default_tol() -> f64 {
    1e-4
}

/// `[output]`
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Output {
    /// Simulated time between snapshots [s]; 0 writes only the first and last.
    #[serde(default)]
    pub snapshot_interval: f64,
    /// Write VTU snapshots (ParaView).
    #[serde(default = "yes")]
    pub vtu: bool,
    /// Write CSV snapshots (default: in 1-D only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub csv: Option<bool>,
    /// Write a PNG picture at the end.
    #[serde(default = "yes")]
    pub picture: bool,
}

fn yes() -> bool {
    true
}

impl Default for Output {
    fn default() -> Self {
        Output {
            snapshot_interval: 0.0,
            vtu: true,
            csv: None,
            picture: true,
        }
    }
}

/// Pair-data precision in scene files.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum PairPrecisionChoice {
    /// f64.
    #[default]
    F64,
    /// f32.
    F32,
}

/// SIMD lane choice in scene files.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum LaneChoice {
    /// Scalar f64.
    Scalar,
    /// 4 × f64.
    F64x4,
    /// 8 × f64 (the default: fastest single-thread here, see README).
    #[default]
    F64x8,
}

/// `[run]`
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Run {
    /// Worker threads; 0 = all cores.
    #[serde(default)]
    pub threads: usize,
    /// SIMD lane for pair arithmetic: `scalar` (the f64 reference path), `f64x4`, `f64x8`
    /// (default). Results agree to round-off; only speed differs.
    #[serde(default)]
    pub lane: LaneChoice,
    /// Element type of the stored pair data (dx, W, F): `f64` or `f32` (half the pair memory;
    /// arithmetic and sums stay f64).
    #[serde(default)]
    pub pair_precision: PairPrecisionChoice,
    /// Width of the pair window in slabs: slabs whose pair data is built per sweep step (paper
    /// §2.2). 1 (the default) keeps the least pair data; a number ≥ the slab count stores all.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub window_slabs: Option<usize>,
    /// Decomposed runs (`mpirun`): accepted steps between load-balancing passes, which move
    /// the slab cuts to equalise the estimated work; 0 balances only at the start. Results do
    /// not depend on it.
    #[serde(default = "default_balance_interval")]
    pub balance_interval: u64,
}

fn default_balance_interval() -> u64 {
    20
}

impl Default for Run {
    fn default() -> Self {
        Run {
            threads: 0,
            lane: LaneChoice::default(),
            pair_precision: PairPrecisionChoice::default(),
            window_slabs: None,
            balance_interval: default_balance_interval(),
        }
    }
}

/// A parsed, validated scene with the file it came from and its fluids' runnable EOS.
#[derive(Clone, Debug)]
pub struct LoadedScene {
    /// The scene.
    pub scene: Scene,
    /// Its file.
    pub file: PathBuf,
    /// One material per `[[fluids]]` entry (tables loaded).
    pub materials: Vec<crate::eos::Material>,
}

/// Read a scene file, apply `--set key=value` overrides, parse and validate it.
pub fn load(path: &Path, overrides: &[String]) -> Result<LoadedScene> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    load_str(&text, path, overrides)
}

/// Parse TOML text into a table; a syntax error names `path`, the line and the reason.
pub fn parse_toml(text: &str, path: &Path) -> Result<toml::Table> {
    text.parse().map_err(|e: toml::de::Error| {
        let line = e
            .span()
            .map(|s| text[..s.start].lines().count().max(1))
            .unwrap_or(0);
        Error::Syntax {
            file: path.to_path_buf(),
            line,
            reason: e.message().trim().replace('\n', "; "),
        }
    })
}

/// As [`load`], from text (`path` is used in messages only).
pub fn load_str(text: &str, path: &Path, overrides: &[String]) -> Result<LoadedScene> {
    let mut table = parse_toml(text, path)?;
    for o in overrides {
        apply_override(&mut table, o).map_err(|(k, r)| Error::config(path, k, r))?;
    }
    let value = toml::Value::Table(table);
    let scene: Scene = serde_path_to_error::deserialize(value).map_err(|e| {
        let mut key = e.path().to_string();
        let msg = e.inner().message().to_string();
        if let Some(f) = msg
            .strip_prefix("missing field `")
            .and_then(|r| r.split('`').next())
        {
            key = if key == "." {
                f.to_string()
            } else {
                format!("{key}.{f}")
            };
        }
        Error::config(path, key, msg)
    })?;
    let mut scene = scene;
    scene
        .apply_resolution()
        .map_err(|(k, r)| Error::config(path, k, r))?;
    validate::validate(&scene).map_err(|(k, r)| Error::config(path, k, r))?;
    let base = path.parent().unwrap_or(Path::new("."));
    let mut materials = Vec::with_capacity(scene.fluids.len());
    for (k, f) in scene.fluids.iter().enumerate() {
        let m = crate::eos::Material::from_eos(&f.eos, base)
            .map_err(|r| Error::config(path, format!("fluids[{k}].eos"), r))?;
        materials.push(m);
    }
    Ok(LoadedScene {
        scene,
        file: path.to_path_buf(),
        materials,
    })
}

/// Set `a.b.c=value` in a TOML table; numeric segments index arrays. The value is parsed as TOML
/// (number, bool, array, string in quotes) and taken as a plain string when that fails.
fn apply_override(table: &mut toml::Table, o: &str) -> std::result::Result<(), (String, String)> {
    let (key, val) = o
        .split_once('=')
        .ok_or_else(|| (o.to_string(), "override must be KEY=VALUE".to_string()))?;
    let key = key.trim();
    let val = val.trim();
    let value: toml::Value = format!("v = {val}")
        .parse::<toml::Table>()
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(val.to_string()));
    let segs: Vec<&str> = key.split('.').collect();
    let bad = |r: &str| (key.to_string(), r.to_string());
    let mut cur: &mut toml::Value = table
        .entry(segs[0].to_string())
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    for s in &segs[1..] {
        cur = match cur {
            toml::Value::Table(t) => t
                .entry(s.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new())),
            toml::Value::Array(a) => {
                let i: usize = s
                    .parse()
                    .map_err(|_| bad("array segment must be an index"))?;
                let len = a.len();
                a.get_mut(i)
                    .ok_or_else(|| bad(&format!("index {i} out of range (length {len})")))?
            }
            _ => return Err(bad(&format!("cannot descend into `{s}`: not a table"))),
        };
    }
    *cur = value;
    Ok(())
}

impl Region {
    /// Particles per axis of the region's lattice (a hex lattice packs rows √3/2 apart).
    pub fn counts(&self, dim: usize) -> Vec<usize> {
        let len: Vec<f64> = (0..dim).map(|a| self.max[a] - self.min[a]).collect();
        let mut n: Vec<usize> = match (&self.particles, self.spacing) {
            (Some(n), _) => n.clone(),
            (None, Some(s)) => len
                .iter()
                .map(|l| ((l / s).round() as usize).max(1))
                .collect(),
            _ => vec![1; dim],
        };
        if self.lattice == Lattice::Hex && dim == 2 && self.particles.is_none() {
            let s = self.spacing.unwrap_or(len[0] / n[0] as f64);
            n[1] = ((len[1] / (s * 3f64.sqrt() / 2.0)).round() as usize).max(1);
        }
        n
    }
    /// Volume per particle [m^d].
    pub fn cell_volume(&self, dim: usize) -> f64 {
        let n = self.counts(dim);
        (0..dim)
            .map(|a| (self.max[a] - self.min[a]) / n[a] as f64)
            .product()
    }
}

impl Scene {
    /// Apply `scene.resolution`: particle counts × f, spacings and an absolute support ÷ f^(1/d).
    fn apply_resolution(&mut self) -> std::result::Result<(), (String, String)> {
        let f = self.scene.resolution;
        if !(f.is_finite() && f > 0.0) {
            return Err((
                "scene.resolution".into(),
                format!("must be a positive finite number, got {f}"),
            ));
        }
        if f == 1.0 {
            return Ok(());
        }
        let dim = self.scene.dimension.clamp(1, 3);
        let g = f.powf(1.0 / dim as f64);
        for r in &mut self.regions {
            if let Some(n) = &mut r.particles {
                for c in n.iter_mut() {
                    *c = ((*c as f64 * g).round() as usize).max(1);
                }
            }
            if let Some(h) = &mut r.spacing {
                *h /= g;
            }
        }
        for nz in &mut self.nozzles {
            if let Some(h) = &mut nz.spacing {
                *h /= g;
            }
        }
        if let Some(h) = &mut self.kernel.support {
            *h /= g;
        }
        self.scene.resolution = 1.0;
        Ok(())
    }

    /// η = H/Δx: from `support` over the first region's spacing, or from `neighbours`
    /// (1-D N = 2η, 2-D N = πη², 3-D N = 4πη³/3).
    pub fn eta(&self) -> f64 {
        let dim = self.dim();
        match (self.kernel.support, self.kernel.neighbours) {
            (Some(h), _) => h / self.spacing0(),
            (_, Some(nb)) => match dim {
                1 => nb / 2.0,
                2 => (nb / std::f64::consts::PI).sqrt(),
                _ => (3.0 * nb / (4.0 * std::f64::consts::PI)).cbrt(),
            },
            _ => 1.0,
        }
    }
    /// Layers and spacing of a nozzle's inflow buffer: deep enough (2H) that the layer at the
    /// wall has a full neighbourhood behind it.
    pub fn nozzle_layers(&self, nz: &Nozzle) -> (usize, f64) {
        let spacing = nz.spacing.unwrap_or_else(|| self.spacing0());
        (
            (2.0 * self.max_support() / spacing).ceil() as usize + 1,
            spacing,
        )
    }
    /// Mean spacing (volume per particle)^(1/d) of the first region.
    pub fn spacing0(&self) -> f64 {
        let dim = self.dim();
        self.regions
            .first()
            .map(|r| r.cell_volume(dim).powf(1.0 / dim as f64))
            .unwrap_or(1.0)
    }
    /// Largest initial support radius: the constant H, or η times the coarsest region spacing.
    pub fn max_support(&self) -> f64 {
        let dim = self.dim();
        let eta = self.eta();
        match self.kernel.smoothing {
            Smoothing::Constant => eta * self.spacing0(),
            Smoothing::Variable => self
                .regions
                .iter()
                .map(|r| eta * r.cell_volume(dim).powf(1.0 / dim as f64))
                .fold(0.0, f64::max),
        }
    }
    /// Spatial dimension.
    pub fn dim(&self) -> usize {
        self.scene.dimension
    }
    /// The scene as TOML with every default filled in (written as `scene.resolved.toml`).
    pub fn resolved_toml(&self) -> String {
        toml::to_string_pretty(self).unwrap_or_else(|e| format!("# could not serialise: {e}\n"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overrides_set_nested_and_indexed_keys() {
        let mut t: toml::Table = "[time]\nt_end = 1.0\n[[regions]]\nrho = 1.0\n"
            .parse()
            .unwrap();
        apply_override(&mut t, "time.t_end=0.5").unwrap();
        apply_override(&mut t, "regions.0.rho=2").unwrap();
        apply_override(&mut t, "kernel.kind=wendland_c4").unwrap();
        assert_eq!(t["time"]["t_end"].as_float(), Some(0.5));
        assert_eq!(t["regions"][0]["rho"].as_integer(), Some(2));
        assert_eq!(t["kernel"]["kind"].as_str(), Some("wendland_c4"));
        assert!(apply_override(&mut t, "regions.3.rho=2").is_err());
        assert!(apply_override(&mut t, "novalue").is_err());
    }
}
