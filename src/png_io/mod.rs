//! PNG files, read one way and written one way by every part of the program:
//! `render` and job frames, goldens and regress artifacts, `diff` inputs and diff
//! images, and the images of the reports.
//!
//! - [`read_png`] decodes a whole file (every CRC and the Adler-32 checked, to its
//!   end chunk) into the RGBA8 pixels pixelmatch's pngjs would see, for every colour
//!   type and bit depth, with the format the file stores and its [`Record`]. So
//!   `diff`, `regress` and a resumed job agree on what a file holds.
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
pub use read::{decode_png, read_png, read_rgba, Png, ReadError};
pub use record::Record;
pub use write::{encode_png, encoder, push_rgb, write_png, write_rgba, Pixels, PngOptions, MAX_PNG_LEVEL};
