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
        // Pair costs, upper triangle; recomputed for the merged component only.
        let n = gs.len();
        let mut cost = vec![f64::INFINITY; n * n];
        for i in 0..n {
            for j in i + 1..n {
                cost[i * n + j] = gs[i].merge_cost(&gs[j])?;
            }
        }
        let mut alive = vec![true; n];
        let mut left = n;
        let mut merges = Vec::new();
        loop {
            if let CompactTo::Count(k) = to
                && left <= k
            {
                break;
            }
            let mut pick: Option<(usize, usize, f64)> = None;
            for i in (0..n).filter(|&i| alive[i]) {
                for j in (i + 1..n).filter(|&j| alive[j]) {
                    let c = cost[i * n + j];
                    if pick.is_none_or(|(_, _, b)| c < b) {
                        pick = Some((i, j, c));
                    }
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
                cost[a * n + b] = gs[a].merge_cost(&gs[b])?;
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
