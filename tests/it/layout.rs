//! The shape of the project (issue 14): no import cycle between top-level modules, physics below
//! the sweep, no source file over 800 lines, no environment variable read outside `main.rs`, a
//! short README whose links resolve, no unused dependency.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Every `.rs` file under `src/`.
fn sources() -> Vec<PathBuf> {
    fn walk(d: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|x| x == "rs") {
                out.push(p);
            }
        }
    }
    let mut v = Vec::new();
    walk(&Path::new(env!("CARGO_MANIFEST_DIR")).join("src"), &mut v);
    v.sort();
    v
}

/// The file's code without comments and without its `#[cfg(test)]` part; `None` for a unit-test
/// file (`tests.rs`).
fn code(p: &Path) -> Option<String> {
    if p.file_name().is_some_and(|f| f == "tests.rs") {
        return None;
    }
    let s = std::fs::read_to_string(p).unwrap();
    let s = match s.find("#[cfg(test)]") {
        Some(k) => &s[..k],
        None => &s[..],
    };
    Some(
        s.lines()
            .map(|l| match l.find("//") {
                Some(k) => &l[..k],
                None => l,
            })
            .collect::<Vec<_>>()
            .join("\n"),
    )
}

/// The top-level module a file belongs to (`sim` for `src/sim/step.rs`).
fn top(p: &Path) -> String {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let rel = p.strip_prefix(&src).unwrap();
    let first = rel
        .components()
        .next()
        .unwrap()
        .as_os_str()
        .to_string_lossy();
    first.trim_end_matches(".rs").to_string()
}

/// Top-level module → the top-level modules it names as `crate::…`.
fn imports() -> BTreeMap<String, BTreeSet<String>> {
    let mut g: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for p in sources() {
        let t = top(&p);
        if t == "lib" || t == "main" {
            continue;
        }
        let deps = g.entry(t.clone()).or_default();
        let Some(c) = code(&p) else { continue };
        for (k, _) in c.match_indices("crate::") {
            let name: String = c[k + 7..]
                .chars()
                .take_while(|ch| ch.is_ascii_lowercase() || *ch == '_')
                .collect();
            if !name.is_empty() && name != t {
                deps.insert(name);
            }
        }
    }
    g
}

#[test]
fn no_import_cycle_between_modules() {
    let g = imports();
    // depth-first search for a back edge
    fn visit(
        v: &str,
        g: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, u8>,
        path: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        state.insert(v.to_string(), 1);
        path.push(v.to_string());
        for w in g.get(v).into_iter().flatten() {
            if !g.contains_key(w) {
                continue;
            }
            match state.get(w.as_str()).copied().unwrap_or(0) {
                1 => {
                    let k = path.iter().position(|x| x == w).unwrap();
                    let mut cyc = path[k..].to_vec();
                    cyc.push(w.clone());
                    return Some(cyc);
                }
                0 => {
                    if let Some(c) = visit(w, g, state, path) {
                        return Some(c);
                    }
                }
                _ => {}
            }
        }
        path.pop();
        state.insert(v.to_string(), 2);
        None
    }
    let mut state = BTreeMap::new();
    assert!(g.len() > 15, "found only {} modules", g.len());
    for v in g.keys() {
        if state.get(v.as_str()).copied().unwrap_or(0) == 0 {
            let cyc = visit(v, &g, &mut state, &mut Vec::new());
            assert!(cyc.is_none(), "import cycle: {}", cyc.unwrap().join(" → "));
        }
    }
    // the layering docs/architecture.md states
    for (low, high) in [
        ("physics", "sweep"),
        ("pairs", "physics"),
        ("integrate", "sim"),
        ("integrate", "physics"),
    ] {
        assert!(!g[low].contains(high), "`{low}` imports `{high}`");
    }
}

#[test]
fn no_source_file_over_800_lines() {
    let long: Vec<String> = sources()
        .into_iter()
        .filter_map(|p| {
            let n = std::fs::read_to_string(&p).unwrap().lines().count();
            (n > 800).then(|| format!("{} ({n} lines)", p.display()))
        })
        .collect();
    assert!(long.is_empty(), "over 800 lines: {long:?}");
}

#[test]
fn environment_read_only_in_main() {
    let readers: Vec<String> = sources()
        .into_iter()
        .filter(|p| p.file_name().is_some_and(|f| f != "main.rs"))
        .filter(|p| code(p).is_some_and(|c| c.contains("env::var") || c.contains("env::vars")))
        .map(|p| p.display().to_string())
        .collect();
    assert!(readers.is_empty(), "environment read in {readers:?}");
}

/// README is the short entry page of issue 14 (≤ 250 lines) and each `docs/` or `tools/` file
/// it links to exists.
#[test]
fn readme_is_short_and_its_links_resolve() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    let n = readme.lines().count();
    assert!(
        n <= 250,
        "README.md has {n} lines (at most 250; the rest belongs in docs/)"
    );
    let missing: Vec<&str> = readme
        .split("](")
        .skip(1)
        .filter_map(|rest| rest.split(')').next())
        .filter(|target| !target.starts_with("http"))
        .map(|target| target.split('#').next().unwrap())
        .filter(|path| !root.join(path).exists())
        .collect();
    assert!(
        missing.is_empty(),
        "README.md links to missing files: {missing:?}"
    );
}

/// Every `[dependencies]` crate of Cargo.toml is named in `src/` (issue 14: no unused
/// dependency in `cargo tree`), and the dev-dependencies in `benches/` or `tests/`.
#[test]
fn every_dependency_is_used() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let manifest = std::fs::read_to_string(root.join("Cargo.toml")).unwrap();
    let table = |name: &str| -> Vec<String> {
        let head = format!("[{name}]");
        let Some(start) = manifest.find(&head) else {
            return Vec::new();
        };
        manifest[start + head.len()..]
            .lines()
            .take_while(|l| !l.starts_with('['))
            .filter_map(|l| l.split_once('=').map(|(k, _)| k.trim().replace('-', "_")))
            .filter(|k| !k.is_empty() && !k.starts_with('#'))
            .collect()
    };
    let text_under = |dirs: &[&str]| -> String {
        let mut all = String::new();
        for d in dirs {
            let mut stack = vec![root.join(d)];
            while let Some(p) = stack.pop() {
                if p.is_dir() {
                    stack.extend(std::fs::read_dir(&p).unwrap().map(|e| e.unwrap().path()));
                } else if p.extension().is_some_and(|e| e == "rs") {
                    all.push_str(&std::fs::read_to_string(&p).unwrap());
                }
            }
        }
        all
    };
    let named = |text: &str, krate: &str| {
        text.contains(&format!("{krate}::")) || text.contains(&format!("use {krate}"))
    };
    let src = text_under(&["src"]);
    let dev = text_under(&["benches", "tests"]);
    let deps = table("dependencies");
    assert!(deps.len() >= 10, "parsed {deps:?} from Cargo.toml");
    let unused: Vec<&String> = deps.iter().filter(|k| !named(&src, k)).collect();
    let dev_unused: Vec<String> = table("dev-dependencies")
        .into_iter()
        .filter(|k| !named(&dev, k))
        .collect();
    assert!(
        unused.is_empty(),
        "dependencies not named in src/: {unused:?}"
    );
    assert!(
        dev_unused.is_empty(),
        "dev-dependencies not named in benches/ or tests/: {dev_unused:?}"
    );
}
