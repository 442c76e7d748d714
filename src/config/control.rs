//! The scene file's schema, part 3: `[time]`, `[output]`, `[run]` and `[checkpoint]`.

use serde::{Deserialize, Serialize};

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
    /// The same method in low-storage Shu–Osher form: one stage state and one derivative at a
    /// time (about 64 bytes per particle less on a 2-D two-fluid scene); equal in exact
    /// arithmetic, its results differ from `SspRk3`'s at round-off.
    SspRk3LowStorage,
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
    /// Fragment statistics of the liquid at every snapshot (`fragments.csv`, `fragments.png`,
    /// `summary.json`'s `fragments`); absent: on in a scene with a nozzle, off otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fragments: Option<Fragments>,
}

/// `[output.fragments]`: which liquid the fragment statistics group, and the symmetry planes
/// its fragments are mirrored in (`crate::sim::fragments`).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Fragments {
    /// Compute them (a jet's default is on; `false` turns them off).
    #[serde(default = "yes")]
    pub enabled: bool,
    /// The liquid's fluid name (default: the first nozzle's fluid, else the only fluid).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fluid: Option<String>,
    /// Axes whose lower face (x_a = domain.min[a]) is a symmetry plane: each fragment stands for
    /// itself and its mirror images (default: the wall axes on which the first nozzle's centre
    /// lies on the lower face, e.g. the jets' y = 0 axis).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub symmetry: Option<Vec<usize>>,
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
            fragments: None,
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

/// Pair-arithmetic precision in scene files (`run.pair_arithmetic`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum PairArithmeticChoice {
    /// f64 lanes.
    #[default]
    F64,
    /// f32 lanes for r, W and F.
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
    /// 8 × f64 (the default: fastest single-thread here, see docs/performance.md).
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
    /// Precision of the pair geometry's kernel stage: `f64` (default) or `f32` (r, W and F in
    /// f32 lanes from the f64 r² of relative coordinates; the pair set is the f64 one).
    #[serde(default, skip_serializing_if = "is_default")]
    pub pair_arithmetic: PairArithmeticChoice,
    /// Width of the pair window in slabs: slabs whose pair data is built per sweep step (paper
    /// §2.2). 1 (the default) keeps the least pair data; a number ≥ the slab count stores all.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub window_slabs: Option<usize>,
    /// Decomposed runs (`mpirun`): accepted steps between load-balancing passes, which move
    /// the slab cuts to equalise the estimated work; 0 balances only at the start. Results do
    /// not depend on it.
    #[serde(default = "default_balance_interval")]
    pub balance_interval: u64,
    /// Decomposed runs: the rank grid, blocks along x, y (and z) whose product is the rank
    /// count (`[2, 2]`: 2 x slabs of 2 y blocks each); absent: slabs along x. Results do not
    /// depend on it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rank_grid: Option<Vec<usize>>,
    /// Decomposed runs: the halo's depth (docs/mpi.md "Halo depth"): `deep` (default; one
    /// exchange of P·H per right-hand side), `thin` (one support deep, exchanged again before
    /// each chained pass) or `auto` (the measured rule). Results do not depend on it.
    #[serde(default, skip_serializing_if = "is_default")]
    pub halo: HaloChoice,
    /// Decomposed runs with a thin halo: run each pass on the slabs that read no halo particle
    /// while the pass's exchange is in flight (a communication thread). Results do not depend
    /// on it.
    #[serde(default, skip_serializing_if = "is_default")]
    pub halo_overlap: bool,
}

/// `run.halo`: the depth of a decomposed run's halo.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum HaloChoice {
    /// Every particle within P·H (P chained passes), exchanged once per right-hand side.
    #[default]
    Deep,
    /// Every particle within H, with the earlier passes' values exchanged before each pass.
    Thin,
    /// Thin where the deep halo's redundant band is a large share of a rank's slab
    /// ([`crate::domain::thin::choose`]).
    Auto,
}

/// True for a field's default value (serde's `skip_serializing_if`: the resolved scene lists
/// only keys that differ from their defaults).
pub(crate) fn is_default<T: Default + PartialEq>(v: &T) -> bool {
    *v == T::default()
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
            pair_arithmetic: PairArithmeticChoice::default(),
            window_slabs: None,
            balance_interval: default_balance_interval(),
            rank_grid: None,
            halo: HaloChoice::default(),
            halo_overlap: false,
        }
    }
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
