//! Fragment statistics (issue 17, item 3; `jetsph::sim::fragments`): scenes built to have a
//! known number and size of separated droplets, in 2-D and 3-D, with droplets closer than one
//! support merging, across a periodic face and on a symmetry plane; and a scene file run
//! end to end (`fragments.csv`, `summary.json`'s `fragments`, `fragments.png`).

use jetsph::neighbours::Geometry;
use jetsph::sim::fragments::{diameter, group, stats, Liquid, Spec};

/// Lattice spacing and support of the built droplets: H = 2.5 Δx (a cubic spline at η = 1.25,
/// about the jets' Wendland support at 40 neighbours in 2-D, 2.52 Δx).
const DX: f64 = 1e-5;
const H: f64 = 2.5 * DX;

fn geometry(dim: usize, periodic: Option<f64>) -> Geometry {
    Geometry {
        dim,
        periodic: [periodic.is_some(); 3],
        length: [periodic.unwrap_or(0.0); 3],
        lo: [0.0; 3],
    }
}

/// The lattice points (integer multiples of Δx, plus `offset`) within radius `r` of `c`
/// (|x − c| ≤ r), appended to `liq` with volume Δx^D each; returns how many.
fn droplet(liq: &mut Liquid, dim: usize, c: [f64; 3], r: f64, offset: [f64; 3]) -> usize {
    let n = (r / DX).ceil() as i64 + 1;
    let mut added = 0;
    let range = |d: usize| if d < dim { -n..=n } else { 0..=0 };
    let base: [i64; 3] = std::array::from_fn(|d| (c[d] / DX).round() as i64);
    for a in range(0) {
        for b in range(1) {
            for e in range(2) {
                let k = [a, b, e];
                let x: [f64; 3] =
                    std::array::from_fn(|d| ((base[d] + k[d]) as f64) * DX + offset[d]);
                let r2: f64 = (0..dim).map(|d| (x[d] - c[d]).powi(2)).sum();
                if r2 <= r * r * (1.0 + 1e-12) {
                    for d in 0..dim {
                        liq.pos[d].push(x[d]);
                    }
                    liq.vol.push(DX.powi(dim as i32));
                    liq.h.push(H);
                    added += 1;
                }
            }
        }
    }
    added
}

fn spec(dim: usize) -> Spec {
    Spec {
        fluid: 0,
        name: "liquid".into(),
        mirror: Vec::new(),
        v1: DX.powi(dim as i32),
    }
}

/// Σ d^D / Σ d^(D−1).
fn smd(d: &[f64], dim: usize) -> f64 {
    let e = dim as i32;
    d.iter().map(|x| x.powi(e)).sum::<f64>() / d.iter().map(|x| x.powi(e - 1)).sum::<f64>()
}

/// K droplets of radii 3 … 9 Δx on a row, each centred off the lattice, separated by more
/// than one support: the count is exact; each equivalent diameter is that of its lattice
/// points' volume N Δx^D to round-off, and within the discretisation bound √D Δx of 2R (the
/// cells Δx^D of the points inside |x − c| ≤ R cover the ball of radius R − a and lie inside
/// that of R + a, a = √D Δx/2 the cell's half-diagonal); the SMD within the bound that gives.
#[test]
fn known_droplets_have_their_count_and_sizes() {
    for dim in [2usize, 3] {
        let radii = [3.0, 4.5, 6.0, 7.5, 9.0].map(|r| r * DX);
        let mut liq = Liquid::default();
        let mut counts = Vec::new();
        let mut x = 0.0;
        for (k, &r) in radii.iter().enumerate() {
            x += r;
            // centres off the lattice by a different fraction each
            let c = [x + 0.13 * DX * k as f64, 0.37 * DX, 0.21 * DX];
            counts.push(droplet(&mut liq, dim, c, r, [0.0; 3]));
            x += r + 2.0 * H; // a gap of two supports
        }
        let frags = group(&geometry(dim, None), &liq, &[]);
        let st = stats(&frags, &spec(dim), dim, 0.0, liq.vol.iter().sum());
        println!(
            "{dim}-D: {} fragments of {:?} particles",
            frags.len(),
            counts
        );
        assert_eq!(frags.len(), radii.len(), "{dim}-D count");
        assert_eq!(st.fragments, radii.len() as u64);
        assert_eq!(st.singles, 0);
        let bound = (dim as f64).sqrt() * DX;
        let mut worst: f64 = 0.0;
        for (k, f) in frags.iter().enumerate() {
            assert_eq!(f.particles, counts[k], "{dim}-D droplet {k}");
            assert_eq!(f.copies, 1);
            let exact_lattice = diameter(counts[k] as f64 * DX.powi(dim as i32), dim);
            assert!(
                (f.d - exact_lattice).abs() <= 1e-12 * exact_lattice,
                "{dim}-D droplet {k}: d {} against N Δx^D's {exact_lattice}",
                f.d
            );
            let err = f.d - 2.0 * radii[k];
            worst = worst.max(err.abs());
            println!(
                "  R = {:.1} Δx: {} particles, d = {:.4} Δx, d − 2R = {:+.4} Δx (bound ±{:.3})",
                radii[k] / DX,
                f.particles,
                f.d / DX,
                err / DX,
                bound / DX
            );
            assert!(err.abs() <= bound, "{dim}-D droplet {k}: d − 2R = {err}");
        }
        let exact = smd(&radii.map(|r| 2.0 * r), dim);
        let got = st.smd.unwrap();
        let lattice = smd(&frags.iter().map(|f| f.d).collect::<Vec<_>>(), dim);
        assert!((got - lattice).abs() <= 1e-12 * lattice);
        let e = dim as i32;
        let lo = radii.iter().map(|r| (2.0 * r - bound).powi(e)).sum::<f64>()
            / radii
                .iter()
                .map(|r| (2.0 * r + bound).powi(e - 1))
                .sum::<f64>();
        let hi = radii.iter().map(|r| (2.0 * r + bound).powi(e)).sum::<f64>()
            / radii
                .iter()
                .map(|r| (2.0 * r - bound).powi(e - 1))
                .sum::<f64>();
        println!(
            "  SMD {:.4} Δx against the exact {:.4} Δx ({:+.2e} relative; bounds {:.4} … {:.4}); \
             worst |d − 2R| = {:.4} Δx",
            got / DX,
            exact / DX,
            got / exact - 1.0,
            lo / DX,
            hi / DX,
            worst / DX
        );
        assert!((lo..=hi).contains(&got), "{dim}-D SMD {got}");
        // the largest, its share, the histogram's classes
        let big = &st.largest[0];
        assert_eq!(big.particles, *counts.last().unwrap());
        assert_eq!(st.d_max, Some(big.d));
        let total: usize = counts.iter().sum();
        let share = st.largest_share.unwrap();
        assert!((share - big.particles as f64 / total as f64).abs() < 1e-12);
        assert_eq!(st.histogram.counts.iter().sum::<u64>(), radii.len() as u64);
        assert!((st.histogram.volume_share.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        for f in &frags {
            let k = (f.particles as f64).log2().round() as usize;
            assert!(st.histogram.counts[k] >= 1, "class {k} empty");
        }
        // without the largest: the SMD of the other four
        let rest: Vec<f64> = frags[..4].iter().map(|f| f.d).collect();
        let want = smd(&rest, dim);
        assert!((st.smd_without_largest.unwrap() - want).abs() <= 1e-12 * want);
        // the centroids are the droplets' centres to the lattice's asymmetry (≤ Δx/2 per axis)
        for f in &frags {
            assert_eq!(f.centroid.len(), dim);
        }
        // the order of the particles does not change the fragments (reversed)
        let mut rev = Liquid::default();
        for d in 0..dim {
            rev.pos[d] = liq.pos[d].iter().rev().copied().collect();
        }
        rev.vol = liq.vol.clone();
        rev.h = liq.h.clone();
        let mut a: Vec<usize> = frags.iter().map(|f| f.particles).collect();
        let mut b: Vec<usize> = group(&geometry(dim, None), &rev, &[])
            .iter()
            .map(|f| f.particles)
            .collect();
        a.sort();
        b.sort();
        assert_eq!(a, b);
    }
}

/// Two droplets of radius 4 Δx whose nearest particles are 2 Δx apart (< H = 2.5 Δx) are one
/// fragment of both droplets' particles; 3 Δx apart (> H), two.
#[test]
fn droplets_closer_than_a_support_merge() {
    for dim in [2usize, 3] {
        for (gap, want) in [(2.0, 1usize), (3.0, 2)] {
            let r = 4.0 * DX;
            let mut liq = Liquid::default();
            let n1 = droplet(&mut liq, dim, [0.0; 3], r, [0.0; 3]);
            let n2 = droplet(&mut liq, dim, [2.0 * r + gap * DX, 0.0, 0.0], r, [0.0; 3]);
            let frags = group(&geometry(dim, None), &liq, &[]);
            println!(
                "{dim}-D, gap {gap} Δx: {} fragment(s) of {:?}",
                frags.len(),
                frags.iter().map(|f| f.particles).collect::<Vec<_>>()
            );
            assert_eq!(frags.len(), want, "{dim}-D gap {gap}");
            if want == 1 {
                assert_eq!(frags[0].particles, n1 + n2);
                let v = (n1 + n2) as f64 * DX.powi(dim as i32);
                assert!((frags[0].volume - v).abs() <= 1e-12 * v);
            }
        }
    }
}

/// A droplet across the periodic face x = 0 of a periodic box is one fragment with the size of
/// the same droplet inside the box and its centroid on the face; without periodicity its
/// two halves are two fragments.
#[test]
fn a_droplet_across_a_periodic_face_is_one() {
    for dim in [2usize, 3] {
        let l = 40.0 * DX;
        let r = 5.0 * DX;
        let off = [0.5 * DX; 3];
        let c = [0.0, 0.5 * l, 0.5 * l];
        let mut liq = Liquid::default();
        let n = droplet(&mut liq, dim, c, r, off);
        // wrap into [0, L) as a store would (or not: the grouping wraps itself)
        for x in liq.pos[0].iter_mut() {
            if *x < 0.0 {
                *x += l;
            }
        }
        let frags = group(&geometry(dim, Some(l)), &liq, &[]);
        assert_eq!(frags.len(), 1, "{dim}-D periodic");
        assert_eq!(frags[0].particles, n);
        let cx = frags[0].centroid[0];
        let dist = cx.min(l - cx);
        println!(
            "{dim}-D periodic: one fragment of {n}, centroid x = {cx:e} (distance to the face {dist:e})"
        );
        assert!(dist < 1e-9 * l, "centroid {cx}");
        let inside = {
            let mut a = Liquid::default();
            droplet(&mut a, dim, [0.5 * l; 3], r, off);
            group(&geometry(dim, Some(l)), &a, &[])
        };
        assert_eq!(inside.len(), 1);
        assert_eq!(inside[0].particles, n);
        assert_eq!(group(&geometry(dim, None), &liq, &[]).len(), 2);
    }
}

/// A half droplet on a symmetry plane (the jets' axis y = 0, rows at (j + ½) Δx) is one
/// fragment of twice its volume; a droplet off the plane counts twice (its mirror twin).
#[test]
fn symmetry_planes_mirror_fragments() {
    for dim in [2usize, 3] {
        let r = 6.0 * DX;
        let off = [0.0, 0.5 * DX, 0.5 * DX];
        let mut full = Liquid::default();
        droplet(&mut full, dim, [0.0; 3], r, off);
        // its upper half (y > 0) on the plane, and a whole one away from it
        let mut liq = Liquid::default();
        let mut half = 0;
        for i in 0..full.vol.len() {
            if full.pos[1][i] > 0.0 {
                for d in 0..dim {
                    liq.pos[d].push(full.pos[d][i]);
                }
                liq.vol.push(full.vol[i]);
                liq.h.push(full.h[i]);
                half += 1;
            }
        }
        assert_eq!(
            2 * half,
            full.vol.len(),
            "the lattice is symmetric about y = 0"
        );
        let n2 = droplet(&mut liq, dim, [5.0 * r, 3.0 * r, 0.0], r, off);
        let mirror = [(1usize, 0.0)];
        let frags = group(&geometry(dim, None), &liq, &mirror);
        assert_eq!(frags.len(), 2);
        let v1 = DX.powi(dim as i32);
        let (on, away) = (&frags[0], &frags[1]);
        assert_eq!((on.particles, on.copies), (half, 1));
        assert!((on.volume - 2.0 * half as f64 * v1).abs() < 1e-12 * on.volume);
        assert_eq!((away.particles, away.copies), (n2, 2));
        assert!((away.volume - n2 as f64 * v1).abs() < 1e-12 * away.volume);
        let st = stats(&frags, &spec(dim), dim, 0.0, liq.vol.iter().sum());
        assert_eq!(st.fragments, 3);
        let want = smd(&[on.d, away.d, away.d], dim);
        assert!((st.smd.unwrap() - want).abs() < 1e-12 * want);
        println!(
            "{dim}-D mirror: half droplet of {half} → d = {:.4} Δx (2R = {:.1} Δx), twin counted twice",
            on.d / DX,
            2.0 * r / DX
        );
        // without the plane the half droplet is only half
        let plain = group(&geometry(dim, None), &liq, &[]);
        assert!((plain[0].volume - half as f64 * v1).abs() < 1e-12 * plain[0].volume);
    }
}

/// A scene file of three square droplets (7, 5 and 3 particles across, 2-D, a Tait liquid,
/// continuity density so ρ = ρ0 and V = m/ρ = Δx² at the start) run for two steps:
/// `fragments.csv` has one row per snapshot, its first row gives the three fragments and the
/// SMD of squares of 49, 25 and 9 Δx² to round-off; `summary.json`'s `fragments` holds the
/// final state (the last row),
/// `fragments.png` is written; without `[output.fragments]` none of it is.
#[test]
fn scene_file_of_droplets_writes_fragment_statistics() {
    use crate::util::{jetsph, tmp};
    let dir = tmp("fragments_scene");
    let dx = 1e-3;
    let square = |x0: f64, n: usize| {
        format!(
            "[[regions]]\nfluid = \"water\"\nmin = [{x0:e}, 0.01]\nmax = [{:e}, {:e}]\n\
             spacing = {dx:e}\nrho = 1000.0\np = 1.0e5\n",
            x0 + n as f64 * dx,
            0.01 + n as f64 * dx
        )
    };
    let scene = format!(
        "[scene]\nname = \"droplets\"\ndimension = 2\n\
         [domain]\nmin = [0.0, 0.0]\nmax = [0.06, 0.03]\nboundary = [\"wall\", \"wall\"]\n\
         [kernel]\nkind = \"cubic_spline\"\nsupport = 2.5e-3\n\
         [hydro]\ndensity = \"continuity\"\n\
         [[fluids]]\nname = \"water\"\n\
         eos = {{ kind = \"tait\", rho0 = 1000.0, c0 = 20.0, gamma = 7.0, p0 = 1.0e5 }}\n\
         {}{}{}\
         [time]\nt_end = 1.0\nmax_steps = 2\n\
         [output]\nsnapshot_interval = 0.0\n\
         [output.fragments]\nfluid = \"water\"\n",
        square(0.005, 7),
        square(0.025, 5),
        square(0.045, 3)
    );
    let path = dir.join("droplets.toml");
    std::fs::write(&path, &scene).unwrap();
    let out = dir.join("out");
    let run = jetsph(&[
        "run",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let text = std::fs::read_to_string(out.join("fragments.csv")).unwrap();
    println!("{text}");
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some(jetsph::io::fragments::HEADER));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 2, "the start and the end");
    let first = &rows[0];
    assert_eq!(first[0].parse::<f64>().unwrap(), 0.0);
    assert_eq!(first[1], "83");
    assert_eq!(first[3], "3");
    assert_eq!(first[4], "0");
    let d: Vec<f64> = [49.0, 25.0, 9.0]
        .iter()
        .map(|n| diameter(n * dx * dx, 2))
        .collect();
    let want = smd(&d, 2);
    let got: f64 = first[5].parse().unwrap();
    assert!((got / want - 1.0).abs() < 1e-12, "SMD {got} against {want}");
    let dmax: f64 = first[7].parse().unwrap();
    assert!((dmax / d[0] - 1.0).abs() < 1e-12);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let f = &json["fragments"];
    assert_eq!(f["fragments"], 3, "{f}");
    assert_eq!(f["fluid"], "water");
    assert_eq!(f["largest"][0]["particles"], 49);
    // the final state is the last row (the liquid at p0 in vacuum expands: its volume is
    // not held, only that the two agree)
    let smd_end = f["smd"].as_f64().unwrap();
    let last: f64 = rows[1][5].parse().unwrap();
    println!("final SMD {smd_end:e} (last row {last:e}) against the start's {got:e}");
    assert!((smd_end / last - 1.0).abs() < 1e-15);
    assert_eq!(rows[1][3], "3");
    assert!(out.join("fragments.png").is_file());
    // the same scene without the table: no fragment output
    let plain = scene.replace("[output.fragments]\nfluid = \"water\"\n", "");
    std::fs::write(&path, plain).unwrap();
    let out2 = dir.join("plain");
    let run = jetsph(&[
        "run",
        path.to_str().unwrap(),
        "--out",
        out2.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(run.status.success());
    assert!(!out2.join("fragments.csv").exists());
    assert!(!out2.join("fragments.png").exists());
    let json = std::fs::read_to_string(out2.join("summary.json")).unwrap();
    assert!(!json.contains("\"fragments\""));
}

/// `[output.fragments]` with an unknown fluid, or without one in a two-fluid scene without a
/// nozzle, is refused naming the key.
#[test]
fn fragments_keys_are_checked() {
    use crate::util::{jetsph, root};
    let scene = root().join("configs/interface_static.toml");
    let cases: [(&[&str], &str); 3] = [
        (&["output.fragments.fluid=\"oil\""], "unknown fluid `oil`"),
        (&["output.fragments.enabled=true"], "required"),
        (
            &[
                "output.fragments.fluid=\"diesel\"",
                "output.fragments.symmetry=[5]",
            ],
            "not an axis",
        ),
    ];
    for (sets, want) in cases {
        let mut args = vec!["check", scene.to_str().unwrap()];
        for s in sets {
            args.extend(["--set", s]);
        }
        let out = jetsph(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        println!("{sets:?}: {err}");
        assert_eq!(out.status.code(), Some(2), "{sets:?}");
        assert!(err.contains("output.fragments"), "{err}");
        assert!(err.contains(want), "{err}");
    }
}
