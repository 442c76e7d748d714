//! What `jetsph resume` continues from: one checkpoint file holding the whole state (a serial
//! run's, or one written before per-rank sets existed), or a per-rank set named by its
//! manifest. A rank opens only what it needs: on the writer's rank count its own piece
//! (mapped), on another rank count the metadata of one piece (streamed).

use super::format::{fault, Header};
use super::piece::PieceFile;
use super::read::{check_scene_of, load_scene_of, parse_scene, resolve, run_state_of};
use super::set::{Manifest, MANIFEST};
use super::{Checkpoint, RunState};
use crate::config::{LoadedScene, Scene};
use crate::domain::Comm;
use crate::error::{Fault, Result};
use crate::sim::Simulation;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A checkpoint to resume from.
pub enum Source {
    /// One file holding the whole state.
    File(Box<Checkpoint>),
    /// A per-rank set.
    Set(Box<SetSource>),
}

/// A per-rank set opened by one rank of the resuming run.
pub struct SetSource {
    /// The manifest file.
    pub manifest_path: PathBuf,
    /// The set's folder.
    pub dir: PathBuf,
    /// The manifest.
    pub manifest: Manifest,
    /// The header of the piece the metadata comes from (step, time, controller state, …: the
    /// same in every piece; the particle count and running sums are that piece's).
    pub header: Header,
    /// The piece the metadata comes from.
    pub meta_path: PathBuf,
    scene_toml: String,
    scene_file: PathBuf,
    pvd: String,
    /// This rank's own piece, mapped and checked against the manifest (a resume on the
    /// writer's rank count); `None` on another rank count.
    pub own: Option<Checkpoint>,
    /// On another rank count: the piece the metadata came from (its index), already checked.
    pub(super) meta_piece: Option<(usize, PieceFile)>,
}

/// The file `path` names: a checkpoint file, a set's manifest, a set's folder (its
/// manifest) or a checkpoint folder (the newest its `index.toml` names).
pub fn locate(path: &Path) -> Result<PathBuf> {
    if path.is_dir() && path.join(MANIFEST).is_file() {
        return Ok(path.join(MANIFEST));
    }
    let p = resolve(path)?;
    if p.is_dir() && p.join(MANIFEST).is_file() {
        return Ok(p.join(MANIFEST));
    }
    Ok(p)
}

/// Whether `path` (after [`locate`]) is a set's manifest.
pub fn is_manifest(path: &Path) -> bool {
    path.extension().is_some_and(|e| e == "toml")
}

impl Source {
    /// Open `path` (see [`locate`]) for rank `rank` of a run on `size` ranks and check what
    /// this rank reads: the whole file; or the manifest and, on the writer's rank count, this
    /// rank's piece (mapped; length, CRC-32, rank and step against the manifest), on another
    /// rank count the piece `rank mod ranks` (streamed) for the metadata.
    pub fn open(path: &Path, rank: usize, size: usize) -> Result<Self> {
        let p = locate(path)?;
        if !is_manifest(&p) {
            let peek = Checkpoint::read(&p)?;
            if peek.header.ranks > 1 {
                let m = p.parent().unwrap_or(Path::new(".")).join(MANIFEST);
                return Err(fault(
                    &p,
                    Fault::Format(format!(
                        "rank {} of a {}-rank checkpoint set: resume from its manifest {}",
                        peek.header.rank,
                        peek.header.ranks,
                        m.display()
                    )),
                ));
            }
            return Checkpoint::open(&p).map(|c| Source::File(Box::new(c)));
        }
        let manifest = Manifest::read(&p)?;
        let dir = p.parent().unwrap_or(Path::new(".")).to_path_buf();
        let ranks = manifest.ranks as usize;
        if size == ranks {
            let e = &manifest.pieces[rank];
            let piece = dir.join(&e.file);
            let own = Checkpoint::open_as(&piece, rank as u32, manifest.ranks)?;
            let h = &own.header;
            let what = if h.file_bytes != e.bytes {
                Some(format!(
                    "{} bytes, the manifest lists {}",
                    h.file_bytes, e.bytes
                ))
            } else if own.stored_crc() != e.crc32 {
                Some(format!(
                    "CRC-32 {:#010x}, the manifest lists {:#010x}",
                    own.stored_crc(),
                    e.crc32
                ))
            } else if h.step != manifest.step || h.particles != e.particles {
                Some(format!("step {}, {} particles", h.step, h.particles))
            } else if manifest.scene_hash() != Some(h.scene_hash) {
                Some(format!("scene hash {:#018x}", h.scene_hash))
            } else {
                None
            };
            if let Some(w) = what {
                return Err(fault(
                    &piece,
                    Fault::Format(format!(
                        "{w}: not the piece {} lists (a damaged or replaced piece)",
                        p.display()
                    )),
                ));
            }
            let (scene_toml, scene_file, pvd) = (
                own.scene_toml()?.to_string(),
                own.scene_file()?,
                own.text("pvd")?.to_string(),
            );
            return Ok(Source::Set(Box::new(SetSource {
                manifest_path: p,
                dir,
                header: own.header,
                meta_path: own.path.clone(),
                scene_toml,
                scene_file,
                pvd,
                manifest,
                own: Some(own),
                meta_piece: None,
            })));
        }
        let k = rank % ranks;
        let e = &manifest.pieces[k];
        let meta = PieceFile::open(&dir.join(&e.file), e, &manifest)?;
        let scene_toml = meta.text("scene")?;
        if super::fnv1a64(scene_toml.as_bytes()) != meta.header.scene_hash {
            return Err(fault(
                &meta.path,
                Fault::Format("the scene does not match its hash in the header".into()),
            ));
        }
        Ok(Source::Set(Box::new(SetSource {
            scene_file: PathBuf::from(meta.text("scene_file")?),
            pvd: meta.text("pvd")?,
            scene_toml,
            header: meta.header,
            meta_path: meta.path.clone(),
            manifest_path: p,
            dir,
            manifest,
            own: None,
            meta_piece: Some((k, meta)),
        })))
    }

    /// The checkpoint file, or the set's manifest.
    pub fn path(&self) -> &Path {
        match self {
            Source::File(c) => &c.path,
            Source::Set(s) => &s.manifest_path,
        }
    }

    /// A header with the step, time and time-loop state.
    pub fn header(&self) -> &Header {
        match self {
            Source::File(c) => &c.header,
            Source::Set(s) => &s.header,
        }
    }

    /// The scene to resume with ([`Checkpoint::load_scene`]).
    pub fn load_scene(&self, overrides: &[String]) -> Result<LoadedScene> {
        match self {
            Source::File(c) => c.load_scene(overrides),
            Source::Set(s) => load_scene_of(
                &s.manifest_path,
                &s.scene_toml,
                &s.scene_file,
                s.header.t,
                overrides,
            ),
        }
    }

    /// The stored scene.
    pub fn scene(&self) -> Result<Scene> {
        match self {
            Source::File(c) => c.scene(),
            Source::Set(s) => parse_scene(&s.meta_path, &s.scene_toml),
        }
    }

    /// The run's output schedule.
    pub fn run_state(&self) -> Result<RunState> {
        match self {
            Source::File(c) => c.run_state(),
            Source::Set(s) => run_state_of(&s.meta_path, &s.header, &s.pvd),
        }
    }

    /// The output folder a resume writes to by default: the one holding the checkpoint
    /// folder (`OUT/checkpoints/ckpt_N.jsph` or `OUT/checkpoints/ckpt_N/manifest.toml`).
    pub fn default_out(&self) -> PathBuf {
        let up = match self {
            Source::File(_) => 2,
            Source::Set(_) => 3,
        };
        let mut p = self.path().to_path_buf();
        for _ in 0..up {
            p = p.parent().map(Path::to_path_buf).unwrap_or_default();
        }
        if p.as_os_str().is_empty() {
            PathBuf::from(".")
        } else {
            p
        }
    }

    /// The simulation continuing from this checkpoint on the ranks of `comm` (`None`: this
    /// process alone). A set restores each rank's part with its decomposition in place
    /// (collective over `comm`); a single file gives the whole state, which the run then
    /// decomposes as a fresh one.
    pub fn restore(&self, loaded: &LoadedScene, comm: Option<Arc<dyn Comm>>) -> Result<Simulation> {
        match self {
            Source::File(c) => super::restore(loaded, c),
            Source::Set(s) => {
                check_scene_of(&s.meta_path, &s.scene_toml, &loaded.scene, &loaded.file)?;
                // the writer's rank count and rank grid: each rank its own piece; another
                // count or grid (`run.rank_grid` changed on resume): decomposed anew
                let size = comm.as_ref().map_or(1, |c| c.size());
                let grid = crate::domain::resolve_grid(
                    loaded.scene.run.rank_grid.as_deref(),
                    size,
                    loaded.scene.dim(),
                )
                .map_err(|why| crate::Error::config(&loaded.file, "run.rank_grid", why))?;
                match &s.own {
                    Some(own) if size == 1 || super::restore::piece_grid(own, size) == grid => {
                        super::restore::restore_own(loaded, own, comm)
                    }
                    _ => super::spread::restore_spread(loaded, s, comm, grid),
                }
            }
        }
    }
}
