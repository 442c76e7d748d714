//! Unit tests of the tabulated EOS: parsing, validation, interpolation, and the shipped Diesel
//! table against its generator ([`super::diesel`]).

use super::diesel;
use super::*;

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)
}

fn path() -> PathBuf {
    PathBuf::from("test.csv")
}

fn csv_1d(rows: &[(f64, f64, f64)]) -> String {
    let mut s = String::from("# test table\n# units: kg/m^3, Pa, m/s\nrho,p,cs\n");
    for (r, p, c) in rows {
        s += &format!("{r:e},{p:e},{c:e}\n");
    }
    s
}

const GAMMA: f64 = 5.0 / 3.0;

/// Adiabatic ideal gas through the air of Table 1 (22.4 kg/m³, 50 bar).
fn adiabat(rho: f64) -> (f64, f64) {
    let k = 5.0e6 / 22.4_f64.powf(GAMMA);
    let p = k * rho.powf(GAMMA);
    (p, (GAMMA * p / rho).sqrt())
}

fn adiabat_table(n: usize, lo: f64, hi: f64) -> Table {
    let rows: Vec<_> = (0..n)
        .map(|k| {
            let r = lo + (hi - lo) * k as f64 / (n - 1) as f64;
            let (p, c) = adiabat(r);
            (r, p, c)
        })
        .collect();
    Table::parse(&csv_1d(&rows), &path(), OffTable::Error).unwrap()
}

#[test]
fn table_is_send_sync() {
    fn check<T: Send + Sync>() {}
    check::<Table>();
}

#[test]
fn exact_on_every_node_1d() {
    // Non-uniform nodes on purpose.
    let rows: Vec<_> = (0..25)
        .map(|k| {
            let r = 5.0 * (1.0 + 0.3 * k as f64 + 0.01 * (k * k) as f64);
            let (p, c) = adiabat(r);
            (r, p, c)
        })
        .collect();
    let t = Table::parse(&csv_1d(&rows), &path(), OffTable::Error).unwrap();
    assert!(!t.is_2d());
    assert_eq!(t.t_range(), None);
    for &(r, p, c) in &rows {
        // Parse what was written, so the comparison is to the file's digits.
        let r: f64 = format!("{r:e}").parse().unwrap();
        let p: f64 = format!("{p:e}").parse().unwrap();
        let c: f64 = format!("{c:e}").parse().unwrap();
        let (pi, ci) = t.eval(r, f64::NAN).unwrap();
        assert!(rel(pi, p) <= 1e-12, "p at {r}: {pi} vs {p}");
        assert!(rel(ci, c) <= 1e-12, "cs at {r}: {ci} vs {c}");
    }
}

/// A smooth, non-trivial p(ρ, T), c(ρ, T) on a grid, rows shuffled.
fn grid_2d() -> (String, Vec<(f64, f64, f64, f64)>) {
    let rhos: Vec<f64> = (0..9)
        .map(|k| 700.0 + 12.5 * k as f64 + (k * k) as f64)
        .collect();
    let temps = [300.0, 330.0, 373.15, 420.0, 500.0];
    let mut pts = Vec::new();
    for &t in &temps {
        for &r in &rhos {
            let p = 1.0e6 * (r / 700.0).powf(9.0) * (t / 300.0) - 2.0e5;
            let c = 1200.0 * (r / 700.0).powf(4.0) * (300.0 / t).sqrt();
            pts.push((r, t, p, c));
        }
    }
    // deterministic shuffle: stride through the list
    let n = pts.len();
    let order: Vec<usize> = (0..n).map(|i| (i * 17 + 5) % n).collect();
    let mut s = String::from("# 2-D test\n\n  T , cs, rho ,p\n");
    for &i in &order {
        let (r, t, p, c) = pts[i];
        s += &format!("  {t} , {c:e},{r},  {p:e}\n");
        if i % 7 == 0 {
            s += "\n   # interleaved comment\n";
        }
    }
    (s, pts)
}

#[test]
fn exact_on_every_node_2d() {
    let (text, pts) = grid_2d();
    let t = Table::parse(&text, &path(), OffTable::Error).unwrap();
    assert!(t.is_2d());
    assert_eq!(t.t_range(), Some((300.0, 500.0)));
    for &(r, tt, p, c) in &pts {
        let p: f64 = format!("{p:e}").parse().unwrap();
        let c: f64 = format!("{c:e}").parse().unwrap();
        let (pi, ci) = t.eval(r, tt).unwrap();
        assert!(rel(pi, p) <= 1e-12, "p at ({r}, {tt}): {pi} vs {p}");
        assert!(rel(ci, c) <= 1e-12, "cs at ({r}, {tt}): {ci} vs {c}");
    }
}

#[test]
fn monotone_between_nodes_for_monotone_data() {
    // Steps, plateaus and a steep rise: an ordinary cubic spline overshoots
    // here; PCHIP must not.
    let rho = [1.0, 2.0, 3.0, 3.1, 5.0, 6.0, 7.0, 8.0, 9.5, 10.0];
    let p = [0.0, 0.0, 0.0, 10.0, 10.5, 10.5, 11.0, 30.0, 30.0, 31.0];
    let c = [5.0, 4.0, 4.0, 3.0, 1.0, 0.9, 0.9, 0.5, 0.2, 0.1]; // decreasing
    let rows: Vec<_> = (0..rho.len()).map(|k| (rho[k], p[k], c[k])).collect();
    let t = Table::parse(&csv_1d(&rows), &path(), OffTable::Error).unwrap();
    let n = 2000;
    let mut prev = t.eval(rho[0], 0.0).unwrap();
    for i in 1..=n {
        let r = rho[0] + (rho[rho.len() - 1] - rho[0]) * i as f64 / n as f64;
        let cur = t.eval(r, 0.0).unwrap();
        assert!(
            cur.0 >= prev.0 - 1e-12,
            "p not monotone at {r}: {} < {}",
            cur.0,
            prev.0
        );
        assert!(cur.1 <= prev.1 + 1e-12, "cs not monotone at {r}");
        // bounded by the data of its interval
        let k = locate(&rho, r).min(rho.len() - 2);
        assert!(cur.0 >= p[k] - 1e-12 && cur.0 <= p[k + 1] + 1e-12);
        assert!(cur.1 <= c[k] + 1e-12 && cur.1 >= c[k + 1] - 1e-12);
        prev = cur;
    }
    // flat data stay exactly flat
    assert_eq!(t.eval(2.5, 0.0).unwrap().0, 0.0);
    assert_eq!(t.eval(5.5, 0.0).unwrap().0, 10.5);

    // 2-D: monotone in rho on and between isotherms
    let (text, _) = grid_2d();
    let t2 = Table::parse(&text, &path(), OffTable::Error).unwrap();
    for &tt in &[300.0, 315.0, 373.15, 450.0, 500.0] {
        let mut prev = t2.eval(700.0, tt).unwrap();
        for i in 1..=500 {
            let r = 700.0 + (864.0 - 700.0) * i as f64 / 500.0;
            let cur = t2.eval(r, tt).unwrap();
            assert!(
                cur.0 >= prev.0 && cur.1 >= prev.1,
                "not monotone at ({r}, {tt})"
            );
            prev = cur;
        }
    }
}

#[test]
fn adiabatic_ideal_gas_convergence() {
    // p = K ρ^γ, γ = 5/3, c = sqrt(γ p/ρ) on n uniform nodes; the error is
    // sampled at 9 points inside every interval. The air of the jet is at
    // 22.4 kg/m³: [15, 30] kg/m³ covers its compression waves, [5, 50]
    // kg/m³ is a tenfold range where h/ρ is large at the low end.
    for &(lo, hi) in &[(15.0, 30.0), (5.0, 50.0)] {
        let mut errs = Vec::new();
        for &n in &[20usize, 40, 80] {
            let t = adiabat_table(n, lo, hi);
            let (mut ep, mut ec) = (0.0_f64, 0.0_f64);
            let h = (hi - lo) / (n - 1) as f64;
            for k in 0..n - 1 {
                for j in 1..10 {
                    let r = lo + h * (k as f64 + j as f64 / 10.0);
                    let (p, c) = t.eval(r, 0.0).unwrap();
                    let (pe, ce) = adiabat(r);
                    ep = ep.max(rel(p, pe));
                    ec = ec.max(rel(c, ce));
                }
            }
            errs.push((n, ep, ec));
        }
        println!("PCHIP on the adiabat p = K rho^(5/3), rho in [{lo}, {hi}] kg/m^3:");
        println!("   n    max rel err p    max rel err c");
        for &(n, ep, ec) in &errs {
            println!("{n:4}    {ep:12.3e}    {ec:12.3e}");
        }
        for w in errs.windows(2) {
            let (n0, p0, c0) = w[0];
            let (n1, p1, c1) = w[1];
            let f = (n1 as f64 - 1.0) / (n0 as f64 - 1.0);
            let (op, oc) = ((p0 / p1).ln() / f.ln(), (c0 / c1).ln() / f.ln());
            println!("   observed order {n0} -> {n1}: p {op:.2}, c {oc:.2}");
            assert!(
                p1 <= p0 / 4.0,
                "p error not falling like n^-2: {p0} -> {p1}"
            );
            assert!(
                c1 <= c0 / 4.0,
                "c error not falling like n^-2: {c0} -> {c1}"
            );
        }
        assert!(errs[2].1 < 1e-4 && errs[2].2 < 1e-4);
    }
}

fn reject(text: &str) -> TableError {
    match Table::parse(text, &path(), OffTable::Error) {
        Ok(_) => panic!("accepted a malformed table:\n{text}"),
        Err(e) => e,
    }
}

#[test]
fn malformed_tables_are_rejected_with_line_and_reason() {
    let ok = "# ok\nrho,p,cs\n700,1e5,1000\n710,2e6,1010\n720,5e6,1030\n";
    assert!(Table::parse(ok, &path(), OffTable::Error).is_ok());
    let cases: &[(&str, &str, usize, &str)] = &[
        ("unknown column", "# c\nrho,p,c\n700,1e5,1000\n710,2e6,1010\n", 2, "unknown column 'c'"),
        ("missing column", "# c\n\nrho , p\n700,1e5\n710,2e6\n", 3, "missing column(s) cs"),
        ("duplicate column", "rho,p,p,cs\n700,1,1,1000\n", 1, "duplicate column 'p'"),
        ("no header", "# only comments\n\n# here\n", 0, "no header"),
        ("field count", "rho,p,cs\n700,1e5,1000\n710,2e6\n720,5e6,1030\n", 3, "expected 3 fields"),
        ("field count 2-D", "rho,T,p,cs\n700,300,1e5,1000,7\n", 2, "expected 4 fields"),
        ("unparsable", "rho,p,cs\n700,1e5,1000\n710,2x6,1010\n", 3, "cannot parse '2x6'"),
        ("empty field", "rho,p,cs\n700,,1000\n710,2e6,1010\n", 2, "cannot parse ''"),
        ("not finite", "rho,p,cs\n700,1e5,1000\n710,inf,1010\n", 3, "not finite"),
        ("nan", "rho,p,cs\n700,1e5,NaN\n710,2e6,1010\n", 2, "not finite"),
        ("density order", "rho,p,cs\n700,1e5,1000\n710,2e6,1010\n710,3e6,1020\n", 4, "density not strictly increasing"),
        ("density order 2", "rho,p,cs\n700,1e5,1000\n\n690,2e6,1010\n", 4, "density not strictly increasing"),
        ("non-positive density", "rho,p,cs\n0,1e5,1000\n710,2e6,1010\n", 2, "non-positive density"),
        ("negative density", "rho,p,cs\n-1,1e5,1000\n710,2e6,1010\n", 2, "non-positive density"),
        ("unstable", "rho,p,cs\n700,1e5,1000\n710,2e6,1010\n720,1e6,1030\n", 4, "pressure decreases"),
        ("zero sound speed", "rho,p,cs\n700,1e5,1000\n710,2e6,0\n", 3, "non-positive sound speed"),
        ("negative sound speed", "rho,p,cs\n700,1e5,-5\n710,2e6,10\n", 2, "non-positive sound speed"),
        ("one node", "# one\nrho,p,cs\n700,1e5,1000\n", 0, "fewer than 2 density nodes"),
        ("no node", "rho,p,cs\n", 0, "fewer than 2 density nodes"),
        (
            "2-D duplicate",
            "rho,T,p,cs\n700,300,1e5,1000\n710,300,2e6,1010\n700,400,2e5,990\n710,400,3e6,1000\n700,300,1e5,1000\n",
            6,
            "duplicate grid point",
        ),
        (
            "2-D missing",
            "rho,T,p,cs\n700,300,1e5,1000\n710,300,2e6,1010\n700,400,2e5,990\n",
            0,
            "missing grid point rho = 710 kg/m³, T = 400 K",
        ),
        (
            "2-D unstable",
            "rho,T,p,cs\n700,300,1e5,1000\n710,300,2e6,1010\n700,400,2e5,990\n710,400,1e5,1000\n",
            5,
            "pressure decreases with density at T = 400 K",
        ),
        (
            "2-D one temperature",
            "rho,T,p,cs\n700,300,1e5,1000\n710,300,2e6,1010\n",
            0,
            "fewer than 2 temperature nodes",
        ),
        (
            "2-D bad temperature",
            "rho,T,p,cs\n700,0,1e5,1000\n710,300,2e6,1010\n",
            2,
            "non-positive temperature",
        ),
    ];
    assert!(cases.len() >= 8);
    for &(what, text, line, keyword) in cases {
        let e = reject(text);
        println!("{what:22} -> {e}");
        assert_eq!(e.line, line, "{what}: wrong line in '{e}'");
        assert!(
            e.reason.contains(keyword),
            "{what}: '{}' lacks '{keyword}'",
            e.reason
        );
        assert_eq!(e.file, path());
    }
}

#[test]
fn error_display_format() {
    let e = reject("rho,p,cs\n700,1e5,1000\n");
    assert_eq!(
        e.to_string(),
        "test.csv: line 0: fewer than 2 density nodes (1 data rows)"
    );
    let e = reject("rho,p,cs\n700,1e5,1000\n710,x,1\n");
    assert_eq!(
        e.to_string(),
        "test.csv: line 3: cannot parse 'x' as a number (column p)"
    );
}

#[test]
fn format_allows_whitespace_order_crlf() {
    let text = "\u{feff}# c\r\n\r\n  cs ,  rho,p  \r\n 1000 , 700 , 1e5\r\n\t1010,\t710,\t2e6 \r\n";
    let t = Table::parse(text, &path(), OffTable::Error).unwrap();
    assert_eq!(t.rho_range(), (700.0, 710.0));
    assert_eq!(t.eval(710.0, 0.0).unwrap(), (2e6, 1010.0));
}

#[test]
fn off_table_error_versus_clamp() {
    let text = "rho,p,cs\n700,1e5,1000\n710,2e6,1010\n720,5e6,1030\n";
    let strict = Table::parse(text, &path(), OffTable::Error).unwrap();
    let e = strict.eval(699.0, 0.0).unwrap_err();
    assert!(e.contains("699") && e.contains("[700, 720]"), "{e}");
    let e = strict.eval(721.0, 0.0).unwrap_err();
    assert!(e.contains("outside"), "{e}");
    assert!(strict.eval(f64::NAN, 0.0).is_err());
    assert_eq!(strict.clamped(), 0);

    let lax = Table::parse(text, &path(), OffTable::Clamp).unwrap();
    assert_eq!(lax.eval(650.0, 0.0).unwrap(), (1e5, 1000.0));
    assert_eq!(lax.clamped(), 1);
    assert_eq!(lax.eval(800.0, 0.0).unwrap(), (5e6, 1030.0));
    assert_eq!(lax.clamped(), 2);
    lax.eval(705.0, 0.0).unwrap(); // inside: not counted
    lax.eval(720.0, 0.0).unwrap(); // the edge itself: not counted
    assert_eq!(lax.clamped(), 2);
    assert!(
        lax.eval(f64::INFINITY, 0.0).is_err(),
        "non-finite is never clamped"
    );
    assert_eq!(lax.clamped(), 2);

    // 2-D: temperature off the table
    let (g, _) = grid_2d();
    let strict = Table::parse(&g, &path(), OffTable::Error).unwrap();
    let e = strict.eval(750.0, 600.0).unwrap_err();
    assert!(
        e.contains("temperature 600 K") && e.contains("[300, 500]"),
        "{e}"
    );
    assert!(strict.eval(750.0, f64::NAN).is_err());
    let lax = Table::parse(&g, &path(), OffTable::Clamp).unwrap();
    assert_eq!(
        lax.eval(750.0, 600.0).unwrap(),
        lax.eval(750.0, 500.0).unwrap()
    );
    assert_eq!(lax.clamped(), 1);
    // both clamped in one call counts once
    assert_eq!(
        lax.eval(10.0, 10.0).unwrap(),
        lax.eval(700.0, 300.0).unwrap()
    );
    assert_eq!(lax.clamped(), 2);
}

#[test]
fn clamped_lookups_are_counted_by_edge_and_uncounted_lookups_are_not() {
    let text = "rho,p,cs\n700,1e5,1000\n710,2e6,1010\n720,5e6,1030\n";
    let lax = Table::parse(text, &path(), OffTable::Clamp).unwrap();
    for rho in [650.0, 699.9, 705.0, 720.0, 800.0, 650.0] {
        lax.eval(rho, 0.0).unwrap();
    }
    let e = lax.edge_counts();
    assert_eq!(
        (e.rho_below, e.rho_above, e.t_below, e.t_above),
        (3, 1, 0, 0)
    );
    assert_eq!(lax.clamped(), e.rho_below + e.rho_above);
    assert_eq!(lax.eval_uncounted(10.0, 0.0).unwrap(), (1e5, 1000.0));
    assert_eq!(lax.edge_pressures(0.0), (1e5, 5e6));
    assert_eq!(
        lax.clamped(),
        4,
        "uncounted lookups leave the counters alone"
    );

    // 2-D: a lookup off both axes counts once in `clamped`, once at each of its edges
    let (g, _) = grid_2d();
    let lax = Table::parse(&g, &path(), OffTable::Clamp).unwrap();
    lax.eval(10.0, 10.0).unwrap();
    lax.eval(750.0, 600.0).unwrap();
    lax.eval(1.0e4, 400.0).unwrap();
    let e = lax.edge_counts();
    assert_eq!(
        (e.rho_below, e.rho_above, e.t_below, e.t_above),
        (1, 1, 1, 1)
    );
    assert_eq!(lax.clamped(), 3);
}

#[test]
fn load_reads_a_file_and_reports_io_errors() {
    let dir = std::env::temp_dir().join(format!("eos-tabulated-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("t.csv");
    std::fs::write(&f, "rho,p,cs\n700,1e5,1000\n710,2e6,1010\n").unwrap();
    let t = Table::load(&f, OffTable::Error).unwrap();
    assert_eq!(t.rho_range(), (700.0, 710.0));
    let missing = dir.join("nope.csv");
    let e = Table::load(&missing, OffTable::Error).unwrap_err();
    assert_eq!(e.line, 0);
    assert!(e.reason.contains("cannot read"));
    assert!(e
        .to_string()
        .starts_with(&format!("{}: line 0: ", missing.display())));
    std::fs::remove_dir_all(&dir).unwrap();
}

fn diesel_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/eos/diesel_100C.csv")
}

/// Compares the shipped table with its generator, line by line (numbers to 1e-9 relative,
/// less than one unit in the last printed digit; comments exactly). The file's bytes are
/// read before anything is written: with `JETSPH_WRITE_TABLES=1` the regenerated table is
/// written afterwards and the test still fails if the committed file differed, so a stale
/// file is never compared with itself.
#[test]
fn diesel_table_matches_generator() {
    let committed = std::fs::read_to_string(diesel_path()).expect("configs/eos/diesel_100C.csv");
    let gen = diesel::csv_text();
    if std::env::var("JETSPH_WRITE_TABLES").as_deref() == Ok("1") && committed != gen {
        std::fs::write(diesel_path(), &gen).unwrap();
        println!("rewrote {} from the generator", diesel_path().display());
    }
    let (fl, gl): (Vec<&str>, Vec<&str>) = (committed.lines().collect(), gen.lines().collect());
    assert_eq!(fl.len(), gl.len(), "line count differs from the generator");
    for (i, (a, b)) in fl.iter().zip(&gl).enumerate() {
        let nums =
            |s: &str| -> Option<Vec<f64>> { s.split(',').map(|x| x.trim().parse().ok()).collect() };
        match (nums(a), nums(b)) {
            (Some(x), Some(y)) if !a.starts_with('#') => {
                assert_eq!(x.len(), y.len(), "line {}", i + 1);
                for (u, v) in x.iter().zip(&y) {
                    assert!(rel(*u, *v) < 1e-9, "line {}: {a} vs {b}", i + 1);
                }
            }
            _ => assert_eq!(a, b, "line {} differs from the generator", i + 1),
        }
    }
}

/// The generator's constants against the digits its sources and the file's header give,
/// each to half a unit in the last printed digit: anchor 772.5 kg/m³ at 50 bar (the
/// paper's Table 1), ρ0 = 827.55 kg/m³ (API 39.5), c_a = 1092.7 m/s, (∂c/∂P)_T = 6.107 m/s
/// per MPa, K_a = 922.4 MPa, K' = 11.310, 49 nodes. Independently of the generator,
/// Batzle & Wang (1992) Eqs. (18)–(20a) are written out here from the paper's coefficients
/// and evaluated at the fitted ρ0: they must give the anchor density and the generator's
/// c_a and ∂c/∂P to round-off.
#[test]
fn diesel_generator_constants_match_the_sources() {
    let f = diesel::fit();
    let digits = [
        ("rho0 [kg/m^3]", f.rho0 * 1000.0, 827.55, 0.005),
        ("API gravity", 141.5 / f.rho0 - 131.5, 39.5, 0.05),
        ("c_a [m/s]", f.c_a, 1092.7, 0.05),
        ("(dc/dP)_T [m/s per MPa]", f.dcdp * 1e6, 6.107, 0.0005),
        ("K_a [MPa]", f.k_a / 1e6, 922.4, 0.05),
        ("K'", f.kprime, 11.310, 0.0005),
    ];
    for (name, got, printed, half_unit) in digits {
        println!(
            "Diesel {name}: generator {got:.6}, printed {printed}, |diff| {:.2e} (bound {half_unit})",
            (got - printed).abs()
        );
        assert!(
            (got - printed).abs() <= half_unit,
            "{name}: {got} vs {printed}"
        );
    }
    assert_eq!(diesel::pressures().len(), 49, "49 nodes, 1 to 2000 bar");
    assert_eq!(
        (diesel::RHO_A, diesel::P_A, diesel::T_C),
        (772.5, 5.0e6, 100.0)
    );

    // Batzle & Wang (1992), Geophysics 57, 1396–1408, written out again: ρ0 in g/cm³ at
    // 15.6 °C and 0.1 MPa, T in °C, P in MPa.
    let (r0, t, p) = (f.rho0, 100.0_f64, 5.0_f64);
    let rho_p = r0 + (0.00277 * p - 1.71e-7 * p * p * p) * (r0 - 1.15).powi(2) + 3.49e-4 * p; // (18)
    let rho = rho_p / (0.972 + 3.81e-4 * (t + 17.78).powf(1.175)); // (19)
    let v = |p: f64| {
        2096.0 * (r0 / (2.6 - r0)).sqrt() - 3.7 * t
            + 4.64 * p
            + 0.0115 * (4.12 * (1.08 / r0 - 1.0).sqrt() - 1.0) * t * p
    }; // (20a)
    let dvdp = (v(p + 0.5) - v(p - 0.5)) / 1.0; // exact: (20a) is linear in P
    println!(
        "Batzle-Wang (18)-(20a) at rho0 = {:.4} kg/m^3: rho = {:.6} kg/m^3, V = {:.4} m/s, dV/dP = {dvdp:.5} m/s per MPa",
        r0 * 1000.0,
        rho * 1000.0,
        v(p)
    );
    assert!(
        rel(rho * 1000.0, 772.5) < 1e-12,
        "Eqs. (18)-(19): {}",
        rho * 1000.0
    );
    assert!(rel(v(p), f.c_a) < 1e-14, "Eq. (20a): {} vs {}", v(p), f.c_a);
    assert!(rel(dvdp * 1e-6, f.dcdp) < 1e-12, "dV/dP: {dvdp}");
    // K' = 1 + 2 ρ c (dc/dp) is d(ρc²)/dp along the isentrope, since dρ/dp = 1/c²
    assert!(rel(f.kprime, 1.0 + 2.0 * 772.5 * v(p) * dvdp * 1e-6) < 1e-12);
}

#[test]
fn diesel_table_loads_and_holds_the_anchor() {
    let t = Table::load(&diesel_path(), OffTable::Error).unwrap();
    assert!(!t.is_2d());
    let (p, c) = t.eval(diesel::RHO_A, 0.0).unwrap();
    assert_eq!(p, diesel::P_A, "50 bar exactly at 772.5 kg/m^3");
    let f = diesel::fit();
    // the node's c is printed to 1e-4 m/s
    println!(
        "Diesel 50-bar node: c = {c} m/s, generator {:.7} m/s, |diff| {:.1e} (bound 5e-5)",
        f.c_a,
        (c - f.c_a).abs()
    );
    assert!((c - f.c_a).abs() <= 5e-5);
    // range: 1 bar to 2000 bar
    let (lo, hi) = t.rho_range();
    assert_eq!(t.eval(lo, 0.0).unwrap().0, 1e5);
    assert_eq!(t.eval(hi, 0.0).unwrap().0, 2e8);
    // c^2 = dp/drho along the table, checked between nodes
    let mut worst = 0.0_f64;
    for &r in &[772.3, 775.0, 790.0, 820.0, 850.0] {
        let h = 1e-4;
        let dpdr = (t.eval(r + h, 0.0).unwrap().0 - t.eval(r - h, 0.0).unwrap().0) / (2.0 * h);
        let c = t.eval(r, 0.0).unwrap().1;
        worst = worst.max(rel(dpdr, c * c));
    }
    println!("Diesel table: max rel |dp/drho - c^2| between nodes {worst:.2e} (bound 7e-4)");
    assert!(worst < 7e-4, "dp/drho vs c^2: {worst}");
    // between nodes the table reproduces the closed form it was built from
    let ps = diesel::pressures();
    let (mut ep, mut ec) = (0.0_f64, 0.0_f64);
    for w in ps.windows(2) {
        for j in 1..4 {
            let pm = w[0] + (w[1] - w[0]) * j as f64 / 4.0;
            let (rm, cm) = diesel::murnaghan(&f, pm);
            let (pi, ci) = t.eval(rm, 0.0).unwrap();
            // pressure error as a fraction of the bulk modulus rho c^2
            // (the density error it implies); p itself is ~0 at 1 bar
            ep = ep.max((pi - pm).abs() / (rm * cm * cm));
            ec = ec.max(rel(ci, cm));
        }
    }
    println!(
        "Diesel table vs its closed form between nodes: max |dp|/(rho c^2) {ep:.2e}, max rel err c {ec:.2e} (bounds 4e-6, 8e-6)"
    );
    assert!(ep < 4e-6 && ec < 8e-6, "{ep:e} {ec:e}");
}

/// An exact Tait liquid (ρ0 770 kg/m³, c0 1100 m/s, γ 11.3, p0 50 bar; B = ρ0 c0²/γ) and its
/// table on 11 nodes 760 … 860 kg/m³: returns (CSV text, B, the law ρ ↦ (p, c)).
fn exact_tait() -> (String, f64, impl Fn(f64) -> (f64, f64)) {
    let (rho0, c0, gamma, p0) = (770.0_f64, 1100.0_f64, 11.3_f64, 5.0e6_f64);
    let b = rho0 * c0 * c0 / gamma;
    let tait = move |r: f64| {
        let s = r / rho0;
        (
            p0 + b * (s.powf(gamma) - 1.0),
            (gamma * b / rho0 * s.powf(gamma - 1.0)).sqrt(),
        )
    };
    let mut text = String::from("rho,p,cs\n");
    for k in 0..11 {
        let r = 760.0 + 10.0 * k as f64;
        let (p, c) = tait(r);
        text.push_str(&format!("{r},{p:e},{c:e}\n"));
    }
    (text, b, tait)
}

#[test]
fn extrapolate_continues_a_tait_table_exactly_and_is_counted() {
    // nodes of an exact Tait liquid: the fit at either edge is that liquid (K′ = γ exactly)
    let (text, b, tait) = exact_tait();
    let t = Table::parse(&text, &path(), OffTable::Extrapolate).unwrap();
    for r in [600.0, 740.0, 759.999, 860.001, 900.0, 1000.0] {
        let (p, c) = t.eval(r, 0.0).unwrap();
        let (pe, ce) = tait(r);
        let dp = (p - pe).abs() / b;
        let dc = (c - ce).abs() / ce;
        println!("rho = {r}: p = {p:e} (Tait {pe:e}, |Δp|/B = {dp:.1e}), c = {c} ({ce}, {dc:.1e})");
        assert!(dp < 1e-9 && dc < 1e-9, "rho = {r}");
    }
    let e = t.edge_counts();
    assert_eq!((e.rho_below, e.rho_above, t.clamped()), (3, 3, 6));
    // inside: the table itself; below the edge p falls under the edge pressure (not clamped)
    assert_eq!(t.eval(800.0, 0.0).unwrap().0, tait(800.0).0);
    assert!(t.eval(700.0, 0.0).unwrap().0 < t.edge_pressures(0.0).0);
    assert!(
        t.eval(700.0, 0.0).unwrap().0 < 0.0,
        "a stretched liquid goes into tension"
    );
}

#[test]
fn a_named_cavitation_pressure_floors_the_tait_extrapolation() {
    // the exact Tait liquid of the test above, floored at p_cav below its table
    let (text, b, tait) = exact_tait();
    let p_cav = -1.0e7; // the table itself reaches −6.3 MPa at its 760 kg/m³ edge
    let t = Table::parse(&text, &path(), OffTable::Extrapolate)
        .unwrap()
        .with_cavitation(p_cav);
    assert_eq!(t.cavitation(), Some(p_cav));
    // where Tait is above the floor it holds (inside the table and just below it); deeper in
    // tension the pressure stays at p_cav with Tait's sound speed; above the table, Tait
    for r in [800.0, 759.0, 720.0, 700.0, 600.0, 900.0] {
        let (p, c) = t.eval(r, 0.0).unwrap();
        let (pe, ce) = tait(r);
        let want = if r < 760.0 { pe.max(p_cav) } else { pe };
        println!("rho = {r}: p = {p:e} (want {want:e}), c = {c} ({ce})");
        assert!(
            (p - want).abs() < 1e-9 * b && (c - ce).abs() < 1e-9 * ce,
            "rho = {r}"
        );
    }
    assert!(
        tait(700.0).0 < p_cav && tait(759.0).0 > p_cav,
        "the cases straddle the floor"
    );
    // counted as off-table lookups, like the extrapolation
    assert_eq!(t.edge_counts().rho_below, 4);
}
