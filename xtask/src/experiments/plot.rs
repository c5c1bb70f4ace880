//! Shared plotting helpers (plotters, PNG, an embedded font so a fresh machine needs none).

use plotters::style::FontStyle;

/// The figures' palette: Okabe & Ito's colour-blind-safe colours (plus greys), shared by
/// every experiment so a method keeps its colour across figures.
pub mod palette {
    use plotters::style::RGBColor;
    /// Blue: IGMN.
    pub const BLUE: RGBColor = RGBColor(0, 114, 178);
    /// Vermilion: the main baseline.
    pub const ORANGE: RGBColor = RGBColor(213, 94, 0);
    /// Bluish green: a second baseline, references.
    pub const GREEN: RGBColor = RGBColor(0, 158, 115);
    /// Reddish purple: the paper's values.
    pub const PURPLE: RGBColor = RGBColor(204, 121, 167);
    /// Dark grey: bounds and annotations.
    pub const GREY: RGBColor = RGBColor(110, 110, 110);
    /// Light grey: context (walls, reference data).
    pub const LIGHT_GREY: RGBColor = RGBColor(150, 150, 150);
    /// The eight Okabe–Ito colours, for categories (cycled).
    pub const CATEGORICAL: [RGBColor; 8] = [
        RGBColor(0, 114, 178),
        RGBColor(230, 159, 0),
        RGBColor(0, 158, 115),
        RGBColor(204, 121, 167),
        RGBColor(86, 180, 233),
        RGBColor(213, 94, 0),
        RGBColor(240, 228, 66),
        RGBColor(0, 0, 0),
    ];
}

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

/// The x and y ranges that show `(x0, x1, y0, y1)` at equal x/y scale in an area of `px` pixels
/// (less 80 × 95 pixels of label areas, caption and margins), with `margin` metres on every
/// side and a free band of `band` metres above (for a legend that covers no data).
pub fn equal_aspect(
    px: (u32, u32),
    (x0, x1, y0, y1): (f64, f64, f64, f64),
    margin: f64,
    band: f64,
) -> (std::ops::Range<f64>, std::ops::Range<f64>) {
    let (plot_w, plot_h) = (px.0 as f64 - 80.0, px.1 as f64 - 95.0);
    let mpp = ((x1 - x0 + 2.0 * margin) / plot_w).max((y1 - y0 + 2.0 * margin + band) / plot_h);
    let (cx, ylo) = (0.5 * (x0 + x1), y0 - margin);
    (
        cx - 0.5 * plot_w * mpp..cx + 0.5 * plot_w * mpp,
        ylo..ylo + plot_h * mpp,
    )
}

/// Draws the series labels in a white, black-bordered box at `position`.
pub fn draw_legend<'a, DB, CT>(
    chart: &mut plotters::chart::ChartContext<'a, DB, CT>,
    position: plotters::chart::SeriesLabelPosition,
    font_size: u32,
    background: f64,
) -> Result<(), String>
where
    DB: plotters::prelude::DrawingBackend + 'a,
    CT: plotters::coord::CoordTranslate,
{
    use plotters::style::{BLACK, Color, WHITE};
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(background))
        .border_style(BLACK)
        .label_font(("sans-serif", font_size))
        .position(position)
        .draw()
        .map_err(|e| e.to_string())
}
