//! What the binary was compiled for against what the running CPU has. `jetsph info` prints
//! both; `main` refuses to run a build whose instructions this CPU lacks, which would otherwise
//! die with SIGILL (illegal instruction) at its first SIMD loop.

/// One x86 instruction-set feature: whether the binary was compiled with it and whether the
/// CPU running it has it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Feature {
    /// Rust's name of the feature (`target_feature`, `is_x86_feature_detected!`).
    pub name: &'static str,
    /// Enabled at compile time (`-C target-cpu=...` or `-C target-feature=...`).
    pub compiled: bool,
    /// Reported by this CPU (CPUID, via `std::arch::is_x86_feature_detected!`).
    pub cpu: bool,
}

/// Whether this CPU (and its OS, for the AVX register states) has feature `name`, read from
/// CPUID and XGETBV directly: `is_x86_feature_detected!` answers `true` without asking the CPU
/// for a feature enabled at compile time, which is exactly the case to catch here.
#[cfg(target_arch = "x86_64")]
pub fn on_cpu(name: &str) -> bool {
    use std::arch::x86_64::{__cpuid, __cpuid_count, _xgetbv};
    #[allow(unused_unsafe)]
    // SAFETY: CPUID exists on every x86-64 CPU; leaves above the reported maximum are not read.
    let (l1, l7, e1) = unsafe {
        let max = __cpuid(0).eax;
        let emax = __cpuid(0x8000_0000).eax;
        let l1 = __cpuid(1);
        let l7 = if max >= 7 { __cpuid_count(7, 0).ebx } else { 0 };
        let e1 = if emax >= 0x8000_0001 {
            __cpuid(0x8000_0001).ecx
        } else {
            0
        };
        (l1, l7, e1)
    };
    let bit = |r: u32, b: u32| r >> b & 1 == 1;
    let osxsave = bit(l1.ecx, 27);
    // SAFETY: XGETBV is available when the OS set OSXSAVE (checked first).
    let xcr0 = if osxsave { unsafe { _xgetbv(0) } } else { 0 };
    let avx_os = xcr0 & 0b110 == 0b110; // XMM and YMM state
    let avx512_os = avx_os && xcr0 & 0b1110_0000 == 0b1110_0000; // opmask, ZMM state
    match name {
        "cmpxchg16b" => bit(l1.ecx, 13),
        "popcnt" => bit(l1.ecx, 23),
        "sse3" => bit(l1.ecx, 0),
        "sse4.1" => bit(l1.ecx, 19),
        "sse4.2" => bit(l1.ecx, 20),
        "ssse3" => bit(l1.ecx, 9),
        "avx" => avx_os && bit(l1.ecx, 28),
        "avx2" => avx_os && bit(l7, 5),
        "bmi1" => bit(l7, 3),
        "bmi2" => bit(l7, 8),
        "f16c" => avx_os && bit(l1.ecx, 29),
        "fma" => avx_os && bit(l1.ecx, 12),
        "lzcnt" => bit(e1, 5),
        "movbe" => bit(l1.ecx, 22),
        "avx512f" => avx512_os && bit(l7, 16),
        "avx512dq" => avx512_os && bit(l7, 17),
        "avx512cd" => avx512_os && bit(l7, 28),
        "avx512bw" => avx512_os && bit(l7, 30),
        "avx512vl" => avx512_os && bit(l7, 31),
        _ => false,
    }
}

/// Off x86-64 none of these features exists, nor can one be compiled in.
#[cfg(not(target_arch = "x86_64"))]
pub fn on_cpu(_name: &str) -> bool {
    false
}

macro_rules! features {
    ($($f:tt),* $(,)?) => {
        vec![$(Feature { name: $f, compiled: cfg!(target_feature = $f), cpu: on_cpu($f) }),*]
    };
}

/// The features that the levels x86-64-v2, -v3 and -v4 add to the baseline, in that order.
pub fn features() -> Vec<Feature> {
    features!(
        "cmpxchg16b",
        "popcnt",
        "sse3",
        "sse4.1",
        "sse4.2",
        "ssse3", // v2
        "avx",
        "avx2",
        "bmi1",
        "bmi2",
        "f16c",
        "fma",
        "lzcnt",
        "movbe", // v3
        "avx512f",
        "avx512bw",
        "avx512cd",
        "avx512dq",
        "avx512vl", // v4
    )
}

/// The highest x86-64 micro-architecture level whose features all satisfy `has`.
pub fn level(has: impl Fn(&str) -> bool) -> &'static str {
    let all = |names: &[&str]| names.iter().all(|n| has(n));
    let v2 = all(&["cmpxchg16b", "popcnt", "sse3", "sse4.1", "sse4.2", "ssse3"]);
    let v3 = v2
        && all(&[
            "avx", "avx2", "bmi1", "bmi2", "f16c", "fma", "lzcnt", "movbe",
        ]);
    let v4 = v3 && all(&["avx512f", "avx512bw", "avx512cd", "avx512dq", "avx512vl"]);
    match (v2, v3, v4) {
        (_, _, true) => "x86-64-v4",
        (_, true, _) => "x86-64-v3",
        (true, _, _) => "x86-64-v2",
        _ => "x86-64",
    }
}

/// The level of `fs` as compiled (`cpu == false`) or as this CPU has it (`cpu == true`).
pub fn level_of(fs: &[Feature], cpu: bool) -> &'static str {
    level(|n| {
        fs.iter()
            .any(|f| f.name == n && if cpu { f.cpu } else { f.compiled })
    })
}

/// Features compiled in that this CPU lacks (the instructions that would raise SIGILL).
pub fn missing(fs: &[Feature]) -> Vec<&'static str> {
    fs.iter()
        .filter(|f| f.compiled && !f.cpu)
        .map(|f| f.name)
        .collect()
}

/// The warning for a build this CPU cannot run, or `None` when it can.
pub fn lacking_warning(fs: &[Feature]) -> Option<String> {
    let m = missing(fs);
    (!m.is_empty()).then(|| {
        format!(
            "WARNING: this binary was built for {} but this CPU lacks {}: it would die with an \
             illegal instruction (SIGILL); rebuild on this node with RUSTFLAGS=\"-C \
             target-cpu=native\" or use the default (x86-64-v3) build",
            level_of(fs, false),
            m.join(", ")
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn f(name: &'static str, compiled: bool, cpu: bool) -> Feature {
        Feature {
            name,
            compiled,
            cpu,
        }
    }

    #[test]
    fn levels_follow_their_feature_sets() {
        let v3 = [
            "cmpxchg16b",
            "popcnt",
            "sse3",
            "sse4.1",
            "sse4.2",
            "ssse3",
            "avx",
            "avx2",
            "bmi1",
            "bmi2",
            "f16c",
            "fma",
            "lzcnt",
            "movbe",
        ];
        assert_eq!(level(|n| v3.contains(&n)), "x86-64-v3");
        assert_eq!(level(|n| v3[..6].contains(&n)), "x86-64-v2");
        assert_eq!(
            level(|n| v3.contains(&n) || n.starts_with("avx512")),
            "x86-64-v4"
        );
        // AVX-512F alone without the rest of v4 is still v3
        assert_eq!(level(|n| v3.contains(&n) || n == "avx512f"), "x86-64-v3");
        assert_eq!(level(|n| n != "fma" && v3.contains(&n)), "x86-64-v2");
        assert_eq!(level(|_| false), "x86-64");
    }

    #[test]
    fn warning_names_exactly_the_missing_features() {
        let fs = [
            f("avx2", true, true),
            f("avx512f", true, false),
            f("avx512vl", true, false),
            f("fma", false, false),
        ];
        assert_eq!(missing(&fs), vec!["avx512f", "avx512vl"]);
        let w = lacking_warning(&fs).expect("a warning");
        assert!(w.contains("lacks avx512f, avx512vl:"), "{w}");
        assert!(w.contains("SIGILL"), "{w}");
        assert_eq!(lacking_warning(&fs[..1]), None);
        assert_eq!(lacking_warning(&fs[3..]), None);
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn cpuid_agrees_with_std_where_std_asks_the_cpu() {
        // `is_x86_feature_detected!` asks the CPU only for features not compiled in
        macro_rules! agree {
            ($($f:tt),*) => {$(
                if !cfg!(target_feature = $f) {
                    assert_eq!(on_cpu($f), std::arch::is_x86_feature_detected!($f), $f);
                }
            )*};
        }
        agree!(
            "cmpxchg16b",
            "popcnt",
            "sse3",
            "sse4.1",
            "sse4.2",
            "ssse3",
            "avx",
            "avx2",
            "bmi1",
            "bmi2",
            "f16c",
            "fma",
            "lzcnt",
            "movbe",
            "avx512f",
            "avx512bw",
            "avx512cd",
            "avx512dq",
            "avx512vl"
        );
        assert!(!on_cpu("no such feature"));
    }

    #[test]
    fn this_build_runs_on_this_cpu() {
        // the test binary got this far, so whatever it was compiled for is present; a
        // detection that reports a compiled-in feature missing here is wrong
        let fs = features();
        assert_eq!(missing(&fs), Vec::<&str>::new(), "{fs:?}");
        assert_eq!(
            fs.iter().find(|f| f.name == "avx512f").map(|f| f.compiled),
            Some(cfg!(target_feature = "avx512f"))
        );
    }
}
