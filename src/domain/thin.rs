//! The thin halo (issue 18 item 5; the paper's code exchanged per pass): each rank receives the
//! particles within one support H of its own, and before each chained pass that reads what an
//! earlier one wrote at neighbours ([`crate::sweep::relay::relay_points`]) it receives its halo
//! particles' values of those frame columns, and of their wall ghosts, from their owners. The
//! owner computed them with the particle's whole neighbourhood, in the global (key, id) order,
//! so they are the serial run's bits, and so is every owned result.
//!
//! The sweep runs a pass that follows a relay point fused with the earlier ones on the slabs
//! that read no halo particle, and on the border slabs only at its last step, after the
//! exchange; with `run.halo_overlap` the exchange runs on a communication thread while the
//! pass runs on that step's other slabs.

use super::{Comm, Decomp};
use crate::config::HaloChoice;
use crate::pairs::Frame;
use crate::physics::{Col, Cols, Pipeline};
use crate::sweep::relay::{frame_col, frame_col_mut, frame_keys, relay_points, Relay};
use crate::sweep::{Evaluator, RhsInput, RhsOutput};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Instant;

/// The halo of one right-hand side.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HaloDepth {
    /// P·H, one exchange.
    Deep,
    /// H, an exchange before each relay point; `overlap`: with the interior slabs.
    Thin {
        /// Overlap the exchange with the interior slabs.
        overlap: bool,
    },
}

/// Measured extra cost of a thin halo's right-hand side over a deep one's on the same
/// particles, as a fraction: the border slabs' pair data built twice, the extra exchanges and
/// the wait for the neighbours' end of sweep. The mean of three quiet-machine measurements
/// (+0.48, +0.40, +0.04: `tools/halo_depth 40 2`, docs/mpi.md "Halo depth"; the loaded
/// machine's had given 0.1).
pub const THIN_OVERHEAD: f64 = 0.3;

/// The halo for `choice` given all ranks' x extents, the largest support and `passes` chained
/// passes: `auto` predicts each rank's evaluated particles relative to its own, 1 + s·P·H/w
/// deep and (1 + s·H/w)(1 + [`THIN_OVERHEAD`]) thin (w the rank's width, s its sides with a
/// neighbour), and takes thin when it is less on the widest-halo rank. The same on every rank.
pub fn choose(
    choice: HaloChoice,
    overlap: bool,
    passes: usize,
    extents: &[(f64, f64)],
    h: f64,
    periodic: bool,
) -> HaloDepth {
    let thin = HaloDepth::Thin { overlap };
    match choice {
        HaloChoice::Deep => HaloDepth::Deep,
        HaloChoice::Thin => thin,
        HaloChoice::Auto if passes < 2 => HaloDepth::Deep,
        HaloChoice::Auto => {
            let live: Vec<(f64, f64)> = extents.iter().copied().filter(|e| e.0 <= e.1).collect();
            let k = live.len();
            let worst = (0..k)
                .map(|r| {
                    let sides = if periodic && k > 1 {
                        2.0
                    } else {
                        (r > 0) as u8 as f64 + (r + 1 < k) as u8 as f64
                    };
                    sides / (live[r].1 - live[r].0).max(h * 1e-6)
                })
                .fold(0.0, f64::max);
            let deep = 1.0 + worst * passes as f64 * h;
            let thin_cost = (1.0 + worst * h) * (1.0 + THIN_OVERHEAD);
            if thin_cost < deep {
                thin
            } else {
                HaloDepth::Deep
            }
        }
    }
}

/// Counters of the thin halo's exchanges (the deep one's single exchange counted too).
#[derive(Clone, Debug, Default)]
pub struct HaloStats {
    /// Halo exchanges (the right-hand side's first and each relay point's), summed.
    pub exchanges: u64,
    /// Halo particles received, summed over exchanges.
    pub particles: u64,
    /// Seconds this rank's evaluating thread was blocked in halo exchanges.
    pub wait_s: f64,
    /// Right-hand sides evaluated with a thin halo.
    pub thin_rhs: u64,
}

/// An exchange in flight: the send buffers (blocking) or the communication thread.
enum Flight {
    Send(Vec<Vec<u64>>),
    Thread(JoinHandle<Vec<Vec<u64>>>),
}

/// The [`Relay`] of one right-hand side: this rank's send lists and where its owned and halo
/// particles sit in the evaluation's (merged) input order.
struct ThinRelay<'a> {
    comm: Arc<dyn Comm>,
    lists: &'a [Vec<usize>],
    owned_at: &'a [u32],
    halo_at: Vec<u32>,
    foreign: Vec<bool>,
    overlap: bool,
    frame_of: Vec<u32>,
    ghost_start: Vec<u32>,
    ghost_frame: Vec<u32>,
    keys: Vec<(Col, usize)>,
    flight: Option<Flight>,
    stats: &'a mut HaloStats,
}

impl ThinRelay<'_> {
    /// Frame index of each input particle and each one's ghosts' (in ghost order), once per
    /// evaluation (the frame order is fixed while it runs).
    fn index(&mut self, perm: &[u32], ghost_of: &[u32]) {
        let nl = self.foreign.len();
        self.frame_of = vec![u32::MAX; nl];
        let mut gframe = vec![0u32; ghost_of.len()];
        for (k, &p) in perm.iter().enumerate() {
            let p = p as usize;
            if p < nl {
                self.frame_of[p] = k as u32;
            } else {
                gframe[p - nl] = k as u32;
            }
        }
        let mut start = vec![0u32; nl + 1];
        for &o in ghost_of {
            start[o as usize + 1] += 1;
        }
        for i in 0..nl {
            start[i + 1] += start[i];
        }
        let mut fill = start.clone();
        let mut frames = vec![0u32; ghost_of.len()];
        for (g, &o) in ghost_of.iter().enumerate() {
            frames[fill[o as usize] as usize] = gframe[g];
            fill[o as usize] += 1;
        }
        self.ghost_start = start;
        self.ghost_frame = frames;
    }

    fn ghosts(&self, l: usize) -> &[u32] {
        &self.ghost_frame[self.ghost_start[l] as usize..self.ghost_start[l + 1] as usize]
    }
}

impl Relay for ThinRelay<'_> {
    fn foreign(&self, i: usize) -> bool {
        self.foreign[i]
    }
    fn overlap(&self) -> bool {
        self.overlap
    }
    fn start(&mut self, cols: Cols, frame: &Frame, perm: &[u32], ghost_of: &[u32]) {
        if self.frame_of.is_empty() {
            self.index(perm, ghost_of);
        }
        self.keys = frame_keys(frame, cols);
        let vecs: Vec<&[f64]> = self.keys.iter().map(|&k| frame_col(frame, k)).collect();
        // per particle: its ghost count, then per column its value and its ghosts' values
        let send: Vec<Vec<u64>> = self
            .lists
            .iter()
            .map(|l| {
                let mut b = Vec::new();
                for &i in l {
                    let li = self.owned_at[i] as usize;
                    let (f, gs) = (self.frame_of[li] as usize, self.ghosts(li));
                    b.push(gs.len() as u64);
                    for v in &vecs {
                        b.push(v[f].to_bits());
                        b.extend(gs.iter().map(|&g| v[g as usize].to_bits()));
                    }
                }
                b
            })
            .collect();
        self.flight = Some(if self.overlap {
            let comm = self.comm.clone();
            Flight::Thread(std::thread::spawn(move || comm.alltoallv_u64(send)))
        } else {
            Flight::Send(send)
        });
    }
    fn finish(&mut self, frame: &mut Frame) {
        let t = Instant::now();
        let recv = match self.flight.take().expect("finish after start") {
            Flight::Send(send) => self.comm.alltoallv_u64(send),
            Flight::Thread(h) => h.join().expect("the halo's communication thread"),
        };
        self.stats.wait_s += t.elapsed().as_secs_f64();
        self.stats.exchanges += 1;
        let keys = std::mem::take(&mut self.keys);
        let mut j = 0;
        for buf in &recv {
            let mut w = 0;
            while w < buf.len() {
                let li = self.halo_at[j] as usize;
                let f = self.frame_of[li] as usize;
                let gs = self.ghosts(li).to_vec();
                assert_eq!(
                    buf[w] as usize,
                    gs.len(),
                    "thin halo: a halo particle's wall ghosts differ from its owner's"
                );
                w += 1;
                for &k in &keys {
                    let v = frame_col_mut(frame, k);
                    v[f] = f64::from_bits(buf[w]);
                    for (q, &g) in gs.iter().enumerate() {
                        v[g as usize] = f64::from_bits(buf[w + 1 + q]);
                    }
                    w += 1 + gs.len();
                }
                j += 1;
            }
        }
        assert_eq!(
            j,
            self.halo_at.len(),
            "thin halo: every halo particle relayed"
        );
        self.stats.particles += j as u64;
    }
}

/// Evaluate the merged input `local` (owned and halo particles in (key, id) order: `order[k]`
/// is owned particle s < n or halo row s − n; `owned_at[i]` owned particle i's place) with the
/// thin halo's exchanges between passes. `lists` are this rank's send lists (store indices).
/// Collective.
#[allow(clippy::too_many_arguments)]
pub(super) fn eval_thin(
    eval: &mut Evaluator,
    dc: &mut Decomp,
    lists: &[Vec<usize>],
    local: &RhsInput,
    order: &[u32],
    owned_at: &[u32],
    overlap: bool,
    out: &mut RhsOutput,
) {
    let n = owned_at.len();
    let mut halo_at = vec![0u32; order.len() - n];
    let mut foreign = vec![false; order.len()];
    for (k, &s) in order.iter().enumerate() {
        if let Some(j) = (s as usize).checked_sub(n) {
            halo_at[j] = k as u32;
            foreign[k] = true;
        }
    }
    let mut relay = ThinRelay {
        comm: dc.comm.clone(),
        lists,
        owned_at,
        halo_at,
        foreign,
        overlap,
        frame_of: Vec::new(),
        ghost_start: Vec::new(),
        ghost_frame: Vec::new(),
        keys: Vec::new(),
        flight: None,
        stats: &mut dc.stats.halo,
    };
    eval.eval_relayed(local, out, Some(&mut relay));
    dc.stats.halo.thin_rhs += 1;
}

/// A rank with no particles in a thin-halo right-hand side: it takes part in the other ranks'
/// exchanges (with nothing to send or receive). Collective.
pub(super) fn idle_thin(eval: &Evaluator, dc: &mut Decomp) {
    let points = relay_points(&Pipeline::new(&eval.phys)).len();
    for _ in 0..points {
        let t = Instant::now();
        let size = dc.comm.size();
        let _ = dc.comm.alltoallv_u64(vec![Vec::new(); size]);
        dc.stats.halo.wait_s += t.elapsed().as_secs_f64();
        dc.stats.halo.exchanges += 1;
    }
    dc.stats.halo.thin_rhs += 1;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auto_takes_thin_only_where_the_deep_band_is_a_large_share() {
        let h = 1.0;
        // two ranks of width 100 H: deep band 2 H of 100 H, thin not worth its overhead
        let wide = [(0.0, 100.0), (100.0, 200.0)];
        assert_eq!(
            choose(HaloChoice::Auto, false, 3, &wide, h, false),
            HaloDepth::Deep
        );
        // slabs 4 H wide between two neighbours: deep evaluates 1 + 2·3/4 = 2.5×, thin 1.5 × 1.3
        let narrow: Vec<(f64, f64)> = (0..4)
            .map(|r| (4.0 * r as f64, 4.0 * r as f64 + 4.0))
            .collect();
        assert_eq!(
            choose(HaloChoice::Auto, true, 3, &narrow, h, false),
            HaloDepth::Thin { overlap: true }
        );
        // one chained pass: the halos are the same
        assert_eq!(
            choose(HaloChoice::Auto, false, 1, &narrow, h, false),
            HaloDepth::Deep
        );
        assert_eq!(
            choose(HaloChoice::Thin, false, 1, &wide, h, false),
            HaloDepth::Thin { overlap: false }
        );
        assert_eq!(
            choose(HaloChoice::Deep, true, 3, &narrow, h, false),
            HaloDepth::Deep
        );
    }
}
