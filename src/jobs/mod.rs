//! Render jobs: many frames (an animation, a grid of overrides, both conventions)
//! rendered, encoded and written as one pipelined, resumable, shardable run.
//!
//! - [`spec`]: the job as a file or the command line describes it (strict parsing).
//! - [`plan`]: the job as a list of images, each named by an index.
//! - [`shard`]: the part of a job one process renders, from `--shard` or a
//!   scheduler's array index (Slurm, Kubernetes).
//! - [`pattern`]: output patterns and destinations.
//! - [`manifest`]: what a rerun trusts: each frame's own scene hash, and the job's
//!   manifest.
//! - [`pipeline`]: frames in flight on the device, PNG encoding on worker threads,
//!   memory bounded by the buffers the channels between them carry.
//! - [`progress`]: the bar, the log lines, or nothing.
//! - [`apng`]: the sequence as one animated PNG.
//!
//! ```no_run
//! use bumpmap::jobs::{self, JobSpec, Plan, Progress, RunOptions, Shard};
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let spec = JobSpec::load("job.toml".as_ref(), None)?;
//! let plan = Plan::new(&spec)?;
//! let options = RunOptions {
//!     renderer: Default::default(),
//!     encode_threads: 2,
//!     png: Default::default(),
//!     shard: Shard::WHOLE,
//!     resume: true,
//!     force: false,
//! };
//! let report = jobs::run(&plan, &options, &mut Progress::quiet(), &|| false)?;
//! println!("{}", report.summary());
//! # Ok(()) }
//! ```

pub mod apng;
pub mod manifest;
pub mod pattern;
pub mod pipeline;
pub mod plan;
pub mod progress;
pub mod shard;
pub mod spec;

pub use pattern::{Destination, Pattern};
pub use pipeline::{run, BufferStats, JobReport, RunOptions};
pub use plan::{Image, Plan};
pub use progress::Progress;
pub use shard::Shard;
pub use spec::{Animation, JobSpec};

use crate::output::OutputError;
use crate::render::RenderError;
use crate::scene::grid::GridError;
use crate::scene::SceneError;

/// Why a job could not run. Messages name the file and line, the image, or the
/// folder.
#[derive(Debug, thiserror::Error)]
pub enum JobError {
    /// The job file or its scene: unreadable, bad TOML, a key unknown, mistyped or
    /// out of range.
    #[error(transparent)]
    File(#[from] SceneError),
    /// A `vary` axis is malformed, repeated, or makes too large a grid.
    #[error(transparent)]
    Grid(#[from] GridError),
    /// A job that cannot run as asked: too many images, two images with one name, an
    /// unknown placeholder, a bad shard.
    #[error("{0}")]
    Invalid(String),
    /// The output folder belongs to another job (or its manifest is unreadable).
    #[error("{0}")]
    Manifest(String),
    /// A frame could not be rendered.
    #[error(transparent)]
    Render(#[from] RenderError),
    /// A frame or the manifest could not be written.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// A PNG encode thread died (a panic) with a frame it was writing: that frame is
    /// missing; every file written is complete.
    #[error("a PNG encode thread died: {0}")]
    Encoder(String),
}
