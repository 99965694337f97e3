//! Frames in flight on lavapipe and on SwiftShader, with the validation layer and
//! synchronization validation required: any message fails the frame, and the monitor, which
//! outlives the renderer, also sees messages and leaks at teardown.

use crate::common::{self, renderer_with, Driver};
use crate::on_each_driver;
use bumpmap::gpu::fault::{self, Fault};
use bumpmap::gpu::GpuError;
use bumpmap::render::{ReadbackPath, RenderError, Renderer, RendererOptions, Variant};
use bumpmap::scene::{MeshSpec, Scene};
use std::time::Duration;

fn options(driver: Driver, frames_in_flight: usize) -> RendererOptions {
    RendererOptions { frames_in_flight, ..common::options(driver) }
}

fn scene(overrides: &[&str]) -> Scene {
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    Scene::parse(bumpmap::scene::DEFAULT_SCENE_TOML, "default", &overrides).unwrap_or_else(|e| panic!("{e}"))
}

/// A stream that changes image size, mesh (plane, sphere, torus) and variant from
/// frame to frame, so slots are resized and meshes retired while frames are in flight.
fn varied_frames() -> Vec<(Scene, Variant)> {
    let mut frames = Vec::new();
    let sizes = [(64, 48), (64, 48), (33, 17), (96, 96), (64, 48), (7, 5), (96, 96)];
    let meshes = ["mesh.shape=plane", "mesh.shape=sphere", "mesh.shape=torus", "mesh.shape=plane"];
    let variants = [Variant::SURFACE_LOCAL, Variant::EYE, Variant::FlatFloor];
    for i in 0..14 {
        let (w, h) = sizes[i % sizes.len()];
        let (width, height) = (format!("width={w}"), format!("height={h}"));
        let time = format!("bump.time={}", i as f64 * 0.05);
        let mut s = scene(&[&width, &height, meshes[(i / 2) % meshes.len()], &time]);
        if matches!(s.mesh, MeshSpec::Sphere { .. } | MeshSpec::Torus { .. }) {
            s.model.translate.z = -4.0;
        }
        frames.push((s, variants[i % variants.len()]));
    }
    frames
}

/// Every frame of `frames`, rendered with `options` through the stream.
fn stream_all(options: &RendererOptions, frames: &[(Scene, Variant)]) -> Vec<image::RgbaImage> {
    let mut r = renderer_with(options);
    let monitor = r.validation_monitor();
    let mut images = Vec::new();
    r.stream(frames.iter().enumerate().map(|(i, (s, v))| (s, *v, i)), |i, pixels| {
        assert_eq!(i, images.len(), "frames come back in submission order");
        images.push(pixels.to_image());
        Ok::<_, RenderError>(())
    })
    .unwrap();
    assert_eq!(r.retired_pending(), 0, "meshes replaced mid-stream were destroyed once their frames finished");
    drop(r);
    assert_eq!(monitor.failures(), 0, "validation or leak reports: {:?}", monitor.messages());
    images
}

on_each_driver!(frames_are_byte_identical_whatever_the_number_in_flight_and_the_readback_path);
fn frames_are_byte_identical_whatever_the_number_in_flight_and_the_readback_path(driver: Driver) {
    let frames = varied_frames();
    let reference = stream_all(&options(driver, 1), &frames);
    assert!(reference.iter().any(|i| i.dimensions() == (96, 96)) && reference.iter().any(|i| i.dimensions() == (7, 5)));
    for n in [2, 3, 8] {
        let images = stream_all(&options(driver, n), &frames);
        for (i, (a, b)) in reference.iter().zip(&images).enumerate() {
            assert!(a == b, "frame {i} differs with {n} in flight");
        }
    }
    // The copy path that discrete GPUs take, forced (on lavapipe, which otherwise
    // reads in place; SwiftShader cannot render into a linear image and copies).
    let copy = RendererOptions { readback: ReadbackPath::Copy, ..options(driver, 3) };
    assert!(!renderer_with(&copy).reads_in_place());
    for (i, (a, b)) in reference.iter().zip(&stream_all(&copy, &frames)).enumerate() {
        assert!(a == b, "frame {i} differs through the copy path");
    }
}

on_each_driver!(three_in_flight_changing_mesh_and_size_mid_stream_is_validation_clean);
fn three_in_flight_changing_mesh_and_size_mid_stream_is_validation_clean(driver: Driver) {
    // stream_all asserts a clean monitor after teardown; this run submits through
    // the ticket API to keep three frames in flight across every change.
    let frames = varied_frames();
    let mut r = renderer_with(&options(driver, 3));
    assert!(r.validation_active());
    let monitor = r.validation_monitor();
    let mut tickets = std::collections::VecDeque::new();
    for (s, v) in &frames {
        if tickets.len() == 3 {
            let (w, h) = {
                let p = r.wait(tickets.pop_front().unwrap()).unwrap();
                (p.width, p.height)
            };
            assert!(w > 0 && h > 0);
        }
        tickets.push_back(r.submit(s, *v).unwrap());
    }
    while let Some(t) = tickets.pop_front() {
        r.wait(t).unwrap();
    }
    drop(r);
    assert_eq!(monitor.failures(), 0, "{:?}", monitor.messages());
}

on_each_driver!(a_replaced_mesh_is_destroyed_only_after_the_frames_that_draw_it);
fn a_replaced_mesh_is_destroyed_only_after_the_frames_that_draw_it(driver: Driver) {
    let mut r = renderer_with(&options(driver, 2));
    // Frame a is large, so it is almost always still drawing when b replaces its mesh.
    let plane = scene(&["width=2048", "height=2048", "mesh.subdivisions=512"]);
    let torus = scene(&["width=32", "height=32", "mesh.shape=torus"]);
    let a = r.submit(&plane, Variant::EYE).unwrap();
    let b = r.submit(&torus, Variant::EYE).unwrap();
    let meshes = |r: &Renderer| r.live_allocations().iter().filter(|n| n.starts_with("mesh vertices")).count();
    // While frame a is not finished, the plane's buffers wait, with a name in the
    // allocator; once it is, the next ring operation may destroy them.
    let (pending, live) = (r.retired_pending(), meshes(&r));
    if !r.is_done(&a).unwrap() {
        assert_eq!((pending, live), (1, 2), "destroyed while frame a still draws");
    } else {
        assert!(pending <= 1 && live == pending + 1, "pending {pending}, live meshes {live}");
    }
    r.wait(a).unwrap();
    // Waiting for the last frame that drew it destroyed it.
    assert_eq!((r.retired_pending(), meshes(&r)), (0, 1));
    r.wait(b).unwrap();
}

on_each_driver!(more_tickets_than_slots_is_a_usage_error_and_the_renderer_stays_usable);
fn more_tickets_than_slots_is_a_usage_error_and_the_renderer_stays_usable(driver: Driver) {
    let mut r = renderer_with(&options(driver, 2));
    let s = scene(&["width=16", "height=16"]);
    let a = r.submit(&s, Variant::EYE).unwrap();
    let b = r.submit(&s, Variant::EYE).unwrap();
    let e = r.submit(&s, Variant::EYE).unwrap_err();
    assert!(e.to_string().contains("all 2 frame slots hold frames not waited for"), "{e}");
    r.wait(a).unwrap();
    r.wait(b).unwrap();
    assert_eq!(r.render(&s).unwrap().dimensions(), (16, 16));
}

on_each_driver!(an_error_in_a_stream_leaves_no_frame_in_flight);
fn an_error_in_a_stream_leaves_no_frame_in_flight(driver: Driver) {
    let mut r = renderer_with(&options(driver, 3));
    let s = scene(&["width=16", "height=16"]);
    let frames = (0..6).map(|i| (&s, Variant::EYE, i));
    let result = r.stream(frames, |i, _| if i == 1 { Err(StreamTestError("stop".into())) } else { Ok(()) });
    assert_eq!(result, Err(StreamTestError("stop".into())));
    // All three slots are free again.
    let tickets: Vec<_> = (0..3).map(|_| r.submit(&s, Variant::EYE).unwrap()).collect();
    for t in tickets {
        r.wait(t).unwrap();
    }
}

impl From<RenderError> for StreamTestError {
    fn from(e: RenderError) -> Self {
        StreamTestError(e.to_string())
    }
}

#[derive(Debug, PartialEq)]
struct StreamTestError(String);

on_each_driver!(a_lost_device_is_an_error_naming_the_frame_and_nothing_hangs);
fn a_lost_device_is_an_error_naming_the_frame_and_nothing_hangs(driver: Driver) {
    fault::inject(Fault::DeviceLost { frame: 2 });
    let mut r = renderer_with(&options(driver, 2));
    let s = scene(&["width=16", "height=16"]);
    let frames = (0..5).map(|i| (&s, Variant::SURFACE_LOCAL, i));
    let mut seen = Vec::new();
    let e = r
        .stream(frames, |i, _| {
            seen.push(i);
            Ok::<_, StreamTestError>(())
        })
        .unwrap_err();
    assert_eq!(seen, [0, 1], "frames before the lost one came through");
    assert!(e.0.contains("device was lost in vkWaitForFences while frame 2 (surface-local)"), "{e:?}");
    fault::inject(Fault::DeviceLost { frame: 0 });
    let direct = renderer_with(&options(driver, 1)).render(&s);
    let e = direct.unwrap_err();
    assert!(e.is_device_lost(), "{e:?}");
    assert!(matches!(e, RenderError::Gpu(GpuError::DeviceLost { .. })));
    // The fault was the next context's only: this one renders.
    assert_eq!(renderer_with(&options(driver, 1)).render(&s).unwrap().dimensions(), (16, 16));
    // Dropping the renderers above waited for the device and destroyed everything.
}

on_each_driver!(a_wait_past_its_bound_is_an_error_naming_the_frame);
fn a_wait_past_its_bound_is_an_error_naming_the_frame(driver: Driver) {
    // Frame 0 never signals its fence (an injected hang), so the real fence wait
    // runs into its 20 ms bound, however fast or loaded the device is.
    let bound = Duration::from_millis(20);
    fault::inject(Fault::Hang { frame: 0 });
    let mut r = renderer_with(&RendererOptions { wait_timeout: bound, ..options(driver, 1) });
    let monitor = r.validation_monitor();
    let s = scene(&["width=16", "height=16", "mesh.shape=torus"]);
    let start = std::time::Instant::now();
    let e = r.render(&s).unwrap_err();
    assert!(start.elapsed() >= bound, "the wait returned after {:?}, before its bound", start.elapsed());
    assert!(matches!(e, RenderError::Gpu(GpuError::Timeout { .. })), "{e:?}");
    assert_eq!(e.to_string(), "frame 0 (surface-local) did not finish within 20ms");
    drop(r);
    assert_eq!(monitor.failures(), 0, "a timed-out frame is torn down cleanly: {:?}", monitor.messages());
}

on_each_driver!(teardown_leaves_the_allocator_empty);
fn teardown_leaves_the_allocator_empty(driver: Driver) {
    let mut r = renderer_with(&options(driver, 2));
    r.render(&scene(&["width=24", "height=24", "mesh.shape=sphere"])).unwrap();
    let live = r.live_allocations();
    // Two slots' uniforms and targets (colour + depth for the sphere's slot), and the mesh.
    assert!(live.iter().any(|n| n.starts_with("uniforms (slot 1)")), "{live:?}");
    assert!(live.iter().any(|n| n.starts_with("depth target")), "{live:?}");
    assert!(live.iter().any(|n| n.starts_with("mesh indices")), "{live:?}");
    let monitor = r.validation_monitor();
    drop(r);
    // The context records whatever the allocator still holds at teardown as a failure.
    assert_eq!(monitor.failures(), 0, "{:?}", monitor.messages());
}
