//! A family of scalar recalls that share their fixed values (docs/algorithm.md §4.3): the one
//! value of a target region recalled from everything else, for many candidates that differ
//! only in a few *varying* values — the Q value of many actions at one state, in
//! reinforcement learning. Per component, what depends only on the fixed values is computed
//! once (O(D²), no factorisation), and only for the components a recall reaches: a bound from
//! the covariance's diagonal (O(|F|) per component) leaves those that cannot matter
//! unprepared. A candidate then costs O(|V|²) per component reached (unrolled for |V| = 1
//! and 2).

use std::cell::RefCell;

use super::{Igmn, RegionRef};
use crate::component::{Component, LN_2PI};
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
    /// How far below the largest log weight a component's bound must lie to be skipped:
    /// 53 ln 2 + ln K, so that the skipped weights sum to less than 2⁻⁵³ of the largest.
    margin: f64,
    /// The fixed values' indices, the values, the varying values' indices, the target's index.
    f: Vec<usize>,
    fixed: Vec<f64>,
    v: Vec<usize>,
    ti: usize,
    /// ln Σ sp.
    log_total: f64,
    /// Per component (the network's order): the diagonal bound of its log weight over every
    /// candidate (+∞ where not known, see [`Igmn::scalar_family`]).
    cheap: Vec<f64>,
    /// The records prepared so far, grown by the recalls.
    lazy: RefCell<Lazy>,
}

/// What the recalls have prepared so far.
#[derive(Debug, Clone)]
struct Lazy {
    /// The components not prepared yet: those a later recall may reach (`hot`), and those
    /// whose diagonal bound lies at most `cold_max` (`cold`, split off after the first recall).
    hot: Vec<usize>,
    cold: Vec<usize>,
    cold_max: f64,
    /// The component of the largest diagonal bound (prepared first).
    first: usize,
    /// The records of the components prepared so far, in the order prepared, 4 + 3|V| + |V|² values
    /// each (offsets below): log p(j) − ½((D − 1) ln 2π + log|C| + ln λ_tt) − ½ e_Fᵀ Λ_FF e_F;
    /// λ_F · e_F with λ = Λ_{·,t}; λ_tt; μ_t; μ_V; g = Λ_VF e_F; λ_V; Λ_VV (row-major).
    rec: Vec<f64>,
    /// Their exact bounds (the largest log weight of any candidate, see
    /// [`Igmn::scalar_family`]) and (key of that bound, component).
    tight: Vec<f64>,
    tight_key: Vec<(i64, usize)>,
    /// Positions of the first `merged` prepared components, by increasing `tight_key`.
    by_tight: Vec<usize>,
    merged: usize,
    /// Scratch of one preparation: u = Λ_{·,F} e_F, e_F, and the bound's M and b.
    u: Vec<f64>,
    e_f: Vec<f64>,
    m_buf: Vec<f64>,
    b_buf: Vec<f64>,
}

/// A pending rank-one update as read: (σ, scale, v); the true precision is (Λ − σ·v vᵀ)·scale.
type PendingRef<'a> = (f64, f64, &'a [f64]);

/// The components a recall's order matches bit for bit with sorting every component's exact
/// bound: the first this many by that bound, the rest after them by index (see
/// [`ScalarFamily::recall`]).
const SORTED: usize = 128;

/// How far below the first recall's cut (in log weight) the diagonal bounds of the
/// components a later recall scans reach: the others are scanned only by a recall whose
/// cut lies below theirs.
const HOT: f64 = 16.0;

/// Offsets in a component's record.
const LOG_CONST: usize = 0;
const LIN_F: usize = 1;
const LTT: usize = 2;
const MU_T: usize = 3;
const MU_V: usize = 4;

/// A bound as a key whose increasing order is the bound's decreasing one (f64::total_cmp's
/// order as integers, complemented), so that orders do not depend on a sorting algorithm.
fn key(b: f64) -> i64 {
    let bits = b.to_bits() as i64;
    !(bits ^ (((bits >> 63) as u64) >> 1) as i64)
}

/// Λ and, in the fast engine, its pending rank-one update (σ, scale, v): the true precision is
/// (Λ − σ·v vᵀ)·scale, read entry by entry as `rank_one_scaled` writes it instead of
/// materialised (K copies of a D × D matrix per family). The naive engine inverts C.
fn precision_of(
    c: &Component,
    fast: bool,
) -> (std::borrow::Cow<'_, [f64]>, Option<PendingRef<'_>>) {
    if fast {
        let pend = c
            .pending
            .map(|p| (p.sigma, p.scale, c.pending_v.as_slice()));
        (std::borrow::Cow::Borrowed(&c.mat[..]), pend)
    } else {
        (std::borrow::Cow::Owned(c.precision(Engine::Naive)), None)
    }
}

/// Entry (i, j) of the true precision.
#[inline]
fn entry(lam: &[f64], pend: Option<PendingRef>, d: usize, i: usize, j: usize) -> f64 {
    match pend {
        None => lam[i * d + j],
        Some((sigma, scale, pv)) => (lam[i * d + j] - sigma * pv[i] * pv[j]) * scale,
    }
}

/// An integer at least log₂ x (x positive and finite; +∞ otherwise): its binary exponent
/// plus one.
fn log2_above(x: f64) -> f64 {
    if x.is_normal() && x > 0.0 {
        (((x.to_bits() >> 52) & 0x7ff) as f64) - 1022.0
    } else {
        f64::INFINITY
    }
}

/// An integer at most log₂ x (x positive and finite; −∞ otherwise): its binary exponent.
fn log2_below(x: f64) -> f64 {
    if x.is_normal() && x > 0.0 {
        (((x.to_bits() >> 52) & 0x7ff) as f64) - 1023.0
    } else {
        f64::NEG_INFINITY
    }
}

/// λ_tt checked positive.
#[inline]
fn target_precision(ltt: f64) -> Result<f64> {
    if ltt > 0.0 && ltt.is_finite() {
        Ok(ltt)
    } else {
        Err(IgmnError::Numerical(
            "a component's precision of the target is not positive".into(),
        ))
    }
}

impl Igmn {
    /// Prepares the recall of the one value of region `target` from all other values, for
    /// candidates whose `fixed` regions take the values `fixed_values` (concatenated in the
    /// order given) and whose `varying` regions differ; every region must be in exactly one of
    /// the three lists. O(K·|F|) now; then [`ScalarFamily::recall`] prepares, in O(D²) once
    /// each, the components it reaches, and costs O(|V|²) per component reached — the same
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
        let fast = self.engine() == Engine::Fast;
        // The diagonal bound: the largest log weight of any candidate is log p(j) −
        // ½((D − 1) ln 2π + log|C_xx|) − ½ e_Fᵀ(C_FF)⁻¹e_F (the exact bound below), and
        // e_Fᵀ(C_FF)⁻¹e_F ≥ e_i²/C_ii for every fixed i. With a relative slack of 10⁻⁶ for
        // the rounding of the tracked diagonal (`Component::var`) and of the two computations.
        let mut cheap = Vec::with_capacity(k);
        for c in &self.comps {
            let b = if fast {
                let pend = c
                    .pending
                    .map(|p| (p.sigma, p.scale, c.pending_v.as_slice()));
                let ltt = target_precision(entry(&c.mat, pend, d, ti, ti))?;
                if c.silenced {
                    f64::NEG_INFINITY
                } else if c.var_inv.len() == d {
                    let qlb = f
                        .iter()
                        .zip(fixed_values)
                        .map(|(&i, x)| {
                            let e = x - c.mean[i];
                            e * e * c.var_inv[i]
                        })
                        .fold(0.0, f64::max);
                    // Bounds of the two logarithms from the exponents alone (within ln 2).
                    let base = log2_above(c.sp) * std::f64::consts::LN_2
                        - log_total
                        - 0.5
                            * ((d - 1) as f64 * LN_2PI
                                + c.log_det
                                + log2_below(ltt) * std::f64::consts::LN_2);
                    base - 0.5 * qlb * (1.0 - 1e-6) + 1e-6 * (1.0 + base.abs())
                } else {
                    f64::INFINITY
                }
            } else {
                // The naive engine: every component prepared now (below).
                f64::INFINITY
            };
            cheap.push(if b.is_nan() { f64::INFINITY } else { b });
        }
        let n1 = nv + 1;
        let family = ScalarFamily {
            generation: self.generation,
            nv,
            margin: 53.0 * std::f64::consts::LN_2 + (k as f64).ln(),
            f: f.clone(),
            fixed: fixed_values.to_vec(),
            v,
            ti,
            log_total,
            lazy: RefCell::new(Lazy {
                hot: (0..k).collect(),
                cold: Vec::new(),
                cold_max: f64::NEG_INFINITY,
                first: (0..k)
                    .max_by_key(|&j| std::cmp::Reverse(key(cheap[j])))
                    .expect("a component"),
                rec: Vec::new(),
                tight: Vec::new(),
                tight_key: Vec::new(),
                by_tight: Vec::new(),
                merged: 0,
                u: vec![0.0; d],
                e_f: vec![0.0; f.len()],
                m_buf: vec![0.0; n1 * n1],
                b_buf: vec![0.0; n1],
            }),
            cheap,
        };
        if !fast {
            // Errors (a target precision that is not positive) surface here, as in the fast
            // engine's pass above.
            let mut st = family.lazy.borrow_mut();
            for j in std::mem::take(&mut st.hot) {
                family.next_record(self, &mut st, j)?;
            }
        }
        Ok(family)
    }
}

impl Lazy {
    /// Merges the components prepared since the last call into `by_tight`.
    fn merge(&mut self) {
        let n = self.tight.len();
        if self.merged == n {
            return;
        }
        let key = &self.tight_key;
        let mut new: Vec<usize> = (self.merged..n).collect();
        new.sort_unstable_by_key(|&p| key[p]);
        let mut out = Vec::with_capacity(n);
        let (mut a, mut b) = (self.by_tight.iter().peekable(), new.iter().peekable());
        while let (Some(&&x), Some(&&y)) = (a.peek(), b.peek()) {
            if key[x] < key[y] {
                out.push(x);
                a.next();
            } else {
                out.push(y);
                b.next();
            }
        }
        out.extend(a);
        out.extend(b);
        self.by_tight = out;
        self.merged = n;
    }
}

impl ScalarFamily {
    /// Prepares the record of component `j` (at the next position) and its exact bound.
    fn next_record(&self, net: &Igmn, st: &mut Lazy, j: usize) -> Result<()> {
        let c = &net.comps[j];
        let d = net.dim();
        let nv = self.nv;
        let (ti, f, v) = (self.ti, &self.f, &self.v);
        let (g_at, lam_v_at, lvv_at) = (MU_V + nv, MU_V + 2 * nv, MU_V + 3 * nv);
        let (lam, pend) = precision_of(c, net.engine() == Engine::Fast);
        let at = |i: usize, jj: usize| entry(&lam, pend, d, i, jj);
        let ltt = target_precision(at(ti, ti))?;
        let Lazy {
            rec,
            u,
            e_f,
            m_buf,
            b_buf,
            ..
        } = st;
        for (e, (&i, x)) in e_f.iter_mut().zip(f.iter().zip(&self.fixed)) {
            *e = x - c.mean[i];
        }
        // u = Λ_{·,F} e_F (Λ symmetric: a combination of its rows F); then e_Fᵀ Λ_FF e_F,
        // Λ_VF e_F and λ_F · e_F are its entries.
        linalg::row_combination(&lam, d, f, e_f, u);
        if let Some((sigma, scale, pv)) = pend {
            let ve: f64 = f.iter().zip(e_f.iter()).map(|(&i, e)| pv[i] * e).sum();
            for (ui, vi) in u.iter_mut().zip(pv) {
                *ui = (*ui - sigma * vi * ve) * scale;
            }
        }
        let quad_f: f64 = f.iter().zip(e_f.iter()).map(|(&i, e)| u[i] * e).sum();
        let log_const = if c.silenced {
            f64::NEG_INFINITY
        } else {
            c.sp.ln()
                - self.log_total
                - 0.5 * ((d - 1) as f64 * LN_2PI + c.log_det + ltt.ln() + quad_f)
        };
        let at0 = rec.len();
        rec.resize(at0 + 4 + 3 * nv + nv * nv, 0.0);
        let r = &mut rec[at0..];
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
        let n1 = nv + 1;
        for a in 0..nv {
            b_buf[a] = r[g_at + a];
            m_buf[a * n1..a * n1 + nv].copy_from_slice(&r[lvv_at + a * nv..lvv_at + (a + 1) * nv]);
            m_buf[a * n1 + nv] = r[lam_v_at + a];
            m_buf[nv * n1 + a] = r[lam_v_at + a];
        }
        b_buf[nv] = r[LIN_F];
        m_buf[nv * n1 + nv] = ltt;
        let bound = if log_const == f64::NEG_INFINITY {
            f64::NEG_INFINITY
        } else {
            match (n1 <= 4)
                .then(|| linalg::inv_quad(m_buf, b_buf, n1))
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
        let bound = if bound.is_nan() { f64::INFINITY } else { bound };
        st.tight.push(bound);
        st.tight_key.push((key(bound), j));
        Ok(())
    }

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
    ///
    /// The components prepared by earlier recalls are visited in decreasing order of their
    /// exact bound, up to the first that lies `margin` below the largest log weight so far
    /// (the cut); then, in index order, the unprepared ones whose diagonal bound reaches the
    /// cut, each prepared, and evaluated if its exact bound reaches the cut too (a family's
    /// first recall starts with the component of the largest diagonal bound). The sum then
    /// runs over the components within `margin` of the largest log weight in the order of
    /// their exact bounds (the first `SORTED` of every component's, the rest by index) — the
    /// order a family that prepared every component visits them in, so the result does not
    /// depend on how many were prepared (test
    /// `a_lazy_recall_gives_the_bits_of_one_that_prepared_every_component`).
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
        let mut st = self.lazy.borrow_mut();
        let st = &mut *st;
        // (position in the order, log weight, conditional mean) of the components evaluated.
        let mut parts: Vec<(usize, f64, f64)> = Vec::with_capacity(64);
        let mut m = f64::NEG_INFINITY;
        let eval = |p: usize, m: &mut f64, parts: &mut Vec<(usize, f64, f64)>, rec: &[f64]| {
            let (l, mean) = self.log_weight(&rec[p * w..(p + 1) * w], varying_values);
            if l.is_nan() {
                return Err(IgmnError::Numerical(
                    "marginal likelihood is not a number".into(),
                ));
            }
            *m = m.max(l);
            parts.push((p, l, mean));
            Ok(())
        };
        st.merge();
        for &p in &st.by_tight {
            if st.tight[p] < m - self.margin {
                // Every later exact bound is at most this one.
                break;
            }
            eval(p, &mut m, &mut parts, &st.rec)?;
        }
        let first_recall = st.tight.is_empty();
        if first_recall {
            // The component of the largest diagonal bound first, for a cut near the final one.
            let j = st.first;
            // `hot` is still every component in index order.
            st.hot.remove(j);
            self.next_record(net, st, j)?;
            eval(0, &mut m, &mut parts, &st.rec)?;
        }
        // The others whose diagonal bound reaches the cut (it only rises): prepared, and
        // evaluated if their exact bound does too. In any order: a component passed over lies
        // below the final cut as well.
        let scan = |list: &mut Vec<usize>,
                    st_rec: &mut Lazy,
                    m: &mut f64,
                    parts: &mut Vec<(usize, f64, f64)>|
         -> Result<()> {
            // In index order (the components' memory order), keeping the rest in it.
            let mut rest = Vec::with_capacity(list.len());
            for &j in list.iter() {
                if self.cheap[j] < *m - self.margin {
                    rest.push(j);
                    continue;
                }
                let p = st_rec.tight.len();
                self.next_record(net, st_rec, j)?;
                if st_rec.tight[p] >= *m - self.margin {
                    eval(p, m, parts, &st_rec.rec)?;
                }
            }
            *list = rest;
            Ok(())
        };
        let mut hot = std::mem::take(&mut st.hot);
        scan(&mut hot, st, &mut m, &mut parts)?;
        if st.cold_max >= m - self.margin {
            let mut cold = std::mem::take(&mut st.cold);
            scan(&mut cold, st, &mut m, &mut parts)?;
            hot.append(&mut cold);
            st.cold_max = f64::NEG_INFINITY;
        }
        if first_recall || st.cold_max == f64::NEG_INFINITY {
            // Split off the components far below this recall's cut: later recalls (whose cuts
            // lie near it) scan only the rest.
            let line = m - self.margin - HOT;
            let (mut keep, mut far) = (Vec::new(), std::mem::take(&mut st.cold));
            for j in hot {
                if self.cheap[j] < line {
                    st.cold_max = st.cold_max.max(self.cheap[j]);
                    far.push(j);
                } else {
                    keep.push(j);
                }
            }
            hot = keep;
            st.cold = far;
        }
        st.hot = hot;
        st.merge();
        if m == f64::NEG_INFINITY {
            // Every weight is −∞ (every component was reached): a uniform posterior.
            self.in_exact_order(st, &mut parts);
            let u = 1.0 / parts.len() as f64;
            return Ok((
                parts.iter().map(|(_, _, mean)| u * mean).sum(),
                f64::NEG_INFINITY,
            ));
        }
        // Below the cut a weight is 0 (posterior_from_log's arithmetic): only those within it
        // enter the sums.
        parts.retain(|&(_, l, _)| l - m >= -self.margin);
        self.in_exact_order(st, &mut parts);
        let mut s = 0.0;
        for (_, l, _) in parts.iter_mut() {
            *l = (*l - m).exp();
            s += *l;
        }
        Ok((
            parts.iter().map(|(_, p, mean)| (p / s) * mean).sum(),
            m + s.ln(),
        ))
    }

    /// Sorts `parts` (by position in the order) into the order of the exact bounds: by
    /// decreasing bound, ties by index, for the first `SORTED` components of that order over
    /// every component, then by index. Every component not prepared has an exact bound below
    /// those of `parts` (its diagonal bound lies below the cut), so a component's rank among
    /// the prepared ones (`by_tight`, merged) is its rank among all.
    fn in_exact_order(&self, st: &Lazy, parts: &mut [(usize, f64, f64)]) {
        let (key, by) = (&st.tight_key, &st.by_tight);
        let rank = |kj: (i64, usize)| by.partition_point(|&p| key[p] < kj);
        // When the lowest of `parts` ranks within the first `SORTED`, all of them do: sorted
        // by bound (the usual case).
        let lowest = parts.iter().map(|&(p, _, _)| key[p]).max();
        if lowest.is_none_or(|lo| rank(lo) < SORTED) {
            // Those of the first loop come in this order already.
            if !parts.is_sorted_by_key(|&(p, _, _)| key[p]) {
                parts.sort_unstable_by_key(|&(p, _, _)| key[p]);
            }
            return;
        }
        parts.sort_unstable_by_key(|&(p, _, _)| {
            let kj = key[p];
            let r = rank(kj);
            if r < SORTED { (0, r) } else { (1, kj.1) }
        });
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

    /// Every record prepared (the state a recall that reaches every component leaves).
    fn prepare_all(f: &ScalarFamily, net: &Igmn) {
        let mut st = f.lazy.borrow_mut();
        let mut all = std::mem::take(&mut st.hot);
        all.append(&mut st.cold);
        for j in all {
            f.next_record(net, &mut st, j).unwrap();
        }
    }

    /// The recall over every component, nothing skipped.
    fn full(f: &ScalarFamily, x: &[f64]) -> f64 {
        let st = f.lazy.borrow();
        let w = 4 + 3 * f.nv + f.nv * f.nv;
        let parts: Vec<(f64, f64)> = st.rec.chunks_exact(w).map(|r| f.log_weight(r, x)).collect();
        let m = parts.iter().map(|p| p.0).fold(f64::NEG_INFINITY, f64::max);
        let s: f64 = parts.iter().map(|p| (p.0 - m).exp()).sum();
        parts.iter().map(|p| (p.0 - m).exp() / s * p.1).sum()
    }

    /// The recall of a family that prepared every component and visits them in the order of
    /// their exact bounds (the first `SORTED` by bound, the rest by index), stopping at the
    /// first bound `margin` below the largest log weight so far (before 2026-12-24, the only
    /// way): the lazy recall must give the same bits.
    fn eager(f: &ScalarFamily, net: &Igmn, x: &[f64]) -> f64 {
        prepare_all(f, net);
        let st = f.lazy.borrow();
        let w = 4 + 3 * f.nv + f.nv * f.nv;
        let mut by: Vec<usize> = (0..st.tight_key.len()).collect();
        by.sort_unstable_by_key(|&p| st.tight_key[p]);
        let rest: Vec<usize> = if by.len() > SORTED {
            let mut r = by.split_off(SORTED);
            r.sort_unstable_by_key(|&p| st.tight_key[p].1);
            r
        } else {
            Vec::new()
        };
        let mut parts: Vec<(f64, f64)> = Vec::new();
        let mut m = f64::NEG_INFINITY;
        for (n, &p) in by.iter().chain(&rest).enumerate() {
            if st.tight[p] < m - f.margin {
                if n < SORTED {
                    break;
                }
                continue;
            }
            let (l, mean) = f.log_weight(&st.rec[p * w..(p + 1) * w], x);
            m = m.max(l);
            parts.push((l, mean));
        }
        let mut s = 0.0;
        for (l, _) in parts.iter_mut() {
            let y = *l - m;
            *l = if y < -f.margin { 0.0 } else { y.exp() };
            s += *l;
        }
        parts.iter().map(|(p, mean)| (p / s) * mean).sum()
    }

    /// Candidates in the bounds and far outside them.
    fn candidates(nv: usize, si: usize) -> Vec<Vec<f64>> {
        (0..25)
            .map(|ci| {
                (0..nv)
                    .map(|a| ((ci * 7 + a * 3 + si) % 11) as f64 / 2.5 - 2.0)
                    .collect()
            })
            .collect()
    }

    #[test]
    fn the_bounds_hold_for_every_candidate_and_skipping_changes_only_rounding() {
        for nv in 1..=3 {
            let net = net(nv, nv as u64);
            assert!(net.len() > 40, "nv {nv}: {} components", net.len());
            let w = 4 + 3 * nv + nv * nv;
            let (mut skipped, mut unprepared) = (0, 0);
            for (si, s) in [[0.2, 0.7], [0.9, 0.1], [0.5, 0.5]].iter().enumerate() {
                // Candidates within the actions' domain (halved) leave components unprepared.
                let lazy = net.scalar_family(&["state"], s, &["action"], "q").unwrap();
                for x in candidates(nv, si) {
                    let x: Vec<f64> = x.iter().map(|a| a / 2.0).collect();
                    lazy.recall(&net, &x).unwrap();
                }
                unprepared += net.len() - lazy.lazy.borrow().tight.len();
                let f = net.scalar_family(&["state"], s, &["action"], "q").unwrap();
                prepare_all(&f, &net);
                let st = f.lazy.borrow();
                for x in candidates(nv, si) {
                    let mut m = f64::NEG_INFINITY;
                    for (p, &(_, j)) in st.tight_key.iter().enumerate() {
                        let (l, _) = f.log_weight(&st.rec[p * w..(p + 1) * w], &x);
                        let (exact, diag) = (st.tight[p], f.cheap[j]);
                        assert!(
                            l <= exact,
                            "nv {nv}: log weight {l} above its bound {exact}"
                        );
                        assert!(exact <= diag, "nv {nv}: exact bound {exact} above {diag}");
                        m = m.max(l);
                    }
                    skipped += st.tight.iter().filter(|&&b| b < m - f.margin).count();
                    let (got, want) = (lazy.recall(&net, &x).unwrap(), full(&f, &x));
                    assert!(
                        (got - want).abs() <= 1e-12 * want.abs().max(1.0),
                        "{got} vs {want}"
                    );
                }
            }
            // Both bounds are useful: many components are never evaluated, and many never
            // prepared.
            assert!(skipped > 0, "nv {nv}: nothing skipped");
            assert!(unprepared > 0, "nv {nv}: every component prepared");
        }
    }

    #[test]
    fn a_lazy_recall_gives_the_bits_of_one_that_prepared_every_component() {
        // More components than `SORTED`, so that the order's two parts both occur.
        let mut big = Igmn::new(
            IgmnConfig::classic(vec![
                Region::uniform("state", 2, 0.0, 1.0),
                Region::uniform("action", 2, -1.0, 1.0),
                Region::uniform("q", 1, -2.0, 2.0),
            ])
            .delta(0.01)
            .novelty(Novelty::ChiSquare { beta: 0.1 })
            .removal(crate::Removal::Off),
        )
        .unwrap();
        let mut draws = crate::linalg::small_kernel_tests::vals(3000 * 4, 7)
            .into_iter()
            .map(|x| (x + 3.0) / 6.0);
        for _ in 0..3000 {
            let mut z: Vec<f64> = (0..4).map(|_| draws.next().unwrap()).collect();
            z[2] = 2.0 * z[2] - 1.0;
            z[3] = 2.0 * z[3] - 1.0;
            z.push((3.0 * z[0]).sin() + (z[2] + z[3]) * z[1]);
            big.learn(&z).unwrap();
        }
        assert!(big.len() > 2 * SORTED, "{} components", big.len());
        for (nv, net) in [(1, net(1, 11)), (2, net(2, 12)), (2, big)] {
            for (si, s) in [[0.2, 0.7], [0.9, 0.1], [0.5, 0.5], [3.0, -2.0]]
                .iter()
                .enumerate()
            {
                let lazy = net.scalar_family(&["state"], s, &["action"], "q").unwrap();
                let all = lazy.clone();
                for x in candidates(nv, si) {
                    let (got, want) = (lazy.recall(&net, &x).unwrap(), eager(&all, &net, &x));
                    assert_eq!(got.to_bits(), want.to_bits(), "nv {nv}, {s:?}, {x:?}");
                }
            }
        }
    }
}
