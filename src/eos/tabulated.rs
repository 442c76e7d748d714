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
//! range; [`OffTable::Clamp`] evaluates at the nearest edge and counts the
//! lookup in a counter read by [`Table::clamped`].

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
}

/// Pressure and sound speed along one isotherm (or the only curve of a 1-D
/// table), both as PCHIP interpolants on the table's density nodes.
#[derive(Debug, Clone)]
struct Curve {
    p: Pchip,
    cs: Pchip,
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

    /// p and c_s at (rho, T); T is ignored by a 1-D table.
    ///
    /// Returns `(p [Pa], c_s [m/s])`. Outside the table the [`OffTable`]
    /// chosen at load time applies: `Error` returns `Err` with the value and
    /// the range, `Clamp` evaluates at the nearest edge and adds one to
    /// [`Table::clamped`] (one per call, whether the density, the
    /// temperature or both were clamped). A non-finite density (or, in a 2-D
    /// table, temperature) is always an error.
    pub fn eval(&self, rho: f64, t: f64) -> Result<(f64, f64), String> {
        let mut clamped = false;
        let r = self.bring_in(rho, self.rho_range(), "density", "kg/m³", &mut clamped)?;
        let kr = locate(&self.rho, r);
        let at = |c: &Curve| (c.p.eval(&self.rho, kr, r), c.cs.eval(&self.rho, kr, r));
        let out = if self.is_2d() {
            let range = (self.temp[0], self.temp[self.temp.len() - 1]);
            let tt = self.bring_in(t, range, "temperature", "K", &mut clamped)?;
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
        if clamped {
            self.clamped.fetch_add(1, Ordering::Relaxed);
        }
        Ok(out)
    }

    /// How many lookups were clamped to the edge of the table so far (always
    /// 0 with [`OffTable::Error`]).
    pub fn clamped(&self) -> u64 {
        self.clamped.load(Ordering::Relaxed)
    }

    /// `v` itself when it lies in `range`, its clamp under
    /// [`OffTable::Clamp`], an error otherwise.
    fn bring_in(
        &self,
        v: f64,
        (lo, hi): (f64, f64),
        what: &str,
        unit: &str,
        clamped: &mut bool,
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
            OffTable::Clamp => {
                *clamped = true;
                Ok(v.clamp(lo, hi))
            }
        }
    }
}

#[cfg(test)]
mod tests {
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
        let text =
            "\u{feff}# c\r\n\r\n  cs ,  rho,p  \r\n 1000 , 700 , 1e5\r\n\t1010,\t710,\t2e6 \r\n";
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

    /// Generator of `configs/eos/diesel_100C.csv`. The sources and the method
    /// are written into the file's header by [`diesel::csv_text`].
    mod diesel {
        /// Anchor of the paper's Table 1.
        pub const RHO_A: f64 = 772.5;
        pub const P_A: f64 = 5.0e6;
        pub const T_C: f64 = 100.0;

        /// Batzle & Wang (1992) Eqs. (18) and (19): density (g/cm³) of a dead
        /// oil of reference density `rho0` (g/cm³ at 15.6 °C, 0.1 MPa) at
        /// `t` °C and `p` MPa.
        pub fn bw_density(rho0: f64, t: f64, p: f64) -> f64 {
            let rho_p =
                rho0 + (0.00277 * p - 1.71e-7 * p.powi(3)) * (rho0 - 1.15).powi(2) + 3.49e-4 * p;
            rho_p / (0.972 + 3.81e-4 * (t + 17.78).powf(1.175))
        }

        /// Batzle & Wang (1992) Eq. (20a): sound speed (m/s) of a dead oil.
        pub fn bw_velocity(rho0: f64, t: f64, p: f64) -> f64 {
            2096.0 * (rho0 / (2.6 - rho0)).sqrt() - 3.7 * t + 4.64 * p + 0.0115 * bw_b(rho0) * t * p
        }

        /// (∂V/∂P)_T of Eq. (20a), m/s per MPa.
        pub fn bw_dvdp(rho0: f64, t: f64) -> f64 {
            4.64 + 0.0115 * bw_b(rho0) * t
        }

        fn bw_b(rho0: f64) -> f64 {
            4.12 * (1.08 / rho0 - 1.0).sqrt() - 1.0
        }

        pub struct Fit {
            /// g/cm³ at 15.6 °C, 0.1 MPa
            pub rho0: f64,
            pub c_a: f64,
            pub dcdp: f64,
            pub k_a: f64,
            pub kprime: f64,
        }

        pub fn fit() -> Fit {
            // ρ0 such that Eqs. (18)+(19) give the anchor density; the density
            // is increasing in ρ0, so bisect.
            let target = RHO_A / 1000.0;
            let (mut lo, mut hi) = (0.6, 1.0);
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                if bw_density(mid, T_C, P_A / 1e6) < target {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            let rho0 = 0.5 * (lo + hi);
            let c_a = bw_velocity(rho0, T_C, P_A / 1e6);
            let dcdp = bw_dvdp(rho0, T_C) * 1e-6; // m/s per Pa
            let k_a = RHO_A * c_a * c_a;
            let kprime = 1.0 + 2.0 * RHO_A * c_a * dcdp;
            Fit {
                rho0,
                c_a,
                dcdp,
                k_a,
                kprime,
            }
        }

        /// Density and sound speed at pressure `p` (Pa) on the Murnaghan
        /// barotrope through the anchor.
        pub fn murnaghan(f: &Fit, p: f64) -> (f64, f64) {
            let k = f.k_a + f.kprime * (p - P_A);
            let rho = RHO_A * (k / f.k_a).powf(1.0 / f.kprime);
            (rho, (k / rho).sqrt())
        }

        /// Node pressures, Pa: 1, 5, 10, 20, 30, 40, 50, 60, 75, 100, 125,
        /// 150 bar, then every 50 bar from 200 to 2000 bar.
        pub fn pressures() -> Vec<f64> {
            let mut bar: Vec<f64> = vec![
                1.0, 5.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 75.0, 100.0, 125.0, 150.0,
            ];
            bar.extend((4..=40).map(|k| 50.0 * k as f64));
            bar.into_iter().map(|b| b * 1e5).collect()
        }

        pub fn rows() -> Vec<(f64, f64, f64)> {
            let f = fit();
            pressures()
                .into_iter()
                .map(|p| {
                    let (rho, c) = murnaghan(&f, p);
                    (rho, p, c)
                })
                .collect()
        }

        pub fn row_text(rho: f64, p: f64, c: f64) -> String {
            format!("{rho:.6},{p:.0},{c:.4}")
        }

        /// The whole file: comment block, header, rows.
        pub fn csv_text() -> String {
            let f = fit();
            let api = 141.5 / f.rho0 - 131.5;
            let rows = rows();
            let cmp = |bar: f64| {
                let p = bar * 1e5;
                let (_, c) = murnaghan(&f, p);
                format!(
                    "#     {bar:6.0} bar:  Eq. (20a) {:7.1} m/s   table {c:7.1} m/s",
                    bw_velocity(f.rho0, T_C, p / 1e6)
                )
            };
            let first = rows[0];
            let last = rows[rows.len() - 1];
            let mut s = String::new();
            let mut l = |line: &str| {
                s.push_str(line);
                s.push('\n');
            };
            l("# Diesel fuel at 100 °C (373.15 K): barotropic equation of state p(rho), c_s(rho)");
            l("# for jetsph. Schnetter, Kunze & Speith, \"Fluid Jet Simulations using SPH\", Table 1:");
            l("# Diesel 772.5 kg/m^3 at 50 bar and 100 °C, \"tabulated\" EOS.");
            l("#");
            l("# Format (see src/eos/tabulated.rs): '#' lines are comments, blank lines are ignored,");
            l("# the first other line is the header; columns rho [kg/m^3], p [Pa], cs [m/s],");
            l("# density strictly increasing, pressure non-decreasing.");
            l("#");
            l("# Sources");
            l("#  [BW]  M. Batzle and Z. Wang, \"Seismic properties of pore fluids\", Geophysics 57(11),");
            l("#        1396-1408 (1992), doi:10.1190/1.1443207. Correlations for dead (gas-free)");
            l("#        petroleum oils in terms of the reference density rho0 [g/cm^3, 15.6 °C, 0.1 MPa],");
            l("#        T [°C], P [MPa]:");
            l("#        Eq. (18)  rho_P = rho0 + (0.00277 P - 1.71e-7 P^3)(rho0 - 1.15)^2 + 3.49e-4 P");
            l("#        Eq. (19)  rho   = rho_P / (0.972 + 3.81e-4 (T + 17.78)^1.175)");
            l("#        Eq. (20a) V     = 2096 sqrt(rho0/(2.6 - rho0)) - 3.7 T + 4.64 P");
            l("#                          + 0.0115 [4.12 sqrt(1.08/rho0 - 1) - 1] T P      [m/s]");
            l("#        (V is the ultrasonic, i.e. isentropic, sound speed.)");
            l("#  [M]   F. D. Murnaghan, \"The compressibility of media under extreme pressures\",");
            l("#        Proc. Natl. Acad. Sci. USA 30, 244-247 (1944): bulk modulus linear in pressure.");
            l("#");
            l("# Method");
            l("#  Anchor (paper, Table 1): rho_a = 772.5 kg/m^3 at p_a = 50 bar, T = 100 °C.");
            l(&format!(
                "#  1. rho0 such that [BW] Eqs. (18)+(19) give rho_a at 100 °C, 5 MPa: rho0 = {:.2} kg/m^3",
                f.rho0 * 1000.0
            ));
            l(&format!(
                "#     (API gravity {api:.1}), an ordinary diesel density (EN 590: 820-845 kg/m^3 at 15 °C)."
            ));
            l(&format!(
                "#  2. [BW] Eq. (20a) at 100 °C, 5 MPa: c_a = {:.1} m/s, (dc/dP)_T = {:.3} m/s per MPa;",
                f.c_a,
                f.dcdp * 1e6
            ));
            l(&format!(
                "#     isentropic bulk modulus K_a = rho_a c_a^2 = {:.1} MPa.",
                f.k_a / 1e6
            ));
            l("#  3. Eq. (20a) is linear in P; instead of extrapolating it to 2000 bar the pressure");
            l("#     dependence is carried by a linear isentropic bulk modulus [M],");
            l("#       K_s(p) = K_a + K' (p - p_a),  K' = dK_s/dp = 1 + 2 rho_a c_a (dc/dP)");
            l(&format!(
                "#     with K' = {:.3} from step 2. Integrating drho/dp = 1/c^2 = rho/K_s from the anchor:",
                f.kprime
            ));
            l("#       rho(p) = rho_a [1 + K'(p - p_a)/K_a]^(1/K'),   c_s(p) = sqrt(K_s(p)/rho(p)),");
            l("#     so that c_s^2 = dp/drho holds exactly along the table.");
            l("#  4. Nodes at p = 1, 5, 10, 20, 30, 40, 50, 60, 75, 100, 125, 150 bar and every 50 bar");
            l(&format!(
                "#     from 200 to 2000 bar: {} nodes, rho {:.3}..{:.3} kg/m^3, c_s {:.1}..{:.1} m/s.",
                rows.len(),
                first.0,
                last.0,
                first.2,
                last.2
            ));
            l("#     rho printed to 1e-6 kg/m^3, p in Pa, c_s to 1e-4 m/s. The 50-bar node is exact.");
            l("#  Eq. (20a) itself at 100 °C, for comparison:");
            l(&cmp(1.0));
            l(&cmp(500.0));
            l(&cmp(1000.0));
            l(&cmp(2000.0));
            l("#");
            l("# Caveats");
            l("#  [BW] is a correlation for petroleum oils by density, not a measurement on this diesel.");
            l("#  Diesel-specific measurements stop below 100 °C: Dzida & Prusakiewicz, Fuel 87 (2008)");
            l("#  1941-1948 (293-318 K, 0.1-101 MPa); Payri, Salvador, Gimeno & Bracho, Fuel 90 (2011)");
            l("#  1172-1180 (298-343 K, 15-180 MPa); Tat & Van Gerpen, JAOCS 80 (2003) 1127-1130");
            l("#  (20 and 40 °C, to 32.46 MPa). c_s and dc/dP are taken at 100 °C; the adiabatic");
            l("#  heating along a true isentrope is not modelled. K' is held constant although it");
            l("#  falls with pressure in real liquids, so c_s is likely too high at the top of the table.");
            l("#");
            l("# Generated by the test diesel_table_matches_generator in src/eos/tabulated.rs, which checks");
            l("# this file; `JETSPH_WRITE_TABLES=1 cargo test --release diesel_table` rewrites it.");
            l("rho,p,cs");
            for (rho, p, c) in rows {
                l(&row_text(rho, p, c));
            }
            s
        }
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
        let committed =
            std::fs::read_to_string(diesel_path()).expect("configs/eos/diesel_100C.csv");
        let gen = diesel::csv_text();
        if std::env::var("JETSPH_WRITE_TABLES").as_deref() == Ok("1") && committed != gen {
            std::fs::write(diesel_path(), &gen).unwrap();
            println!("rewrote {} from the generator", diesel_path().display());
        }
        let (fl, gl): (Vec<&str>, Vec<&str>) = (committed.lines().collect(), gen.lines().collect());
        assert_eq!(fl.len(), gl.len(), "line count differs from the generator");
        for (i, (a, b)) in fl.iter().zip(&gl).enumerate() {
            let nums = |s: &str| -> Option<Vec<f64>> {
                s.split(',').map(|x| x.trim().parse().ok()).collect()
            };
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
}
