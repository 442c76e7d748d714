//! `summary.json`'s record of a run: what it computed, how fast, how much memory, and the
//! state of its tabulated fluids.

use serde::Serialize;
use std::collections::BTreeMap;

/// What `summary.json` holds.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// Scene name.
    pub scene: String,
    /// Dimension.
    pub dimension: usize,
    /// Particles.
    pub particles: usize,
    /// Accepted steps.
    pub steps: u64,
    /// Rejected steps (embedded error control).
    pub rejected_steps: u64,
    /// Right-hand-side evaluations.
    pub rhs_evaluations: u64,
    /// Final simulated time [s].
    pub t_end: f64,
    /// Wall time of the run [s].
    pub wall_seconds: f64,
    /// Wall time inside right-hand sides [s].
    pub rhs_seconds: f64,
    /// Ordered pairs inside the support, summed over right-hand sides.
    pub pair_interactions: u64,
    /// Pair interactions per second of right-hand-side time.
    pub pips: f64,
    /// How many candidate pairs the pair search tested for those pair interactions.
    pub candidates: Candidates,
    /// Passes a right-hand side runs.
    pub passes: Vec<String>,
    /// Particle columns allocated.
    pub columns: Vec<String>,
    /// Threads used.
    pub threads: usize,
    /// Lane used for pair arithmetic.
    pub lane: String,
    /// |Σm(t) − Σm(t0)| / Σm(t0); `null` for an open scene (a nozzle: see `budget`).
    pub mass_error: Option<f64>,
    /// |Σ m v(t) − Σ m v(t0)| / Σ m|v|(t0) (or / Σm(t0), in m/s, when Σ m|v|(t0) = 0);
    /// walls' and body forces' impulse included; `null` for an open scene.
    pub momentum_error: Option<f64>,
    /// |E(t) − E(t0)| / |E(t0)|, E = Σ m (½v² + u) (or / Σ m (½v² + |u|)(t) when E(t0) = 0);
    /// moving walls' and body forces' work included; `null` for an open scene.
    pub energy_error: Option<f64>,
    /// Mass, momentum and energy budgets: initial + injected + boundary − final = residual,
    /// per quantity (`sim::budget`); `null` after resuming from a checkpoint without one.
    pub budget: Option<crate::sim::Report>,
    /// Smallest accepted step [s].
    pub dt_min: f64,
    /// Median accepted step [s].
    pub dt_median: f64,
    /// Width of the pair window in slabs (slabs per sweep step).
    pub window_slabs: usize,
    /// Slabs of the sweep (last right-hand side).
    pub slabs: usize,
    /// Largest pair-window size [bytes].
    pub pair_window_peak_bytes: usize,
    /// Peak stored pairs / pairs of one right-hand side.
    pub pair_window_fraction: f64,
    /// Peak resident set size [bytes].
    pub peak_rss_bytes: u64,
    /// Peak RSS per particle [bytes].
    pub bytes_per_particle: f64,
    /// The bytes each component allocated at its largest, their sum, the peak RSS and the
    /// rest (summed over ranks; see [`MemoryReport`]).
    pub memory: MemoryReport,
    /// Mass injected through nozzles [kg].
    pub injected_mass: f64,
    /// Jet penetration from the nozzle wall [m] (scenes with a nozzle; see `Simulation::jet_tip`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub jet_tip: Option<f64>,
    /// The liquid's fragments in the final state (`fragments.csv`'s last row in full, with the
    /// largest fragments and the size histogram; [`crate::sim::fragments`]): scenes with a
    /// nozzle or `[output.fragments]`; on rank 0 only in a decomposed run.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fragments: Option<crate::sim::fragments::Stats>,
    /// Tabulated-EOS lookups clamped to a table edge (`off_table = "clamp"`).
    pub eos_clamped: u64,
    /// Per tabulated fluid, by name: its clamped lookups by edge and the share of its particles
    /// at or beyond the table's edges in the final state (see [`LiquidState`]).
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub liquid_state: BTreeMap<String, LiquidState>,
    /// Interface diagnostics of a multi-fluid run (interior liquid, gas internal energy), for
    /// either formulation ([`crate::sim::liquid::TwoFluid`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub two_fluid: Option<crate::sim::liquid::TwoFluid>,
    /// L1(ρ) against the scene's reference solution, if it has one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub l1_rho: Option<f64>,
    /// Ranks of the run (MPI processes).
    pub ranks: usize,
    /// Particles each rank owns at the end.
    pub particles_per_rank: Vec<usize>,
    /// Each rank's peak resident set size [bytes] (`VmHWM`; the whole run, output included).
    pub peak_rss_per_rank: Vec<u64>,
    /// Particles each rank created at set-up (its slab's share; all of them on every rank of
    /// a run resumed from a checkpoint, which holds the whole state).
    pub created_per_rank: Vec<u64>,
    /// Each rank's peak resident set size at the end of the set-up [bytes] (`VmHWM`).
    pub setup_peak_rss_per_rank: Vec<u64>,
    /// Pair interactions each rank evaluated (its halo's included), summed over right-hand sides.
    pub pairs_per_rank: Vec<u64>,
    /// Fraction of the wall time spent in communication, waiting included (mean over ranks).
    pub comm_wait_fraction: f64,
    /// The same, largest rank.
    pub comm_wait_fraction_max: f64,
    /// max/mean − 1 of the pair interactions per rank over the run (measured work).
    pub imbalance: f64,
    /// max/mean − 1 of the estimated work per rank after the last load-balancing pass.
    pub balance_imbalance: f64,
    /// Load-balancing passes.
    pub balances: u64,
    /// Halo particles received per right-hand side (mean over ranks, last evaluation).
    pub halo_particles: f64,
    /// Particles that migrated between ranks (all ranks, whole run).
    pub migrated: u64,
    /// The halo exchanges of a decomposed run (absent on one rank): docs/mpi.md "Halo depth".
    #[serde(skip_serializing_if = "Option::is_none")]
    pub halo: Option<HaloReport>,
}

/// The halo exchanges of a decomposed run, per rank.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct HaloReport {
    /// Share of the right-hand sides evaluated with the thin halo (0: all deep, 1: all thin).
    pub thin_share: f64,
    /// Halo exchanges per right-hand side (1 deep; 1 + relay points thin), rank 0.
    pub exchanges_per_rhs: f64,
    /// Halo particles received per exchange, each rank.
    pub particles_per_exchange: Vec<f64>,
    /// Seconds the evaluating thread was blocked in halo exchanges, each rank (with overlap,
    /// only the wait left after the interior slabs).
    pub wait_s_per_rank: Vec<f64>,
    /// The same as a fraction of the run's wall time, each rank.
    pub wait_fraction_per_rank: Vec<f64>,
}

impl HaloReport {
    /// From the per-rank figures [exchanges, particles, wait s, thin RHS, evaluations, wall s].
    pub fn of(per: &[Vec<f64>]) -> Self {
        let ranks = per[0].len();
        let ratio = |a: f64, b: f64| if b > 0.0 { a / b } else { 0.0 };
        HaloReport {
            thin_share: ratio(per[3][0], per[4][0]),
            exchanges_per_rhs: ratio(per[0][0], per[4][0]),
            particles_per_exchange: (0..ranks).map(|r| ratio(per[1][r], per[0][r])).collect(),
            wait_s_per_rank: per[2].clone(),
            wait_fraction_per_rank: (0..ranks).map(|r| ratio(per[2][r], per[5][r])).collect(),
        }
    }
}

/// The pair search's candidates, summed over right-hand sides and ranks (`summary.json`'s
/// `candidates`): cells one support wide give 3^d cells of candidates per particle, most of them
/// outside the support; the chunk pre-filter ([`crate::neighbours::ChunkBoxes`]) skips part.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Candidates {
    /// Candidate pairs of the 3^d cells around each particle (a search without pre-filter).
    pub cell_pairs: u64,
    /// Candidate pairs whose distance was tested (after the pre-filter).
    pub tested: u64,
    /// Pairs inside the support (`pair_interactions`).
    pub inside: u64,
    /// inside / cell_pairs.
    pub share_inside_cells: f64,
    /// inside / tested.
    pub share_inside_tested: f64,
}

/// `summary.json`'s `memory`: bytes allocated per component (capacity × element size), each at
/// its largest over the run ([`crate::sim::memory`]), beside the peak RSS. The components'
/// sum is an upper bound of what they held at once; `other_bytes` = peak RSS − that sum is
/// what no component counts (binary and libraries, thread stacks, allocator overhead,
/// short-lived temporaries; negative where allocated pages were never touched).
#[derive(Clone, Debug, Serialize)]
pub struct MemoryReport {
    /// Particle store columns.
    pub store_bytes: u64,
    /// Integrator stage states and derivatives.
    pub stages_bytes: u64,
    /// Right-hand side's frame, cell grid, ghosts and the adapter's copies.
    pub frame_bytes: u64,
    /// Pair window.
    pub pair_window_bytes: u64,
    /// Output writers' buffers and pictures.
    pub output_bytes: u64,
    /// Sum of the above.
    pub accounted_bytes: u64,
    /// Peak resident set size (`VmHWM`).
    pub peak_rss_bytes: u64,
    /// Peak RSS − accounted.
    pub other_bytes: i64,
}

/// One tabulated fluid's state against its table (`summary.json`'s `liquid_state`).
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct LiquidState {
    /// Lookups of this fluid clamped to an edge, whole run (their sum over the fluids is
    /// `eos_clamped`).
    pub lookups_clamped: u64,
    /// Of those, clamped at the low-density (low-pressure) edge.
    pub lookups_below: u64,
    /// Clamped at the high-density (high-pressure) edge. For a ρ-only table
    /// `lookups_below + lookups_above = lookups_clamped`.
    pub lookups_above: u64,
    /// Clamped at the low-temperature edge (ρ × T tables only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lookups_t_below: Option<u64>,
    /// Clamped at the high-temperature edge (ρ × T tables only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lookups_t_above: Option<u64>,
    /// The fluid's particles in the final state (nozzle buffers included, as in `final.csv`).
    pub particles: usize,
    /// Share of them whose pressure is at or below the floor (within 1e-12 relative): the
    /// named `p_cavitation` where the fluid has one, else the table's lowest pressure
    /// `p_table_min`; final state.
    pub share_below: f64,
    /// Share at or above the table's highest pressure `p_table_max`, final state.
    pub share_above: f64,
    /// Pressure at the table's first density node [Pa].
    pub p_table_min: f64,
    /// Pressure at the table's last density node [Pa].
    pub p_table_max: f64,
    /// The fluid's named cavitation pressure [Pa] (`null` without one).
    pub p_cavitation: Option<f64>,
    /// Smallest, median and largest pressure of the fluid's particles, final state [Pa].
    pub p_min: f64,
    /// See `p_min`.
    pub p_median: f64,
    /// See `p_min`.
    pub p_max: f64,
}
