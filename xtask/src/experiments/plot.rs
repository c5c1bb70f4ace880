//! Shared plotting helpers (plotters, PNG, an embedded font so a fresh machine needs none).

use plotters::style::FontStyle;

static FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// Registers the embedded DejaVu Sans as "sans-serif" (idempotent).
pub fn init_fonts() -> Result<(), String> {
    plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
        .map_err(|_| "the embedded font could not be loaded".to_string())
}

/// Points of the ellipse at Mahalanobis distance `k` of a 2-D Gaussian (mean, row-major cov).
pub fn ellipse(mean: [f64; 2], cov: [f64; 4], k: f64) -> Vec<(f64, f64)> {
    // Cholesky of the 2×2 covariance: C = L Lᵀ.
    let l11 = cov[0].max(0.0).sqrt();
    let l21 = if l11 > 0.0 { cov[2] / l11 } else { 0.0 };
    let l22 = (cov[3] - l21 * l21).max(0.0).sqrt();
    (0..=64)
        .map(|i| {
            let t = 2.0 * std::f64::consts::PI * i as f64 / 64.0;
            let (c, s) = (t.cos(), t.sin());
            (mean[0] + k * l11 * c, mean[1] + k * (l21 * c + l22 * s))
        })
        .collect()
}
