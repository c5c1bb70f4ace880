//! Editing a network's components: insert, remove, clear.

use super::Igmn;
use crate::component::Component;
use crate::config::Engine;
use crate::error::{IgmnError, Result, check_vector};
use crate::linalg;

impl Igmn {
    /// Inserts a component with the given mean, covariance (row-major D × D, SPD), sp and age;
    /// returns its id. For mapping (moving components between models) and merging.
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
        if !(sp >= 1.0 && sp.is_finite()) {
            return Err(IgmnError::InvalidParameter {
                name: "sp",
                value: sp,
                reason: "a component's sp must be finite and at least 1 (a created component starts at 1, which keeps every learning rate ω at most ½)",
            });
        }
        if age == 0 {
            return Err(IgmnError::InvalidParameter {
                name: "age",
                value: 0.0,
                reason: "a component's age is at least 1",
            });
        }
        let not_pd = || IgmnError::NotPositiveDefinite {
            what: "an inserted component's covariance".into(),
        };
        if !linalg::is_spd(cov, d) {
            return Err(not_pd());
        }
        let mut l = cov.to_vec();
        linalg::cholesky_in_place(&mut l, d);
        let log_det = linalg::chol_logdet(&l, d);
        let mat = match self.engine() {
            Engine::Naive => cov.to_vec(),
            Engine::Fast => {
                let mut inv = vec![0.0; d * d];
                linalg::chol_inverse(&l, d, &mut inv);
                if !linalg::is_spd(&inv, d) {
                    return Err(not_pd());
                }
                inv
            }
        };
        let id = self.next_id;
        self.next_id += 1;
        self.comps.push(Component {
            id,
            mean: mean.to_vec(),
            mat,
            log_det,
            sp,
            age,
            since_refresh: 0,
            cond: 1.0,
            silenced: false,
            pending: None,
            pending_v: Vec::new(),
        });
        Ok(id)
    }

    /// Removes the component with id `id`.
    pub fn remove_component(&mut self, id: u64) -> Result<()> {
        let pos = self
            .comps
            .iter()
            .position(|c| c.id == id)
            .ok_or(IgmnError::UnknownComponent(id))?;
        self.comps.remove(pos);
        Ok(())
    }

    /// Removes every component (the configuration and the id counter stay).
    pub fn clear(&mut self) {
        self.comps.clear();
    }
}
