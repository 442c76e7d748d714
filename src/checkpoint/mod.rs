//! Checkpoints: memory-mapped restart files from which a run continues bit for bit.
//!
//! # File format (version [`FORMAT_VERSION`], little-endian)
//!
//! | bytes | content |
//! |---|---|
//! | 0..256 | [`Header`] (`#[repr(C)]`): magic `JETSPHCK`, format version, byte-order mark, file length, crate version, rank and rank count, step, time, time-step controller state, RNG state, particle count, next particle id, injected mass, the initial totals, output schedule, hash of the resolved scene |
//! | 256.. | section table: [`Header::section_count`] × [`Section`] (64 bytes each: name, element type, components, offset, bytes, count) |
//! | 64-aligned | sections, each starting on a 64-byte boundary, zero padded: `scene` (resolved scene TOML), `scene_file` (absolute path of the scene file, for EOS tables), `pvd` (snapshot list, JSON), `dts` (accepted steps, f64), then `col.<name>` for every particle column the scene allocates (f64 or u64) |
//! | last 16 | trailer: CRC-32 (crc32fast) of every byte before it (u32), 4 zero bytes, `JSPHEND\0` |
//!
//! Loading maps the file ([`memmap2`]), checks magic, version and length, then the checksum, then
//! the section table against the file length, the rank count and (on restart) the scene; the
//! column sections are cast to `&[f64]`/`&[u64]` in place (alignment checked by
//! [`bytemuck::try_cast_slice`]) and copied into the store. Writing goes to a hidden temporary
//! file in the same folder, which is fsynced and then renamed over the final name (the folder is
//! fsynced too), so a crash or a kill mid-write leaves the previous checkpoint untouched.
//!
//! A state holding a non-finite number is never written.
//!
//! **Per-rank sets.** A decomposed run writes a set instead: each rank its own particles to
//! its own piece `ckpt_<step>/rank_<rank>.jsph` (this format, the header's rank and rank count
//! set, plus the sections `dec.cuts` and `dec.counts`: the decomposition it continues with),
//! and rank 0, once every piece is in place, the manifest `ckpt_<step>/manifest.toml` (every
//! piece's length, CRC-32, particles, x extent and running sums), last and atomically: a set
//! is committed once its manifest exists. No rank holds the whole state. A resume on the
//! writer's rank count maps only the rank's own piece; on another rank count (or serially)
//! each rank reads, streamed, the pieces holding its new slab (`spread`).
//!
//! Parts: `format` (header, section table, flags, trailer), `write` ([`State`], [`write`]),
//! `read` ([`Checkpoint`]: open, validate, sections, stored scene, `jetsph inspect`),
//! `restore` ([`restore`]: the simulation of a resume), `schedule` ([`Schedule`]: when a run
//! writes and which files it keeps), `set` (the manifest, writing a set), `piece` (a piece read
//! in bounded buffers), `source` ([`Source`]: a file or a set, as a resume opens it),
//! `spread` (a set decomposed anew on another rank count); here the constants, the output
//! schedule [`RunState`] and the signal handling.

mod format;
mod piece;
mod read;
mod restore;
mod schedule;
mod set;
mod source;
mod spread;
mod write;

pub use crate::error::Fault;
pub use format::{reseal, Header, Section};
pub use piece::PieceFile;
pub use read::{resolve, Checkpoint};
pub use restore::restore;
pub use schedule::Schedule;
pub use set::{inspect_set, piece_name, set_name, Manifest, PieceEntry, MANIFEST};
pub use source::{is_manifest, locate, SetSource, Source};
pub use write::{write, write_pausing, PieceOf, State};

use crate::config::{CheckpointConfig, Output, Scene};
use std::sync::atomic::{AtomicBool, Ordering};

/// First 8 bytes of every checkpoint.
pub const MAGIC: [u8; 8] = *b"JETSPHCK";
/// Last 8 bytes of every checkpoint.
pub const END_MAGIC: [u8; 8] = *b"JSPHEND\0";
/// Format version written, and the only one read.
pub const FORMAT_VERSION: u32 = 1;
/// Alignment of every section \[bytes\] (a cache line; the store's column alignment).
pub const ALIGN: usize = 64;
/// Byte-order mark: reads back as this number only on a machine of the writer's byte order.
pub const ENDIAN_MARK: u32 = 0x0102_0304;
/// Size of the trailer (checksum, padding, end magic).
pub const TRAILER_BYTES: usize = 16;
/// Exit code of a run stopped by SIGINT/SIGTERM/SIGUSR1 after writing a checkpoint.
pub const EXIT_INTERRUPTED: i32 = 3;
/// Exit code of a run stopped at once by a second SIGINT/SIGTERM (nothing more written).
pub const EXIT_ABORTED: i32 = 4;
/// Set (by the signal handlers of the command line, or by a caller) to stop a run after the
/// current step with a checkpoint.
pub static STOP: AtomicBool = AtomicBool::new(false);
/// Test hook: the environment variable (read by `main` only, into
/// [`crate::run::TestHooks::checkpoint_pause`]) with the milliseconds the writer sleeps
/// half-way through writing the temporary file.
pub const PAUSE_ENV: &str = "JETSPH_TEST_CKPT_PAUSE_MS";

/// Keys `jetsph resume --set` accepts (a trailing `.` takes the whole table): they change when
/// the run stops and what it writes, not the equations.
pub const RESUME_KEYS: [&str; 6] = [
    "time.t_end",
    "time.max_steps",
    "output.",
    "run.threads",
    "run.rank_grid",
    "checkpoint.",
];

/// FNV-1a, 64 bit: the scene hash in the header.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The output schedule of a run, kept so a resumed run continues it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunState {
    /// Number of the next snapshot.
    pub snapshot_index: u64,
    /// Simulated time of the next snapshot \[s\].
    pub next_snapshot: f64,
    /// The last step ended on a snapshot (no extra one at the end).
    pub snap_at_end: bool,
    /// Snapshots written so far (time, VTU file name): the `.pvd` list.
    pub pvd: Vec<(f64, String)>,
}

/// The scene with every key that may change on resume reset: two scenes with equal physics give
/// the same text.
pub fn physics_toml(s: &Scene) -> String {
    let mut c = s.clone();
    c.time.t_end = 0.0;
    c.time.max_steps = None;
    c.output = Output::default();
    c.run.threads = 0;
    c.run.balance_interval = 0;
    c.run.rank_grid = None;
    c.run.halo = Default::default();
    c.run.halo_overlap = false;
    c.checkpoint = CheckpointConfig::default();
    c.resolved_toml()
}

/// Whether [`STOP`] was set (by a signal): the run should write a checkpoint and stop.
pub fn stop_requested() -> bool {
    STOP.load(Ordering::SeqCst)
}

/// Install the signal handlers of the command line. SIGINT/SIGTERM: the first signal sets
/// [`STOP`], a second one exits at once with [`EXIT_ABORTED`] (a checkpoint being written is
/// left as a temporary file; the last good one stays in place). SIGUSR1 only sets [`STOP`]:
/// the batch system's warning before the wall-time limit (Slurm's `--signal=USR1@SECONDS`
/// sends it to every task), so that the run checkpoints after its step and exits with
/// [`EXIT_INTERRUPTED`], the code a requeue chain resumes on (`tools/jetsph_chain`); a repeated
/// warning never aborts the checkpoint it asked for.
pub fn install_signal_handlers() -> std::io::Result<()> {
    use signal_hook::consts::{SIGINT, SIGTERM, SIGUSR1};
    for sig in [SIGINT, SIGTERM] {
        // order matters: the shutdown checks the flag before the second handler sets it
        signal_hook::flag::register_conditional_shutdown(sig, EXIT_ABORTED, &STOP)?;
        signal_hook::flag::register(sig, &STOP)?;
    }
    signal_hook::flag::register(SIGUSR1, &STOP)?;
    Ok(())
}
