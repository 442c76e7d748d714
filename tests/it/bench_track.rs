//! `tools/bench_track`'s parser, CSV history and ratios on its own fixture (`--self-test`: no
//! benchmark runs, well under a second), so a change of criterion's layout or of the CSV shows.

#[test]
fn bench_track_self_test_passes() {
    crate::util::python_self_test("bench_track");
}
