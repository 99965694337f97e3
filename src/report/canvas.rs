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
        let (width, x) = (self.width as usize, x as usize);
        // Row by row as slices: the part of each row that lies on the canvas.
        let cols = (image.width() as usize).min(width.saturating_sub(x));
        if cols == 0 {
            return;
        }
        let rows = (image.height() as usize).min((self.height as usize).saturating_sub(y as usize));
        for (row, line) in image.as_raw().chunks_exact(image.width() as usize * 3).take(rows).enumerate() {
            let start = ((y as usize + row) * width + x) * 3;
            self.rgb[start..start + cols * 3].copy_from_slice(&line[..cols * 3]);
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_blit_copies_the_image_at_its_corner_clipped_to_the_canvas() {
        // A 3×2 image with every pixel distinct, put at (2, 1) on a 4×2 canvas: its
        // first two columns of its first row land on row 1; the rest is off the canvas.
        let image = image::RgbImage::from_fn(3, 2, |x, y| image::Rgb([x as u8 + 1, y as u8 + 1, 9]));
        let mut canvas = Canvas::new(4, 2, [0, 0, 0]);
        canvas.blit(&image, 2, 1);
        canvas.blit(&image, 4, 0); // wholly right of the canvas: nothing
        canvas.blit(&image, 0, 2); // wholly under it: nothing
        let out = canvas.into_image();
        let expected: Vec<u8> = [[0; 3], [0; 3], [0; 3], [0; 3], [0; 3], [0; 3], [1, 1, 9], [2, 1, 9]].concat();
        assert_eq!(out.as_raw(), &expected);
    }
}
