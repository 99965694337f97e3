//! Render jobs without a device: job files read strictly (key and line), plans,
//! names that must not collide.

use bumpmap::jobs::pattern::Destination;
use bumpmap::jobs::plan::Plan;
use bumpmap::jobs::spec::{JobSpec, MAX_JOB_IMAGES};
use std::path::Path;

/// A job file `job.toml` (and a scene `s.toml` beside it) in a fresh folder.
fn job(text: &str) -> (tempfile::TempDir, std::path::PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("s.toml"), bumpmap::scene::DEFAULT_SCENE_TOML).unwrap();
    let path = dir.path().join("job.toml");
    std::fs::write(&path, text).unwrap();
    (dir, path)
}

/// The job's spec, once its plan was made too (which checks the grid's values).
fn parse(text: &str) -> Result<JobSpec, String> {
    let (dir, path) = job(text);
    let shorten = |e: bumpmap::jobs::JobError| e.to_string().replace(&format!("{}/", dir.path().display()), "");
    let spec = JobSpec::load(&path, None).map_err(shorten)?;
    Plan::new(&spec).map_err(shorten)?;
    Ok(spec)
}

fn plan(text: &str) -> Result<Plan, String> {
    let (_dir, path) = job(text);
    let spec = JobSpec::load(&path, None).map_err(|e| e.to_string())?;
    Plan::new(&spec).map_err(|e| e.to_string())
}

#[test]
fn a_job_file_names_scene_grid_conventions_animation_and_output() {
    let (dir, path) = job(concat!(
        "scene = \"s.toml\"\n",
        "set = [\"width=32\", \"height=16\"]\n",
        "vary = [\"mesh.subdivisions=2,8\", \"bump.amplitude=0.01,0.02,0.03\"]\n",
        "conventions = [\"eye\", \"surface-local\"]\n",
        "frames = 5\nfps = 10\nstart = 100\n",
        "output = \"out/{scene}/{mesh.subdivisions}-{bump.amplitude}-{convention}-{frame:05}.png\"\n",
        "shards = 4\n",
    ));
    let spec = JobSpec::load(&path, None).unwrap();
    assert_eq!((spec.scene.width, spec.scene.height, spec.stem.as_str(), spec.shards), (32, 16, "s", Some(4)));
    let plan = Plan::new(&spec).unwrap();
    assert_eq!(plan.len(), 2 * 3 * 2 * 5);
    assert_eq!(plan.folder(), dir.path().join("out/"));
    let image = plan.image(7); // point 0, convention 1 (surface-local), frame 100 + 2
    assert_eq!((image.point, image.convention.name(), image.frame), (0, "surface-local", 102));
    assert_eq!(plan.file_name(&image), "s/2-0.01-surface-local-00102.png");
    let last = plan.image(plan.len() - 1);
    assert_eq!(plan.file_name(&last), "s/8-0.03-surface-local-00104.png");
    let scene = plan.scene(&last);
    assert_eq!(scene.convention, bumpmap::scene::Convention::SurfaceLocal);
    assert_eq!(scene.mesh, bumpmap::scene::MeshSpec::Plane { min: [-1.0; 2], max: [1.0; 2], subdivisions: 8 });
    // Frame n is at the scene's time plus n / fps.
    assert_eq!(scene.bump.time(), Some(10.4));
    plan.check_names().unwrap();
}

#[test]
fn an_inline_scene_is_a_table_and_its_errors_name_the_job_file_line() {
    let inline = "frames = 2\noutput = \"o/\"\n[scene]\nwidth = 8\n[scene.mesh]\nshape = \"plane\"\n\
                  [scene.bump]\npattern = \"ripple-radial\"\nperiod = 0\n[scene.shading]\nmodel = \"ads\"\n";
    assert_eq!(parse(inline).unwrap_err(), "job.toml:9: bump.period = 0 is out of range: must be in [1e-4, 10000]");
    let spec = parse(&inline.replace("period = 0", "period = 0.5")).unwrap();
    assert_eq!((spec.stem.as_str(), spec.scene.width), ("job", 8));
}

#[test]
fn job_file_errors_name_the_key_and_its_line() {
    let head = "scene = \"s.toml\"\noutput = \"o/\"\n";
    let cases = [
        ("frame = 3\n", "job.toml:3: unknown key frame (did you mean frames?); a job file takes scene, set, vary, conventions, frames, fps, start, output, shards"),
        ("frames = 0\n", "job.toml:3: frames = 0 is out of range: must be in 1..=1000000"),
        ("frames = \"ten\"\n", "job.toml:3: frames = \"ten\": expected an integer in 1..=1000000"),
        ("frames = 2\nfps = -1\n", "job.toml:4: fps = -1 is out of range: must be in (0, 10000]"),
        ("fps = 30\n", "job.toml:3: fps applies to an animation: set frames too"),
        ("set = \"width=8\"\n", "job.toml:3: set = \"width=8\": expected an array of strings, e.g. set = [\"width=256\", \"bump.amplitude=0.03\"]"),
        ("set = [\"width=8\",\n  \"heigth=8\"]\n", "job.toml:4: set \"heigth=8\": unknown key heigth (did you mean height?)"),
        ("vary = [\n\"mesh.subdivisions=2,0\"]\n", "job.toml:4: --set mesh.subdivisions=0: mesh.subdivisions = 0 is out of range: must be in 1..=2048"),
        ("vary = [\"mesh.subdivisions\"]\n", "job.toml:3: expected KEY=V1,V2,…, e.g. mesh.subdivisions=2,4,8"),
        ("conventions = [\"eye\", \"eye\"]\n", "job.toml:3: conventions = [\"eye\", \"eye\"]: expected an array of conventions, each one of [\"surface-local\", \"eye\"], none twice"),
        ("conventions = [\"eye\"]\nvary = [\"convention=eye,surface-local\"]\n", "job.toml:3: conventions and a varied convention both choose the convention; give one of them"),
        ("shards = 0\n", "job.toml:3: shards = 0 is out of range: must be in 1..=1000000"),
    ];
    for (extra, want) in cases {
        let got = parse(&format!("{head}{extra}")).unwrap_err();
        assert!(got.starts_with(want), "{extra:?}:\n got: {got}\nwant: {want}");
    }
    assert_eq!(
        parse("scene = 3\noutput = \"o/\"\n").unwrap_err(),
        "job.toml:1: scene = 3: expected a scene file path (relative to the job file) or a [scene] table"
    );
    assert_eq!(
        parse("output = \"o/\"\n").unwrap_err(),
        "job.toml: missing key scene: a scene file path (relative to the job file) or a [scene] table"
    );
    assert!(parse("scene = \"missing.toml\"\noutput = \"o/\"\n")
        .unwrap_err()
        .starts_with("job.toml:1: scene = \"missing.toml\": cannot read"));
    assert_eq!(
        parse("scene = \"s.toml\"\n").unwrap_err(),
        "job.toml: no output: set output (e.g. output = \"frames/\") or give -o"
    );
    let e = parse("scene = \"s.toml\"\noutput = \"o/{frame:4}.png\"\n").unwrap_err();
    assert!(e.starts_with("job.toml:2: output = o/{frame:4}.png: output pattern \"{frame:4}.png\""), "{e}");
    assert!(parse("scene = \"s.toml\"\noutput = \"o/\"\nframes = [").unwrap_err().starts_with("job.toml:3:"));
}

#[test]
fn the_output_of_the_command_line_replaces_the_job_files() {
    let (dir, path) = job("scene = \"s.toml\"\n");
    let out = Destination::parse("elsewhere/", dir.path(), "-o").unwrap();
    let spec = JobSpec::load(&path, Some(out)).unwrap();
    assert_eq!(Plan::new(&spec).unwrap().folder(), dir.path().join("elsewhere/"));
}

#[test]
fn jobs_are_bounded_in_images_and_time() {
    let e = plan("scene = \"s.toml\"\noutput = \"o/\"\nframes = 1000000\nconventions = [\"eye\", \"surface-local\"]\n")
        .unwrap_err();
    assert_eq!(e, format!("the job has 2000000 images (1 grid points x 2 conventions x 1000000 frames), more than the {MAX_JOB_IMAGES} allowed; split it into several jobs"));
    let e = plan("scene = \"s.toml\"\noutput = \"o/\"\nframes = 10\nfps = 1e-9\n").unwrap_err();
    assert!(e.starts_with("frame 9 is at animation time 9000000000, beyond [-1000000000, 1000000000]"), "{e}");
}

#[test]
fn two_images_with_one_name_are_refused_naming_both_and_the_missing_placeholder() {
    let base = "scene = \"s.toml\"\nframes = 3\n";
    let e = plan(&format!("{base}output = \"o/{{scene}}.png\"\n")).unwrap().check_names().unwrap_err().to_string();
    assert_eq!(e, "output pattern {scene}.png gives two images one file name, s.png: frame 0 (surface-local) and frame 1 (surface-local); add {frame:04} to it");
    let e = plan(&format!("{base}vary = [\"mesh.subdivisions=2,4\"]\nconventions = [\"eye\", \"surface-local\"]\noutput = \"o/{{frame}}.png\"\n"))
        .unwrap()
        .check_names()
        .unwrap_err()
        .to_string();
    assert!(e.ends_with("frame 0 (eye, mesh.subdivisions=2) and frame 0 (surface-local, mesh.subdivisions=2); add {convention} to it"), "{e}");
    let e = plan(&format!("{base}vary = [\"mesh.subdivisions=2,4\"]\noutput = \"o/{{frame}}.png\"\n"))
        .unwrap()
        .check_names()
        .unwrap_err()
        .to_string();
    assert!(e.ends_with("add {mesh.subdivisions} to it"), "{e}");
    // Values that look alike once made safe for a file name.
    let e = plan(&format!(
        "{base}vary = [\"light.position=[1,1,2],\\\"[1,1,2]\\\"\"]\noutput = \"o/{{light.position}}-{{frame}}.png\"\n"
    ));
    assert!(e.is_err() || e.unwrap().check_names().is_err());
    let e =
        plan(&format!("{base}output = \"o/{{mesh.subdivisons}}-{{frame}}.png\"\nvary = [\"mesh.subdivisions=2,4\"]\n"))
            .unwrap_err();
    assert_eq!(e, "output pattern {mesh.subdivisons}-{frame}.png: {mesh.subdivisons} is not a varied key (did you mean mesh.subdivisions?); the varied keys are mesh.subdivisions");
    plan(&format!("{base}output = \"o/{{frame}}.png\"\n")).unwrap().check_names().unwrap();
}

#[test]
fn a_plan_costs_nothing_per_frame_until_asked() {
    // A million frames plan at once; names are computed from the index.
    let p = plan("scene = \"s.toml\"\noutput = \"o/\"\nframes = 1000000\n").unwrap();
    assert_eq!(p.file_name(&p.image(999_999)), "s-surface-local-999999.png");
    assert!(Path::new(&p.file_name(&p.image(0))).is_relative());
}
