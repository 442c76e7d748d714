//! What `jetsph info` says about the CPU level the binary was built for and the CPU running it
//! (issue 16, item 2), and `tools/target_cpu_compare`'s table on its own fixture.

use crate::util::jetsph;

#[test]
fn info_names_the_build_level_and_this_cpu() {
    let out = jetsph(&["info"]);
    let s = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{s}");
    let avx512 = cfg!(target_feature = "avx512f");
    let built = s
        .lines()
        .find(|l| l.starts_with("built for: "))
        .expect("built for line");
    assert!(
        built.contains(if avx512 {
            "AVX-512F yes"
        } else {
            "AVX-512F no"
        }),
        "{built}"
    );
    assert_eq!(
        built.contains("x86-64-v3"),
        cfg!(target_feature = "avx2") && !avx512,
        "{built}"
    );
    assert!(s.lines().any(|l| l.starts_with("this CPU: x86-64")), "{s}");
    // this test binary runs here, so nothing compiled in can be missing
    assert!(!s.contains("WARNING"), "{s}");
    let f64x8 = s
        .lines()
        .find(|l| l.contains("lane f64x8"))
        .expect("f64x8 lane");
    assert_eq!(f64x8.contains("AVX-512"), avx512, "{f64x8}");
}

#[test]
fn target_cpu_compare_self_test_passes() {
    crate::util::python_self_test("target_cpu_compare");
}
