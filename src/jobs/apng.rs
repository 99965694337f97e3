//! An animated PNG of a job's sequence (`--apng OUT.png`), assembled from the frames
//! on disk once they are all done, so it works the same after a resumed or a sharded
//! run (rerun the job without a shard: it renders nothing that is done).

use super::plan::Plan;
use super::shard::Shard;
use super::JobError;
use crate::output::{self, OutputError};
use crate::png_io::{self, ColorType, PngOptions};
use std::path::Path;

/// Whether `plan` can become one animated PNG when run as `shard`.
pub fn check(plan: &Plan, shard: Shard, out: &Path) -> Result<(), JobError> {
    png_io::check_png_name(out, "--apng", "the animation").map_err(JobError::Invalid)?;
    let why = if plan.is_single_file() {
        Some("the job writes one image file, not a sequence".to_string())
    } else if plan.points() > 1 || plan.conventions_per_point() > 1 {
        Some(format!(
            "an animated PNG holds one sequence, and this job has {} ({} grid points x {} conventions)",
            plan.points() * plan.conventions_per_point(),
            plan.points(),
            plan.conventions_per_point()
        ))
    } else if shard.count > 1 {
        Some(format!(
            "it needs the whole job, and this run is shard {shard}: once the shards are done, run the job once \
             more without a shard (it renders nothing that is done) with --apng"
        ))
    } else {
        None
    };
    match why {
        Some(why) => Err(JobError::Invalid(format!("--apng {}: {why}", out.display()))),
        None => Ok(()),
    }
}

/// Writes the job's frames, in order, as an animated PNG at `out` (atomically), each
/// shown for 1/fps s, looping.
pub fn write(plan: &Plan, out: &Path, png: &PngOptions) -> Result<(), JobError> {
    let first = plan.scene(&plan.image(0));
    let (width, height) = (first.width, first.height);
    let (num, den) = delay(plan.animation().map_or(1.0, |a| a.fps));
    let mut frame_error = None;
    let written = output::write_atomically(out, png.fsync, |w| {
        let mut encoder = png_io::encoder(w, width, height, ColorType::Rgb, png.level);
        let frames = u32::try_from(plan.len()).map_err(|_| "too many frames".to_string())?;
        encoder.set_animated(frames, 0).map_err(|e| e.to_string())?;
        encoder.set_frame_delay(num, den).map_err(|e| e.to_string())?;
        let mut writer = encoder.write_header().map_err(|e| e.to_string())?;
        let mut rgb = Vec::new();
        for i in 0..plan.len() {
            let path = plan.path(&plan.image(i));
            let frame = png_io::read_png(&path).map_err(|e| {
                let message = format!("cannot read the frame: {}", e.message);
                frame_error = Some(OutputError { path: path.clone(), message: message.clone() });
                message
            })?;
            if (frame.image.dimensions(), frame.color, frame.bit_depth) != ((width, height), ColorType::Rgb, 8) {
                return Err(format!("{}: not an 8-bit RGB {width}x{height} frame", path.display()));
            }
            rgb.clear();
            png_io::push_rgb(frame.image.as_raw(), &mut rgb);
            writer.write_image_data(&rgb).map_err(|e| e.to_string())?;
        }
        writer.finish().map_err(|e| e.to_string())
    });
    match (written, frame_error) {
        (Err(_), Some(e)) | (Err(e), None) => Err(e.into()),
        (Ok(()), _) => Ok(()),
    }
}

/// A frame delay of 1/fps s as the 16-bit fraction APNG stores.
fn delay(fps: f64) -> (u16, u16) {
    for scale in [1000u32, 100, 10, 1] {
        let den = (fps * scale as f64).round();
        if (1.0..=u16::MAX as f64).contains(&den) {
            let (mut num, mut den) = (scale, den as u32);
            let g = gcd(num, den);
            (num, den) = (num / g, den / g);
            return (num as u16, den as u16);
        }
    }
    (u16::MAX, 1)
}

fn gcd(a: u32, b: u32) -> u32 {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_frame_delay_is_one_over_fps() {
        assert_eq!(super::delay(24.0), (1, 24));
        assert_eq!(super::delay(29.97), (100, 2997));
        assert_eq!(super::delay(0.5), (2, 1));
        assert_eq!(super::delay(1e4), (1, 10000));
    }
}
