//! Helpers the integration modules share: the crate root, a fresh scratch folder, and the
//! built binary.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The crate's root folder (scene files are named relative to it).
pub fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// An empty scratch folder `name` under the test target's temporary folder.
pub fn tmp(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Run the built binary with `args` (no `RUST_BACKTRACE`, so a panic would say so).
pub fn jetsph(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_jetsph"))
        .args(args)
        .env_remove("RUST_BACKTRACE")
        .output()
        .expect("cannot start the jetsph binary")
}
