//! A run's snapshots in a decomposed run without gathering the state: VTU pieces per rank
//! tied by a `.pvtu`, CSV rows merged by id on rank 0, and the fragment statistics from the
//! liquid's rows alone (see docs/mpi.md, "Output").

use super::append_liquid_rows;
use crate::error::{Error, Result};
use crate::io;
use crate::io::fragments::FragmentLog;
use crate::io::quantile::kth_finite_ranks;
use crate::io::ranks::Ranks;
use crate::io::tip::TipLog;
use crate::particles::Field;
use crate::sim::fragments::{Liquid, Spec};
use crate::sim::liquid::{FluidState, TwoFluid};
use crate::sim::Simulation;
use std::path::Path;

/// What a snapshot writes: CSV and VTU files under `dir`, the rows of the liquid-state
/// series `series` (scenes with a tabulated fluid), and the fragment statistics of `frag`
/// (`fragments.csv` under `out`).
pub(super) struct SnapOut<'a> {
    pub dir: &'a Path,
    pub out: &'a Path,
    pub csv: bool,
    pub vtu: bool,
    pub series: Option<&'a Path>,
    pub frag: Option<&'a Spec>,
}

/// Write snapshot `k` (collective): the liquid-state rows (on the gathered state), the
/// fragment statistics, the VTU file or pieces (listed in `pvd`) and the CSV file.
pub(super) fn snapshot(
    sim: &mut Simulation,
    so: &SnapOut,
    k: usize,
    pvd: &mut Vec<(f64, String)>,
    frags: &mut FragmentLog,
) -> Result<()> {
    let ranks = Ranks::new(sim.comm());
    if sim.has_tabulated_fluid() {
        let states = liquid_state(sim);
        if let Some(path) = so.series {
            append_liquid_rows(path, sim, &states)?;
        }
    }
    if let Some(spec) = so.frag {
        if let Some(st) = fragment_stats(sim, spec, ranks) {
            frags.push(st);
            frags.write_csv(so.out)?;
        }
    }
    if so.vtu {
        let name = io::write_snapshot(so.dir, &format!("snap_{k:04}"), sim, ranks)?;
        pvd.push((sim.t, name));
        if ranks.is_root() {
            let p = so.dir.join("snapshots.pvd");
            io::vtu::write_pvd(&p, pvd).map_err(|reason| Error::Output {
                path: p.clone(),
                reason,
            })?;
        }
    }
    if so.csv {
        io::write_csv_ranks(&so.dir.join(format!("snap_{k:04}.csv")), sim, ranks)?;
    }
    note_output(sim);
    Ok(())
}

/// The fragment statistics of the whole run on rank 0 (`None` elsewhere): every rank's liquid
/// rows (id, position, volume, H) merged in id order, so rank 0 holds the liquid's
/// (D + 3) words per particle and nothing else of the state. Collective.
fn fragment_stats(
    sim: &Simulation,
    spec: &Spec,
    ranks: Ranks,
) -> Option<crate::sim::fragments::Stats> {
    let (liq, ids) = sim.liquid_with_ids(spec);
    if !ranks.distributed() {
        return Some(sim.fragment_stats_of(spec, &liq));
    }
    let dim = sim.dim();
    let row = |k: usize, out: &mut Vec<u64>| {
        out.push(ids[k]);
        out.extend((0..dim).map(|d| liq.pos[d][k].to_bits()));
        out.extend([liq.vol[k].to_bits(), liq.h[k].to_bits()]);
    };
    let mut all = Liquid::default();
    ranks.merge_to_root(ids.len(), dim + 3, &row, &mut |r: &[u64]| {
        for d in 0..dim {
            all.pos[d].push(f64::from_bits(r[1 + d]));
        }
        all.vol.push(f64::from_bits(r[1 + dim]));
        all.h.push(f64::from_bits(r[2 + dim]));
    });
    ranks.is_root().then(|| sim.fragment_stats_of(spec, &all))
}

/// [`Simulation::liquid_state`] of the whole run without gathering it: the counts are summed
/// over the ranks and the smallest, median and largest pressure per fluid found by the
/// rank-reduced selection ([`crate::io::quantile::kth_finite_ranks`]). The same as on the
/// gathered state while every pressure is finite (a run stops on a non-finite state; a NaN
/// would sort into the gathered list, here it is passed over). Collective.
pub(super) fn liquid_state(sim: &Simulation) -> Vec<FluidState> {
    let ranks = Ranks::new(sim.comm());
    let mut states = sim.liquid_state();
    if !ranks.distributed() {
        return states;
    }
    let p = sim.pressures_uncounted();
    let nf = sim.eval.phys.fluids.len();
    let fluid = sim
        .store
        .has(Field::Fluid)
        .then(|| sim.store.col(Field::Fluid).u64());
    let of = |i: usize| fluid.map_or(0, |f| f[i] as usize).min(nf - 1);
    let mut counts: Vec<f64> = states
        .iter()
        .flat_map(|s| [s.particles, s.below, s.above].map(|c| c as f64))
        .collect();
    ranks.sum(&mut counts);
    for (k, s) in states.iter_mut().enumerate() {
        let n = counts[3 * k] as usize;
        (s.particles, s.below, s.above) =
            (n, counts[3 * k + 1] as usize, counts[3 * k + 2] as usize);
        let v = |i: usize| if of(i) == k { p[i] } else { f64::NAN };
        let at = |j: usize| kth_finite_ranks(p.len(), &v, j, ranks).unwrap_or(f64::NAN);
        s.p_min = at(0);
        s.p_median = at(n / 2);
        s.p_max = at(n.wrapping_sub(1));
    }
    states
}

/// [`Simulation::two_fluid_state`] of the whole run without gathering it: every rank sends
/// the positions and fluids of its particles within H of another rank's block to that rank (the
/// neighbours its interior test needs), and the counts and percentiles are reduced over the
/// ranks (the rank-reduced selection; the same as on the gathered state while the values are
/// finite). Collective.
pub(super) fn two_fluid_state(sim: &Simulation) -> Option<TwoFluid> {
    let ranks = Ranks::new(sim.comm());
    let dc = match sim.par.as_ref() {
        Some(dc) if ranks.distributed() => dc,
        _ => return sim.two_fluid_state(),
    };
    if !sim.store.has(Field::Fluid) {
        return None;
    }
    let h = sim.h_max();
    let (me, size) = ranks.rank_size();
    let dim = sim.dim();
    let st = &sim.store;
    let fl = st.col(Field::Fluid).u64();
    let pos = |i: usize, d: usize| {
        if d < dim {
            st.get(Field::pos(d))[i]
        } else {
            0.0
        }
    };
    let mut send = vec![Vec::new(); size];
    for (i, &f) in fl.iter().enumerate() {
        let p = [pos(i, 0), pos(i, 1), pos(i, 2)];
        // the ranks whose block lies within H of the particle on every axis
        dc.cuts.ranks_near(p, h, |r| {
            if r != me {
                send[r].extend(p.map(f64::to_bits));
                send[r].push(f);
            }
        });
    }
    let halo: Vec<([f64; 3], u64)> = dc
        .comm
        .alltoallv_u64(send)
        .iter()
        .flat_map(|b| b.chunks_exact(4).collect::<Vec<_>>())
        .map(|w| ([w[0], w[1], w[2]].map(f64::from_bits), w[3]))
        .collect();
    let select = |v: &[f64], qs: &[f64], below: usize| {
        let mut c = [v.len() as f64, below as f64];
        ranks.sum(&mut c);
        let n = c[0] as usize;
        let q = qs
            .iter()
            .map(|&q| {
                if n == 0 {
                    return f64::NAN;
                }
                let k = ((q * (n - 1) as f64).floor() as usize).min(n - 1);
                kth_finite_ranks(v.len(), &|i| v[i], k, ranks).unwrap_or(f64::NAN)
            })
            .collect();
        (n, c[1] as usize, q)
    };
    sim.two_fluid_state_with(&halo, &select)
}

/// Count the output writers' buffers into the memory accounting.
pub(super) fn note_output(sim: &mut Simulation) {
    let pic = sim.scene.output.picture;
    let b = io::output_bytes(sim.store.len(), sim.dim(), pic);
    sim.mem.output = sim.mem.output.max(b);
}

/// Add the jet tip now to `tips` (a collective: every rank calls it) and rewrite `tip.csv`
/// (rank 0); nothing for a scene without a nozzle (`tips` is `None`).
pub(super) fn record_tip(
    sim: &Simulation,
    tips: Option<&mut TipLog>,
    out: &Path,
    root: bool,
) -> Result<()> {
    let Some(tips) = tips else {
        return Ok(());
    };
    tips.push(sim.t, sim.jet_tip());
    if root {
        tips.write_csv(out)?;
    }
    Ok(())
}

/// The pictures of the state now under `pics` as `name` (collective; rank 0 writes).
pub(super) fn pictures(sim: &Simulation, pics: &Path, name: &str) -> Result<()> {
    let made = match sim.is_root() {
        true => std::fs::create_dir_all(pics).map_err(|e| Error::io(pics, e)),
        false => Ok(()),
    };
    // every rank stops if rank 0 cannot make the folder (the drawing is collective)
    if sim.any_rank(made.is_err()) {
        made?;
        return Err(Error::Output {
            path: pics.to_path_buf(),
            reason: "rank 0 could not create the folder".into(),
        });
    }
    io::pictures::final_picture(sim, &pics.join(name))
}
