//! A family of scalar recalls that share their fixed values (docs/algorithm.md §4.3): the one
//! value of a target region recalled from everything else, for many candidates that differ
//! only in a few *varying* values — the Q value of many actions at one state, in
//! reinforcement learning. Per component, what depends only on the fixed values is computed
//! once (O(D²), no factorisation); a candidate then costs O(|V|²) per component (unrolled for
//! |V| = 1 and 2).

use super::{Igmn, RegionRef};
use crate::component::LN_2PI;
use crate::config::Engine;
use crate::error::{IgmnError, Result, check_vector};
use crate::linalg;

/// Recalls of a one-value target region from every other value, for candidates that share the
/// values of the `fixed` regions and differ in those of the `varying` ones; see
/// [`Igmn::scalar_family`]. Like a [`crate::RecallPlan`], it answers only for the network state it
/// was built on.
#[derive(Debug, Clone)]
pub struct ScalarFamily {
    generation: u64,
    /// Number of varying values |V|.
    nv: usize,
    /// Per component, a record of 4 + 3|V| + |V|² values (offsets below): log p(j) −
    /// ½((D − 1) ln 2π + log|C| + ln λ_tt) − ½ e_Fᵀ Λ_FF e_F; λ_F · e_F with λ = Λ_{·,t}; λ_tt;
    /// μ_t; μ_V; g = Λ_VF e_F; λ_V; Λ_VV (row-major). In the network's order of components.
    rec: Vec<f64>,
    /// The components (indices of records) in the order a recall visits them: that of `bound`.
    order: Vec<usize>,
    /// Per component of `order`: an upper bound of its log weight over every candidate (see
    /// [`Igmn::scalar_family`]): decreasing over the first `SORTED`, the rest below those.
    bound: Vec<f64>,
    /// How far below the largest log weight a component's bound must lie to be skipped:
    /// 53 ln 2 + ln K, so that the skipped weights sum to less than 2⁻⁵³ of the largest.
    margin: f64,
}

/// A pending rank-one update as read: (σ, scale, v); the true precision is (Λ − σ·v vᵀ)·scale.
type PendingRef<'a> = (f64, f64, &'a [f64]);

/// How many components a family keeps in order of their bound (the rest come after them,
/// unordered).
const SORTED: usize = 128;

/// Offsets in a component's record.
const LOG_CONST: usize = 0;
const LIN_F: usize = 1;
const LTT: usize = 2;
const MU_T: usize = 3;
const MU_V: usize = 4;

impl Igmn {
    /// Prepares the recall of the one value of region `target` from all other values, for
    /// candidates whose `fixed` regions take the values `fixed_values` (concatenated in the
    /// order given) and whose `varying` regions differ; every region must be in exactly one of
    /// the three lists. O(K·D²) once, then [`ScalarFamily::recall`] costs O(K·|V|²) — the same
    /// estimate as [`Igmn::recall_mean`] of the target given the fixed and varying regions, up
    /// to rounding. A recall skips the components whose weight, for any candidate, is provably
    /// below 2⁻⁵³/K of the largest (docs/algorithm.md §4.3).
    ///
    /// ```
    /// use igmn_core::{Igmn, IgmnConfig, Region};
    ///
    /// let mut net = Igmn::new(IgmnConfig::classic(vec![
    ///     Region::uniform("state", 2, 0.0, 1.0),
    ///     Region::uniform("action", 1, -1.0, 1.0),
    ///     Region::uniform("q", 1, -1.0, 1.0),
    /// ]))?;
    /// for i in 0..300 {
    ///     let (s, a) = ((i % 10) as f64 / 10.0, ((i * 7) % 21) as f64 / 10.0 - 1.0);
    ///     net.learn(&[s, 1.0 - s, a, s * a])?;
    /// }
    /// let family = net.scalar_family(&["state"], &[0.3, 0.7], &["action"], "q")?;
    /// for a in [-0.5, 0.0, 0.5] {
    ///     let fast = family.recall(&net, &[a])?;
    ///     let slow = net.recall_mean(&["state", "action"], &[0.3, 0.7, a], &["q"])?[0];
    ///     assert!((fast - slow).abs() < 1e-9);
    /// }
    /// # Ok::<(), igmn_core::IgmnError>(())
    /// ```
    pub fn scalar_family<F: RegionRef, V: RegionRef, T: RegionRef>(
        &self,
        fixed: &[F],
        fixed_values: &[f64],
        varying: &[V],
        target: T,
    ) -> Result<ScalarFamily> {
        let (f, v, o) = self.partition(fixed, varying, false)?;
        let t = target.resolve(&self.cfg)?;
        let t_span = self.cfg.span_of(t);
        if t_span.len() != 1 {
            return Err(IgmnError::InvalidParameter {
                name: "target",
                value: t_span.len() as f64,
                reason: "a scalar family recalls a region of exactly one value",
            });
        }
        let ti = t_span.start;
        if o != [ti] {
            // The target must be the only region in neither list.
            let name = &self.cfg.regions()[t].name;
            return Err(if f.contains(&ti) || v.contains(&ti) {
                IgmnError::RegionOverlap(name.clone())
            } else {
                IgmnError::InvalidParameter {
                    name: "fixed, varying",
                    value: o.len() as f64,
                    reason: "every region but the target must be fixed or varying",
                }
            });
        }
        check_vector(fixed_values, f.len())?;
        if self.comps.is_empty() {
            return Err(IgmnError::EmptyModel);
        }
        let d = self.dim();
        let log_total = self.total_sp().ln();
        let (k, nv) = (self.comps.len(), v.len());
        let w = 4 + 3 * nv + nv * nv;
        let (g_at, lam_v_at, lvv_at) = (MU_V + nv, MU_V + 2 * nv, MU_V + 3 * nv);
        // The records in the network's order, written once each (no zeroing, no permuting
        // copy: the recall visits them through `order`).
        let mut recs: Vec<f64> = Vec::with_capacity(k * w);
        let mut r = vec![0.0; w];
        let mut bounds: Vec<f64> = Vec::with_capacity(k);
        // M = [[Λ_VV, λ_V], [λ_Vᵀ, λ_tt]] and b = (g, l_F), per component, from its record.
        let n1 = nv + 1;
        let mut m_buf = vec![0.0; n1 * n1];
        let mut b_buf = vec![0.0; n1];
        let mut e_f = vec![0.0; f.len()];
        let mut u = vec![0.0; d];
        let fast = self.engine() == Engine::Fast;
        for c in &self.comps {
            // Λ and, in the fast engine, its pending rank-one update (σ, scale, v): the true
            // precision is (Λ − σ·v vᵀ)·scale, read entry by entry as `rank_one_scaled` writes
            // it instead of materialised (K copies of a D × D matrix per family).
            let owned;
            let (lam, pend): (&[f64], Option<PendingRef>) = if fast {
                let pend = c
                    .pending
                    .map(|p| (p.sigma, p.scale, c.pending_v.as_slice()));
                (&c.mat, pend)
            } else {
                owned = c.precision(self.engine());
                (&owned, None)
            };
            let at = |i: usize, jj: usize| match pend {
                None => lam[i * d + jj],
                Some((sigma, scale, pv)) => (lam[i * d + jj] - sigma * pv[i] * pv[jj]) * scale,
            };
            let ltt = at(ti, ti);
            if !(ltt > 0.0 && ltt.is_finite()) {
                return Err(IgmnError::Numerical(
                    "a component's precision of the target is not positive".into(),
                ));
            }
            for (e, (&i, x)) in e_f.iter_mut().zip(f.iter().zip(fixed_values)) {
                *e = x - c.mean[i];
            }
            // u = Λ_{·,F} e_F (Λ symmetric: a combination of its rows F); then e_Fᵀ Λ_FF e_F,
            // Λ_VF e_F and λ_F · e_F are its entries.
            linalg::row_combination(lam, d, &f, &e_f, &mut u);
            if let Some((sigma, scale, pv)) = pend {
                let ve: f64 = f.iter().zip(&e_f).map(|(&i, e)| pv[i] * e).sum();
                for (ui, vi) in u.iter_mut().zip(pv) {
                    *ui = (*ui - sigma * vi * ve) * scale;
                }
            }
            let quad_f: f64 = f.iter().zip(&e_f).map(|(&i, e)| u[i] * e).sum();
            let log_const = if c.silenced {
                f64::NEG_INFINITY
            } else {
                c.sp.ln()
                    - log_total
                    - 0.5 * ((d - 1) as f64 * LN_2PI + c.log_det + ltt.ln() + quad_f)
            };
            r[LOG_CONST] = log_const;
            r[LIN_F] = u[ti];
            r[LTT] = ltt;
            r[MU_T] = c.mean[ti];
            for (a, &i) in v.iter().enumerate() {
                r[MU_V + a] = c.mean[i];
                r[g_at + a] = u[i];
                r[lam_v_at + a] = at(ti, i);
                for (b, &jj) in v.iter().enumerate() {
                    r[lvv_at + a * nv + b] = at(i, jj);
                }
            }
            // The bound: over all e_V (and e_t), eᵀΛe = c + 2bᵀy + yᵀMy with y = (e_V, e_t)
            // is smallest at c − bᵀM⁻¹b, so the candidate's part −½(quad_v − lin²/λ_tt) of the
            // log weight is at most ½ bᵀM⁻¹b.
            for a in 0..nv {
                b_buf[a] = r[g_at + a];
                m_buf[a * n1..a * n1 + nv]
                    .copy_from_slice(&r[lvv_at + a * nv..lvv_at + (a + 1) * nv]);
                m_buf[a * n1 + nv] = r[lam_v_at + a];
                m_buf[nv * n1 + a] = r[lam_v_at + a];
            }
            b_buf[nv] = r[LIN_F];
            m_buf[nv * n1 + nv] = ltt;
            let bound = if log_const == f64::NEG_INFINITY {
                f64::NEG_INFINITY
            } else {
                match (n1 <= 4)
                    .then(|| linalg::inv_quad(&m_buf, &b_buf, n1))
                    .flatten()
                {
                    // With a slack for the rounding of the two ways of computing it.
                    Some(q) => {
                        let ub = log_const + 0.5 * q;
                        ub + 1e-9 * (1.0 + ub.abs() + q.abs())
                    }
                    // Not positive definite in floating point, or |V| > 3: never skipped.
                    None => f64::INFINITY,
                }
            };
            bounds.push(if bound.is_nan() { f64::INFINITY } else { bound });
            recs.extend_from_slice(&r);
        }
        // Decreasing bound, ties by index: a total order (f64::total_cmp's, as integers,
        // complemented so that ascending is decreasing), so the result does not depend on the
        // algorithm. Only the first `SORTED` need an order (a recall rarely gets past them);
        // the rest follow in index order, all with smaller bounds.
        let order = |b: f64| {
            let bits = b.to_bits() as i64;
            !(bits ^ (((bits >> 63) as u64) >> 1) as i64)
        };
        let keyed: Vec<(i64, usize)> = bounds
            .iter()
            .enumerate()
            .map(|(j, &b)| (order(b), j))
            .collect();
        let ranked: Vec<(i64, usize)> = if k > SORTED {
            // The SORTED-th key, then one pass in index order: the keys up to it (exactly
            // SORTED, the keys being distinct) sorted, the rest as they come.
            let mut top = keyed.clone();
            let kth = *top.select_nth_unstable(SORTED - 1).1;
            top.clear();
            top.extend(keyed.iter().copied().filter(|x| *x <= kth));
            top.sort_unstable();
            top.extend(keyed.iter().copied().filter(|x| *x > kth));
            top
        } else {
            let mut all = keyed;
            all.sort_unstable();
            all
        };
        Ok(ScalarFamily {
            generation: self.generation,
            nv,
            rec: recs,
            order: ranked.iter().map(|&(_, j)| j).collect(),
            bound: ranked.iter().map(|&(_, j)| bounds[j]).collect(),
            margin: 53.0 * std::f64::consts::LN_2 + (k as f64).ln(),
        })
    }
}

impl ScalarFamily {
    /// One component's (record `r`) log weight and conditional mean of the target for a
    /// candidate with varying values `x`. With e = (e_F, e_V): eᵀΛ_xx e = e_FᵀΛ_FF e_F +
    /// 2 e_Vᵀ g + e_VᵀΛ_VV e_V and λᵀe = λ_F·e_F + λ_V·e_V; the marginal distance of x is
    /// eᵀΛ_xx e − (λᵀe)²/λ_tt and the target's conditional mean μ_t − λᵀe/λ_tt. The full form is
    /// a distance (≥ 0); only its part beyond the fixed values can be negative, so it is not
    /// clamped here.
    #[inline]
    fn log_weight(&self, r: &[f64], x: &[f64]) -> (f64, f64) {
        let nv = self.nv;
        let (g_at, lam_v_at, lvv_at) = (MU_V + nv, MU_V + 2 * nv, MU_V + 3 * nv);
        let (quad_v, lin_v) = match nv {
            // Unrolled: two actions of a robot (the usual case), or one.
            2 => {
                let (e0, e1) = (x[0] - r[MU_V], x[1] - r[MU_V + 1]);
                let l = &r[lvv_at..lvv_at + 4];
                let s0 = l[0] * e0 + l[1] * e1;
                let s1 = l[2] * e0 + l[3] * e1;
                (
                    e0 * (s0 + 2.0 * r[g_at]) + e1 * (s1 + 2.0 * r[g_at + 1]),
                    r[lam_v_at] * e0 + r[lam_v_at + 1] * e1,
                )
            }
            1 => {
                let e0 = x[0] - r[MU_V];
                (e0 * (r[lvv_at] * e0 + 2.0 * r[g_at]), r[lam_v_at] * e0)
            }
            _ => {
                let e = |a: usize| x[a] - r[MU_V + a];
                let (mut quad_v, mut lin_v) = (0.0, 0.0);
                for a in 0..nv {
                    let row = &r[lvv_at + a * nv..lvv_at + (a + 1) * nv];
                    let s: f64 = row.iter().enumerate().map(|(b, l)| l * e(b)).sum();
                    quad_v += e(a) * (s + 2.0 * r[g_at + a]);
                    lin_v += r[lam_v_at + a] * e(a);
                }
                (quad_v, lin_v)
            }
        };
        let lin = r[LIN_F] + lin_v;
        let ltt = r[LTT];
        (
            r[LOG_CONST] - 0.5 * (quad_v - lin * lin / ltt),
            r[MU_T] - lin / ltt,
        )
    }

    /// The recalled target for a candidate with these varying values (in the order of the
    /// family's varying regions). [`IgmnError::StalePlan`] once the network has changed.
    pub fn recall(&self, net: &Igmn, varying_values: &[f64]) -> Result<f64> {
        Ok(self.recall_with_density(net, varying_values)?.0)
    }

    /// [`ScalarFamily::recall`] and the natural logarithm of the mixture's density of the
    /// candidate's fixed and varying values together, ln p(x) = ln Σ_j p(j)·N(x; μ_x,j, C_xx,j)
    /// (summed over the components within the cut; the rest weigh less than 2⁻⁵³ of it): how
    /// familiar the model is with the candidate — low where the recall extrapolates. −∞ when
    /// every weight is.
    ///
    /// ```
    /// use igmn_core::{Igmn, IgmnConfig, Region};
    ///
    /// let mut net = Igmn::new(IgmnConfig::classic(vec![
    ///     Region::uniform("state", 1, 0.0, 1.0),
    ///     Region::uniform("action", 1, -1.0, 1.0),
    ///     Region::uniform("q", 1, -1.0, 1.0),
    /// ]))?;
    /// // Actions near 0.5 only.
    /// for i in 0..200 {
    ///     let (s, a) = ((i % 10) as f64 / 10.0, 0.5 + ((i * 7) % 11) as f64 / 100.0);
    ///     net.learn(&[s, a, a - s])?;
    /// }
    /// let family = net.scalar_family(&["state"], &[0.4], &["action"], "q")?;
    /// let (_, seen) = family.recall_with_density(&net, &[0.55])?;
    /// let (_, unseen) = family.recall_with_density(&net, &[-0.8])?;
    /// assert!(seen > unseen + 5.0);
    /// # Ok::<(), igmn_core::IgmnError>(())
    /// ```
    pub fn recall_with_density(&self, net: &Igmn, varying_values: &[f64]) -> Result<(f64, f64)> {
        if net.generation != self.generation {
            return Err(IgmnError::StalePlan);
        }
        check_vector(varying_values, self.nv)?;
        let w = 4 + 3 * self.nv + self.nv * self.nv;
        // The components in decreasing order of their bound; once a bound lies `margin` below
        // the largest log weight so far, no later component can carry weight.
        let mut parts: Vec<(f64, f64)> = Vec::with_capacity(self.bound.len().min(64));
        let mut m = f64::NEG_INFINITY;
        for (j, (&o, &bound)) in self.order.iter().zip(&self.bound).enumerate() {
            if bound < m - self.margin {
                if j < SORTED {
                    // Every later bound is at most this one.
                    break;
                }
                continue;
            }
            let (l, mean) = self.log_weight(&self.rec[o * w..(o + 1) * w], varying_values);
            if l.is_nan() {
                return Err(IgmnError::Numerical(
                    "marginal likelihood is not a number".into(),
                ));
            }
            m = m.max(l);
            parts.push((l, mean));
        }
        // posterior_from_log's arithmetic over the components evaluated.
        if m == f64::NEG_INFINITY {
            // Every weight is −∞: a uniform posterior.
            let u = 1.0 / parts.len() as f64;
            return Ok((
                parts.iter().map(|(_, mean)| u * mean).sum(),
                f64::NEG_INFINITY,
            ));
        }
        // An evaluated component below the same cut weighs nothing either.
        let mut s = 0.0;
        for (l, _) in parts.iter_mut() {
            let x = *l - m;
            *l = if x < -self.margin { 0.0 } else { x.exp() };
            s += *l;
        }
        Ok((
            parts.iter().map(|(p, mean)| (p / s) * mean).sum(),
            m + s.ln(),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{IgmnConfig, Novelty, Region};

    /// A network over state (2), action (`nv`) and q, with narrow components so that most of
    /// them carry no weight at a given state.
    fn net(nv: usize, seed: u64) -> Igmn {
        let mut net = Igmn::new(
            IgmnConfig::classic(vec![
                Region::uniform("state", 2, 0.0, 1.0),
                Region::uniform("action", nv, -1.0, 1.0),
                Region::uniform("q", 1, -2.0, 2.0),
            ])
            .delta(0.03)
            .novelty(Novelty::ChiSquare { beta: 0.1 }),
        )
        .unwrap();
        // Uniform in [0, 1) from the kernels' test values (uniform in [−3, 3)).
        let mut draws = crate::linalg::small_kernel_tests::vals(400 * (3 + nv), seed)
            .into_iter()
            .map(|x| (x + 3.0) / 6.0);
        let mut next = move || draws.next().expect("enough draws");
        for _ in 0..400 {
            let s = [next(), next()];
            let a: Vec<f64> = (0..nv).map(|_| 2.0 * next() - 1.0).collect();
            let q = (3.0 * s[0]).sin() + a.iter().sum::<f64>() * s[1];
            let mut z = s.to_vec();
            z.extend(&a);
            z.push(q);
            net.learn(&z).unwrap();
        }
        net
    }

    /// The recall over every component, nothing skipped.
    fn full(f: &ScalarFamily, x: &[f64]) -> f64 {
        let w = 4 + 3 * f.nv + f.nv * f.nv;
        let parts: Vec<(f64, f64)> = f.rec.chunks_exact(w).map(|r| f.log_weight(r, x)).collect();
        let m = parts.iter().map(|p| p.0).fold(f64::NEG_INFINITY, f64::max);
        let s: f64 = parts.iter().map(|p| (p.0 - m).exp()).sum();
        parts.iter().map(|p| (p.0 - m).exp() / s * p.1).sum()
    }

    #[test]
    fn the_bound_holds_for_every_candidate_and_skipping_changes_only_rounding() {
        for nv in 1..=3 {
            let net = net(nv, nv as u64);
            assert!(net.len() > 40, "nv {nv}: {} components", net.len());
            let w = 4 + 3 * nv + nv * nv;
            let mut skipped = 0;
            for (si, s) in [[0.2, 0.7], [0.9, 0.1], [0.5, 0.5]].iter().enumerate() {
                let f = net.scalar_family(&["state"], s, &["action"], "q").unwrap();
                // Candidates in the bounds and far outside them.
                for ci in 0..25 {
                    let x: Vec<f64> = (0..nv)
                        .map(|a| ((ci * 7 + a * 3 + si) % 11) as f64 / 2.5 - 2.0)
                        .collect();
                    let mut m = f64::NEG_INFINITY;
                    for (&o, &b) in f.order.iter().zip(&f.bound) {
                        let r = &f.rec[o * w..(o + 1) * w];
                        let (l, _) = f.log_weight(r, &x);
                        assert!(l <= b, "nv {nv}: log weight {l} above its bound {b}");
                        m = m.max(l);
                    }
                    skipped += f.bound.iter().filter(|&&b| b < m - f.margin).count();
                    let (got, want) = (f.recall(&net, &x).unwrap(), full(&f, &x));
                    assert!(
                        (got - want).abs() <= 1e-12 * want.abs().max(1.0),
                        "{got} vs {want}"
                    );
                }
            }
            // The bound is useful: many components are never evaluated.
            assert!(skipped > 0, "nv {nv}: nothing skipped");
        }
    }
}
