//! `tools/bench_track`'s parser, CSV history and ratios on its own fixture (`--self-test`: no
//! benchmark runs, well under a second), so a change of criterion's layout or of the CSV shows.

use crate::util::root;
use std::process::Command;

#[test]
fn bench_track_self_test_passes() {
    let out = Command::new("python3")
        .arg(root().join("tools/bench_track"))
        .arg("--self-test")
        .output()
        .expect("cannot start python3");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success() && stdout.contains("self-test: ok"),
        "tools/bench_track --self-test failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
