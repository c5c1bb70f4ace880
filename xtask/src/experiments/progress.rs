//! Progress bars for the experiments' long loops (indicatif on stderr; hidden when stderr is
//! not a terminal, so CI logs and redirected runs stay clean).

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// A bar of `len` `unit`s labelled `what`, with counts, rate and ETA.
pub fn bar(len: u64, what: &str, unit: &str) -> ProgressBar {
    let b = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr());
    let template =
        format!("{{prefix}} {{bar:40}} {{pos}}/{{len}} {unit}, {{elapsed}} elapsed, ETA {{eta}}");
    if let Ok(style) = ProgressStyle::with_template(&template) {
        b.set_style(style);
    }
    b.set_prefix(what.to_string());
    b
}
