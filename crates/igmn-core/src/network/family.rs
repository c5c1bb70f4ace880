//! A family of scalar recalls that share their fixed values (docs/algorithm.md §4.3): the one
//! value of a target region recalled from everything else, for many candidates that differ
//! only in a few *varying* values — the Q value of many actions at one state, in
//! reinforcement learning. Per component, what depends only on the fixed values is computed
//! once (O(D²), no factorisation); a candidate then costs O(|V|²) per component (unrolled for
//! |V| = 1 and 2).

use super::{Igmn, RegionRef};
use crate::component::LN_2PI;
use crate::error::{IgmnError, Result, check_vector};

/// Recalls of a one-value target region from every other value, for candidates that share the
/// values of the `fixed` regions and differ in those of the `varying` ones; see
/// [`Igmn::scalar_family`]. Like a [`crate::RecallPlan`], it answers only for the network state it
/// was built on.
#[derive(Debug, Clone)]
pub struct ScalarFamily {
    generation: u64,
    /// Number of varying values |V|.
    nv: usize,
    /// Per component (struct of arrays): log p(j) − ½((D − 1) ln 2π + log|C| + ln λ_tt) −
    /// ½ e_Fᵀ Λ_FF e_F.
    log_const: Vec<f64>,
    /// Per component: Λ_VF e_F (|V| each).
    g: Vec<f64>,
    /// Per component: Λ_VV (|V| × |V|, row-major).
    lvv: Vec<f64>,
    /// Per component: μ_V (|V|).
    mu_v: Vec<f64>,
    /// Per component: λ_F · e_F with λ = Λ_{·,t}.
    lin_f: Vec<f64>,
    /// Per component: λ_V (|V|).
    lam_v: Vec<f64>,
    /// Per component: λ_tt.
    ltt: Vec<f64>,
    /// Per component: μ_t.
    mu_t: Vec<f64>,
}

impl Igmn {
    /// Prepares the recall of the one value of region `target` from all other values, for
    /// candidates whose `fixed` regions take the values `fixed_values` (concatenated in the
    /// order given) and whose `varying` regions differ; every region must be in exactly one of
    /// the three lists. O(K·D²) once, then [`ScalarFamily::recall`] costs O(K·|V|²) — the same
    /// estimate as [`Igmn::recall_mean`] of the target given the fixed and varying regions, up
    /// to rounding.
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
        let mut fam = ScalarFamily {
            generation: self.generation,
            nv,
            log_const: Vec::with_capacity(k),
            g: Vec::with_capacity(k * nv),
            lvv: Vec::with_capacity(k * nv * nv),
            mu_v: Vec::with_capacity(k * nv),
            lin_f: Vec::with_capacity(k),
            lam_v: Vec::with_capacity(k * nv),
            ltt: Vec::with_capacity(k),
            mu_t: Vec::with_capacity(k),
        };
        let mut e_f = vec![0.0; f.len()];
        // Fixed values that are one contiguous run of indices (a state region) are read as a
        // slice: the same products summed in the same order, without the index gathers.
        let run = f
            .first()
            .filter(|&&f0| f.iter().enumerate().all(|(k, &i)| i == f0 + k))
            .map(|&f0| f0..f0 + f.len());
        let dot = |r: &[f64], e_f: &[f64]| -> f64 {
            match &run {
                Some(span) => r[span.clone()].iter().zip(e_f).map(|(a, b)| a * b).sum(),
                None => f.iter().zip(e_f).map(|(&j, ej)| r[j] * ej).sum(),
            }
        };
        for c in &self.comps {
            let lam = c.precision_view(self.engine());
            let row = |i: usize| &lam[i * d..(i + 1) * d];
            let ltt = lam[ti * d + ti];
            if !(ltt > 0.0 && ltt.is_finite()) {
                return Err(IgmnError::Numerical(
                    "a component's precision of the target is not positive".into(),
                ));
            }
            for (e, (&i, x)) in e_f.iter_mut().zip(f.iter().zip(fixed_values)) {
                *e = x - c.mean[i];
            }
            // e_Fᵀ Λ_FF e_F, Λ_VF e_F, λ_F · e_F.
            let mut quad_f = 0.0;
            for (&i, ei) in f.iter().zip(&e_f) {
                quad_f += ei * dot(row(i), &e_f);
            }
            for &i in &v {
                fam.g.push(dot(row(i), &e_f));
            }
            let trow = row(ti);
            let lin_f: f64 = dot(trow, &e_f);
            for &i in &v {
                for &j in &v {
                    fam.lvv.push(lam[i * d + j]);
                }
            }
            fam.log_const.push(if c.silenced {
                f64::NEG_INFINITY
            } else {
                c.sp.ln()
                    - log_total
                    - 0.5 * ((d - 1) as f64 * LN_2PI + c.log_det + ltt.ln() + quad_f)
            });
            fam.mu_v.extend(v.iter().map(|&i| c.mean[i]));
            fam.lin_f.push(lin_f);
            fam.lam_v.extend(v.iter().map(|&i| trow[i]));
            fam.ltt.push(ltt);
            fam.mu_t.push(c.mean[ti]);
        }
        Ok(fam)
    }
}

impl ScalarFamily {
    /// The recalled target for a candidate with these varying values (in the order of the
    /// family's varying regions). [`IgmnError::StalePlan`] once the network has changed.
    pub fn recall(&self, net: &Igmn, varying_values: &[f64]) -> Result<f64> {
        if net.generation != self.generation {
            return Err(IgmnError::StalePlan);
        }
        check_vector(varying_values, self.nv)?;
        let nv = self.nv;
        let k = self.log_const.len();
        // One component's log weight and conditional mean for this candidate.
        let mut e_v = [0.0f64; 8];
        let mut e_heap;
        let e_v: &mut [f64] = if nv <= e_v.len() {
            &mut e_v[..nv]
        } else {
            e_heap = vec![0.0; nv];
            &mut e_heap
        };
        let mut eval = |j: usize| -> (f64, f64) {
            if nv == 2 {
                // The same operations as below, in the same order, unrolled (two actions of a
                // robot, the usual case).
                let (x0, x1) = (varying_values[0], varying_values[1]);
                let mv = &self.mu_v[2 * j..2 * j + 2];
                let (e0, e1) = (x0 - mv[0], x1 - mv[1]);
                let l = &self.lvv[4 * j..4 * j + 4];
                let g = &self.g[2 * j..2 * j + 2];
                let s0 = l[0] * e0 + l[1] * e1;
                let s1 = l[2] * e0 + l[3] * e1;
                let mut quad_v = 0.0;
                quad_v += e0 * (s0 + 2.0 * g[0]);
                quad_v += e1 * (s1 + 2.0 * g[1]);
                let lv = &self.lam_v[2 * j..2 * j + 2];
                let lin = self.lin_f[j] + (lv[0] * e0 + lv[1] * e1);
                let ltt = self.ltt[j];
                return (
                    self.log_const[j] - 0.5 * (quad_v - lin * lin / ltt),
                    self.mu_t[j] - lin / ltt,
                );
            }
            if nv == 1 {
                let e0 = varying_values[0] - self.mu_v[j];
                let s0 = self.lvv[j] * e0;
                let mut quad_v = 0.0;
                quad_v += e0 * (s0 + 2.0 * self.g[j]);
                let lin = self.lin_f[j] + self.lam_v[j] * e0;
                let ltt = self.ltt[j];
                return (
                    self.log_const[j] - 0.5 * (quad_v - lin * lin / ltt),
                    self.mu_t[j] - lin / ltt,
                );
            }
            let mu_v = &self.mu_v[j * nv..(j + 1) * nv];
            for ((e, x), m) in e_v.iter_mut().zip(varying_values).zip(mu_v) {
                *e = x - m;
            }
            // With e = (e_F, e_V): eᵀΛ_xx e = e_FᵀΛ_FF e_F + 2 e_Vᵀ g + e_VᵀΛ_VV e_V and
            // λᵀe = λ_F·e_F + λ_V·e_V; the marginal distance of x is eᵀΛ_xx e − (λᵀe)²/λ_tt and
            // the target's conditional mean μ_t − λᵀe/λ_tt.
            let lvv = &self.lvv[j * nv * nv..(j + 1) * nv * nv];
            let g = &self.g[j * nv..(j + 1) * nv];
            let mut quad_v = 0.0;
            for (r, er) in e_v.iter().enumerate() {
                let row = &lvv[r * nv..(r + 1) * nv];
                let s: f64 = row.iter().zip(e_v.iter()).map(|(a, b)| a * b).sum();
                quad_v += er * (s + 2.0 * g[r]);
            }
            let lam_v = &self.lam_v[j * nv..(j + 1) * nv];
            let lin = self.lin_f[j]
                + lam_v
                    .iter()
                    .zip(e_v.iter())
                    .map(|(a, b)| a * b)
                    .sum::<f64>();
            let ltt = self.ltt[j];
            // The full form is a distance (≥ 0); only its part beyond the fixed values can be
            // negative, so it is not clamped here.
            (
                self.log_const[j] - 0.5 * (quad_v - lin * lin / ltt),
                self.mu_t[j] - lin / ltt,
            )
        };
        let mut parts: Vec<(f64, f64)> = (0..k).map(&mut eval).collect();
        if parts.iter().any(|(l, _)| l.is_nan()) {
            return Err(IgmnError::Numerical(
                "marginal likelihood is not a number".into(),
            ));
        }
        // posterior_from_log's arithmetic, the mean summed in the same order.
        let m = parts
            .iter()
            .map(|(l, _)| *l)
            .fold(f64::NEG_INFINITY, f64::max);
        if m == f64::NEG_INFINITY {
            // Every weight is −∞: a uniform posterior.
            let u = 1.0 / parts.len() as f64;
            return Ok(parts.iter().map(|(_, mean)| u * mean).sum());
        }
        let mut s = 0.0;
        for (l, _) in parts.iter_mut() {
            *l = (*l - m).exp();
            s += *l;
        }
        Ok(parts.iter().map(|(p, mean)| (p / s) * mean).sum())
    }
}
