//! Editing a network's components: insert, remove, clear, merge, absorb another network, and
//! transform a region by an affine map (docs/algorithm.md §6). Every operation validates
//! first and changes the network only when it cannot fail any more.

use super::Igmn;
use crate::component::Component;
use crate::config::Engine;
use crate::error::{IgmnError, Result, check_vector};
use crate::gaussian::{Gaussian, symmetrise};
use crate::linalg;

/// How [`Igmn::absorb`] brings another network's components in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Absorb {
    /// Every component is inserted as it is (with a new id).
    Insert,
    /// Each incoming component is merged (moment matching, n = sp) into the nearest existing
    /// one when their Bhattacharyya distance is at most the given value, else inserted.
    MergeWithin(f64),
}

impl Igmn {
    /// Inserts a component with the given mean, covariance (row-major D × D, symmetric positive
    /// definite), sp (≥ 1) and age (≥ 1); returns its id. For mapping and merging.
    pub fn insert_component(
        &mut self,
        mean: &[f64],
        cov: &[f64],
        sp: f64,
        age: u64,
    ) -> Result<u64> {
        let d = self.dim();
        check_vector(mean, d)?;
        check_vector(cov, d * d)?;
        let mut comp = Component::from_gaussian(self.next_id, mean, cov, sp, age, self.engine())?;
        // As if it had been created age − 1 vectors ago.
        comp.born = self.stats.learned.saturating_sub(age - 1);
        self.next_id += 1;
        self.comps.push(comp);
        self.touch();
        Ok(self.next_id - 1)
    }

    /// Removes the component with id `id`.
    pub fn remove_component(&mut self, id: u64) -> Result<()> {
        let pos = self.position(id)?;
        self.comps.remove(pos);
        self.touch();
        Ok(())
    }

    /// Removes every component (the configuration and the id counter stay).
    pub fn clear(&mut self) {
        self.comps.clear();
        self.touch();
    }

    pub(crate) fn position(&self, id: u64) -> Result<usize> {
        self.comps
            .iter()
            .position(|c| c.id == id)
            .ok_or(IgmnError::UnknownComponent(id))
    }

    /// Merges component `b` into component `a` by moment matching with n = sp
    /// ([`Gaussian::merge`]): `a` keeps its id and place and takes the merged mean,
    /// covariance, sp = sp_a + sp_b and age = max(age_a, age_b); `b` is removed. Returns `a`.
    ///
    /// ```
    /// use igmn_core::{Igmn, IgmnConfig, Region};
    ///
    /// let mut map = Igmn::new(IgmnConfig::classic(vec![Region::uniform("xy", 2, -5.0, 5.0)]))?;
    /// let a = map.insert_component(&[0.0, 0.0], &[0.1, 0.0, 0.0, 0.1], 3.0, 1)?;
    /// let b = map.insert_component(&[1.0, 0.0], &[0.1, 0.0, 0.0, 0.1], 1.0, 1)?;
    /// map.merge_components(a, b)?;
    /// let m = map.component(a)?;
    /// assert_eq!((map.len(), m.sp()), (1, 4.0));
    /// assert!((m.mean()[0] - 0.25).abs() < 1e-12);            // (3·0 + 1·1) / 4
    /// assert!((m.covariance()[0] - (0.1 + 0.1875)).abs() < 1e-12); // + (3·1/16)·1²
    /// # Ok::<(), igmn_core::IgmnError>(())
    /// ```
    pub fn merge_components(&mut self, a: u64, b: u64) -> Result<u64> {
        if a == b {
            return Err(IgmnError::InvalidParameter {
                name: "b",
                value: b as f64,
                reason: "a component cannot be merged with itself",
            });
        }
        let (pa, pb) = (self.position(a)?, self.position(b)?);
        let ga = self.component(a)?.gaussian();
        let gb = self.component(b)?.gaussian();
        let m = ga.merge(&gb)?;
        let age = self.comps[pa].age.max(self.comps[pb].age);
        let mut merged =
            Component::from_gaussian(a, &m.mean, &m.cov, m.weight, age, self.engine())?;
        merged.born = self.comps[pa].born.min(self.comps[pb].born);
        self.comps[pa] = merged;
        self.comps.remove(pb);
        self.touch();
        Ok(a)
    }

    /// Brings in the components of `other` (a network over the same regions, e.g. a local map
    /// into the global one): inserted, or merged into the nearest existing component
    /// ([`Absorb::MergeWithin`]). Returns, per component of `other` in order, the id it now
    /// lives under here. On error nothing changes.
    ///
    /// `other`'s history becomes part of this network's, as if its vectors had been learned
    /// after this network's own: its counters ([`Igmn::stats`]: vectors learned, components
    /// created and removed, repairs …) are added to these, and each incoming component keeps
    /// the number of vectors it has seen since its creation, so that the rate rule of removal
    /// ([`crate::Removal::Rate`]) judges it as `other` would have (a merged component keeps
    /// the older of the two creations).
    pub fn absorb(&mut self, other: &Igmn, how: Absorb) -> Result<Vec<u64>> {
        let same = self.cfg.regions().len() == other.cfg.regions().len()
            && self
                .cfg
                .regions()
                .iter()
                .zip(other.cfg.regions())
                .all(|(a, b)| a.dim() == b.dim());
        if !same {
            return Err(IgmnError::Incompatible(
                "the two networks do not have regions of the same dimensions".into(),
            ));
        }
        if let Absorb::MergeWithin(t) = how
            && (t < 0.0 || t.is_nan())
        {
            return Err(IgmnError::InvalidParameter {
                name: "merge distance",
                value: t,
                reason: "a Bhattacharyya distance is ≥ 0",
            });
        }
        let engine = self.engine();
        // Where `other`'s history starts in this network's count of vectors.
        let base = self.stats.learned;
        let mut comps = self.comps.clone();
        let mut next_id = self.next_id;
        let mut ids = Vec::with_capacity(other.len());
        // Gaussians of the components, kept in step with `comps`.
        let mut here: Vec<Gaussian> = self.components().map(|v| v.gaussian()).collect();
        // tr C of each, for a lower bound of the distance: the log-determinant term is ≥ 0 and
        // ΔᵀC̄⁻¹Δ ≥ |Δ|²/tr C̄, so D_B ≥ |Δ|² / (4 (tr C₁ + tr C₂)). A pair whose bound exceeds
        // the threshold or the best distance so far (by more than rounding) is not computed:
        // the choice is the one the full search makes.
        let trace = |g: &Gaussian| -> f64 {
            let d = g.mean.len();
            (0..d).map(|i| g.cov[i * d + i]).sum()
        };
        let mut traces: Vec<f64> = here.iter().map(trace).collect();
        let beyond = |bound: f64, limit: f64| bound * (1.0 - 1e-9) - 1e-12 > limit;
        for v in other.components() {
            let g = v.gaussian();
            let tg = trace(&g);
            let target = match how {
                Absorb::Insert => None,
                Absorb::MergeWithin(t) => {
                    let mut best: Option<(usize, f64)> = None;
                    for (j, h) in here.iter().enumerate() {
                        let d2: f64 = g
                            .mean
                            .iter()
                            .zip(&h.mean)
                            .map(|(a, b)| (a - b) * (a - b))
                            .sum();
                        let bound = d2 / (4.0 * (tg + traces[j]));
                        if beyond(bound, best.map_or(t, |(_, b)| b.min(t))) {
                            continue;
                        }
                        let dist = g.bhattacharyya(h)?;
                        if dist <= t && best.is_none_or(|(_, b)| dist < b) {
                            best = Some((j, dist));
                        }
                    }
                    best.map(|(j, _)| j)
                }
            };
            match target {
                Some(j) => {
                    let m = here[j].merge(&g)?;
                    let age = comps[j].age.max(v.age());
                    let id = comps[j].id;
                    let born = comps[j].born.min(base + v.comp.born);
                    comps[j] =
                        Component::from_gaussian(id, &m.mean, &m.cov, m.weight, age, engine)?;
                    comps[j].born = born;
                    traces[j] = trace(&m);
                    here[j] = m;
                    ids.push(id);
                }
                None => {
                    let mut c = Component::from_gaussian(
                        next_id,
                        &g.mean,
                        &g.cov,
                        g.weight,
                        v.age(),
                        engine,
                    )?;
                    c.born = base + v.comp.born;
                    comps.push(c);
                    traces.push(tg);
                    here.push(g);
                    ids.push(next_id);
                    next_id += 1;
                }
            }
        }
        self.comps = comps;
        self.next_id = next_id;
        let (st, o) = (&mut self.stats, &other.stats);
        st.learned += o.learned;
        st.created += o.created;
        st.removed += o.removed;
        st.pd_violations += o.pd_violations;
        st.refreshes += o.refreshes;
        st.repairs += o.repairs;
        st.max_log_det_drift = st.max_log_det_drift.max(o.max_log_det_drift);
        self.touch();
        Ok(ids)
    }

    /// Applies the affine map x_r ← R·x_r + t to region `region` of every component:
    /// μ_r ← Rμ_r + t, C ← TCTᵀ with T = I except R on the region's block (a rigid map is a
    /// rotation R and a translation t: the pose correction of mapping). The precision becomes
    /// T⁻ᵀΛT⁻¹ and log|C| grows by 2·ln|det R|, without re-factorising. `r` is row-major
    /// D_r × D_r and must be invertible.
    ///
    /// ```
    /// use igmn_core::{Igmn, IgmnConfig, Region};
    ///
    /// // A map component at (1, 0) elongated along x; the pose correction turns it by 90°
    /// // about the origin and shifts it by (0, 2).
    /// let mut map = Igmn::new(IgmnConfig::classic(vec![Region::uniform("xy", 2, -5.0, 5.0)]))?;
    /// map.insert_component(&[1.0, 0.0], &[0.5, 0.0, 0.0, 0.1], 2.0, 1)?;
    /// map.transform_region("xy", &[0.0, -1.0, 1.0, 0.0], &[0.0, 2.0])?;
    /// let c = map.components().next().unwrap();
    /// assert!((c.mean()[0] - 0.0).abs() < 1e-12 && (c.mean()[1] - 3.0).abs() < 1e-12);
    /// let cov = c.covariance();
    /// assert!((cov[0] - 0.1).abs() < 1e-12 && (cov[3] - 0.5).abs() < 1e-12); // now along y
    /// # Ok::<(), igmn_core::IgmnError>(())
    /// ```
    pub fn transform_region<R: super::RegionRef>(
        &mut self,
        region: R,
        r: &[f64],
        t: &[f64],
    ) -> Result<()> {
        let ids: Vec<u64> = self.comps.iter().map(|c| c.id).collect();
        self.transform(region, r, t, &ids)
    }

    /// [`Igmn::transform_region`] for the one component `id`.
    pub fn transform_component<R: super::RegionRef>(
        &mut self,
        id: u64,
        region: R,
        r: &[f64],
        t: &[f64],
    ) -> Result<()> {
        self.position(id)?;
        self.transform(region, r, t, &[id])
    }

    fn transform<R: super::RegionRef>(
        &mut self,
        region: R,
        r: &[f64],
        t: &[f64],
        ids: &[u64],
    ) -> Result<()> {
        let k = region.resolve(&self.cfg)?;
        let span = self.cfg.span_of(k);
        let dr = span.len();
        check_vector(r, dr * dr)?;
        check_vector(t, dr)?;
        let (r_inv, det) = linalg::lu_inverse(r, dr).ok_or(IgmnError::InvalidParameter {
            name: "r",
            value: 0.0,
            reason: "the map's matrix must be invertible",
        })?;
        let d = self.dim();
        let engine = self.engine();
        let log_det_step = 2.0 * det.abs().ln();
        // Growth bound of the condition number: κ(R)² ≤ (‖R‖_F ‖R⁻¹‖_F)², 1 for a rotation.
        let fro = |m: &[f64]| m.iter().map(|v| v * v).sum::<f64>();
        let orthogonal = (0..dr).all(|i| {
            (0..dr).all(|j| {
                let s: f64 = (0..dr).map(|q| r[q * dr + i] * r[q * dr + j]).sum();
                (s - if i == j { 1.0 } else { 0.0 }).abs() < 1e-12
            })
        });
        let growth = if orthogonal {
            1.0
        } else {
            fro(r) * fro(&r_inv)
        };
        // Work on copies: every component is transformed or none is.
        let mut out = Vec::with_capacity(ids.len());
        for &id in ids {
            let mut c = self.comps[self.position(id)?].clone();
            c.materialize();
            let mu: Vec<f64> = (0..dr)
                .map(|i| {
                    (0..dr)
                        .map(|j| r[i * dr + j] * c.mean[span.start + j])
                        .sum::<f64>()
                        + t[i]
                })
                .collect();
            c.mean[span.clone()].copy_from_slice(&mu);
            // Fast: Λ' = SᵀΛS with S = T⁻¹ (R⁻¹ on the block); naive: C' = TCTᵀ.
            let m = match engine {
                Engine::Fast => &r_inv,
                Engine::Naive => r,
            };
            let mat = &mut c.mat;
            let mut seg = vec![0.0; dr];
            match engine {
                Engine::Fast => {
                    // Columns: Λ[i, span] ← Λ[i, span]·R⁻¹; rows: Λ[span, j] ← R⁻ᵀ·Λ[span, j].
                    for i in 0..d {
                        for (b, s) in seg.iter_mut().enumerate() {
                            *s = (0..dr)
                                .map(|a| mat[i * d + span.start + a] * m[a * dr + b])
                                .sum();
                        }
                        mat[i * d + span.start..i * d + span.end].copy_from_slice(&seg);
                    }
                    for j in 0..d {
                        for (b, s) in seg.iter_mut().enumerate() {
                            *s = (0..dr)
                                .map(|a| m[a * dr + b] * mat[(span.start + a) * d + j])
                                .sum();
                        }
                        for (b, s) in seg.iter().enumerate() {
                            mat[(span.start + b) * d + j] = *s;
                        }
                    }
                }
                Engine::Naive => {
                    // Rows: C[span, j] ← R·C[span, j]; columns: C[i, span] ← C[i, span]·Rᵀ.
                    for j in 0..d {
                        for (a, s) in seg.iter_mut().enumerate() {
                            *s = (0..dr)
                                .map(|b| m[a * dr + b] * mat[(span.start + b) * d + j])
                                .sum();
                        }
                        for (a, s) in seg.iter().enumerate() {
                            mat[(span.start + a) * d + j] = *s;
                        }
                    }
                    for i in 0..d {
                        for (a, s) in seg.iter_mut().enumerate() {
                            *s = (0..dr)
                                .map(|b| mat[i * d + span.start + b] * m[a * dr + b])
                                .sum();
                        }
                        mat[i * d + span.start..i * d + span.end].copy_from_slice(&seg);
                    }
                }
            }
            symmetrise(mat, d);
            c.log_det += log_det_step;
            c.cond *= growth;
            if c.mean.iter().chain(&c.mat).any(|v| !v.is_finite()) || !c.log_det.is_finite() {
                return Err(IgmnError::Numerical(format!(
                    "transforming component {id} gives non-finite values"
                )));
            }
            if engine == Engine::Fast && c.cond > crate::component::fast::KAPPA_REFACTOR {
                c.refresh().ok_or_else(|| {
                    IgmnError::Numerical(format!("component {id} does not factor after the map"))
                })?;
            }
            out.push(c);
        }
        for c in out {
            let pos = self.position(c.id)?;
            self.comps[pos] = c;
        }
        self.touch();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use crate::{Absorb, Igmn, IgmnConfig, Novelty, Region, Removal};

    /// A network with the rate rule of removal that has learned `n` vectors of a zig-zag.
    fn learned(n: usize, phase: f64) -> Igmn {
        let mut net = Igmn::new(
            IgmnConfig::classic(vec![Region::uniform("x", 2, 0.0, 1.0)])
                .delta(0.05)
                .novelty(Novelty::ChiSquare { beta: 0.1 })
                .removal(Removal::Rate { rho: 0.01 }),
        )
        .unwrap();
        for i in 0..n {
            let t = (i as f64 * 0.37 + phase).fract();
            net.learn(&[t, (3.0 * t).fract()]).unwrap();
        }
        net
    }

    #[test]
    fn absorbing_adds_the_history_and_keeps_each_components_count_of_vectors_seen() {
        for how in [Absorb::Insert, Absorb::MergeWithin(0.05)] {
            let (mut a, b) = (learned(150, 0.0), learned(90, 0.5));
            let (sa, sb) = (a.stats().clone(), b.stats().clone());
            let born_a: Vec<u64> = a.comps.iter().map(|c| c.born).collect();
            let ids = a.absorb(&b, how).unwrap();
            let st = a.stats();
            assert_eq!(st.learned, sa.learned + sb.learned);
            assert_eq!(st.created, sa.created + sb.created);
            assert_eq!(st.removed, sa.removed + sb.removed);
            for (cb, id) in b.comps.iter().zip(&ids) {
                let c = a.comps.iter().find(|c| c.id == *id).unwrap();
                // Vectors seen since creation: as in `b` for an inserted component, the
                // older creation's for a merged one.
                let seen_b = sb.learned - cb.born;
                let seen = st.learned - c.born;
                match a.comps.iter().position(|c| c.id == *id) {
                    Some(j) if j < born_a.len() => {
                        assert_eq!(seen, (st.learned - born_a[j]).max(seen_b))
                    }
                    _ => assert_eq!(seen, seen_b),
                }
            }
            // Consistent with what the loader checks, and learning goes on.
            let back = Igmn::from_bytes(&a.to_bytes().unwrap()).unwrap();
            assert_eq!(back, a);
            a.learn(&[0.3, 0.9]).unwrap();
        }
    }
}
