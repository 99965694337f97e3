//! An RGB pixel buffer to compose sheets on: images blitted in, rectangles filled,
//! text drawn by `plotters` (its bitmap backend over the same buffer) in the
//! embedded DejaVu Sans.

use super::ReportError;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// Horizontal alignment of a text at its anchor point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Align {
    /// The anchor is the text's left end.
    Left,
    /// The anchor is the text's middle.
    Center,
    /// The anchor is the text's right end.
    Right,
}

/// An RGB image being drawn on.
pub struct Canvas {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    rgb: Vec<u8>,
}

/// An RGB colour.
pub type Rgb = [u8; 3];

impl Canvas {
    /// A canvas filled with `background`.
    pub fn new(width: u32, height: u32, background: Rgb) -> Canvas {
        super::register_font();
        // slice::repeat copies by doubling: a 1800×1340 sheet's 7 MB in about a
        // millisecond, where a cycled iterator took tens.
        let rgb = background.repeat(width as usize * height as usize);
        Canvas { width, height, rgb }
    }

    /// Copies `image` with its top-left corner at `(x, y)`, clipped to the canvas.
    pub fn blit(&mut self, image: &image::RgbImage, x: u32, y: u32) {
        for (row, line) in image.rows().enumerate() {
            let cy = y as usize + row;
            if cy >= self.height as usize {
                break;
            }
            for (col, p) in line.enumerate() {
                let cx = x as usize + col;
                if cx >= self.width as usize {
                    break;
                }
                let i = (cy * self.width as usize + cx) * 3;
                self.rgb[i..i + 3].copy_from_slice(&p.0);
            }
        }
    }

    /// Fills the rectangle `[x, x + w) × [y, y + h)`, clipped to the canvas.
    pub fn fill(&mut self, x: u32, y: u32, w: u32, h: u32, color: Rgb) {
        for cy in y..(y + h).min(self.height) {
            for cx in x..(x + w).min(self.width) {
                let i = (cy as usize * self.width as usize + cx as usize) * 3;
                self.rgb[i..i + 3].copy_from_slice(&color);
            }
        }
    }

    /// A one-pixel outline of the rectangle `[x, x + w) × [y, y + h)`.
    pub fn outline(&mut self, x: u32, y: u32, w: u32, h: u32, color: Rgb) {
        if w == 0 || h == 0 {
            return;
        }
        self.fill(x, y, w, 1, color);
        self.fill(x, y + h - 1, w, 1, color);
        self.fill(x, y, 1, h, color);
        self.fill(x + w - 1, y, 1, h, color);
    }

    /// Draws `text` of `size` pixels with its top edge at `y`, aligned at `x`.
    pub fn text(&mut self, text: &str, x: i32, y: i32, size: f64, color: Rgb, align: Align) -> Result<(), ReportError> {
        let h = match align {
            Align::Left => HPos::Left,
            Align::Center => HPos::Center,
            Align::Right => HPos::Right,
        };
        let color = RGBColor(color[0], color[1], color[2]);
        let style = TextStyle::from(("sans-serif", size).into_font()).color(&color).pos(Pos::new(h, VPos::Top));
        let backend = BitMapBackend::with_buffer(&mut self.rgb, (self.width, self.height));
        let area = backend.into_drawing_area();
        area.draw(&Text::new(text.to_string(), (x, y), style)).map_err(ReportError::draw)?;
        area.present().map_err(ReportError::draw)
    }

    /// The width in pixels `text` takes at `size`.
    pub fn text_width(&self, text: &str, size: f64) -> u32 {
        super::register_font();
        let font = ("sans-serif", size).into_font();
        font.box_size(text).map(|(w, _)| w).unwrap_or((text.chars().count() as f64 * size * 0.6) as u32)
    }

    /// The finished image.
    pub fn into_image(self) -> image::RgbImage {
        image::RgbImage::from_raw(self.width, self.height, self.rgb).expect("width × height × 3 bytes")
    }
}
