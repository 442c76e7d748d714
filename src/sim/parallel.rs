//! The decomposed run: the [`Simulation`] methods that talk to other ranks (reductions,
//! migration, load balancing, and gathering the whole state on rank 0 for output). With one
//! rank each is the identity. The halo exchange inside a right-hand side is
//! [`crate::domain::eval_distributed`].

use super::Simulation;
use crate::domain::{balanced_grid, imbalance, Comm, Decomp, SerialComm};
use crate::error::Result;
use crate::particles::{Field, ParticleStore};
use crate::sweep::RhsOutput;
use std::sync::Arc;

impl Simulation {
    fn active_comm(&self) -> Option<&dyn Comm> {
        self.par
            .as_ref()
            .filter(|p| p.active())
            .map(|p| p.comm.as_ref())
    }

    /// The communicator of a decomposed run (`None` for one process, and while the gathered
    /// state is swapped in for output).
    pub fn comm(&self) -> Option<&dyn Comm> {
        self.active_comm()
    }
    /// Element-wise minimum over ranks (collective in a decomposed run).
    pub fn reduce_min(&self, v: &mut [f64]) {
        if let Some(c) = self.active_comm() {
            c.min_f64(v);
        }
    }
    /// Element-wise maximum over ranks.
    pub fn reduce_max(&self, v: &mut [f64]) {
        if let Some(c) = self.active_comm() {
            c.max_f64(v);
        }
    }
    /// Element-wise sum over ranks (folded in rank order: the same bits on every rank).
    pub fn reduce_sum(&self, v: &mut [f64]) {
        if let Some(c) = self.active_comm() {
            c.sum_f64(v);
        }
    }
    /// True on every rank when `flag` is true on any.
    pub fn any_rank(&self, flag: bool) -> bool {
        match self.active_comm() {
            Some(c) => c.any(flag),
            None => flag,
        }
    }
    /// The end-of-step decisions, the same on every rank in one collective: rank 0's
    /// `rank0` (a decision that depends on a clock, e.g. a wall-time checkpoint, is taken
    /// once) and whether `any` holds on some rank (e.g. a signal arrived).
    pub fn step_flags(&self, rank0: bool, any: bool) -> (bool, bool) {
        match self.active_comm() {
            Some(c) => {
                let b = |f: bool| if f { 1.0 } else { 0.0 };
                let all = c.allgather_f64(&[b(rank0), b(any)]);
                (all[0] > 0.0, all.chunks(2).any(|r| r[1] > 0.0))
            }
            None => (rank0, any),
        }
    }
    /// This process's rank and the rank count.
    pub fn rank_size(&self) -> (usize, usize) {
        self.par
            .as_ref()
            .map(|p| (p.comm.rank(), p.comm.size()))
            .unwrap_or((0, 1))
    }
    /// True on the rank that writes output (rank 0).
    pub fn is_root(&self) -> bool {
        self.rank_size().0 == 0
    }

    /// The rank grid of this scene on `size` ranks (`run.rank_grid`; slabs without it), or
    /// the scene file's error naming the key.
    pub fn rank_grid(&self, size: usize) -> Result<[usize; 3]> {
        crate::domain::resolve_grid(self.scene.run.rank_grid.as_deref(), size, self.dim())
            .map_err(|why| crate::Error::config(&self.file, "run.rank_grid", why))
    }

    fn positions(&self) -> Vec<&[f64]> {
        (0..self.dim())
            .map(|d| self.store.get(Field::pos(d)))
            .collect()
    }

    /// The owner under `cuts` of each particle (store order), by its full position.
    fn owners(&self, cuts: &crate::domain::Cuts) -> Vec<usize> {
        let pos = self.positions();
        (0..self.store.len())
            .map(|i| {
                let mut p = [0.0; 3];
                for (c, col) in p.iter_mut().zip(&pos) {
                    *c = col[i];
                }
                cuts.owner(p)
            })
            .collect()
    }

    /// Join the ranks of `comm` with the whole state set up or loaded on every rank (a resumed
    /// checkpoint; a fresh run sets up decomposed: [`Simulation::new_decomposed`]): each keeps
    /// the particles of its block, with cuts balanced on the estimated work. No communication.
    pub fn attach(&mut self, comm: Arc<dyn Comm>, balance_interval: u64) -> Result<()> {
        let size = comm.size();
        let grid = self.rank_grid(size)?;
        let mut dc = Decomp::new(comm, balance_interval, grid);
        dc.local_only = true;
        self.par = Some(dc);
        if size > 1 {
            // one right-hand side of the whole state measures every particle's pair count; the
            // derived columns it writes are put back, so the run continues exactly as on one rank
            self.sort();
            let saved = self.store.clone();
            let stats = self.eval.stats.clone();
            self.eval.pair_counts = Some(Vec::new());
            let mut out = RhsOutput::default();
            self.rhs(None, &mut out);
            self.store = saved;
            self.eval.stats = stats;
            let w = self.work_weights();
            let cuts = balanced_grid(&SerialComm, grid, &self.positions(), &w);
            let owners = self.owners(&cuts);
            let dc = self.par.as_mut().expect("attached");
            dc.cuts = cuts;
            let me = dc.comm.rank();
            let keep: Vec<usize> = (0..owners.len()).filter(|&i| owners[i] == me).collect();
            let keys: Vec<u64> = keep.iter().map(|&i| dc.keys[i]).collect();
            dc.keys = keys;
            let mut load = vec![0.0; size];
            for (&r, &wi) in owners.iter().zip(&w) {
                load[r] += wi;
            }
            dc.stats.balance_imbalance = imbalance(&load);
            self.store.retain_rows(&keep);
            // the loss of `keep`'s complement is a subsequence: still in sort order
        }
        if let Some(dc) = &mut self.par {
            dc.local_only = false;
        }
        Ok(())
    }

    /// Work per particle (store order): its pair-segment length in the last right-hand side
    /// plus a fixed per-particle cost; particles added since (nozzle releases) get the mean.
    /// Without a measurement, the particles in its sort cell (one support radius wide), which
    /// is proportional to its neighbour count at constant H (needs fresh sort keys).
    fn work_weights(&self) -> Vec<f64> {
        use crate::domain::WORK_OVERHEAD as OVERHEAD;
        let dc = self.par.as_ref().expect("attached");
        let n = self.store.len();
        let counts: &[u32] = if dc.active() {
            &dc.counts
        } else {
            self.eval.pair_counts.as_deref().unwrap_or(&[])
        };
        if !counts.is_empty() && counts.len() <= n {
            let mean = counts.iter().map(|&c| c as f64).sum::<f64>() / counts.len() as f64;
            return (0..n)
                .map(|i| counts.get(i).map(|&c| c as f64).unwrap_or(mean) + OVERHEAD)
                .collect();
        }
        let keys = &dc.keys;
        let mut w = vec![0.0; keys.len()];
        let mut a = 0;
        while a < keys.len() {
            let mut b = a;
            while b < keys.len() && keys[b] == keys[a] {
                b += 1;
            }
            w[a..b].fill((b - a) as f64);
            a = b;
        }
        w
    }

    /// Start of a step in a decomposed run: move the cuts when balancing is due, then send
    /// every particle outside this rank's slab to its owner ([`Self::migrate`]).
    pub(crate) fn redistribute(&mut self) {
        let Some(dc) = self.par.as_ref().filter(|p| p.active()) else {
            return;
        };
        let every = dc.balance_interval;
        if every > 0 && self.step > 0 && self.step.is_multiple_of(every) {
            self.balance();
            self.par.as_mut().expect("attached").stats.balances += 1;
        }
        self.migrate();
    }

    /// Move the cuts to the weighted quantiles of the work ([`Self::work_weights`]) over all
    /// ranks, and record the resulting imbalance. Collective; the particles stay where they
    /// are until [`Self::migrate`].
    pub(crate) fn balance(&mut self) {
        if self.par.as_ref().is_some_and(|dc| dc.counts.is_empty()) {
            self.sort();
        }
        let w = self.work_weights();
        let dc = self.par.as_ref().expect("attached");
        let size = dc.comm.size();
        let cuts = balanced_grid(dc.comm.as_ref(), dc.cuts.grid, &self.positions(), &w);
        let mut load = vec![0.0; size];
        for (&r, &wi) in self.owners(&cuts).iter().zip(&w) {
            load[r] += wi;
        }
        let dc = self.par.as_mut().expect("attached");
        dc.cuts = cuts;
        dc.comm.sum_f64(&mut load);
        dc.stats.balance_imbalance = imbalance(&load);
    }

    /// Send every particle outside this rank's block to its owner (with all its columns).
    /// Collective.
    pub(crate) fn migrate(&mut self) {
        let Some(dc) = self.par.as_ref().filter(|p| p.active()) else {
            return;
        };
        let (me, size) = (dc.comm.rank(), dc.comm.size());
        let n = self.store.len();
        let mut lists = vec![Vec::new(); size];
        let mut keep = Vec::with_capacity(n);
        for (i, r) in self.owners(&dc.cuts).into_iter().enumerate() {
            if r == me {
                keep.push(i);
            } else {
                lists[r].push(i);
            }
        }
        let dc = self.par.as_mut().expect("attached");
        dc.stats.migrated += (n - keep.len()) as u64;
        let send: Vec<Vec<u64>> = lists
            .iter()
            .map(|l| {
                let mut b = Vec::new();
                self.store.pack_rows(l, &mut b);
                b
            })
            .collect();
        let recv = dc.comm.alltoallv_u64(send);
        if keep.len() != self.store.len() {
            self.store.retain_rows(&keep);
        }
        for r in &recv {
            self.store.append_rows(r);
        }
        self.sorted = false;
    }

    /// Every rank's `text` on rank 0 (rank order); `None` elsewhere. Collective.
    pub fn gather_text(&self, text: &str) -> Option<Vec<String>> {
        let Some(c) = self.active_comm() else {
            return Some(vec![text.to_string()]);
        };
        let mut words: Vec<u64> = vec![text.len() as u64];
        words.extend(text.as_bytes().chunks(8).map(|ch| {
            let mut b = [0u8; 8];
            b[..ch.len()].copy_from_slice(ch);
            u64::from_le_bytes(b)
        }));
        let mut send = vec![Vec::new(); c.size()];
        send[0] = words;
        let recv = c.alltoallv_u64(send);
        if c.rank() != 0 {
            return None;
        }
        Some(
            recv.iter()
                .map(|w| {
                    let len = w.first().copied().unwrap_or(0) as usize;
                    let bytes: Vec<u8> = w.iter().skip(1).flat_map(|x| x.to_le_bytes()).collect();
                    String::from_utf8_lossy(&bytes[..len.min(bytes.len())]).into_owned()
                })
                .collect(),
        )
    }

    /// Run `f` on the whole state: in a decomposed run rank 0 gathers every particle (in id
    /// order) and the summed counters, runs `f` with collectives made local, and gets
    /// `Some`; the other ranks get `None`. Collective.
    pub fn gathered<R>(&mut self, f: impl FnOnce(&Simulation) -> Result<R>) -> Result<Option<R>> {
        let Some(dc) = self.par.as_ref().filter(|p| p.active()) else {
            return f(self).map(Some);
        };
        let comm = dc.comm.clone();
        let mut send = vec![Vec::new(); comm.size()];
        let all: Vec<usize> = (0..self.store.len()).collect();
        self.store.pack_rows(&all, &mut send[0]);
        let recv = comm.alltoallv_u64(send);
        // the running sums (injected mass, budget) over ranks
        let mut sc = vec![self.injected_mass];
        sc.extend(self.budget.to_array());
        comm.sum_f64(&mut sc);
        let mut nid = [self.next_id as f64];
        comm.max_f64(&mut nid);
        if comm.rank() != 0 {
            return Ok(None);
        }
        let mut whole = ParticleStore::new(0, &self.store.fields());
        for r in &recv {
            whole.append_rows(r);
        }
        let ids = whole.ids();
        let mut perm: Vec<u32> = (0..whole.len() as u32).collect();
        perm.sort_by_key(|&i| ids[i as usize]);
        whole.permute(&perm);
        std::mem::swap(&mut self.store, &mut whole);
        let saved = (self.injected_mass, self.next_id, self.sorted, self.budget);
        self.injected_mass = sc[0];
        self.budget = super::Budget::from_slice(&sc[1..]).expect("budget length");
        self.next_id = nid[0] as u64;
        self.par.as_mut().expect("attached").local_only = true;
        let res = f(self);
        self.par.as_mut().expect("attached").local_only = false;
        std::mem::swap(&mut self.store, &mut whole);
        (self.injected_mass, self.next_id, self.sorted, self.budget) = saved;
        res.map(Some)
    }
}
