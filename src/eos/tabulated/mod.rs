//! Tabulated equation of state read from a CSV file.
//!
//! # File format
//!
//! * A line whose first non-blank character is `#` is a comment. Use the
//!   comments for the sources of the data, the units and how the nodes were
//!   made; every table shipped with jetsph starts with such a block.
//! * Blank lines are ignored anywhere.
//! * The first line that is neither blank nor a comment is the header. It
//!   names the columns, separated by commas, in any order:
//!   - `rho,p,cs` — a 1-D table in density: `rho` in kg/m³, `p` in Pa, `cs`
//!     (the sound speed) in m/s. The rows must come in strictly increasing
//!     density.
//!   - `rho,T,p,cs` — a 2-D table on a rectangular density × temperature
//!     grid, `T` in K. The rows may come in any order, but every (rho, T)
//!     pair of the grid must be present exactly once. Rows that belong to the
//!     same grid density (or temperature) must spell exactly the same number.
//! * Every other line is a data row with one value per header column,
//!   separated by commas; whitespace around the values is allowed. Values are
//!   decimal floating-point numbers (`772.5`, `5e6`, `5.0E+06`).
//!
//! Example:
//!
//! ```text
//! # Diesel at 100 °C; source: ... (units kg/m^3, Pa, m/s)
//! rho,        p,        cs
//! 768.279428, 100000,   1062.2954
//! 772.5,      5.0e6,    1092.7242
//! ```
//!
//! # Validation
//!
//! [`Table::parse`] rejects, with a [`TableError`] naming the file and the
//! 1-based line (0 for a whole-file problem):
//!
//! * a missing header, an unknown, duplicate or missing header column;
//! * a row with the wrong number of fields, a value that does not parse or is
//!   not finite;
//! * a non-positive density, temperature or sound speed;
//! * 1-D: density not strictly increasing; 2-D: a duplicate or a missing grid
//!   point;
//! * a pressure that decreases with density (dp/dρ < 0 is thermodynamically
//!   unstable), in 2-D along every isotherm;
//! * fewer than 2 density nodes (2-D also: fewer than 2 temperatures).
//!
//! # Interpolation
//!
//! Pressure and sound speed are interpolated in density with the monotone
//! piecewise-cubic Hermite interpolant of Fritsch & Carlson (SIAM J. Numer.
//! Anal. 17, 238–246, 1980), "PCHIP": the node derivatives are the weighted
//! harmonic means of the neighbouring secant slopes (Fritsch & Butland, SIAM
//! J. Sci. Stat. Comput. 5, 300–304, 1984, as in SLATEC PCHIM), set to zero
//! where the data have a local extremum, with the one-sided three-point
//! formula at the ends. These derivatives lie in the Fritsch–Carlson
//! monotonicity region, so the interpolant is monotone wherever the data are,
//! never overshoots them, and reproduces every node exactly. Its error for
//! smooth data falls like h³ with the node spacing h.
//!
//! A 2-D table is interpolated with PCHIP in density on the two isotherms that
//! bracket the requested temperature, then linearly in temperature.
//!
//! # Off the table
//!
//! [`OffTable`] chooses what a lookup outside the table does:
//! [`OffTable::Error`] returns an error naming the value and the table's
//! range; [`OffTable::Extrapolate`] continues the table past its density edges
//! with the Tait law through the two outermost nodes (see [`OffTable`]), the
//! temperature clamped; [`OffTable::Clamp`] evaluates at the nearest edge and counts the
//! lookup in a counter read by [`Table::clamped`]; [`Table::edge_counts`] says at which edge
//! (low or high density, low or high temperature).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// A problem found while reading a table: the file, the line and what is
/// wrong. Displayed as `"{file}: line {line}: {reason}"`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{}: line {line}: {reason}", file.display())]
pub struct TableError {
    /// The table's path, as given to [`Table::load`] or [`Table::parse`].
    pub file: PathBuf,
    /// The 1-based line number; 0 for a problem of the whole file.
    pub line: usize,
    /// What is wrong, in words.
    pub reason: String,
}

/// What a lookup outside the range of the table does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OffTable {
    /// Return an error that names the requested value and the table's range.
    Error,
    /// Evaluate at the nearest edge of the table and count the lookup (see
    /// [`Table::clamped`]).
    Clamp,
    /// Past a density edge, continue with the Tait law
    /// p = p_e + B((ρ/ρ_e)^γ − 1), c² = c_e² (ρ/ρ_e)^(γ−1), fitted at the edge node e:
    /// γ = ΔK/Δp (K = ρc², the bulk modulus, between the two outermost nodes: a
    /// Tait liquid's K′ = γ) and B = K_e/γ, so p and c are continuous there. A
    /// temperature off a 2-D table is clamped. Counted like [`OffTable::Clamp`].
    Extrapolate,
}

/// A tabulated equation of state p(ρ[, T]), c_s(ρ[, T]) read from CSV.
///
/// See the [module documentation](self) for the file format, the validation
/// and the interpolation. A `Table` is immutable after loading except for its
/// clamp counter, which is atomic, so it is `Send + Sync` and can be shared
/// between threads behind an `Arc` or a plain reference.
#[derive(Debug)]
pub struct Table {
    file: PathBuf,
    off: OffTable,
    /// Density nodes, strictly increasing.
    rho: Vec<f64>,
    /// Temperature nodes, strictly increasing; empty for a 1-D table.
    temp: Vec<f64>,
    /// One curve per temperature node (exactly one for a 1-D table).
    curves: Vec<Curve>,
    clamped: AtomicU64,
    /// Clamped lookups per edge: density below, above; temperature below, above.
    edges: [AtomicU64; 4],
    /// A named cavitation pressure [Pa] under [`OffTable::Extrapolate`]: below the table's
    /// low-density edge the Tait pressure is floored there (see [`Table::with_cavitation`]).
    cavitation: Option<f64>,
}

/// Lookups clamped at each edge of a table (see [`Table::edge_counts`]). A lookup clamped in
/// both density and temperature counts once at each of its two edges.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct EdgeCounts {
    /// Density below the table's first node (the low-pressure edge).
    pub rho_below: u64,
    /// Density above the table's last node (the high-pressure edge).
    pub rho_above: u64,
    /// Temperature below the first node (2-D tables only).
    pub t_below: u64,
    /// Temperature above the last node (2-D tables only).
    pub t_above: u64,
}

/// Pressure and sound speed along one isotherm (or the only curve of a 1-D
/// table), both as PCHIP interpolants on the table's density nodes.
#[derive(Debug, Clone)]
struct Curve {
    p: Pchip,
    cs: Pchip,
}

impl Curve {
    /// p and c at a density `rho` off the nodes `x`: the Tait law fitted at the nearer edge
    /// node (see [`OffTable::Extrapolate`]). Where the fit degenerates (γ not positive and
    /// finite) the edge values continue linearly in p with the edge's c.
    fn tait(&self, x: &[f64], rho: f64) -> (f64, f64) {
        let n = x.len();
        let (e, f) = if rho < x[0] { (0, 1) } else { (n - 1, n - 2) };
        let (pe, ce, re) = (self.p.y[e], self.cs.y[e], x[e]);
        let (ke, kf) = (re * ce * ce, x[f] * self.cs.y[f] * self.cs.y[f]);
        let gamma = (kf - ke) / (self.p.y[f] - pe);
        if !(gamma.is_finite() && gamma > 0.0) {
            return (pe + ce * ce * (rho - re), ce);
        }
        let s = rho / re;
        (
            pe + ke / gamma * (s.powf(gamma) - 1.0),
            ce * s.powf(0.5 * (gamma - 1.0)),
        )
    }
}

/// Values and node derivatives of a monotone cubic Hermite interpolant.
#[derive(Debug, Clone)]
struct Pchip {
    y: Vec<f64>,
    d: Vec<f64>,
}

impl Pchip {
    /// The interpolant through `(x[k], y[k])`; `x` strictly increasing, at
    /// least two nodes.
    fn new(x: &[f64], y: Vec<f64>) -> Pchip {
        let d = pchip_slopes(x, &y);
        Pchip { y, d }
    }

    /// Value at `v`, where `k` is the interval from [`locate`].
    fn eval(&self, x: &[f64], k: usize, v: f64) -> f64 {
        let n = x.len();
        if k + 1 >= n {
            return self.y[n - 1];
        }
        let h = x[k + 1] - x[k];
        let t = (v - x[k]) / h;
        let s = 1.0 - t;
        // Hermite basis written so that t = 0 returns y[k] exactly and a flat
        // interval (equal values, zero slopes) stays exactly flat.
        let h01 = t * t * (3.0 - 2.0 * t);
        let h10 = t * s * s;
        let h11 = -t * t * s;
        self.y[k] + (self.y[k + 1] - self.y[k]) * h01 + h * (h10 * self.d[k] + h11 * self.d[k + 1])
    }
}

/// Node derivatives of the monotone piecewise-cubic Hermite interpolant
/// (Fritsch–Carlson 1980 with the Fritsch–Butland 1984 harmonic mean).
fn pchip_slopes(x: &[f64], y: &[f64]) -> Vec<f64> {
    let n = x.len();
    debug_assert!(n >= 2 && y.len() == n);
    let h: Vec<f64> = x.windows(2).map(|w| w[1] - w[0]).collect();
    let del: Vec<f64> = (0..n - 1).map(|k| (y[k + 1] - y[k]) / h[k]).collect();
    let mut d = vec![0.0; n];
    if n == 2 {
        d[0] = del[0];
        d[1] = del[0];
        return d;
    }
    for k in 1..n - 1 {
        // Zero at a local extremum or a flat neighbour; otherwise the weighted
        // harmonic mean, which keeps alpha = d/del and beta below 3.
        if del[k - 1] * del[k] > 0.0 {
            let w1 = 2.0 * h[k] + h[k - 1];
            let w2 = h[k] + 2.0 * h[k - 1];
            d[k] = (w1 + w2) / (w1 / del[k - 1] + w2 / del[k]);
        }
    }
    d[0] = end_slope(h[0], h[1], del[0], del[1]);
    d[n - 1] = end_slope(h[n - 2], h[n - 3], del[n - 2], del[n - 3]);
    d
}

/// One-sided three-point end derivative, limited to keep the end interval
/// monotone (the end condition of SLATEC PCHIM / Moler's `pchip`).
fn end_slope(h0: f64, h1: f64, del0: f64, del1: f64) -> f64 {
    let d = ((2.0 * h0 + h1) * del0 - h0 * del1) / (h0 + h1);
    if d * del0 <= 0.0 {
        0.0
    } else if del0 * del1 <= 0.0 && d.abs() > 3.0 * del0.abs() {
        3.0 * del0
    } else {
        d
    }
}

/// The interval `k` with `x[k] <= v < x[k + 1]`, or `x.len() - 1` when `v`
/// is the last node. `v` must lie in `[x[0], x[n-1]]`.
fn locate(x: &[f64], v: f64) -> usize {
    let idx = x.partition_point(|&xi| xi <= v);
    idx.saturating_sub(1)
}

/// Column positions named by the header.
#[derive(Debug, Clone)]
struct Columns {
    names: Vec<String>,
    rho: usize,
    temp: Option<usize>,
    p: usize,
    cs: usize,
}

const EXPECTED: &str = "expected rho,p,cs or rho,T,p,cs";

fn parse_header(s: &str) -> Result<Columns, String> {
    let names: Vec<String> = s.split(',').map(|f| f.trim().to_string()).collect();
    let (mut rho, mut temp, mut p, mut cs) = (None, None, None, None);
    for (i, name) in names.iter().enumerate() {
        let slot = match name.as_str() {
            "rho" => &mut rho,
            "T" => &mut temp,
            "p" => &mut p,
            "cs" => &mut cs,
            "" => return Err(format!("empty column name in the header ({EXPECTED})")),
            other => {
                return Err(format!(
                    "unknown column '{other}' in the header ({EXPECTED}; the first \
                     non-comment line must be the header)"
                ))
            }
        };
        if slot.is_some() {
            return Err(format!("duplicate column '{name}' in the header"));
        }
        *slot = Some(i);
    }
    let missing: Vec<&str> = [("rho", rho), ("p", p), ("cs", cs)]
        .iter()
        .filter(|(_, v)| v.is_none())
        .map(|(n, _)| *n)
        .collect();
    match (rho, p, cs) {
        (Some(rho), Some(p), Some(cs)) => Ok(Columns {
            names,
            rho,
            temp,
            p,
            cs,
        }),
        _ => Err(format!(
            "missing column(s) {} in the header ({EXPECTED})",
            missing.join(", ")
        )),
    }
}

/// One parsed data row.
#[derive(Debug, Clone, Copy)]
struct Row {
    line: usize,
    rho: f64,
    temp: f64,
    p: f64,
    cs: f64,
}

fn parse_row(s: &str, cols: &Columns, line: usize) -> Result<Row, String> {
    let fields: Vec<&str> = s.split(',').map(str::trim).collect();
    let n = cols.names.len();
    if fields.len() != n {
        return Err(format!(
            "expected {n} fields ({}), found {}",
            cols.names.join(","),
            fields.len()
        ));
    }
    let mut vals = Vec::with_capacity(n);
    for (f, name) in fields.iter().zip(&cols.names) {
        let v: f64 = f
            .parse()
            .map_err(|_| format!("cannot parse '{f}' as a number (column {name})"))?;
        if !v.is_finite() {
            return Err(format!("value '{f}' is not finite (column {name})"));
        }
        vals.push(v);
    }
    let row = Row {
        line,
        rho: vals[cols.rho],
        temp: cols.temp.map_or(f64::NAN, |i| vals[i]),
        p: vals[cols.p],
        cs: vals[cols.cs],
    };
    if row.rho <= 0.0 {
        return Err(format!(
            "non-positive density {} kg/m³ (the density must be > 0)",
            row.rho
        ));
    }
    if cols.temp.is_some() && row.temp <= 0.0 {
        return Err(format!(
            "non-positive temperature {} K (the temperature must be > 0, in kelvin)",
            row.temp
        ));
    }
    if row.cs <= 0.0 {
        return Err(format!(
            "non-positive sound speed {} m/s (the sound speed must be > 0)",
            row.cs
        ));
    }
    Ok(row)
}

fn unstable(p: f64, prev_p: f64, prev_line: usize, at: &str) -> String {
    format!(
        "pressure decreases with density{at}: {p} Pa after {prev_p} Pa on line {prev_line} \
         (dp/drho < 0 is thermodynamically unstable)"
    )
}

impl Table {
    /// Reads and validates the table in the file `path` (format in the
    /// [module documentation](self)). A file that cannot be read is reported
    /// as a [`TableError`] on line 0.
    pub fn load(path: &Path, off: OffTable) -> Result<Table, TableError> {
        let text = std::fs::read_to_string(path).map_err(|e| TableError {
            file: path.to_path_buf(),
            line: 0,
            reason: format!("cannot read the table: {e}"),
        })?;
        Table::parse(&text, path, off)
    }

    /// Validates and builds a table from the CSV `text`; `path` names it in
    /// errors and lookup messages.
    pub fn parse(text: &str, path: &Path, off: OffTable) -> Result<Table, TableError> {
        let err = |line: usize, reason: String| TableError {
            file: path.to_path_buf(),
            line,
            reason,
        };
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let mut cols: Option<Columns> = None;
        let mut rows: Vec<Row> = Vec::new();
        for (i, raw) in text.lines().enumerate() {
            let line = i + 1;
            let s = raw.trim();
            if s.is_empty() || s.starts_with('#') {
                continue;
            }
            match &cols {
                None => cols = Some(parse_header(s).map_err(|r| err(line, r))?),
                Some(c) => rows.push(parse_row(s, c, line).map_err(|r| err(line, r))?),
            }
        }
        let cols = cols.ok_or_else(|| err(0, format!("no header line ({EXPECTED})")))?;
        let table = if cols.temp.is_some() {
            Table::build_2d(&rows).map_err(|(l, r)| err(l, r))?
        } else {
            Table::build_1d(&rows).map_err(|(l, r)| err(l, r))?
        };
        let (rho, temp, curves) = table;
        Ok(Table {
            file: path.to_path_buf(),
            off,
            rho,
            temp,
            curves,
            clamped: AtomicU64::new(0),
            edges: Default::default(),
            cavitation: None,
        })
    }

    #[allow(clippy::type_complexity)]
    fn build_1d(rows: &[Row]) -> Result<(Vec<f64>, Vec<f64>, Vec<Curve>), (usize, String)> {
        for w in rows.windows(2) {
            let (a, b) = (w[0], w[1]);
            if b.rho <= a.rho {
                return Err((
                    b.line,
                    format!(
                        "density not strictly increasing: {} kg/m³ follows {} kg/m³ on line {}",
                        b.rho, a.rho, a.line
                    ),
                ));
            }
            if b.p < a.p {
                return Err((b.line, unstable(b.p, a.p, a.line, "")));
            }
        }
        if rows.len() < 2 {
            return Err((
                0,
                format!("fewer than 2 density nodes ({} data rows)", rows.len()),
            ));
        }
        let rho: Vec<f64> = rows.iter().map(|r| r.rho).collect();
        let curve = Curve {
            p: Pchip::new(&rho, rows.iter().map(|r| r.p).collect()),
            cs: Pchip::new(&rho, rows.iter().map(|r| r.cs).collect()),
        };
        Ok((rho, Vec::new(), vec![curve]))
    }

    #[allow(clippy::type_complexity)]
    fn build_2d(rows: &[Row]) -> Result<(Vec<f64>, Vec<f64>, Vec<Curve>), (usize, String)> {
        let axis = |f: fn(&Row) -> f64| {
            let mut v: Vec<f64> = rows.iter().map(f).collect();
            v.sort_by(f64::total_cmp);
            v.dedup();
            v
        };
        let rho = axis(|r| r.rho);
        let temp = axis(|r| r.temp);
        if rho.len() < 2 {
            return Err((
                0,
                format!("fewer than 2 density nodes ({} distinct)", rho.len()),
            ));
        }
        if temp.len() < 2 {
            return Err((
                0,
                format!(
                    "fewer than 2 temperature nodes ({} distinct); a table at one \
                     temperature is written as rho,p,cs",
                    temp.len()
                ),
            ));
        }
        let (nr, nt) = (rho.len(), temp.len());
        let index = |axis: &[f64], v: f64| axis.partition_point(|&a| a < v);
        let mut grid: Vec<Option<Row>> = vec![None; nr * nt];
        for r in rows {
            let cell = &mut grid[index(&temp, r.temp) * nr + index(&rho, r.rho)];
            if let Some(first) = cell {
                return Err((
                    r.line,
                    format!(
                        "duplicate grid point rho = {} kg/m³, T = {} K (first on line {})",
                        r.rho, r.temp, first.line
                    ),
                ));
            }
            *cell = Some(*r);
        }
        let mut curves = Vec::with_capacity(nt);
        for (it, &t) in temp.iter().enumerate() {
            let mut line_rows = Vec::with_capacity(nr);
            for (ir, &r) in rho.iter().enumerate() {
                match grid[it * nr + ir] {
                    Some(row) => line_rows.push(row),
                    None => {
                        return Err((
                            0,
                            format!(
                                "missing grid point rho = {r} kg/m³, T = {t} K (the rows must \
                                 cover the full {nr} × {nt} density × temperature grid)"
                            ),
                        ))
                    }
                }
            }
            for w in line_rows.windows(2) {
                if w[1].p < w[0].p {
                    let at = format!(" at T = {t} K");
                    return Err((w[1].line, unstable(w[1].p, w[0].p, w[0].line, &at)));
                }
            }
            curves.push(Curve {
                p: Pchip::new(&rho, line_rows.iter().map(|r| r.p).collect()),
                cs: Pchip::new(&rho, line_rows.iter().map(|r| r.cs).collect()),
            });
        }
        Ok((rho, temp, curves))
    }

    /// Whether the table is 2-D (density × temperature).
    pub fn is_2d(&self) -> bool {
        !self.temp.is_empty()
    }

    /// The first and last density nodes, kg/m³.
    pub fn rho_range(&self) -> (f64, f64) {
        (self.rho[0], self.rho[self.rho.len() - 1])
    }

    /// The first and last temperature nodes in K; `None` for a 1-D table.
    pub fn t_range(&self) -> Option<(f64, f64)> {
        if self.is_2d() {
            Some((self.temp[0], self.temp[self.temp.len() - 1]))
        } else {
            None
        }
    }

    /// The table with a named cavitation pressure `p_cav` [Pa] (under
    /// [`OffTable::Extrapolate`]): stretched below the low-density edge the liquid follows the
    /// Tait law into tension until its pressure reaches `p_cav`, and stays there,
    /// p = max(p_Tait(ρ), p_cav), with the Tait sound speed (a cavitating liquid cannot carry
    /// more tension than its cavitation threshold; Brennen 1995, *Cavitation and Bubble
    /// Dynamics*, §1.2–1.3). The sound speed is kept so the step stays set by the liquid.
    pub fn with_cavitation(mut self, p_cav: f64) -> Table {
        self.cavitation = Some(p_cav);
        self
    }

    /// The named cavitation pressure [Pa], if any.
    pub fn cavitation(&self) -> Option<f64> {
        self.cavitation
    }

    /// p and c_s at (rho, T); T is ignored by a 1-D table.
    ///
    /// Returns `(p [Pa], c_s [m/s])`. Outside the table the [`OffTable`]
    /// chosen at load time applies: `Error` returns `Err` with the value and
    /// the range, `Clamp` evaluates at the nearest edge and adds one to
    /// [`Table::clamped`] (one per call, whether the density, the
    /// temperature or both were clamped). A non-finite density (or, in a 2-D
    /// table, temperature) is always an error.
    pub fn eval(&self, rho: f64, t: f64) -> Result<(f64, f64), String> {
        let mut edges = [false; 4];
        let out = self.lookup(rho, t, &mut edges)?;
        if edges.iter().any(|&e| e) {
            self.clamped.fetch_add(1, Ordering::Relaxed);
            for (c, _) in self.edges.iter().zip(edges).filter(|(_, e)| *e) {
                c.fetch_add(1, Ordering::Relaxed);
            }
        }
        Ok(out)
    }

    /// [`Table::eval`] without counting anything: for diagnostics that must not change the
    /// counters (the edge pressures, the pressure of a particle in a report).
    pub fn eval_uncounted(&self, rho: f64, t: f64) -> Result<(f64, f64), String> {
        self.lookup(rho, t, &mut [false; 4])
    }

    /// The pressures [Pa] at the table's first and last density nodes, at temperature `t`
    /// (ignored by a 1-D table): the pressures a clamped lookup gives. NaN where `t` is off a
    /// 2-D table under [`OffTable::Error`].
    pub fn edge_pressures(&self, t: f64) -> (f64, f64) {
        let (lo, hi) = self.rho_range();
        let p = |r: f64| self.eval_uncounted(r, t).map_or(f64::NAN, |v| v.0);
        (p(lo), p(hi))
    }

    /// p and c_s with the clamped edges flagged in `edges` (density below, above; temperature
    /// below, above).
    fn lookup(&self, rho: f64, t: f64, edges: &mut [bool; 4]) -> Result<(f64, f64), String> {
        let (e_rho, e_t) = edges.split_at_mut(2);
        let r = self.bring_in(rho, self.rho_range(), "density", "kg/m³", e_rho)?;
        let kr = locate(&self.rho, r);
        let tait = self.off == OffTable::Extrapolate && r != rho;
        let at = |c: &Curve| {
            if tait {
                c.tait(&self.rho, rho)
            } else {
                (c.p.eval(&self.rho, kr, r), c.cs.eval(&self.rho, kr, r))
            }
        };
        let (p, c) = if self.is_2d() {
            let range = (self.temp[0], self.temp[self.temp.len() - 1]);
            let tt = self.bring_in(t, range, "temperature", "K", e_t)?;
            let kt = locate(&self.temp, tt);
            if kt + 1 >= self.temp.len() {
                at(&self.curves[kt])
            } else {
                let w = (tt - self.temp[kt]) / (self.temp[kt + 1] - self.temp[kt]);
                let (p0, c0) = at(&self.curves[kt]);
                let (p1, c1) = at(&self.curves[kt + 1]);
                (p0 + w * (p1 - p0), c0 + w * (c1 - c0))
            }
        } else {
            at(&self.curves[0])
        };
        Ok(match self.cavitation {
            Some(p_cav) if tait && rho < r => (p.max(p_cav), c),
            _ => (p, c),
        })
    }

    /// How many lookups were clamped to the edge of the table so far (always
    /// 0 with [`OffTable::Error`]).
    pub fn clamped(&self) -> u64 {
        self.clamped.load(Ordering::Relaxed)
    }

    /// The clamped lookups so far, by edge.
    pub fn edge_counts(&self) -> EdgeCounts {
        let c = |k: usize| self.edges[k].load(Ordering::Relaxed);
        EdgeCounts {
            rho_below: c(0),
            rho_above: c(1),
            t_below: c(2),
            t_above: c(3),
        }
    }

    /// `v` itself when it lies in `range`, its clamp under
    /// [`OffTable::Clamp`], an error otherwise.
    fn bring_in(
        &self,
        v: f64,
        (lo, hi): (f64, f64),
        what: &str,
        unit: &str,
        edge: &mut [bool],
    ) -> Result<f64, String> {
        if !v.is_finite() {
            return Err(format!("{}: {what} {v} is not finite", self.file.display()));
        }
        if v >= lo && v <= hi {
            return Ok(v);
        }
        match self.off {
            OffTable::Error => Err(format!(
                "{}: {what} {v} {unit} is outside the table's range [{lo}, {hi}] {unit}",
                self.file.display()
            )),
            OffTable::Clamp | OffTable::Extrapolate => {
                edge[usize::from(v > hi)] = true;
                Ok(v.clamp(lo, hi))
            }
        }
    }
}

#[cfg(test)]
mod diesel;
#[cfg(test)]
mod tests;
