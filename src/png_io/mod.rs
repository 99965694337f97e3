//! PNG files, read one way and written one way by every part of the program:
//! `render` and job frames, goldens and regress artifacts, `diff` inputs and diff
//! images, and the images of the reports.
//!
//! - [`read_png`] decodes a whole file (every CRC and the Adler-32 checked, to its
//!   end chunk) into the RGBA8 pixels pixelmatch's pngjs would see, for every colour
//!   type and bit depth, with the format the file stores and its [`Record`]. So
//!   `diff`, `regress` and a resumed job agree on what a file holds.
//! - [`decode_samples`] decodes the same way into the samples as stored (16-bit
//!   kept), refusing a file by its header before allocating its pixels: what the
//!   textures of `crate::asset::texture` are made from.
//! - [`write_png`] encodes 8-bit RGB or RGBA with a [`Record`] at a compression level
//!   ([`PngOptions`]) into a temporary file renamed over the destination.
//! - [`record`] is what a PNG records about how it was made (scene identity, device,
//!   driver, resolved scene), one keyword family for frames and goldens.
//!
//! (Not named `png`: that is the crate it is built on.)

mod read;
pub mod record;
mod write;

pub use png::ColorType;
pub use read::{
    decode_png, decode_samples, dimensions, read_png, read_rgba, Header, Png, ReadError, SampleLimits, Samples,
    SamplesError,
};
pub use record::Record;
pub use write::{
    encode_png, encode_png_parallel, encoder, push_rgb, write_png, write_png_rows, write_rgba, Pixels, PngOptions,
    RowWriter, MAX_PNG_LEVEL,
};

use std::path::Path;

/// Whether `path` names a PNG file (its extension is `png`, in any case).
pub fn is_png_name(path: &Path) -> bool {
    path.extension().is_some_and(|e| e.eq_ignore_ascii_case("png"))
}

/// Checks that the output `path`, given as `what` (`-o`, `--apng`), ends in `.png`:
/// every image the program writes is a PNG, and a name that says otherwise (`.jpg`,
/// `.gif`) would mislead whoever opens it. The message proposes the `.png` name.
pub fn check_png_name(path: &Path, what: &str, holds: &str) -> Result<(), String> {
    if is_png_name(path) {
        return Ok(());
    }
    let named = if path.as_os_str().is_empty() { "an empty name".to_string() } else { path.display().to_string() };
    let proposal = match path.file_name() {
        Some(_) => path.with_extension("png"),
        None => Path::new("out.png").to_path_buf(),
    };
    Err(format!(
        "{what} {named}: {holds} is written as PNG; give a file name ending in .png, e.g. {what} {}",
        proposal.display()
    ))
}
