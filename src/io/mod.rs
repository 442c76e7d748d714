//! Output: `final.csv`, snapshots (VTU for ParaView with a `.pvd` time series; CSV in 1-D),
//! `summary.json`, and PNG pictures.

pub mod fragments;
pub mod picture;
pub mod pictures;
pub mod quantile;
pub mod tip;
pub mod vtu;

use crate::error::{Error, Result};
use crate::particles::Field;
use crate::sim::Simulation;
use std::fmt::Write as _;
use std::path::Path;

/// Write `final.csv` (and CSV snapshots): a header, then one row per particle in id order with
/// `id, x[, y, z], vx[, vy, vz], rho, p, u, m, h, fluid` (fluid is 0 in single-fluid scenes;
/// p comes from the EOS, h from the constant support where there is no `h` column). Streams to
/// the file, so memory stays O(N) in numbers, not in text.
pub fn write_csv(path: &Path, sim: &Simulation) -> Result<()> {
    use std::io::Write;
    let io_err = |e| Error::io(path, e);
    let file = std::fs::File::create(path).map_err(io_err)?;
    let mut w = std::io::BufWriter::with_capacity(WRITE_BUFFER, file);
    let st = &sim.store;
    let dim = sim.dim();
    let mut head: Vec<&str> = vec!["id"];
    head.extend((0..dim).map(|d| Field::pos(d).name()));
    head.extend((0..dim).map(|d| Field::vel(d).name()));
    head.extend(["rho", "p", "u", "m", "h", "fluid"]);
    writeln!(w, "{}", head.join(",")).map_err(io_err)?;
    let ids = st.ids();
    let mut idx: Vec<u32> = (0..st.len() as u32).collect();
    idx.sort_by_key(|&i| ids[i as usize]);
    let mut line = String::with_capacity(256);
    for i in idx {
        let i = i as usize;
        line.clear();
        write!(line, "{}", ids[i]).unwrap();
        for d in 0..dim {
            write!(line, ",{:e}", st.get(Field::pos(d))[i]).unwrap();
        }
        for d in 0..dim {
            write!(line, ",{:e}", st.get(Field::vel(d))[i]).unwrap();
        }
        let h = sim.h_of(i);
        let fluid = if st.has(Field::Fluid) {
            st.col(Field::Fluid).u64()[i]
        } else {
            0
        };
        write!(
            line,
            ",{:e},{:e},{:e},{:e},{:e},{fluid}",
            st.get(Field::Rho)[i],
            sim.p_cs_at(i).0,
            st.get(Field::U)[i],
            st.get(Field::M)[i],
            h
        )
        .unwrap();
        writeln!(w, "{line}").map_err(io_err)?;
    }
    w.flush().map_err(io_err)
}

/// Write text to a file, naming the file on failure.
pub fn write_text(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text).map_err(|e| Error::io(path, e))
}

/// Write a VTU snapshot of every allocated column (velocity as a vector), plus pressure and
/// sound speed, each array streamed from the store in place ([`vtu::write_vtu`]): the
/// snapshot copies nothing of the state. Array names and order are those of the format's
/// first version (`velocity`, `id`, the other columns in registry order, `p`, `cs`), so
/// ParaView state files keep working.
pub fn write_snapshot_vtu(path: &Path, sim: &Simulation) -> Result<()> {
    let store = &sim.store;
    let dim = sim.dim();
    let coords: Vec<&[f64]> = (0..dim).map(|d| store.get(Field::pos(d))).collect();
    let vel: Vec<&[f64]> = (0..dim).map(|d| store.get(Field::vel(d))).collect();
    let mut data = vec![
        vtu::PointData::Vector("velocity", &vel),
        vtu::PointData::Int("id", store.ids()),
    ];
    for f in store.fields() {
        if matches!(
            f,
            Field::Id
                | Field::X
                | Field::Y
                | Field::Z
                | Field::Vx
                | Field::Vy
                | Field::Vz
                | Field::P
                | Field::Cs
        ) {
            continue;
        }
        match f.info().elem {
            crate::particles::ElemType::U64 => {
                data.push(vtu::PointData::Int(f.name(), store.col(f).u64()))
            }
            crate::particles::ElemType::F64 => {
                data.push(vtu::PointData::Scalar(f.name(), store.get(f)))
            }
        }
    }
    let p = |i: usize| sim.p_cs_at(i).0;
    let cs = |i: usize| sim.p_cs_at(i).1;
    data.push(vtu::PointData::Computed("p", &p));
    data.push(vtu::PointData::Computed("cs", &cs));
    vtu::write_vtu(path, &coords, &data).map_err(|reason| Error::Output {
        path: path.to_path_buf(),
        reason,
    })
}

/// Capacity of each output file's write buffer [bytes].
pub const WRITE_BUFFER: usize = 1 << 20;

/// Bytes the output writers allocate besides the columns they read in place, for `n`
/// particles in `dim` dimensions (the memory accounting's `output`): a file's write buffer
/// ([`WRITE_BUFFER`]) plus `final.csv`'s id order (4 B per particle); a picture's RGB bitmap
/// (1000 × 900 × 3 B) and the quantile scratch (at most 4,096 values); in 1-D the profile
/// picture's sorted copies (an index and four columns, 40 B per particle). The writers do not
/// run at the same time, so this is the largest of them.
pub fn output_bytes(n: usize, dim: usize, picture: bool) -> usize {
    let csv = WRITE_BUFFER + 4 * n;
    let pic = match (picture, dim) {
        (false, _) => 0,
        (true, 1) => 3 * 1200 * 900 + 48 * n,
        (true, _) => 3 * 1000 * 900 + 8 * 4096,
    };
    csv.max(pic)
}

/// Peak resident set size of this process in bytes (`VmHWM` of /proc/self/status), if known.
pub fn peak_rss_bytes() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}
