//! What `compare` and `sweep` write: heatmaps, the labelled sheet, `metrics.json`,
//! the HTML pages (and the pieces every page shares, [`html`]), the sweep's CSV and
//! plots, and the terminal tables.
//!
//! Text is drawn with `plotters` in DejaVu Sans, embedded in the binary
//! (`assets/fonts/`, Bitstream Vera licence), so nothing depends on the fonts of
//! the machine and nothing is downloaded.

pub mod banded;
pub mod canvas;
pub mod compare;
pub mod heatmap;
pub mod html;
pub mod sweep;
pub mod viewer;

/// `n` and the noun, in the plural unless `n` is 1: `1 scene`, `0 scenes`,
/// `14 goldens`. The nouns the program counts take an `s`.
pub fn count(n: usize, noun: &str) -> String {
    if n == 1 {
        format!("1 {noun}")
    } else {
        format!("{n} {noun}s")
    }
}

/// DejaVu Sans 2.37, unmodified (`assets/fonts/LICENSE-DejaVu.txt`).
pub static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// Why a report could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A report file could not be written.
    #[error(transparent)]
    Output(#[from] crate::output::OutputError),
    /// plotters could not draw text or a chart.
    #[error("drawing: {0}")]
    Draw(String),
    /// A JSON or CSV file could not be encoded.
    #[error("encoding {what}: {message}")]
    Encode {
        /// The file being encoded (`metrics.json`, `sweep.csv`).
        what: String,
        /// The encoder's error.
        message: String,
    },
}

impl ReportError {
    fn draw(e: impl std::fmt::Display) -> ReportError {
        ReportError::Draw(e.to_string())
    }
}

/// Registers the embedded font as plotters' `sans-serif`, once.
pub fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        if plotters::style::register_font("sans-serif", plotters::style::FontStyle::Normal, FONT).is_err() {
            log::warn!("the embedded font does not parse; labels will be missing");
        }
    });
}
