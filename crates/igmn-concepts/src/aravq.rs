//! ARAVQ — the Adaptive Resource-Allocating Vector Quantizer of Linåker & Niklasson (2000),
//! the related method the paper discusses (it ran no comparison).
//!
//! ARAVQ keeps a buffer of the last n inputs and their moving average x̄. With the mismatch of
//! the buffer against the model vectors, d_M = mean_i min_k ‖x_i − m_k‖, and against the
//! moving average, d_x̄ = mean_i ‖x_i − x̄‖, a new model vector x̄ is allocated when the buffer
//! is stable (d_x̄ ≤ ε) and x̄ would reduce the mismatch by at least δ (d_M − d_x̄ ≥ δ). The
//! winner is the model vector nearest x̄; when the buffer is stable and the winner is within ε
//! of x̄ it moves towards x̄ by α. Our reading of the published description; the parameters
//! (n, δ, ε, α) are the caller's — `AravqConfig::new` sets n = 10, α = 0.02 and scales δ and ε
//! to the flow's ranges (δ = 0.3 and ε = 0.2 of the mean range, the order of the values used
//! for sonar flows), stated in each experiment.

/// Settings of [`Aravq`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AravqConfig {
    /// Buffer length n.
    pub buffer: usize,
    /// Mismatch reduction δ needed to allocate a model vector.
    pub delta: f64,
    /// Stability threshold ε.
    pub epsilon: f64,
    /// Learning rate α of the winner.
    pub alpha: f64,
}

impl AravqConfig {
    /// n = 10, α = 0.02, δ = 0.3·r and ε = 0.2·r with r the mean width of `ranges`.
    pub fn new(ranges: &[(f64, f64)]) -> Self {
        let r = ranges.iter().map(|(a, b)| b - a).sum::<f64>() / ranges.len().max(1) as f64;
        AravqConfig {
            buffer: 10,
            delta: 0.3 * r,
            epsilon: 0.2 * r,
            alpha: 0.02,
        }
    }
}

/// One step of [`Aravq::observe`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AravqStep {
    /// Index of the winning model vector (`None` before the first one exists).
    pub winner: Option<usize>,
    /// A model vector allocated at this step.
    pub created: bool,
}

/// The quantizer.
#[derive(Debug, Clone)]
pub struct Aravq {
    cfg: AravqConfig,
    buf: std::collections::VecDeque<Vec<f64>>,
    /// The model vectors, in allocation order.
    pub models: Vec<Vec<f64>>,
}

fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

impl Aravq {
    /// An empty quantizer.
    pub fn new(cfg: AravqConfig) -> Self {
        Aravq {
            cfg,
            buf: Default::default(),
            models: Vec::new(),
        }
    }

    /// Feeds one input.
    pub fn observe(&mut self, x: &[f64]) -> AravqStep {
        self.buf.push_back(x.to_vec());
        if self.buf.len() > self.cfg.buffer.max(1) {
            self.buf.pop_front();
        }
        let n = self.buf.len() as f64;
        let d = x.len();
        let mean: Vec<f64> = (0..d)
            .map(|i| self.buf.iter().map(|v| v[i]).sum::<f64>() / n)
            .collect();
        let d_mean = self.buf.iter().map(|v| dist(v, &mean)).sum::<f64>() / n;
        let d_models = if self.models.is_empty() {
            f64::INFINITY
        } else {
            self.buf
                .iter()
                .map(|v| {
                    self.models
                        .iter()
                        .map(|m| dist(v, m))
                        .fold(f64::INFINITY, f64::min)
                })
                .sum::<f64>()
                / n
        };
        let full = self.buf.len() >= self.cfg.buffer.max(1);
        let stable = d_mean <= self.cfg.epsilon;
        let mut created = false;
        if full && stable && d_models - d_mean >= self.cfg.delta {
            self.models.push(mean.clone());
            created = true;
        }
        let winner = (0..self.models.len())
            .min_by(|&a, &b| dist(&self.models[a], &mean).total_cmp(&dist(&self.models[b], &mean)));
        if let Some(w) = winner
            && !created
            && stable
            && dist(&self.models[w], &mean) <= self.cfg.epsilon
        {
            let a = self.cfg.alpha;
            for (m, v) in self.models[w].iter_mut().zip(&mean) {
                *m += a * (v - *m);
            }
        }
        AravqStep { winner, created }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Model vectors are allocated once the buffer has settled after each novelty event, and
    /// only then; returning to a known regime allocates nothing.
    #[test]
    fn model_vectors_appear_at_the_novelty_events() {
        let mut q = Aravq::new(AravqConfig {
            buffer: 5,
            delta: 0.3,
            epsilon: 0.2,
            alpha: 0.02,
        });
        let regime = |t: usize| match t / 50 {
            0 | 2 => [0.0, 0.0],
            _ => [1.0, 1.0],
        };
        let mut created_at = Vec::new();
        for t in 0..150 {
            if q.observe(&regime(t)).created {
                created_at.push(t);
            }
        }
        // The buffer fills at t = 4; the switch at t = 50 settles once the buffer holds only
        // the new regime (t = 54). Back at t = 100: the first model vector still fits.
        assert_eq!(created_at, vec![4, 54]);
        assert_eq!(q.models.len(), 2);
    }
}
