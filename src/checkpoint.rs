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

use crate::config::{CheckpointConfig, LoadedScene, Output, Scene};
use crate::error::{Error, Result};
use crate::particles::{ElemType, Field, ParticleStore, FIELDS};
use crate::sim::{Simulation, Totals};
use bytemuck::{Pod, Zeroable};
use std::collections::VecDeque;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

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
/// Exit code of a run stopped by SIGINT/SIGTERM after writing a checkpoint.
pub const EXIT_INTERRUPTED: i32 = 3;
/// Exit code of a run stopped at once by a second SIGINT/SIGTERM (nothing more written).
pub const EXIT_ABORTED: i32 = 4;
/// Set (by the signal handlers of the command line, or by a caller) to stop a run after the
/// current step with a checkpoint.
pub static STOP: AtomicBool = AtomicBool::new(false);
/// Test hook: milliseconds the writer sleeps half-way through writing the temporary file.
pub const PAUSE_ENV: &str = "JETSPH_TEST_CKPT_PAUSE_MS";

/// Keys `jetsph resume --set` accepts (a trailing `.` takes the whole table): they change when
/// the run stops and what it writes, not the equations.
pub const RESUME_KEYS: [&str; 5] = [
    "time.t_end",
    "time.max_steps",
    "output.",
    "run.threads",
    "checkpoint.",
];

const FLAG_DT_CTRL: u32 = 1;
const FLAG_RNG: u32 = 2;
const FLAG_SNAP_AT_END: u32 = 4;
const LIMITERS: [&str; 4] = ["cfl", "force", "viscosity", "error controller"];

/// The fixed-size file header (256 bytes, `#[repr(C)]`, read with one unaligned copy).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct Header {
    /// [`MAGIC`].
    pub magic: [u8; 8],
    /// [`FORMAT_VERSION`].
    pub version: u32,
    /// [`ENDIAN_MARK`].
    pub endian: u32,
    /// Length of the whole file \[bytes\].
    pub file_bytes: u64,
    /// Size of this header \[bytes\] (256).
    pub header_bytes: u32,
    /// Entries in the section table.
    pub section_count: u32,
    /// `CARGO_PKG_VERSION` of the writer, zero padded.
    pub crate_version: [u8; 16],
    /// Rank of the process that wrote the file (0 without MPI).
    pub rank: u32,
    /// Ranks of the run (1 without MPI).
    pub ranks: u32,
    /// Bit 0: `dt_ctrl` holds the error controller's proposal; bit 1: `rng_state` is used; bit
    /// 2: the last step ended on a snapshot.
    pub flags: u32,
    /// What limited the last step (index into cfl, force, viscosity, error controller).
    pub last_limiter: u32,
    /// FNV-1a 64 hash of the `scene` section.
    pub scene_hash: u64,
    /// Accepted steps.
    pub step: u64,
    /// Rejected steps.
    pub rejected: u64,
    /// Simulated time \[s\].
    pub t: f64,
    /// Step the embedded error controller proposed for the next step \[s\] (flag bit 0).
    pub dt_ctrl: f64,
    /// RNG state (flag bit 1; jetsph draws random numbers only at set-up, so unused).
    pub rng_state: u64,
    /// Particles (elements per column section).
    pub particles: u64,
    /// Id the next particle entering through a nozzle gets.
    pub next_id: u64,
    /// Mass injected through nozzles so far \[kg\].
    pub injected_mass: f64,
    /// Initial totals: mass, momentum x/y/z, momentum scale, energy, energy scale.
    pub initial: [f64; 7],
    /// Number of the next snapshot file.
    pub snapshot_index: u64,
    /// Simulated time of the next snapshot \[s\].
    pub next_snapshot: f64,
    /// Zero.
    pub reserved: [u64; 6],
}

const HEADER_BYTES: usize = std::mem::size_of::<Header>();
const _: () = assert!(HEADER_BYTES == 256);
const SECTION_BYTES: usize = std::mem::size_of::<Section>();
const _: () = assert!(SECTION_BYTES == 64);

/// One entry of the section table (64 bytes).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct Section {
    /// Name, UTF-8, zero padded (`scene`, `dts`, `col.x`, ...).
    pub name: [u8; 32],
    /// Element type: 0 bytes, 1 f64, 2 u64.
    pub elem: u32,
    /// Components per element (1 for every section written now).
    pub components: u32,
    /// Offset from the start of the file (a multiple of [`ALIGN`]).
    pub offset: u64,
    /// Length \[bytes\] (without padding).
    pub bytes: u64,
    /// Elements.
    pub count: u64,
}

impl Section {
    /// The name as text (`?` if it is not UTF-8).
    pub fn name(&self) -> &str {
        let end = self.name.iter().position(|&b| b == 0).unwrap_or(32);
        std::str::from_utf8(&self.name[..end]).unwrap_or("?")
    }
    fn elem_name(&self) -> &'static str {
        match self.elem {
            0 => "bytes",
            1 => "f64",
            2 => "u64",
            _ => "unknown",
        }
    }
}

/// Why a checkpoint cannot be used (the file is named by [`Error::Checkpoint`]).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum Fault {
    /// The file does not start with [`MAGIC`].
    #[error("not a jetsph checkpoint (wrong magic number {found:?})")]
    WrongMagic {
        /// The first bytes found.
        found: Vec<u8>,
    },
    /// A format version this build does not read.
    #[error(
        "unsupported checkpoint format version {found} (this build reads version {supported})"
    )]
    UnsupportedVersion {
        /// Version in the file.
        found: u32,
        /// Version supported.
        supported: u32,
    },
    /// The file is shorter than its header says (or than a header).
    #[error("truncated: {actual} bytes, the header says {expected}")]
    Truncated {
        /// Bytes expected.
        expected: u64,
        /// Bytes present.
        actual: u64,
    },
    /// The file is longer than its header says.
    #[error("{actual} bytes, but the header says {expected}: trailing bytes or a damaged header")]
    TrailingBytes {
        /// Bytes expected.
        expected: u64,
        /// Bytes present.
        actual: u64,
    },
    /// The data does not match the checksum in the trailer.
    #[error(
        "checksum mismatch: stored {stored:#010x}, computed {computed:#010x} (the file is damaged)"
    )]
    ChecksumMismatch {
        /// Stored CRC-32.
        stored: u32,
        /// CRC-32 of the bytes.
        computed: u32,
    },
    /// The section table points outside the file or is inconsistent.
    #[error("section table: {0}")]
    SectionTable(String),
    /// The checkpoint belongs to another scene (or another set of columns).
    #[error("scene mismatch: {0}")]
    SceneMismatch(String),
    /// Written by a run with another rank count.
    #[error("written by rank {rank} of {ranks}, but this run has {expected} rank(s)")]
    RankMismatch {
        /// Rank in the file.
        rank: u32,
        /// Rank count in the file.
        ranks: u32,
        /// Rank count of this run.
        expected: u32,
    },
    /// The state holds a non-finite number: no checkpoint is written.
    #[error("not written: non-finite {what}; the last good checkpoint is kept")]
    NonFinite {
        /// Column (and index) or scalar.
        what: String,
    },
    /// A section's content is malformed.
    #[error("{0}")]
    Format(String),
}

fn fault(path: &Path, f: Fault) -> Error {
    Error::Checkpoint {
        path: path.to_path_buf(),
        fault: f,
    }
}

/// FNV-1a, 64 bit: the scene hash in the header.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

fn align_up(x: usize) -> usize {
    x.div_ceil(ALIGN) * ALIGN
}

/// Recompute the trailer of a checkpoint held in memory (for tools and tests that edit a header
/// on purpose); `bytes` must be at least a trailer long.
pub fn reseal(bytes: &mut [u8]) {
    let n = bytes.len() - TRAILER_BYTES;
    let crc = crc32fast::hash(&bytes[..n]);
    bytes[n..n + 4].copy_from_slice(&crc.to_le_bytes());
    bytes[n + 4..n + 8].fill(0);
    bytes[n + 8..].copy_from_slice(&END_MAGIC);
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

/// Everything a checkpoint holds, borrowed from a simulation (or, in benchmarks, made up).
pub struct State<'a> {
    /// Resolved scene TOML.
    pub scene_toml: &'a str,
    /// Scene file (EOS tables are found beside it).
    pub scene_file: &'a Path,
    /// The particles.
    pub store: &'a ParticleStore,
    /// Accepted steps.
    pub step: u64,
    /// Rejected steps.
    pub rejected: u64,
    /// Simulated time \[s\].
    pub t: f64,
    /// Error controller's proposal for the next step.
    pub dt_ctrl: Option<f64>,
    /// Next particle id.
    pub next_id: u64,
    /// Injected mass \[kg\].
    pub injected_mass: f64,
    /// Totals at the start.
    pub initial: Totals,
    /// What limited the last step.
    pub last_limiter: &'a str,
    /// Accepted step sizes.
    pub dts: &'a [f64],
    /// Output schedule.
    pub run: &'a RunState,
}

impl<'a> State<'a> {
    /// The state of a simulation, with the run's output schedule and its resolved scene text.
    pub fn of(sim: &'a Simulation, scene_toml: &'a str, run: &'a RunState) -> Self {
        State {
            scene_toml,
            scene_file: &sim.file,
            store: &sim.store,
            step: sim.step,
            rejected: sim.rejected,
            t: sim.t,
            dt_ctrl: sim.dt_ctrl,
            next_id: sim.next_id,
            injected_mass: sim.injected_mass,
            initial: sim.initial,
            last_limiter: sim.last_limiter,
            dts: &sim.dts,
            run,
        }
    }
}

fn elem_code(e: ElemType) -> u32 {
    match e {
        ElemType::F64 => 1,
        ElemType::U64 => 2,
    }
}

fn find_nonfinite(st: &State) -> Option<String> {
    for (what, v) in [
        ("time", st.t),
        ("injected mass", st.injected_mass),
        ("controller step", st.dt_ctrl.unwrap_or(0.0)),
    ] {
        if !v.is_finite() {
            return Some(what.to_string());
        }
    }
    for f in st.store.fields() {
        let c = st.store.col(f);
        if c.elem() == ElemType::F64 {
            if let Some(i) = c.f64().iter().position(|v| !v.is_finite()) {
                return Some(format!("{} of particle {i}", f.name()));
            }
        }
    }
    None
}

/// Write `st` to `path` atomically: a temporary file beside it, fsynced, renamed over `path`,
/// folder fsynced. Returns the file length. Refuses a state with a non-finite value.
pub fn write(path: &Path, st: &State) -> Result<u64> {
    if let Some(what) = find_nonfinite(st) {
        return Err(fault(path, Fault::NonFinite { what }));
    }
    let pvd = serde_json::to_string(&st.run.pvd).map_err(|e| Error::Other(e.to_string()))?;
    // absolute, so a resume from another folder finds the scene's EOS tables
    let scene_file = std::fs::canonicalize(st.scene_file)
        .unwrap_or_else(|_| st.scene_file.to_path_buf())
        .to_string_lossy()
        .into_owned();
    // (name, elem, count, bytes)
    let mut secs: Vec<(String, u32, u64, &[u8])> = vec![
        (
            "scene".into(),
            0,
            st.scene_toml.len() as u64,
            st.scene_toml.as_bytes(),
        ),
        (
            "scene_file".into(),
            0,
            scene_file.len() as u64,
            scene_file.as_bytes(),
        ),
        ("pvd".into(), 0, pvd.len() as u64, pvd.as_bytes()),
        (
            "dts".into(),
            1,
            st.dts.len() as u64,
            bytemuck::cast_slice(st.dts),
        ),
    ];
    for f in st.store.fields() {
        let c = st.store.col(f);
        secs.push((
            format!("col.{}", f.name()),
            elem_code(c.elem()),
            c.len() as u64,
            bytemuck::cast_slice(c.words()),
        ));
    }
    let mut table: Vec<Section> = Vec::with_capacity(secs.len());
    let mut off = align_up(HEADER_BYTES + SECTION_BYTES * secs.len());
    for (name, elem, count, bytes) in &secs {
        let mut s = Section::zeroed();
        s.name[..name.len()].copy_from_slice(name.as_bytes());
        s.elem = *elem;
        s.components = 1;
        s.offset = off as u64;
        s.bytes = bytes.len() as u64;
        s.count = *count;
        table.push(s);
        off = align_up(off + bytes.len());
    }
    let file_bytes = off + TRAILER_BYTES;
    let mut h = Header::zeroed();
    h.magic = MAGIC;
    h.version = FORMAT_VERSION;
    h.endian = ENDIAN_MARK;
    h.file_bytes = file_bytes as u64;
    h.header_bytes = HEADER_BYTES as u32;
    h.section_count = secs.len() as u32;
    let v = env!("CARGO_PKG_VERSION").as_bytes();
    h.crate_version[..v.len().min(16)].copy_from_slice(&v[..v.len().min(16)]);
    h.rank = 0;
    h.ranks = 1;
    h.flags = if st.dt_ctrl.is_some() {
        FLAG_DT_CTRL
    } else {
        0
    } | if st.run.snap_at_end {
        FLAG_SNAP_AT_END
    } else {
        0
    };
    h.last_limiter = LIMITERS
        .iter()
        .position(|&l| l == st.last_limiter)
        .unwrap_or(0) as u32;
    h.scene_hash = fnv1a64(st.scene_toml.as_bytes());
    h.step = st.step;
    h.rejected = st.rejected;
    h.t = st.t;
    h.dt_ctrl = st.dt_ctrl.unwrap_or(0.0);
    h.particles = st.store.len() as u64;
    h.next_id = st.next_id;
    h.injected_mass = st.injected_mass;
    let i = &st.initial;
    h.initial = [
        i.mass,
        i.momentum[0],
        i.momentum[1],
        i.momentum[2],
        i.momentum_scale,
        i.energy,
        i.energy_scale,
    ];
    h.snapshot_index = st.run.snapshot_index;
    h.next_snapshot = st.run.next_snapshot;

    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "checkpoint".into());
    let tmp = path.with_file_name(format!(".{name}.tmp"));
    let io = |p: &Path| {
        let p = p.to_path_buf();
        move |e| Error::io(p, e)
    };
    let mut file = std::fs::File::create(&tmp).map_err(io(&tmp))?;
    let mut crc = crc32fast::Hasher::new();
    let mut pos = 0usize;
    let zeros = [0u8; ALIGN];
    let mut put = |file: &mut std::fs::File, b: &[u8]| -> std::io::Result<()> {
        crc.update(b);
        pos += b.len();
        file.write_all(b)
    };
    let mut head = Vec::with_capacity(table[0].offset as usize);
    head.extend_from_slice(bytemuck::bytes_of(&h));
    head.extend_from_slice(bytemuck::cast_slice(&table));
    head.resize(table[0].offset as usize, 0);
    put(&mut file, &head).map_err(io(&tmp))?;
    let pause = std::env::var(PAUSE_ENV)
        .ok()
        .and_then(|v| v.parse::<u64>().ok());
    for (k, (_, _, _, bytes)) in secs.iter().enumerate() {
        if k == secs.len() / 2 {
            if let Some(ms) = pause {
                eprintln!("checkpoint: test pause inside write of {}", tmp.display());
                std::thread::sleep(std::time::Duration::from_millis(ms));
            }
        }
        put(&mut file, bytes).map_err(io(&tmp))?;
        let pad = align_up(bytes.len()) - bytes.len();
        put(&mut file, &zeros[..pad]).map_err(io(&tmp))?;
    }
    debug_assert_eq!(pos, file_bytes - TRAILER_BYTES);
    let mut trailer = [0u8; TRAILER_BYTES];
    trailer[..4].copy_from_slice(&crc.finalize().to_le_bytes());
    trailer[8..].copy_from_slice(&END_MAGIC);
    file.write_all(&trailer).map_err(io(&tmp))?;
    file.sync_all().map_err(io(&tmp))?;
    drop(file);
    std::fs::rename(&tmp, path).map_err(io(path))?;
    sync_dir(path);
    Ok(file_bytes as u64)
}

/// fsync the folder holding `path` so a rename survives a power loss (best effort).
fn sync_dir(path: &Path) {
    if let Some(d) = path.parent() {
        let d = if d.as_os_str().is_empty() {
            Path::new(".")
        } else {
            d
        };
        if let Ok(f) = std::fs::File::open(d) {
            let _ = f.sync_all();
        }
    }
}

/// A checkpoint file mapped into memory, its header and section table.
pub struct Checkpoint {
    /// The file.
    pub path: PathBuf,
    map: memmap2::Mmap,
    /// Its header.
    pub header: Header,
    /// Its section table (validated by [`Checkpoint::open`]).
    pub sections: Vec<Section>,
}

impl Checkpoint {
    /// Map `path` and check it fully: magic, version, length, checksum, section table, rank
    /// count. A folder stands for the newest checkpoint its `index.toml` names.
    pub fn open(path: &Path) -> Result<Self> {
        let ck = Self::read(path)?;
        ck.verify_checksum()?;
        let mut ck = ck;
        ck.sections = ck.read_table()?;
        if ck.header.ranks != 1 || ck.header.rank != 0 {
            return Err(fault(
                &ck.path,
                Fault::RankMismatch {
                    rank: ck.header.rank,
                    ranks: ck.header.ranks,
                    expected: 1,
                },
            ));
        }
        let scene = ck.bytes("scene")?;
        if fnv1a64(scene) != ck.header.scene_hash {
            return Err(fault(
                &ck.path,
                Fault::Format("the scene does not match its hash in the header".into()),
            ));
        }
        Ok(ck)
    }

    /// Map `path` and check only magic, version and length (what [`Checkpoint::inspect`]
    /// needs to print a damaged file); the section table is left empty.
    pub fn read(path: &Path) -> Result<Self> {
        let path = resolve(path)?;
        let p = path.as_path();
        let file = std::fs::File::open(p).map_err(|e| Error::io(p, e))?;
        // SAFETY: the map is read-only and private to this process; jetsph never writes a
        // checkpoint in place (it renames a new file over it), so the bytes do not change under
        // the map unless another program truncates the file, which the length check below
        // cannot rule out afterwards. That is the usual, documented risk of mapping files.
        let map = unsafe { memmap2::Mmap::map(&file) }.map_err(|e| Error::io(p, e))?;
        let len = map.len() as u64;
        if map.len() >= 8 && map[..8] != MAGIC {
            return Err(fault(
                p,
                Fault::WrongMagic {
                    found: map[..8].to_vec(),
                },
            ));
        }
        if map.len() >= 12 {
            let v = u32::from_le_bytes([map[8], map[9], map[10], map[11]]);
            if v != FORMAT_VERSION {
                return Err(fault(
                    p,
                    Fault::UnsupportedVersion {
                        found: v,
                        supported: FORMAT_VERSION,
                    },
                ));
            }
        }
        if map.len() < HEADER_BYTES + TRAILER_BYTES {
            let expected = if map.len() >= 24 {
                u64::from_le_bytes(map[16..24].try_into().unwrap_or([0; 8]))
            } else {
                (HEADER_BYTES + TRAILER_BYTES) as u64
            };
            return Err(fault(
                p,
                Fault::Truncated {
                    expected: expected.max((HEADER_BYTES + TRAILER_BYTES) as u64),
                    actual: len,
                },
            ));
        }
        let header: Header = bytemuck::pod_read_unaligned(&map[..HEADER_BYTES]);
        if len < header.file_bytes {
            return Err(fault(
                p,
                Fault::Truncated {
                    expected: header.file_bytes,
                    actual: len,
                },
            ));
        }
        if len > header.file_bytes {
            return Err(fault(
                p,
                Fault::TrailingBytes {
                    expected: header.file_bytes,
                    actual: len,
                },
            ));
        }
        Ok(Checkpoint {
            path,
            map,
            header,
            sections: Vec::new(),
        })
    }

    /// Check the trailer's CRC-32 against every byte before it.
    pub fn verify_checksum(&self) -> Result<()> {
        let n = self.map.len() - TRAILER_BYTES;
        let t = &self.map[n..];
        let stored = u32::from_le_bytes([t[0], t[1], t[2], t[3]]);
        let computed = crc32fast::hash(&self.map[..n]);
        if stored != computed || t[8..] != END_MAGIC || t[4..8] != [0; 4] {
            return Err(fault(
                &self.path,
                Fault::ChecksumMismatch { stored, computed },
            ));
        }
        Ok(())
    }

    /// Parse the section table and check every entry against the file.
    fn read_table(&self) -> Result<Vec<Section>> {
        let bad = |r: String| fault(&self.path, Fault::SectionTable(r));
        let h = &self.header;
        if h.header_bytes as usize != HEADER_BYTES {
            return Err(bad(format!(
                "header size {} (expected {HEADER_BYTES})",
                h.header_bytes
            )));
        }
        if h.endian != ENDIAN_MARK {
            return Err(bad("written on a machine of the other byte order".into()));
        }
        let data_end = self.map.len() - TRAILER_BYTES;
        let count = h.section_count as usize;
        let table_end = count
            .checked_mul(SECTION_BYTES)
            .and_then(|b| b.checked_add(HEADER_BYTES))
            .filter(|&e| e <= data_end)
            .ok_or_else(|| bad(format!("{count} entries do not fit in the file")))?;
        let secs: Vec<Section> = (0..count)
            .map(|k| {
                let o = HEADER_BYTES + k * SECTION_BYTES;
                bytemuck::pod_read_unaligned(&self.map[o..o + SECTION_BYTES])
            })
            .collect();
        let mut spans = Vec::with_capacity(count);
        for s in &secs {
            let name = s.name();
            let size = match s.elem {
                0 => 1u64,
                1 | 2 => 8,
                e => return Err(bad(format!("section `{name}`: unknown element type {e}"))),
            };
            let want = s
                .count
                .checked_mul(s.components as u64)
                .and_then(|c| c.checked_mul(size));
            if want != Some(s.bytes) {
                return Err(bad(format!(
                    "section `{name}`: {} bytes for {} × {} elements of {}",
                    s.bytes,
                    s.count,
                    s.components,
                    s.elem_name()
                )));
            }
            let end = s.offset.checked_add(s.bytes);
            if s.offset < table_end as u64 || end.is_none_or(|e| e > data_end as u64) {
                return Err(bad(format!(
                    "section `{name}` at offset {} + {} bytes lies outside the data ({table_end}..{data_end})",
                    s.offset, s.bytes
                )));
            }
            if s.offset % ALIGN as u64 != 0 {
                return Err(bad(format!(
                    "section `{name}` at offset {} is not {ALIGN}-byte aligned",
                    s.offset
                )));
            }
            if s.name.iter().position(|&b| b == 0).is_none() || name == "?" {
                return Err(bad("a section name is not zero-terminated UTF-8".into()));
            }
            if name.starts_with("col.") && s.count != h.particles {
                return Err(bad(format!(
                    "column `{name}` has {} elements, the header says {} particles",
                    s.count, h.particles
                )));
            }
            spans.push((s.offset, s.offset + s.bytes, name.to_string()));
        }
        spans.sort();
        for w in spans.windows(2) {
            if w[1].0 < w[0].1 {
                return Err(bad(format!(
                    "sections `{}` and `{}` overlap",
                    w[0].2, w[1].2
                )));
            }
            if w[1].2 == w[0].2 {
                return Err(bad(format!("section `{}` appears twice", w[0].2)));
            }
        }
        Ok(secs)
    }

    fn section(&self, name: &str) -> Result<&Section> {
        self.sections
            .iter()
            .find(|s| s.name() == name)
            .ok_or_else(|| {
                fault(
                    &self.path,
                    Fault::SectionTable(format!("no `{name}` section")),
                )
            })
    }

    /// The raw bytes of a section (in the map, no copy).
    pub fn bytes(&self, name: &str) -> Result<&[u8]> {
        let s = self.section(name)?;
        Ok(&self.map[s.offset as usize..(s.offset + s.bytes) as usize])
    }

    fn typed<T: Pod>(&self, name: &str, elem: u32) -> Result<&[T]> {
        let s = self.section(name)?;
        if s.elem != elem {
            return Err(fault(
                &self.path,
                Fault::SectionTable(format!("section `{name}` holds {}", s.elem_name())),
            ));
        }
        let b = self.bytes(name)?;
        // a view into the map: no copy; fails (never panics) if misaligned
        bytemuck::try_cast_slice(b).map_err(|e| {
            fault(
                &self.path,
                Fault::SectionTable(format!("section `{name}` cannot be viewed in place: {e}")),
            )
        })
    }

    /// A f64 section viewed in place (zero-copy, alignment checked).
    pub fn f64s(&self, name: &str) -> Result<&[f64]> {
        self.typed(name, 1)
    }

    /// A u64 section viewed in place (zero-copy, alignment checked).
    pub fn u64s(&self, name: &str) -> Result<&[u64]> {
        self.typed(name, 2)
    }

    fn text(&self, name: &str) -> Result<&str> {
        std::str::from_utf8(self.bytes(name)?).map_err(|_| {
            fault(
                &self.path,
                Fault::Format(format!("section `{name}` is not UTF-8")),
            )
        })
    }

    /// The resolved scene TOML the run used.
    pub fn scene_toml(&self) -> Result<&str> {
        self.text("scene")
    }

    /// The scene stored in the checkpoint.
    pub fn scene(&self) -> Result<Scene> {
        toml::from_str(self.scene_toml()?).map_err(|e| {
            fault(
                &self.path,
                Fault::Format(format!("stored scene does not parse: {}", e.message())),
            )
        })
    }

    /// The scene file the run was started from.
    pub fn scene_file(&self) -> Result<PathBuf> {
        Ok(PathBuf::from(self.text("scene_file")?))
    }

    /// The run's output schedule.
    pub fn run_state(&self) -> Result<RunState> {
        let pvd: Vec<(f64, String)> = serde_json::from_str(self.text("pvd")?)
            .map_err(|e| fault(&self.path, Fault::Format(format!("section `pvd`: {e}"))))?;
        Ok(RunState {
            snapshot_index: self.header.snapshot_index,
            next_snapshot: self.header.next_snapshot,
            snap_at_end: self.header.flags & FLAG_SNAP_AT_END != 0,
            pvd,
        })
    }

    /// Fail with [`Fault::SceneMismatch`] unless `scene` has the same physics as the stored
    /// scene (keys of [`RESUME_KEYS`] may differ).
    pub fn check_scene(&self, scene: &Scene, file: &Path) -> Result<()> {
        let mine = physics_toml(&self.scene()?);
        let theirs = physics_toml(scene);
        if mine == theirs {
            return Ok(());
        }
        let (a, b) = mine
            .lines()
            .zip(theirs.lines())
            .find(|(a, b)| a != b)
            .unwrap_or(("(end)", "(end)"));
        Err(fault(
            &self.path,
            Fault::SceneMismatch(format!(
                "written for scene `{}`, not the scene of {}: `{}` here, `{}` there",
                self.scene().map(|s| s.scene.name).unwrap_or_default(),
                file.display(),
                a.trim(),
                b.trim()
            )),
        ))
    }

    /// The scene to resume with: the stored one with `overrides` applied; only keys listed in
    /// [`RESUME_KEYS`] are accepted (others change the physics and are refused).
    pub fn load_scene(&self, overrides: &[String]) -> Result<LoadedScene> {
        for o in overrides {
            let key = o.split_once('=').map(|(k, _)| k.trim()).unwrap_or(o);
            let ok = RESUME_KEYS.iter().any(|&k| {
                if let Some(table) = k.strip_suffix('.') {
                    key.starts_with(k) || key == table
                } else {
                    key == k
                }
            });
            if !ok {
                return Err(Error::config(
                    &self.path,
                    key,
                    format!(
                        "cannot be changed on resume: it would change the physics of the run (allowed: {})",
                        RESUME_KEYS
                            .iter()
                            .map(|k| if k.ends_with('.') { format!("{k}*") } else { k.to_string() })
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                ));
            }
        }
        let file = self.scene_file()?;
        let loaded = crate::config::load_str(self.scene_toml()?, &file, overrides)?;
        if loaded.scene.time.t_end < self.header.t {
            return Err(Error::config(
                &self.path,
                "time.t_end",
                format!(
                    "must not be before the checkpoint's time t = {:e}, got {:e}",
                    self.header.t, loaded.scene.time.t_end
                ),
            ));
        }
        self.check_scene(&loaded.scene, &file)?;
        Ok(loaded)
    }

    /// A human-readable description: header, section table, checksum.
    pub fn inspect(&self) -> String {
        use std::fmt::Write as _;
        let h = &self.header;
        let mut s = String::new();
        let cv = String::from_utf8_lossy(&h.crate_version);
        let _ = writeln!(s, "checkpoint {}", self.path.display());
        let _ = writeln!(
            s,
            "  format version {}, written by jetsph {}, {} bytes",
            h.version,
            cv.trim_end_matches('\0'),
            h.file_bytes
        );
        let _ = writeln!(s, "  rank {} of {}", h.rank, h.ranks);
        let _ = writeln!(
            s,
            "  step {} ({} rejected), t = {:e}, last step limited by {}",
            h.step,
            h.rejected,
            h.t,
            LIMITERS.get(h.last_limiter as usize).unwrap_or(&"?")
        );
        let ctrl = if h.flags & FLAG_DT_CTRL != 0 {
            format!("{:e}", h.dt_ctrl)
        } else {
            "none".into()
        };
        let rng = if h.flags & FLAG_RNG != 0 {
            format!("{:#x}", h.rng_state)
        } else {
            "none".into()
        };
        let _ = writeln!(s, "  controller step {ctrl}, RNG state {rng}");
        let _ = writeln!(
            s,
            "  particles {}, next id {}, injected mass {:e} kg",
            h.particles, h.next_id, h.injected_mass
        );
        let _ = writeln!(
            s,
            "  next snapshot {} at t = {:e}; scene hash {:#018x}",
            h.snapshot_index, h.next_snapshot, h.scene_hash
        );
        match self.read_table() {
            Ok(secs) => {
                let _ = writeln!(s, "  sections ({}):", secs.len());
                let _ = writeln!(
                    s,
                    "    {:<16} {:>5} {:>5} {:>12} {:>12} {:>12}",
                    "name", "type", "comp", "offset", "bytes", "count"
                );
                for x in &secs {
                    let _ = writeln!(
                        s,
                        "    {:<16} {:>5} {:>5} {:>12} {:>12} {:>12}",
                        x.name(),
                        x.elem_name(),
                        x.components,
                        x.offset,
                        x.bytes,
                        x.count
                    );
                }
            }
            Err(e) => {
                let _ = writeln!(s, "  sections: {e}");
            }
        }
        match self.verify_checksum() {
            Ok(()) => {
                let _ = writeln!(s, "  checksum: ok (CRC-32)");
            }
            Err(e) => {
                let _ = writeln!(s, "  checksum: FAILED: {e}");
            }
        }
        s
    }
}

/// A path to a checkpoint, or a folder whose `index.toml` names the newest one.
pub fn resolve(path: &Path) -> Result<PathBuf> {
    if !path.is_dir() {
        return Ok(path.to_path_buf());
    }
    let idx = path.join("index.toml");
    let text = std::fs::read_to_string(&idx).map_err(|e| Error::io(&idx, e))?;
    let t: toml::Table = text.parse().map_err(|e: toml::de::Error| Error::Output {
        path: idx.clone(),
        reason: e.message().to_string(),
    })?;
    let name = t
        .get("latest")
        .and_then(|v| v.as_str())
        .ok_or_else(|| Error::Output {
            path: idx.clone(),
            reason: "no `latest` entry".into(),
        })?;
    Ok(path.join(name))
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
    c.checkpoint = CheckpointConfig::default();
    c.resolved_toml()
}

impl Simulation {
    /// Continue from a checkpoint: the simulation `loaded` sets up (physics, boundaries,
    /// evaluator), with every particle column and every piece of time-loop state replaced by
    /// the checkpoint's. The checkpoint must belong to `loaded`'s scene (same physics, same
    /// columns). The right-hand-side counters restart from zero.
    pub fn from_checkpoint(loaded: &LoadedScene, ck: &Checkpoint) -> Result<Simulation> {
        ck.check_scene(&loaded.scene, &loaded.file)?;
        let mut sim = Simulation::new(loaded)?;
        let fields = sim.store.fields();
        let mismatch = |r: String| fault(&ck.path, Fault::SceneMismatch(r));
        for s in &ck.sections {
            if let Some(name) = s.name().strip_prefix("col.") {
                if !fields.iter().any(|f| f.name() == name) {
                    return Err(mismatch(format!(
                        "column `{name}` is in the checkpoint but not in the scene"
                    )));
                }
            }
        }
        let h = &ck.header;
        let n = usize::try_from(h.particles)
            .map_err(|_| mismatch(format!("{} particles", h.particles)))?;
        let mut store = ParticleStore::new(n, &fields);
        for &f in &fields {
            let name = format!("col.{}", f.name());
            if !ck.sections.iter().any(|s| s.name() == name) {
                return Err(mismatch(format!(
                    "the scene needs column `{}`, the checkpoint has none",
                    f.name()
                )));
            }
            match FIELDS[f as usize].elem {
                ElemType::F64 => store.get_mut(f).copy_from_slice(ck.f64s(&name)?),
                ElemType::U64 => store.col_mut(f).u64_mut().copy_from_slice(ck.u64s(&name)?),
            }
        }
        debug_assert!(fields.contains(&Field::Id));
        sim.store = store;
        sim.t = h.t;
        sim.step = h.step;
        sim.rejected = h.rejected;
        sim.dts = ck.f64s("dts")?.to_vec();
        sim.dt_ctrl = (h.flags & FLAG_DT_CTRL != 0).then_some(h.dt_ctrl);
        sim.next_id = h.next_id;
        sim.injected_mass = h.injected_mass;
        let i = h.initial;
        sim.initial = Totals {
            mass: i[0],
            momentum: [i[1], i[2], i[3]],
            momentum_scale: i[4],
            energy: i[5],
            energy_scale: i[6],
        };
        sim.last_limiter = LIMITERS.get(h.last_limiter as usize).unwrap_or(&"cfl");
        sim.eval.stats = Default::default();
        Ok(sim)
    }
}

/// When a run writes checkpoints, where, and which it keeps.
pub struct Schedule {
    cfg: CheckpointConfig,
    /// Folder of the checkpoints.
    pub dir: PathBuf,
    t0: f64,
    next_time: f64,
    last_wall: Instant,
    last: Option<(u64, PathBuf)>,
    written: VecDeque<PathBuf>,
    verbose: bool,
}

impl Schedule {
    /// The schedule of a run writing under `out`, now at time `t` (on resume: the checkpoint's).
    pub fn new(out: &Path, scene: &Scene, t: f64, verbose: bool) -> Self {
        let cfg = scene.checkpoint.clone();
        let mut s = Schedule {
            dir: out.join(&cfg.dir),
            cfg,
            t0: scene.time.t_start,
            next_time: f64::INFINITY,
            last_wall: Instant::now(),
            last: None,
            written: VecDeque::new(),
            verbose,
        };
        s.set_next_time(t);
        s
    }

    fn set_next_time(&mut self, t: f64) {
        let iv = self.cfg.interval_time;
        self.next_time = if iv > 0.0 {
            self.t0 + iv * (((t - self.t0) / iv).floor() + 1.0)
        } else {
            f64::INFINITY
        };
    }

    /// File name of the checkpoint of `step` (rank 0).
    pub fn file_name(step: u64) -> String {
        format!("ckpt_{step:010}.jsph")
    }

    /// Whether an interval (steps, simulated time, wall clock) asks for a checkpoint now.
    pub fn due(&self, sim: &Simulation) -> bool {
        let c = &self.cfg;
        (c.interval_steps > 0 && sim.step.is_multiple_of(c.interval_steps))
            || sim.t >= self.next_time
            || (c.interval_wall_s > 0.0
                && self.last_wall.elapsed().as_secs_f64() >= c.interval_wall_s)
    }

    /// Whether a checkpoint is due at the end of the run.
    pub fn at_end(&self) -> bool {
        self.cfg.at_end
    }

    /// Write the checkpoint of the current step (once per step: a second call returns the
    /// first file), update `index.toml`, and delete the oldest beyond `keep`.
    pub fn write(&mut self, sim: &Simulation, scene_toml: &str, run: &RunState) -> Result<PathBuf> {
        if let Some((step, p)) = &self.last {
            if *step == sim.step {
                return Ok(p.clone());
            }
        }
        std::fs::create_dir_all(&self.dir).map_err(|e| Error::io(&self.dir, e))?;
        let name = Self::file_name(sim.step);
        let path = self.dir.join(&name);
        let t0 = Instant::now();
        let bytes = write(&path, &State::of(sim, scene_toml, run))?;
        if self.verbose {
            eprintln!(
                "checkpoint: step {}, t = {:.4e}: {} ({:.1} MB, {:.0} ms)",
                sim.step,
                sim.t,
                path.display(),
                bytes as f64 / 1e6,
                t0.elapsed().as_secs_f64() * 1e3
            );
        }
        let idx = format!(
            "# jetsph checkpoint index: the newest good checkpoint (one file per rank)\nlatest = \"{name}\"\nstep = {}\nt = {:e}\nranks = 1\nfiles = [\"{name}\"]\n",
            sim.step, sim.t
        );
        let ip = self.dir.join("index.toml");
        let it = self.dir.join(".index.toml.tmp");
        std::fs::write(&it, idx).map_err(|e| Error::io(&it, e))?;
        std::fs::rename(&it, &ip).map_err(|e| Error::io(&ip, e))?;
        self.written.retain(|p| p != &path);
        self.written.push_back(path.clone());
        while self.written.len() > self.cfg.keep {
            if let Some(old) = self.written.pop_front() {
                let _ = std::fs::remove_file(old);
            }
        }
        self.last = Some((sim.step, path.clone()));
        self.last_wall = Instant::now();
        self.set_next_time(sim.t);
        Ok(path)
    }
}

/// Whether [`STOP`] was set (by a signal): the run should write a checkpoint and stop.
pub fn stop_requested() -> bool {
    STOP.load(Ordering::SeqCst)
}

/// Install the SIGINT/SIGTERM handlers of the command line: the first signal sets [`STOP`],
/// a second one exits at once with [`EXIT_ABORTED`] (a checkpoint being written is left as a
/// temporary file; the last good one stays in place).
pub fn install_signal_handlers() -> std::io::Result<()> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    for sig in [SIGINT, SIGTERM] {
        // order matters: the shutdown checks the flag before the second handler sets it
        signal_hook::flag::register_conditional_shutdown(sig, EXIT_ABORTED, &STOP)?;
        signal_hook::flag::register(sig, &STOP)?;
    }
    Ok(())
}
