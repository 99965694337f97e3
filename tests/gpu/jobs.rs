//! The job pipeline on lavapipe and on SwiftShader, driven through the library: host memory stays
//! bounded by the buffer pool however many frames a job has.

use crate::common::{self, Driver};
use crate::on_each_driver;
use bumpmap::jobs::{self, Animation, Destination, JobSpec, Plan, Progress, RunOptions, Shard};
use bumpmap::png_io::PngOptions;
use bumpmap::render::RendererOptions;
use bumpmap::scene::grid::Grid;
use bumpmap::scene::Scene;

on_each_driver!(a_large_job_through_one_encoder_never_holds_more_than_two_frames_on_the_host);
fn a_large_job_through_one_encoder_never_holds_more_than_two_frames_on_the_host(driver: Driver) {
    let dir = tempfile::tempdir().unwrap();
    let scene = Scene::parse(bumpmap::scene::DEFAULT_SCENE_TOML, "default", &["width=128".into(), "height=128".into()])
        .unwrap();
    let spec = JobSpec {
        scene,
        stem: "big".into(),
        set: Vec::new(),
        grid: Grid::default(),
        conventions: None,
        animation: Some(Animation { frames: 300, fps: 24.0, start: 0 }),
        destination: Destination::Folder { folder: dir.path().to_path_buf(), pattern: None },
        shards: None,
        origin: "test".into(),
    };
    let plan = Plan::new(&spec).unwrap();
    let options = RunOptions {
        renderer: RendererOptions { frames_in_flight: 3, ..common::options(driver) },
        encode_threads: 1,
        // The slowest encoding, so that the encoder is the bottleneck and the
        // render thread has to wait for buffers.
        png: PngOptions { level: 9, fsync: false },
        shard: Shard::WHOLE,
        resume: true,
        force: false,
    };
    let report = jobs::run(&plan, &options, &mut Progress::quiet(), &|| false).unwrap();
    assert_eq!((report.written, report.present, report.stopped), (300, 0, false));
    let b = report.buffers;
    assert_eq!(b.capacity, 2, "two buffers per encode thread");
    assert!(b.allocated <= 2 && b.peak_in_use <= 2, "{b:?}");
    assert!(b.waits > 0, "the render thread outran the encoder and waited: the bound was exercised ({b:?})");
    let pngs = std::fs::read_dir(dir.path())
        .unwrap()
        .filter(|e| e.as_ref().unwrap().file_name().to_string_lossy().ends_with(".png"));
    assert_eq!(pngs.count(), 300);
}
