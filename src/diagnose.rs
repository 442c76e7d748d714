//! Diagnosis of a failed step ("loud failure"): the particle that went non-finite or set a
//! collapsed step, where it was, and which particles were inside its support, so a user can
//! find the spot in `last_good.vtu` / `last_good.csv` and see what it interacted with.

use crate::particles::Field;
use crate::sim::Simulation;

/// At most this many neighbour ids are named in a message (the nearest first).
pub const MAX_LISTED: usize = 16;

/// Neighbour ids for a one-line message: `[3, 7, 9]`, with `… (N in all)` past
/// [`MAX_LISTED`].
pub fn id_list(ids: &[u64]) -> String {
    let shown: Vec<String> = ids.iter().take(MAX_LISTED).map(|i| i.to_string()).collect();
    if ids.len() > MAX_LISTED {
        format!("[{}, … ({} in all)]", shown.join(", "), ids.len())
    } else {
        format!("[{}]", shown.join(", "))
    }
}

impl Simulation {
    /// Position of particle `i` (store order).
    pub fn position_of(&self, i: usize) -> Vec<f64> {
        (0..self.dim())
            .map(|d| self.store.get(Field::pos(d))[i])
            .collect()
    }

    /// Ids of the particles within the support radius H of particle `i` (store order; the
    /// minimum image on periodic axes; H from its last good density, or the largest
    /// finite H, if its own is not finite), nearest first. A brute-force O(N) search: it runs
    /// once, when a run fails. Non-finite distances are skipped.
    pub fn neighbour_ids(&self, i: usize) -> Vec<u64> {
        let dim = self.dim();
        let geo = &self.eval.geo;
        // a particle whose density went bad may have a non-finite support: use the one of its
        // last good density (or the largest finite one), so the diagnosis still lists who was near
        let good = |h: f64| h.is_finite() && h > 0.0;
        let from_rho = self
            .eval
            .phys
            .h_of(self.store.get(Field::M)[i], self.store.get(Field::Rho)[i]);
        let h = match self.h_of(i) {
            h if good(h) => h,
            _ if good(from_rho) => from_rho,
            _ => match self.eval.phys.h_const {
                Some(h) => h,
                None => self
                    .store
                    .get(Field::H)
                    .iter()
                    .cloned()
                    .filter(|h| h.is_finite())
                    .fold(0.0, f64::max),
            },
        };
        let ids = self.store.ids();
        let xi = self.position_of(i);
        let mut near: Vec<(f64, u64)> = (0..self.store.len())
            .filter(|&j| j != i)
            .filter_map(|j| {
                let r2: f64 = (0..dim)
                    .map(|d| {
                        geo.delta(d, xi[d], self.store.get(Field::pos(d))[j])
                            .powi(2)
                    })
                    .sum();
                (r2.is_finite() && r2 < h * h).then_some((r2, ids[j]))
            })
            .collect();
        near.sort_by(|a, b| a.0.total_cmp(&b.0));
        near.into_iter().map(|(_, id)| id).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn id_list_truncates_long_lists() {
        assert_eq!(id_list(&[1, 2, 3]), "[1, 2, 3]");
        let many: Vec<u64> = (0..20).collect();
        let s = id_list(&many);
        assert!(s.ends_with("… (20 in all)]"), "{s}");
        assert!(s.starts_with("[0, 1, 2"), "{s}");
    }
}
