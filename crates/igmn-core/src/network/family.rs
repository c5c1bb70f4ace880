//! A family of scalar recalls that share their fixed values (docs/algorithm.md §4.3): the one
//! value of a target region recalled from everything else, for many candidates that differ
//! only in a few *varying* values — the Q value of many actions at one state, in
//! reinforcement learning. Per component, what depends only on the fixed values is computed
//! once (O(D²), no factorisation); a candidate then costs O(|V|²) per component, and nothing
//! for a component whose weight is bound to be exactly 0 for every candidate of the family.

use super::{Igmn, RegionRef};
use crate::component::LN_2PI;
use crate::error::{IgmnError, Result, check_vector};

/// A component whose log weight lies this far below a candidate's best is skipped: its
/// posterior, e^−746 relative, is exactly 0 in f64 (`exp` underflows below −745.2), so
/// skipping it leaves every sum, and the recall, bit for bit what the full sum gives.
const SKIP_BELOW: f64 = 746.0;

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
    /// Per component: an upper bound of its log weight over every candidate, log p(j) −
    /// ½((D − 1) ln 2π + log|C| + ln λ_tt) − ½ d²_F with d²_F the distance of the fixed values
    /// under the component's marginal over them (never more than the distance of fixed and
    /// varying values together); +∞ where it could not be computed.
    bound: Vec<f64>,
    /// The component of largest bound (the first on ties).
    best: usize,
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
            bound: Vec::with_capacity(k),
            best: 0,
            g: Vec::with_capacity(k * nv),
            lvv: Vec::with_capacity(k * nv * nv),
            mu_v: Vec::with_capacity(k * nv),
            lin_f: Vec::with_capacity(k),
            lam_v: Vec::with_capacity(k * nv),
            ltt: Vec::with_capacity(k),
            mu_t: Vec::with_capacity(k),
        };
        let mut e_f = vec![0.0; f.len()];
        // The block of Λ over the varying values and the target (r × r), and Λ_{V∪t, F} e_F.
        let r = nv + 1;
        let mut m = vec![0.0; r * r];
        let mut h = vec![0.0; r];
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
                let r = row(i);
                let s: f64 = f.iter().zip(&e_f).map(|(&j, ej)| r[j] * ej).sum();
                quad_f += ei * s;
            }
            for &i in &v {
                let r = row(i);
                fam.g
                    .push(f.iter().zip(&e_f).map(|(&j, ej)| r[j] * ej).sum());
            }
            let trow = row(ti);
            let lin_f: f64 = f.iter().zip(&e_f).map(|(&j, ej)| trow[j] * ej).sum();
            for &i in &v {
                for &j in &v {
                    fam.lvv.push(lam[i * d + j]);
                }
            }
            let log_norm = if c.silenced {
                f64::NEG_INFINITY
            } else {
                c.sp.ln() - log_total - 0.5 * ((d - 1) as f64 * LN_2PI + c.log_det + ltt.ln())
            };
            // d²_F = e_Fᵀ(Λ_FF − Λ_FR Λ_RR⁻¹ Λ_RF)e_F = quad_f − hᵀ Λ_RR⁻¹ h, R = V ∪ {t}.
            let (g0, l0) = (fam.g.len() - nv, fam.lvv.len() - nv * nv);
            for a in 0..nv {
                h[a] = fam.g[g0 + a];
                for b in 0..nv {
                    m[a * r + b] = fam.lvv[l0 + a * nv + b];
                }
                m[a * r + nv] = trow[v[a]];
                m[nv * r + a] = trow[v[a]];
            }
            h[nv] = lin_f;
            m[nv * r + nv] = ltt;
            let bound = match quad_solved(&mut m, &h, r) {
                Some(q) => log_norm - 0.5 * (quad_f - q).max(0.0),
                None => f64::INFINITY,
            };
            fam.log_const.push(log_norm - 0.5 * quad_f);
            fam.bound.push(bound);
            fam.mu_v.extend(v.iter().map(|&i| c.mean[i]));
            fam.lin_f.push(lin_f);
            fam.lam_v.extend(v.iter().map(|&i| trow[i]));
            fam.ltt.push(ltt);
            fam.mu_t.push(c.mean[ti]);
        }
        // The first of largest bound (a NaN bound is never the best: it is never skipped).
        let mut best = 0;
        for (j, b) in fam.bound.iter().enumerate() {
            if *b > fam.bound[best] {
                best = j;
            }
        }
        fam.best = best;
        Ok(fam)
    }
}

/// hᵀ M⁻¹ h for a symmetric positive definite r × r matrix M (overwritten by its Cholesky
/// factor); `None` when M is not numerically positive definite.
fn quad_solved(m: &mut [f64], h: &[f64], r: usize) -> Option<f64> {
    for j in 0..r {
        let mut s = m[j * r + j];
        for p in 0..j {
            s -= m[j * r + p] * m[j * r + p];
        }
        if !(s > 0.0 && s.is_finite()) {
            return None;
        }
        let l = s.sqrt();
        m[j * r + j] = l;
        for i in j + 1..r {
            let mut s = m[i * r + j];
            for p in 0..j {
                s -= m[i * r + p] * m[j * r + p];
            }
            m[i * r + j] = s / l;
        }
    }
    // ‖L⁻¹ h‖² by forward substitution.
    let mut y = [0.0f64; 8];
    let mut q = 0.0;
    let mut y_heap;
    let y: &mut [f64] = if r <= y.len() {
        &mut y[..r]
    } else {
        y_heap = vec![0.0; r];
        &mut y_heap
    };
    for i in 0..r {
        let mut s = h[i];
        for p in 0..i {
            s -= m[i * r + p] * y[p];
        }
        y[i] = s / m[i * r + i];
        q += y[i] * y[i];
    }
    q.is_finite().then_some(q)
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
        // Components whose bound lies SKIP_BELOW under the best component's weight would get a
        // posterior of exactly 0: they are skipped (a NaN weight makes the cut NaN, and then
        // nothing is skipped, so the NaN is seen below).
        let cut = if k > 0 {
            eval(self.best).0 - SKIP_BELOW
        } else {
            f64::NEG_INFINITY
        };
        let mut kept: Vec<(f64, f64)> = Vec::with_capacity(k.min(64));
        for j in 0..k {
            if self.bound[j] < cut {
                continue;
            }
            kept.push(eval(j));
        }
        if kept.iter().any(|(l, _)| l.is_nan()) {
            return Err(IgmnError::Numerical(
                "marginal likelihood is not a number".into(),
            ));
        }
        // posterior_from_log over the kept components, the mean summed in the same order.
        let m = kept
            .iter()
            .map(|(l, _)| *l)
            .fold(f64::NEG_INFINITY, f64::max);
        if m == f64::NEG_INFINITY {
            // Every weight is −∞ (nothing was skipped then): a uniform posterior.
            let u = 1.0 / kept.len() as f64;
            return Ok(kept.iter().map(|(_, mean)| u * mean).sum());
        }
        let mut s = 0.0;
        for (l, _) in kept.iter_mut() {
            *l = (*l - m).exp();
            s += *l;
        }
        Ok(kept.iter().map(|(p, mean)| (p / s) * mean).sum())
    }
}

#[cfg(test)]
mod tests {
    use super::quad_solved;

    #[test]
    fn the_quadratic_form_of_the_inverse_is_exact_on_a_hand_case() {
        // M = [[4, 2], [2, 3]], M⁻¹ = [[3, −2], [−2, 4]] / 8, h = (1, 2): hᵀM⁻¹h = 11/8.
        let mut m = vec![4.0, 2.0, 2.0, 3.0];
        let q = quad_solved(&mut m, &[1.0, 2.0], 2).unwrap();
        assert!((q - 11.0 / 8.0).abs() < 1e-15, "{q}");
        // Not positive definite: no bound (the component is then never skipped).
        let mut m = vec![1.0, 2.0, 2.0, 1.0];
        assert_eq!(quad_solved(&mut m, &[1.0, 0.0], 2), None);
    }
}
