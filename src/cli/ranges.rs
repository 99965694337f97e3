//! Every numeric flag's range, checked by clap while it parses: a value out of range
//! is a usage error like any other (exit 2, before anything runs or is written), and
//! clap's message names the flag and the value; these parsers add the range, in the
//! words the scene errors use (`1..=8` for whole numbers, `(0, 10000]` for others).
//!
//! A flag that appears in several subcommands takes its parser from here, so it has
//! one range everywhere (`--in-flight`, `--encode-threads`).

use bumpmap::scene::schema::NumRange;
use std::fmt::Display;
use std::str::FromStr;

/// The most PNG encoding threads `--encode-threads` takes: far more than the cores
/// of any machine it runs on (each thread holds two frame buffers).
pub const MAX_ENCODE_THREADS: u16 = 256;

/// A whole number in `min..=max`. Anything else is refused with the range: a
/// number outside it (`0 is not in 1..=8`) or text that is no whole number of the
/// flag's type (`expected a whole number in 1..=8`).
pub fn whole<T>(min: T, max: T) -> impl Fn(&str) -> Result<T, String> + Clone + Send + Sync + 'static
where
    T: FromStr + PartialOrd + Display + Copy + Send + Sync + 'static,
{
    move |text| match text.trim().parse::<T>() {
        Ok(v) if min <= v && v <= max => Ok(v),
        Ok(v) => Err(format!("{v} is not in {min}..={max}")),
        Err(_) => Err(format!("expected a whole number in {min}..={max}")),
    }
}

/// A finite number in `range`: `0 is not in (0, 10000]`, or, for text that is no
/// number, `expected a number in (0, 10000]`.
pub fn number(range: NumRange) -> impl Fn(&str) -> Result<f64, String> + Clone + Send + Sync + 'static {
    move |text| match text.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && range.contains(v) => Ok(v),
        Ok(_) => Err(format!("{} is not {}", text.trim(), range.rule())),
        Err(_) => Err(format!("expected a number {}", range.rule())),
    }
}

/// `--in-flight`: frames in flight on the device, `1..=MAX_FRAMES_IN_FLIGHT`.
pub fn in_flight() -> impl Fn(&str) -> Result<usize, String> + Clone + Send + Sync + 'static {
    whole(1, bumpmap::gpu::MAX_FRAMES_IN_FLIGHT)
}

/// `--encode-threads`: PNG encoding threads, `1..=MAX_ENCODE_THREADS`.
pub fn encode_threads() -> impl Fn(&str) -> Result<u16, String> + Clone + Send + Sync + 'static {
    whole(1, MAX_ENCODE_THREADS)
}

/// The threads `--encode-threads` asks for, or one per core.
pub fn encode_threads_or_cores(flag: Option<u16>) -> usize {
    flag.map_or_else(|| std::thread::available_parallelism().map_or(2, |n| n.get()), usize::from)
}

/// `--png-level`: `0..=MAX_PNG_LEVEL`.
pub fn png_level() -> impl Fn(&str) -> Result<u8, String> + Clone + Send + Sync + 'static {
    whole(0, bumpmap::png_io::MAX_PNG_LEVEL)
}
