//! Compaction (docs/algorithm.md §7): drop components with too little evidence, then merge the
//! cheapest pair — by Runnalls' upper bound on the KL divergence of the moment-matched merge —
//! until a target count or a cost limit. Needs no data.

use super::Igmn;
use crate::component::Component;
use crate::error::{IgmnError, Result};
use crate::gaussian::Gaussian;

/// Where [`Igmn::compact`] stops merging.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CompactTo {
    /// Merge until K components are left.
    Count(usize),
    /// Merge while the cheapest merge costs at most this (Runnalls' bound, nats × evidence).
    MaxCost(f64),
}

/// What [`Igmn::compact`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct Compacted {
    /// Components dropped for too little evidence.
    pub dropped: usize,
    /// Merges, in order: the two ids merged (the first keeps its id) and the merge's cost.
    pub merges: Vec<(u64, u64, f64)>,
}

impl Igmn {
    /// Drops every component with sp < `min_sp` (keeping at least one: the one with the most
    /// evidence), then greedily merges the pair with the smallest Runnalls cost
    /// ([`Gaussian::merge_cost`]) into one moment-matched component (the one with more
    /// evidence keeps its id, the age is the larger) until `to` is met. On error nothing
    /// changes.
    pub fn compact(&mut self, min_sp: f64, to: CompactTo) -> Result<Compacted> {
        if min_sp.is_nan() || min_sp < 0.0 {
            return Err(IgmnError::InvalidParameter {
                name: "min_sp",
                value: min_sp,
                reason: "the evidence threshold must be ≥ 0",
            });
        }
        match to {
            CompactTo::Count(0) => {
                return Err(IgmnError::InvalidParameter {
                    name: "target K",
                    value: 0.0,
                    reason: "compaction keeps at least one component",
                });
            }
            CompactTo::MaxCost(c) if c.is_nan() => {
                return Err(IgmnError::InvalidParameter {
                    name: "max cost",
                    value: c,
                    reason: "the cost limit must be a number",
                });
            }
            _ => {}
        }
        if self.comps.is_empty() {
            return Err(IgmnError::EmptyModel);
        }
        let engine = self.engine();
        let mut comps = self.comps.clone();
        let before = comps.len();
        let best = comps.iter().map(|c| c.sp).fold(f64::NEG_INFINITY, f64::max);
        let mut kept_best = false;
        comps.retain(|c| {
            let keep = c.sp >= min_sp || (!kept_best && c.sp == best);
            kept_best |= c.sp == best;
            keep
        });
        let dropped = before - comps.len();
        let mut gs: Vec<Gaussian> = comps
            .iter()
            .map(|c| Gaussian {
                mean: c.mean.clone(),
                cov: c.covariance(engine),
                weight: c.sp,
            })
            .collect();
        // The cost of each pair i < j, recomputed for the merged component only: the strict
        // upper triangle stored row by row (n(n − 1)/2 values).
        let n = gs.len();
        let at = |i: usize, j: usize| i * n - i * (i + 1) / 2 + (j - i - 1);
        let mut cost = Vec::with_capacity(n * n.saturating_sub(1) / 2);
        for i in 0..n {
            for j in i + 1..n {
                cost.push(gs[i].merge_cost(&gs[j])?);
            }
        }
        let mut alive = vec![true; n];
        let mut left = n;
        let mut merges = Vec::new();
        // Each row's cheapest live partner after it, (j, cost), the first j on ties: the pair
        // picked is the first cheapest in (i, j) order, as a scan of every pair would pick it,
        // at O(n) per merge instead of O(n²) (a row is rescanned only when its partner merged).
        let row_best = |i: usize, alive: &[bool], cost: &[f64]| -> Option<(usize, f64)> {
            let mut best: Option<(usize, f64)> = None;
            for j in (i + 1..n).filter(|&j| alive[j]) {
                let c = cost[at(i, j)];
                if best.is_none_or(|(_, b)| c < b) {
                    best = Some((j, c));
                }
            }
            best
        };
        let mut best: Vec<Option<(usize, f64)>> =
            (0..n).map(|i| row_best(i, &alive, &cost)).collect();
        loop {
            if let CompactTo::Count(k) = to
                && left <= k
            {
                break;
            }
            let mut pick: Option<(usize, usize, f64)> = None;
            for i in (0..n).filter(|&i| alive[i]) {
                if let Some((j, c)) = best[i]
                    && pick.is_none_or(|(_, _, b)| c < b)
                {
                    pick = Some((i, j, c));
                }
            }
            let Some((i, j, c)) = pick else { break };
            if let CompactTo::MaxCost(limit) = to
                && c > limit
            {
                break;
            }
            // The one with more evidence keeps its id and slot.
            let (keep, gone) = if comps[i].sp >= comps[j].sp {
                (i, j)
            } else {
                (j, i)
            };
            let m = gs[keep].merge(&gs[gone])?;
            let age = comps[keep].age.max(comps[gone].age);
            merges.push((comps[keep].id, comps[gone].id, c));
            let born = comps[keep].born.min(comps[gone].born);
            comps[keep] =
                Component::from_gaussian(comps[keep].id, &m.mean, &m.cov, m.weight, age, engine)?;
            comps[keep].born = born;
            gs[keep] = m;
            alive[gone] = false;
            left -= 1;
            for o in (0..n).filter(|&o| alive[o] && o != keep) {
                let (a, b) = (o.min(keep), o.max(keep));
                cost[at(a, b)] = gs[a].merge_cost(&gs[b])?;
            }
            best[gone] = None;
            for o in (0..n).filter(|&o| alive[o]) {
                let stale = o == keep || best[o].is_some_and(|(p, _)| p == keep || p == gone);
                if stale {
                    best[o] = row_best(o, &alive, &cost);
                } else if o < keep {
                    // Only the pair with `keep` changed in this row: it wins if cheaper, or
                    // as cheap and earlier.
                    let c = cost[at(o, keep)];
                    if c.is_nan() || best[o].is_some_and(|(_, b)| b.is_nan()) {
                        // The scan's rule with a NaN (the first pair of a row stays) is not
                        // this comparison's: rescan.
                        best[o] = row_best(o, &alive, &cost);
                    } else if best[o].is_none_or(|(p, b)| c < b || (c == b && keep < p)) {
                        best[o] = Some((keep, c));
                    }
                }
            }
        }
        self.comps = comps
            .into_iter()
            .zip(&alive)
            .filter_map(|(c, &a)| a.then_some(c))
            .collect();
        self.touch();
        Ok(Compacted { dropped, merges })
    }
}

#[cfg(test)]
mod tests {
    use crate::gaussian::Gaussian;
    use crate::{CompactTo, Igmn, IgmnConfig, Region};

    /// The merges of a scan over every live pair for each merge (the rule before the per-row
    /// minima): (kept id, merged id, cost).
    fn by_full_scan(net: &Igmn, k: usize) -> Vec<(u64, u64, f64)> {
        let mut gs: Vec<(u64, Gaussian)> =
            net.components().map(|c| (c.id(), c.gaussian())).collect();
        let mut out = Vec::new();
        while gs.len() > k {
            let mut pick: Option<(usize, usize, f64)> = None;
            for i in 0..gs.len() {
                for j in i + 1..gs.len() {
                    let c = gs[i].1.merge_cost(&gs[j].1).unwrap();
                    if pick.is_none_or(|(_, _, b)| c < b) {
                        pick = Some((i, j, c));
                    }
                }
            }
            let (i, j, c) = pick.unwrap();
            let (keep, gone) = if gs[i].1.weight >= gs[j].1.weight {
                (i, j)
            } else {
                (j, i)
            };
            let m = gs[keep].1.merge(&gs[gone].1).unwrap();
            out.push((gs[keep].0, gs[gone].0, c));
            gs[keep].1 = m;
            gs.remove(gone);
        }
        out
    }

    #[test]
    fn the_per_row_minima_pick_the_merges_a_full_scan_picks() {
        for seed in 0..6u64 {
            let mut net = Igmn::new(IgmnConfig::classic(vec![Region::uniform(
                "x", 2, -10.0, 10.0,
            )]))
            .unwrap();
            let v = crate::linalg::small_kernel_tests::vals(100 * 6, seed);
            for r in v.chunks_exact(6) {
                // Means on a coarse grid (ties in cost), spreads from narrow to wide and
                // weights from light to heavy, so that a merged component often becomes the
                // cheapest partner of an earlier one.
                let mean = [(r[0] * 2.0).round(), (r[1] * 2.0).round()];
                let (a, b) = (0.05 + r[2] * r[2], 0.05 + r[3] * r[3]);
                let cov = [
                    a,
                    0.1 * r[4] * (a * b).sqrt(),
                    0.1 * r[4] * (a * b).sqrt(),
                    b,
                ];
                net.insert_component(&mean, &cov, 1.0 + 2.0 * r[5].abs(), 1)
                    .unwrap();
            }
            let want = by_full_scan(&net, 7);
            let got = net.compact(0.0, CompactTo::Count(7)).unwrap().merges;
            assert_eq!(got.len(), want.len());
            for (g, w) in got.iter().zip(&want) {
                assert_eq!((g.0, g.1), (w.0, w.1), "seed {seed}");
                assert!(
                    (g.2 - w.2).abs() <= 1e-12 * w.2.abs().max(1.0),
                    "seed {seed}"
                );
            }
        }
    }
}
