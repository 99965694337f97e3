//! The files of a banded `compare` ([`crate::compare::banded`]), the same files as
//! [`super::compare::write`]'s, written as the bands come: each full-size PNG (the
//! three images and the three heatmaps) streamed row by row ([`RowWriter`]), the
//! six pictures of the sheet and the page shrunk as they pass ([`Pictures`]), so that
//! nothing of the image's size is held. Up to 512 pixels a side the files have
//! [`super::compare::write`]'s pixels (the pictures are resized from the same
//! images); beyond, the sheet's images are box-filtered (the mean of the pixels
//! each shown pixel covers) and its heatmaps pick a pixel, where the whole images'
//! sheet uses `image`'s triangle filter. The page embeds the shown pictures, not
//! the full images, and says so; its inspector has no (s, t).

use super::canvas::Canvas;
use super::compare::{draw_sheet, page, summary_json, viewer_config, Summary};
use super::heatmap::{self, PAPER};
use super::viewer::{self, Embedded};
use super::ReportError;
use crate::compare::banded::{BandedComparison, ComparedBand};
use crate::compare::PairKind;
use crate::png_io::{ColorType, RowWriter};
use std::path::{Path, PathBuf};

/// The files' names: the images, in the order of a band's.
const IMAGE_FILES: [&str; 3] = ["surface-local.png", "eye.png", "reference.png"];

/// Writes a banded comparison's files into a folder (a staging folder: see
/// [`crate::output::StagedDir`]) band by band.
pub struct BandedWriter {
    dir: PathBuf,
    width: u32,
    images: Vec<RowWriter>,
    heatmaps: Vec<RowWriter>,
    layout: HeatmapLayout,
    pictures: Pictures,
    row: Vec<u8>,
}

/// Where a heatmap file's scale goes (as [`heatmap::heatmap`] places it).
enum HeatmapLayout {
    /// Right of the map: each row ends with the strip's row.
    Beside(image::RgbImage),
    /// Under the map: each row padded to `width`, then the scale's rows.
    Under { width: u32, scale: image::RgbImage },
}

impl BandedWriter {
    /// Creates the six full-size PNGs of a `width × height` comparison in `dir`.
    pub fn create(dir: &Path, width: u32, height: u32) -> Result<BandedWriter, ReportError> {
        let images = IMAGE_FILES
            .iter()
            .map(|f| RowWriter::create(&dir.join(f), [width, height], ColorType::Rgba, 1))
            .collect::<Result<Vec<_>, _>>()?;
        let layout = if height >= heatmap::SCALE_MIN_HEIGHT {
            let mut strip = Canvas::new(heatmap::SCALE_WIDTH + 8, height, PAPER);
            heatmap::draw_scale(&mut strip, 8, 4, height - 4)?;
            HeatmapLayout::Beside(strip.into_image())
        } else {
            let width = width.max(heatmap::SCALE_ACROSS_MIN_WIDTH + 8);
            let mut scale = Canvas::new(width, 12 + heatmap::SCALE_ACROSS_HEIGHT, PAPER);
            heatmap::draw_scale_across(&mut scale, 4, 12, width - 8)?;
            HeatmapLayout::Under { width, scale: scale.into_image() }
        };
        let size = match &layout {
            HeatmapLayout::Beside(strip) => [width + strip.width(), height],
            HeatmapLayout::Under { width: w, scale } => [*w, height + scale.height()],
        };
        let heatmaps = PairKind::ALL
            .iter()
            .map(|k| RowWriter::create(&dir.join(k.heatmap_file()), size, ColorType::Rgb, 1))
            .collect::<Result<Vec<_>, _>>()?;
        let pictures = Pictures::new(width, height);
        Ok(BandedWriter { dir: dir.to_path_buf(), width, images, heatmaps, layout, pictures, row: Vec::new() })
    }

    /// Writes the next band (bands come top first, every row once).
    pub fn band(&mut self, band: &ComparedBand<'_>) -> Result<(), ReportError> {
        let w = self.width as usize;
        for (i, rgba) in [band.surface_local, band.eye, band.reference].into_iter().enumerate() {
            self.images[i].write(rgba)?;
        }
        self.pictures.add(band);
        for (i, map) in band.maps.iter().enumerate() {
            for (y, pixels) in map.chunks_exact(w).enumerate() {
                let row = band.first_row as usize + y;
                self.row.clear();
                self.row.extend(pixels.iter().flat_map(|&p| heatmap::pixel_color(p)));
                match &self.layout {
                    HeatmapLayout::Beside(strip) => {
                        let s = 3 * strip.width() as usize;
                        self.row.extend_from_slice(&strip.as_raw()[row * s..(row + 1) * s]);
                    }
                    HeatmapLayout::Under { width, .. } => {
                        while self.row.len() < 3 * *width as usize {
                            self.row.extend_from_slice(&PAPER);
                        }
                    }
                }
                self.heatmaps[i].write(&self.row)?;
            }
        }
        Ok(())
    }

    /// Ends the six PNGs and writes the sheet, `metrics.json` and the page; returns
    /// every file's path.
    pub fn finish(self, c: &BandedComparison, name: &str) -> Result<Vec<PathBuf>, ReportError> {
        let mut written = Vec::new();
        for image in self.images {
            written.push(image.finish()?);
        }
        for mut file in self.heatmaps {
            if let HeatmapLayout::Under { scale, .. } = &self.layout {
                file.write(scale.as_raw())?;
            }
            written.push(file.finish()?);
        }
        let shown = self.pictures.finish();
        let summary = Summary::of_banded(c);
        let dir = &self.dir;
        let sheet = draw_sheet(&summary, name, &shown)?;
        let path = dir.join("compare.png");
        let options = crate::png_io::PngOptions { level: 6, ..Default::default() };
        crate::png_io::write_png(&path, &crate::png_io::Pixels::rgb(&sheet), &options, &Default::default())?;
        written.push(path);
        let json = serde_json::to_string_pretty(&summary_json(&summary, name))
            .map_err(|e| ReportError::Encode { what: "metrics.json".into(), message: e.to_string() })?;
        let path = dir.join("metrics.json");
        crate::output::write_file(&path, (json + "\n").as_bytes())?;
        written.push(path);
        let data = viewer_data(c, &shown, name);
        let note = note(c, shown[0].dimensions());
        let path = dir.join("index.html");
        crate::output::write_file(&path, page(&summary, name, &data, Some(&note)).as_bytes())?;
        written.push(path);
        Ok(written)
    }
}

/// The six pictures of a banded comparison's sheet and page (the three images, then
/// the three maps) at the size they are shown, made from the bands as they pass.
pub struct Pictures {
    width: u32,
    shown: Vec<Shrunk>,
    row: Vec<u8>,
}

impl Pictures {
    /// The pictures of a `width × height` comparison, none of its rows added yet.
    pub fn new(width: u32, height: u32) -> Pictures {
        Pictures { width, shown: (0..6).map(|i| Shrunk::new(width, height, i < 3)).collect(), row: Vec::new() }
    }

    /// Adds the next band (bands come top first, every row once).
    pub fn add(&mut self, band: &ComparedBand<'_>) {
        let w = self.width as usize;
        for (i, rgba) in [band.surface_local, band.eye, band.reference].into_iter().enumerate() {
            for (y, row) in rgba.chunks_exact(4 * w).enumerate() {
                self.row.clear();
                crate::png_io::push_rgb(row, &mut self.row);
                self.shown[i].add_row(band.first_row + y as u32, &self.row);
            }
        }
        for (i, map) in band.maps.iter().enumerate() {
            for (y, pixels) in map.chunks_exact(w).enumerate() {
                self.row.clear();
                self.row.extend(pixels.iter().flat_map(|&p| heatmap::pixel_color(p)));
                self.shown[3 + i].add_row(band.first_row + y as u32, &self.row);
            }
        }
    }

    /// The six pictures.
    pub fn finish(self) -> [image::RgbImage; 6] {
        let shown: Vec<image::RgbImage> = self.shown.into_iter().map(Shrunk::finish).collect();
        shown.try_into().expect("six")
    }
}

/// The viewer of a banded comparison: its six `shown` pictures ([`Pictures`]) and
/// its metrics, no (s, t).
pub fn viewer_data(c: &BandedComparison, shown: &[image::RgbImage; 6], name: &str) -> viewer::Data {
    let summary = Summary::of_banded(c);
    let (slots, pairs, modes) = viewer_config(&summary);
    let mut data = viewer::Data::new(slots, pairs, modes);
    let ids = ["surface-local", "eye", "reference"];
    data.images = ids
        .iter()
        .zip(&shown[..3])
        .map(|(id, img)| Embedded { id: id.to_string(), png: viewer::rgb_base64(img) })
        .collect();
    data.heatmaps = PairKind::ALL
        .iter()
        .zip(&shown[3..])
        .map(|(k, img)| Embedded { id: k.key().into(), png: viewer::rgb_base64(img) })
        .collect();
    data.metrics = Some(summary_json(&summary, name));
    data
}

/// What a banded comparison's page says of it, above the viewer: the pictures
/// `shown` at that size.
pub fn note(c: &BandedComparison, shown: (u32, u32)) -> String {
    let (tw, th) = shown;
    format!(
        "Compared in bands of {} rows (the full images would not fit the memory budget). The viewer shows the \
         images and heatmaps at {tw}×{th}{}; the files are the full {}×{} images. The inspector reads the \
         pictures shown and has no (s, t) here.",
        c.band_rows,
        if (tw, th) == (c.scene.width, c.scene.height) { "" } else { ", shrunk" },
        c.scene.width,
        c.scene.height
    )
}

/// One picture of the sheet and the page, made from the rows as they pass: whole
/// up to 512 pixels a side (then resized as the whole images' sheet resizes it),
/// shrunk on the fly beyond.
enum Shrunk {
    /// The whole RGB image, filled row by row.
    Whole { image: image::RgbImage, smooth: bool, shown: (u32, u32) },
    /// The box filter's sums (RGB and count) per shown pixel.
    Mean { sums: Vec<[u32; 4]>, source: (u32, u32), shown: (u32, u32) },
    /// A source pixel per shown pixel (the one at its centre).
    Pick { image: image::RgbImage, source: (u32, u32) },
}

impl Shrunk {
    fn new(width: u32, height: u32, smooth: bool) -> Shrunk {
        let shown = heatmap::display_size(width, height);
        if shown.0 >= width {
            Shrunk::Whole { image: image::RgbImage::new(width, height), smooth, shown }
        } else if smooth {
            Shrunk::Mean { sums: vec![[0; 4]; (shown.0 * shown.1) as usize], source: (width, height), shown }
        } else {
            Shrunk::Pick { image: image::RgbImage::new(shown.0, shown.1), source: (width, height) }
        }
    }

    /// Source row `y`, packed RGB.
    fn add_row(&mut self, y: u32, rgb: &[u8]) {
        match self {
            Shrunk::Whole { image, .. } => {
                let n = 3 * image.width() as usize;
                image.as_mut()[y as usize * n..(y as usize + 1) * n].copy_from_slice(&rgb[..n]);
            }
            Shrunk::Mean { sums, source, shown } => {
                let ty = (y as u64 * shown.1 as u64 / source.1 as u64) as usize;
                for (x, p) in rgb.chunks_exact(3).take(source.0 as usize).enumerate() {
                    let tx = (x as u64 * shown.0 as u64 / source.0 as u64) as usize;
                    let s = &mut sums[ty * shown.0 as usize + tx];
                    for c in 0..3 {
                        s[c] += p[c] as u32;
                    }
                    s[3] += 1;
                }
            }
            Shrunk::Pick { image, source } => {
                let (tw, th) = image.dimensions();
                let centre = |t: u32, n: u32, of: u32| ((2 * t as u64 + 1) * of as u64 / (2 * n as u64)) as u32;
                for ty in (0..th).filter(|&ty| centre(ty, th, source.1) == y) {
                    for tx in 0..tw {
                        let x = centre(tx, tw, source.0) as usize;
                        image.put_pixel(tx, ty, image::Rgb([rgb[3 * x], rgb[3 * x + 1], rgb[3 * x + 2]]));
                    }
                }
            }
        }
    }

    fn finish(self) -> image::RgbImage {
        match self {
            Shrunk::Whole { image, shown, .. } if image.dimensions() == shown => image,
            Shrunk::Whole { image, smooth, shown } => heatmap::fit(&image, shown, smooth).into_owned(),
            Shrunk::Mean { sums, shown, .. } => image::RgbImage::from_fn(shown.0, shown.1, |x, y| {
                let s = sums[(y * shown.0 + x) as usize];
                let n = s[3].max(1);
                image::Rgb([0, 1, 2].map(|c| ((s[c] + n / 2) / n) as u8))
            }),
            Shrunk::Pick { image, .. } => image,
        }
    }
}
