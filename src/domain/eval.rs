//! The halo exchange of a decomposed right-hand side: each rank receives the particles within
//! the stencil depth of its own, evaluates owned and halo particles together in the global
//! order, and keeps the owned results.

use super::thin::{eval_thin, idle_thin, HaloDepth};
use super::{halo_lists, Decomp, RankBox};
use crate::physics::{Col, Pipeline};
use crate::sweep::{Evaluator, RhsInput, RhsOutput};

/// Evaluate the right-hand side of this rank's particles `inp` (store order, keys in
/// `dc.keys`): receive the halo, order owned and halo particles by (key, id), evaluate all of
/// them and keep the owned results in `out`. `extents` are all ranks' boxes for this
/// evaluation, `h_max` the largest support of all ranks, `mode` the halo's depth. Collective.
#[allow(clippy::too_many_arguments)]
pub(crate) fn eval_distributed(
    eval: &mut Evaluator,
    dc: &mut Decomp,
    ids: &[u64],
    inp: &RhsInput,
    extents: &[RankBox],
    h_max: f64,
    mode: HaloDepth,
    out: &mut RhsOutput,
) {
    let dim = eval.phys.dim;
    let n = inp.m.len();
    let passes = match mode {
        HaloDepth::Deep => eval.stencil_passes(),
        HaloDepth::Thin { .. } => 1,
    };
    let depth = passes as f64 * h_max * (1.0 + 1e-9);
    let period: [Option<f64>; 3] =
        std::array::from_fn(|d| (d < dim && eval.geo.periodic[d]).then_some(eval.geo.length[d]));
    let lists = halo_lists(dc.comm.rank(), &inp.x[..dim], extents, depth, period);
    // the halo sends the input columns the pipeline's passes read: positions (the pair search),
    // velocities, mass and u (every scene's force pass and EOS), the fluid where a pass reads
    // it, H where it varies, and the evolved density or volume
    let cols = Pipeline::new(&eval.phys).columns();
    let (multi, var_h, extra) = (cols.has(Col::Fluid), cols.has(Col::H), inp.extra);
    debug_assert_eq!(multi, !inp.fluid.is_empty());
    debug_assert_eq!(var_h, !inp.h.is_empty());
    // row: key, id, x, v, u, m, [fluid], [h], [extra]
    let words = 4 + 2 * dim + multi as usize + var_h as usize + extra.is_some() as usize;
    let pack = |i: usize, b: &mut Vec<u64>| {
        b.push(dc.keys[i]);
        b.push(ids[i]);
        b.extend((0..dim).map(|d| inp.x[d][i].to_bits()));
        b.extend((0..dim).map(|d| inp.v[d][i].to_bits()));
        b.push(inp.u[i].to_bits());
        b.push(inp.m[i].to_bits());
        if multi {
            b.push(inp.fluid[i]);
        }
        if var_h {
            b.push(inp.h[i].to_bits());
        }
        if let Some(e) = extra {
            b.push(e[i].to_bits());
        }
    };
    let send: Vec<Vec<u64>> = lists
        .iter()
        .map(|l| {
            let mut b = Vec::with_capacity(l.len() * words);
            l.iter().for_each(|&i| pack(i, &mut b));
            b
        })
        .collect();
    // only the halo travels as rows; the owned particles are read from their own columns
    let t = std::time::Instant::now();
    let halo = dc.comm.alltoallv_u64(send).concat();
    let nh = halo.len() / words;
    dc.stats.halo.wait_s += t.elapsed().as_secs_f64();
    dc.stats.halo.exchanges += 1;
    dc.stats.halo.particles += nh as u64;
    dc.stats.halo_received += nh as u64;
    dc.stats.last_halo = nh;
    if eval.pair_counts.is_none() {
        eval.pair_counts = Some(Vec::new());
    }
    let order = merged_order(&dc.keys, ids, &halo, words);
    let (order, halo) = (&order, &halo);
    // a column in the merged order: owned particle s < n from its column, halo row s − n
    // from the row's word `c`
    let column = |own: &[f64], c: usize| -> Vec<f64> {
        order
            .iter()
            .map(|&s| match (s as usize).checked_sub(n) {
                None => own[s as usize],
                Some(j) => f64::from_bits(halo[j * words + c]),
            })
            .collect()
    };
    let xs: Vec<Vec<f64>> = (0..dim).map(|d| column(inp.x[d], 2 + d)).collect();
    let vs: Vec<Vec<f64>> = (0..dim).map(|d| column(inp.v[d], 2 + dim + d)).collect();
    let u = column(inp.u, 2 + 2 * dim);
    let m = column(inp.m, 3 + 2 * dim);
    let mut k = 4 + 2 * dim;
    let fluid: Vec<u64> = if multi {
        k += 1;
        order
            .iter()
            .map(|&s| match (s as usize).checked_sub(n) {
                None => inp.fluid[s as usize],
                Some(j) => halo[j * words + k - 1],
            })
            .collect()
    } else {
        Vec::new()
    };
    let h: Vec<f64> = if var_h {
        k += 1;
        column(inp.h, k - 1)
    } else {
        Vec::new()
    };
    let ex: Option<Vec<f64>> = extra.map(|e| column(e, k));
    let empty: &[f64] = &[];
    let mut x = [empty; 3];
    let mut v = [empty; 3];
    for d in 0..dim {
        x[d] = &xs[d];
        v[d] = &vs[d];
    }
    let local = RhsInput {
        x,
        v,
        u: &u,
        m: &m,
        fluid: &fluid,
        h: &h,
        extra: ex.as_deref(),
    };
    let mut owned_at = vec![0u32; n];
    for (k, &s) in order.iter().enumerate() {
        if (s as usize) < n {
            owned_at[s as usize] = k as u32;
        }
    }
    if order.is_empty() {
        *out = RhsOutput::default();
        dc.counts.clear();
        if mode != HaloDepth::Deep {
            idle_thin(eval, dc);
        }
        return;
    }
    match mode {
        HaloDepth::Deep => eval.eval(&local, out),
        HaloDepth::Thin { overlap } => {
            eval_thin(eval, dc, &lists, &local, order, &owned_at, overlap, out)
        }
    }
    if let Some(pc) = &eval.pair_counts {
        dc.counts = owned_at.iter().map(|&k| pc[k as usize]).collect();
    }
    let pick = |c: &mut Vec<f64>| {
        if !c.is_empty() {
            *c = owned_at.iter().map(|&k| c[k as usize]).collect();
        }
    };
    for a in out.a.iter_mut() {
        pick(a);
    }
    for c in [
        &mut out.du,
        &mut out.dextra,
        &mut out.rho,
        &mut out.cs,
        &mut out.mu_max,
        &mut out.p,
        &mut out.frac,
    ] {
        pick(c);
    }
}

/// The evaluation order of owned and halo particles: ascending (key, id), owned particle i as
/// i, halo row j (of `words` words, key and id first) as n + j. The owned particles (`keys`,
/// `ids`, store order) are already in that order after the step's sort: then only the halo is
/// sorted and the two merged (otherwise both are sorted), so no table of the owned rows is
/// built.
fn merged_order(keys: &[u64], ids: &[u64], halo: &[u64], words: usize) -> Vec<u32> {
    let (n, nh) = (ids.len(), halo.len() / words);
    let own = |i: usize| (keys[i], ids[i]);
    let row = |j: usize| (halo[j * words], halo[j * words + 1]);
    let mut hs: Vec<u32> = (0..nh as u32).collect();
    hs.sort_unstable_by_key(|&j| row(j as usize));
    let os: Option<Vec<u32>> = (!(1..n).all(|i| own(i - 1) < own(i))).then(|| {
        let mut v: Vec<u32> = (0..n as u32).collect();
        v.sort_unstable_by_key(|&i| own(i as usize));
        v
    });
    let oi = |a: usize| os.as_ref().map_or(a, |v| v[a] as usize);
    let mut order = Vec::with_capacity(n + nh);
    let (mut a, mut b) = (0, 0);
    while a < n || b < nh {
        if b == nh || (a < n && own(oi(a)) < row(hs[b] as usize)) {
            order.push(oi(a) as u32);
            a += 1;
        } else {
            order.push((n + hs[b] as usize) as u32);
            b += 1;
        }
    }
    order
}

#[cfg(test)]
mod tests {
    use super::merged_order;

    #[test]
    fn merged_order_is_the_sort_of_owned_and_halo_by_key_and_id() {
        // owned in order, and owned out of order; the halo interleaves at both ends
        let words = 3;
        let halo: Vec<u64> = [(5, 9), (1, 4), (7, 2), (5, 1)]
            .iter()
            .flat_map(|&(k, i)| [k, i, 0])
            .collect();
        for (keys, ids) in [
            (vec![2u64, 5, 5, 6], vec![3u64, 0, 2, 8]),
            (vec![5u64, 2, 6, 5], vec![2u64, 3, 8, 0]),
        ] {
            let n = keys.len();
            let mut want: Vec<(u64, u64, u32)> = (0..n)
                .map(|i| (keys[i], ids[i], i as u32))
                .chain((0..4).map(|j| (halo[j * words], halo[j * words + 1], (n + j) as u32)))
                .collect();
            want.sort_unstable();
            let want: Vec<u32> = want.iter().map(|t| t.2).collect();
            assert_eq!(merged_order(&keys, &ids, &halo, words), want);
        }
    }
}
