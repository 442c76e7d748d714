//! Communication between the processes of a run: the [`Comm`] trait the domain layer talks to,
//! [`SerialComm`] for one process, and [`MpiComm`] (cargo feature `mpi`) over the system's MPI
//! through rsmpi. Nothing outside [`crate::domain`] and the command line names MPI.
//!
//! Every collective returns the same bits on every rank: sums, minima and maxima are formed
//! from an all-gather, folded in rank order by each rank, so decisions taken from them (the
//! time step, slab cuts) agree everywhere without a broadcast.

/// The collectives the domain decomposition needs.
pub trait Comm: Send + Sync {
    /// This process's rank.
    fn rank(&self) -> usize;
    /// Number of ranks.
    fn size(&self) -> usize;
    /// All ranks' `mine` (equal lengths), concatenated in rank order.
    fn allgather_f64(&self, mine: &[f64]) -> Vec<f64>;
    /// Personalised all-to-all: `send[r]` goes to rank r; returns what each rank sent here.
    fn alltoallv_u64(&self, send: Vec<Vec<u64>>) -> Vec<Vec<u64>>;
    /// Seconds spent inside communication calls so far (waiting included).
    fn wait_seconds(&self) -> f64;
    /// The transport's name (`serial`, `mpi`).
    fn name(&self) -> &'static str;

    /// Element-wise fold of all ranks' `v` with `f` from `init`, in rank order (same bits on
    /// every rank).
    fn fold_f64(&self, v: &mut [f64], init: f64, f: fn(f64, f64) -> f64) {
        if self.size() == 1 {
            return;
        }
        let all = self.allgather_f64(v);
        let n = v.len();
        for (k, x) in v.iter_mut().enumerate() {
            *x = (0..self.size()).map(|r| all[r * n + k]).fold(init, f);
        }
    }
    /// Element-wise sum over ranks (folded in rank order: the same bits on every rank).
    fn sum_f64(&self, v: &mut [f64]) {
        self.fold_f64(v, 0.0, |a, b| a + b);
    }
    /// Element-wise minimum over ranks.
    fn min_f64(&self, v: &mut [f64]) {
        self.fold_f64(v, f64::INFINITY, f64::min);
    }
    /// Element-wise maximum over ranks.
    fn max_f64(&self, v: &mut [f64]) {
        self.fold_f64(v, f64::NEG_INFINITY, f64::max);
    }
    /// True on every rank if `flag` is true on any.
    fn any(&self, flag: bool) -> bool {
        let mut v = [if flag { 1.0 } else { 0.0 }];
        self.max_f64(&mut v);
        v[0] > 0.0
    }
}

impl std::fmt::Debug for dyn Comm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} rank {} of {}", self.name(), self.rank(), self.size())
    }
}

/// One process: every collective is the identity.
#[derive(Clone, Copy, Debug, Default)]
pub struct SerialComm;

impl Comm for SerialComm {
    fn rank(&self) -> usize {
        0
    }
    fn size(&self) -> usize {
        1
    }
    fn allgather_f64(&self, mine: &[f64]) -> Vec<f64> {
        mine.to_vec()
    }
    fn alltoallv_u64(&self, send: Vec<Vec<u64>>) -> Vec<Vec<u64>> {
        send
    }
    fn wait_seconds(&self) -> f64 {
        0.0
    }
    fn name(&self) -> &'static str {
        "serial"
    }
}

#[cfg(feature = "mpi")]
pub use mpi_impl::MpiComm;

#[cfg(feature = "mpi")]
mod mpi_impl {
    use super::Comm;
    use mpi::datatype::{Partition, PartitionMut};
    use mpi::traits::*;
    use mpi::Count;
    use std::sync::atomic::{AtomicU64, Ordering};
    use std::sync::Mutex;
    use std::time::Instant;

    /// Accumulated seconds (as f64 bits) of a communicator's calls.
    #[derive(Debug, Default)]
    struct Clock(AtomicU64);

    impl Clock {
        fn add(&self, since: Instant) {
            let dt = since.elapsed().as_secs_f64();
            let mut cur = self.0.load(Ordering::Relaxed);
            loop {
                let new = (f64::from_bits(cur) + dt).to_bits();
                match self
                    .0
                    .compare_exchange(cur, new, Ordering::Relaxed, Ordering::Relaxed)
                {
                    Ok(_) => break,
                    Err(c) => cur = c,
                }
            }
        }
        fn get(&self) -> f64 {
            f64::from_bits(self.0.load(Ordering::Relaxed))
        }
    }

    /// MPI_COMM_WORLD of the system's MPI (initialised with `MPI_THREAD_SERIALIZED`: the run
    /// calls MPI from a rayon worker thread, one call at a time, behind a mutex).
    pub struct MpiComm {
        world: Mutex<mpi::topology::SimpleCommunicator>,
        rank: usize,
        size: usize,
        clock: Clock,
        // finalises MPI when the communicator is dropped (after the world handle above)
        _universe: mpi::environment::Universe,
    }

    // SAFETY: MPI is initialised with MPI_THREAD_SERIALIZED and every call goes through the
    // mutex, so no two threads are ever inside MPI at once.
    unsafe impl Send for MpiComm {}
    unsafe impl Sync for MpiComm {}

    impl MpiComm {
        /// Initialise MPI (once per process). `None` if it was already initialised or the
        /// library cannot give serialised threading.
        pub fn init() -> Option<MpiComm> {
            let (universe, level) = mpi::initialize_with_threading(mpi::Threading::Serialized)?;
            if level < mpi::Threading::Serialized {
                return None;
            }
            let world = universe.world();
            let (rank, size) = (world.rank() as usize, world.size() as usize);
            Some(MpiComm {
                world: Mutex::new(world),
                rank,
                size,
                clock: Clock::default(),
                _universe: universe,
            })
        }
    }

    impl Comm for MpiComm {
        fn rank(&self) -> usize {
            self.rank
        }
        fn size(&self) -> usize {
            self.size
        }
        fn allgather_f64(&self, mine: &[f64]) -> Vec<f64> {
            let t = Instant::now();
            let mut all = vec![0.0; mine.len() * self.size];
            {
                let w = self.world.lock().expect("MPI lock");
                w.all_gather_into(mine, &mut all[..]);
            }
            self.clock.add(t);
            all
        }
        fn alltoallv_u64(&self, send: Vec<Vec<u64>>) -> Vec<Vec<u64>> {
            let t = Instant::now();
            let w = self.world.lock().expect("MPI lock");
            let counts: Vec<Count> = send.iter().map(|s| s.len() as Count).collect();
            let mut rcounts = vec![0 as Count; self.size];
            w.all_to_all_into(&counts[..], &mut rcounts[..]);
            let displ = |c: &[Count]| -> Vec<Count> {
                c.iter()
                    .scan(0, |acc, &x| {
                        let d = *acc;
                        *acc += x;
                        Some(d)
                    })
                    .collect()
            };
            let (sd, rd) = (displ(&counts), displ(&rcounts));
            let flat: Vec<u64> = send.into_iter().flatten().collect();
            let mut rbuf = vec![0u64; rcounts.iter().map(|&c| c as usize).sum()];
            {
                let sp = Partition::new(&flat[..], &counts[..], &sd[..]);
                let mut rp = PartitionMut::new(&mut rbuf[..], &rcounts[..], &rd[..]);
                w.all_to_all_varcount_into(&sp, &mut rp);
            }
            drop(w);
            let out = (0..self.size)
                .map(|r| rbuf[rd[r] as usize..(rd[r] + rcounts[r]) as usize].to_vec())
                .collect();
            self.clock.add(t);
            out
        }
        fn wait_seconds(&self) -> f64 {
            self.clock.get()
        }
        fn name(&self) -> &'static str {
            "mpi"
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn serial_collectives_are_identities() {
        let c = SerialComm;
        let mut v = [1.0, -2.0];
        c.sum_f64(&mut v);
        c.min_f64(&mut v);
        c.max_f64(&mut v);
        assert_eq!(v, [1.0, -2.0]);
        assert!(c.any(true) && !c.any(false));
        let r = c.alltoallv_u64(vec![vec![7, 8]]);
        assert_eq!(r, vec![vec![7, 8]]);
    }
}
