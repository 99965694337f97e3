//! Suite discovery: a folder of scene files, each with its golden beside it.
//!
//! `SUITE/NAME.toml` is a scene (any scene file, with an optional `[regress]`
//! table), `SUITE/NAME.png` its golden, shared by every driver, `SUITE/NAME.DRIVER.png`
//! a driver's own golden (DRIVER its identity, [`crate::gpu::drivers::driver_key`]),
//! and `SUITE/regress.toml` (optional) the suite file with `[defaults]` and
//! `[scenes.NAME]` tolerances. Only the folder itself is
//! searched (not its subfolders, where masks may live). Everything is read and
//! checked before anything is rendered, so a bad scene, tolerance or mask is an
//! error (naming the file, key and line) that costs no render.

use super::tolerance::{read_scene_table, Layer, SuiteFile, Tolerance, SUITE_FILE};
use super::RegressError;
use crate::diff::IgnoreMask;
use crate::gpu::drivers::is_driver_key;
use crate::scene::{Scene, SceneError, SceneIdentity};
use std::path::{Path, PathBuf};

/// One scene of a suite, ready to render and compare.
#[derive(Clone, Debug)]
pub struct Case {
    /// The file stem: `torus` for `torus.toml`.
    pub name: String,
    /// The scene file, `NAME.toml` in the suite folder.
    pub scene_path: PathBuf,
    /// `NAME.png` beside the scene, the golden every driver shares (it may not
    /// exist yet).
    pub golden_path: PathBuf,
    /// The driver-specific goldens beside it, `NAME.DRIVER.png`, as (DRIVER, path),
    /// sorted.
    pub driver_goldens: Vec<(String, PathBuf)>,
    /// The scene, resolved.
    pub scene: Scene,
    /// The scene's identity, hex ([`SceneIdentity::hex`]).
    pub scene_hash: String,
    /// Its tolerance: the scene's `[regress]` over the suite file's, over the defaults.
    pub tolerance: Tolerance,
    /// The tolerance keys the scene file's own `[regress]` table sets (which the
    /// suite file may then not set for it).
    pub own_tolerance_keys: Vec<&'static str>,
    /// The ignore mask, read and checked against the scene's size.
    pub mask: Option<IgnoreMask>,
}

impl Case {
    /// Where the golden of `driver_key`'s own is, `NAME.DRIVER.png`, whether or not
    /// it exists.
    pub fn driver_golden_path(&self, driver_key: &str) -> PathBuf {
        self.golden_path.with_file_name(format!("{}.{driver_key}.png", self.name))
    }
}

/// A scene of a suite that cannot be run: its file does not parse, its tolerance
/// or its mask cannot be used. The run gives it a verdict of its own (an error),
/// and runs the others.
#[derive(Clone, Debug)]
pub struct Broken {
    /// The file stem.
    pub name: String,
    /// The scene file.
    pub scene_path: PathBuf,
    /// `NAME.png` beside it.
    pub golden_path: PathBuf,
    /// What is wrong, each naming the file (and where it applies the key and line).
    pub errors: Vec<String>,
}

/// A suite: its cases in name order.
#[derive(Clone, Debug)]
pub struct Suite {
    /// The suite folder.
    pub root: PathBuf,
    /// Every `*.toml` scene but the suite file that could be read, in name order.
    pub cases: Vec<Case>,
    /// The scenes that could not be read, in name order.
    pub broken: Vec<Broken>,
    /// What the suite file's `[defaults]` make of the built-in defaults.
    pub defaults: Tolerance,
    /// PNGs in the folder that are no scene's golden and no mask (a scene renamed or
    /// deleted, its golden left behind).
    pub orphans: Vec<PathBuf>,
}

impl Suite {
    /// Reads the suite in `root`: every scene, its tolerances and its mask. The
    /// folder, the suite file or the scene names being wrong is an error; a scene
    /// that cannot be read is [`Broken`], the others still cases.
    pub fn load(root: &Path) -> Result<Suite, RegressError> {
        let fail = |message: String| RegressError::Suite { path: root.to_path_buf(), message };
        let entries = std::fs::read_dir(root).map_err(|e| fail(format!("cannot read the suite folder: {e}")))?;
        let mut scenes = Vec::new();
        let mut pngs = Vec::new();
        for entry in entries {
            let path = entry.map_err(|e| fail(format!("cannot read the suite folder: {e}")))?.path();
            let Some(name) = path.file_name().and_then(|n| n.to_str()) else { continue };
            if name.starts_with('.') || !path.is_file() {
                continue;
            }
            if name == SUITE_FILE {
                continue;
            }
            match path.extension().and_then(|e| e.to_str()) {
                Some("toml") => scenes.push(path),
                Some("png") => pngs.push(path),
                _ => {}
            }
        }
        scenes.sort();
        if scenes.is_empty() {
            return Err(fail(format!(
                "no scene files (NAME.toml) in the suite folder, so nothing would be tested (a suite is a folder of \
                 scene files, each with its golden NAME.png beside it, and an optional {SUITE_FILE})"
            )));
        }
        let names: Vec<String> =
            scenes.iter().map(|p| p.file_stem().unwrap_or_default().to_string_lossy().into_owned()).collect();
        let file = SuiteFile::load(&root.join(SUITE_FILE))?;
        file.check_names(names.iter().map(String::as_str))?;

        let mut cases = Vec::with_capacity(scenes.len());
        let mut broken = Vec::new();
        for (scene_path, name) in scenes.into_iter().zip(names) {
            match load_case(&file, root, scene_path.clone(), name.clone()) {
                Ok(case) => cases.push(case),
                Err(e) => broken.push(Broken {
                    golden_path: root.join(format!("{name}.png")),
                    name,
                    scene_path,
                    errors: vec![e.to_string()],
                }),
            }
        }
        pngs.sort();
        let mut unclaimed = Vec::new();
        for png in pngs {
            let stem = png.file_stem().unwrap_or_default().to_string_lossy().into_owned();
            // A broken scene's goldens are still its own, not orphans.
            let of_broken = |stem: &str| broken.iter().any(|b| b.name == stem);
            if cases.iter().any(|c| c.name == stem) || of_broken(&stem) {
                continue;
            }
            let owner = stem.rsplit_once('.').filter(|(_, key)| is_driver_key(key));
            match owner.and_then(|(name, key)| cases.iter_mut().find(|c| c.name == name).map(|c| (c, key))) {
                Some((case, key)) => case.driver_goldens.push((key.to_owned(), png)),
                None if owner.is_some_and(|(name, _)| of_broken(name)) => {}
                None => unclaimed.push(png),
            }
        }
        check_driver_names(&cases, root)?;
        let canonical = |p: &Path| p.canonicalize().unwrap_or_else(|_| p.to_path_buf());
        let masks: Vec<PathBuf> =
            cases.iter().filter_map(|c| c.tolerance.ignore_mask.as_deref()).map(canonical).collect();
        let orphans = unclaimed.into_iter().filter(|p| !masks.contains(&canonical(p))).collect();
        Ok(Suite { root: root.to_path_buf(), cases, broken, defaults: file.defaults(root), orphans })
    }
}

/// Reads one scene of the suite: the scene, its tolerance and its mask.
fn load_case(file: &SuiteFile, root: &Path, scene_path: PathBuf, name: String) -> Result<Case, RegressError> {
    let origin = scene_path.display().to_string();
    let text = crate::scene::read_file(&scene_path, "scene file")?;
    let (scene, extra) = Scene::parse_with_extra(&text, &origin, &[], &["regress"])?;
    let own = match extra.get("regress") {
        Some(item) => read_scene_table(item, &text, &origin)?,
        None => Layer::default(),
    };
    let (tolerance, mask_at) = file.tolerance(&name, &own, root)?;
    let mask = match (&tolerance.ignore_mask, mask_at) {
        (Some(path), Some(at)) => Some(read_mask(path, &at, &scene)?),
        _ => None,
    };
    for warning in scene.warnings() {
        log::warn!("{}: {warning}", scene_path.display());
    }
    Ok(Case {
        golden_path: root.join(format!("{name}.png")),
        driver_goldens: Vec::new(),
        scene_hash: SceneIdentity::of(&scene).hex(),
        name,
        scene_path,
        scene,
        tolerance,
        own_tolerance_keys: own.keys(),
        mask,
    })
}

/// A scene named like another scene's driver golden (`torus.swiftshader` beside
/// `torus`) would make `torus.swiftshader.png` the golden of both: an error naming
/// both.
fn check_driver_names(cases: &[Case], root: &Path) -> Result<(), RegressError> {
    for case in cases {
        let Some((name, key)) = case.name.rsplit_once('.').filter(|(_, key)| is_driver_key(key)) else { continue };
        if cases.iter().any(|c| c.name == name) {
            return Err(RegressError::Suite {
                path: case.scene_path.clone(),
                message: format!(
                    "its golden {0}.png would also be the {key} driver's own golden of the scene {name} \
                     ({name}.toml in {1}): rename one of them",
                    case.name,
                    root.display()
                ),
            });
        }
    }
    Ok(())
}

/// Reads an ignore mask and checks it has the scene's size; errors name where the
/// mask was set and the file.
fn read_mask(path: &Path, at: &str, scene: &Scene) -> Result<IgnoreMask, RegressError> {
    let fail = |message: String| SceneError::Key { at: at.to_owned(), key: "ignore_mask".into(), message };
    let image = crate::png_io::read_rgba(path).map_err(|e| fail(format!("ignore_mask {e}")))?;
    if image.dimensions() != (scene.width, scene.height) {
        return Err(fail(format!(
            "ignore_mask {}: {}x{} but the scene is {}x{}",
            path.display(),
            image.width(),
            image.height(),
            scene.width,
            scene.height
        ))
        .into());
    }
    Ok(IgnoreMask::from_image(&image))
}

#[cfg(test)]
mod tests {
    use super::*;

    const SCENE: &str =
        "width = 8\nheight = 6\n[mesh]\nshape = \"plane\"\n[bump]\npattern = \"none\"\n[shading]\nmodel = \"ads\"\n";

    #[test]
    fn a_folder_of_scene_files_alone_is_a_suite_with_default_tolerances() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("b.toml"), SCENE).unwrap();
        std::fs::write(dir.path().join("a.toml"), SCENE).unwrap();
        std::fs::write(dir.path().join("notes.txt"), "not a scene").unwrap();
        let suite = Suite::load(dir.path()).unwrap();
        let names: Vec<&str> = suite.cases.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(names, ["a", "b"]);
        assert_eq!(suite.cases[0].golden_path, dir.path().join("a.png"));
        assert_eq!(suite.cases[0].tolerance, Tolerance::default());
        assert!(suite.orphans.is_empty());
    }

    #[test]
    fn a_scene_may_carry_its_regress_table_and_a_mask_relative_to_the_suite() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir(dir.path().join("masks")).unwrap();
        let mut mask = image::RgbaImage::from_pixel(8, 6, image::Rgba([0, 0, 0, 255]));
        mask.put_pixel(2, 3, image::Rgba([255, 255, 255, 255]));
        mask.save(dir.path().join("masks/a.png")).unwrap();
        let text = format!("{SCENE}\n[regress]\nmax_abs = 4\nignore_mask = \"masks/a.png\"\n");
        std::fs::write(dir.path().join("a.toml"), text).unwrap();
        std::fs::write(dir.path().join("old.png"), b"left behind").unwrap();
        let suite = Suite::load(dir.path()).unwrap();
        let case = &suite.cases[0];
        assert_eq!(case.tolerance.max_abs, 4);
        let mask = case.mask.as_ref().expect("read");
        assert!(mask.is_ignored(2, 3) && !mask.is_ignored(0, 0));
        assert_eq!(suite.orphans, [dir.path().join("old.png")]);
    }

    #[test]
    fn driver_goldens_beside_a_scene_are_its_own_and_a_scene_named_like_one_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("a.toml"), SCENE).unwrap();
        std::fs::write(dir.path().join("a.b.toml"), SCENE).unwrap();
        for png in ["a.png", "a.swiftshader.png", "a.llvmpipe.png", "a.Swift.png", "c.swiftshader.png", "a.b.png"] {
            std::fs::write(dir.path().join(png), b"").unwrap();
        }
        let e = Suite::load(dir.path()).unwrap_err().to_string();
        let says = "a.b.toml: its golden a.b.png would also be the b driver's own golden of the scene a (a.toml in ";
        assert!(e.contains(says) && e.ends_with("): rename one of them"), "{e}");
        std::fs::remove_file(dir.path().join("a.b.toml")).unwrap();
        let suite = Suite::load(dir.path()).unwrap();
        let a = &suite.cases[0];
        let own: Vec<(&str, PathBuf)> = a.driver_goldens.iter().map(|(k, p)| (k.as_str(), p.clone())).collect();
        assert_eq!(
            own,
            [
                ("b", dir.path().join("a.b.png")),
                ("llvmpipe", dir.path().join("a.llvmpipe.png")),
                ("swiftshader", dir.path().join("a.swiftshader.png"))
            ]
        );
        assert_eq!(a.driver_golden_path("swiftshader"), dir.path().join("a.swiftshader.png"));
        // Not a driver identity (capitals), or of no scene: orphans.
        assert_eq!(suite.orphans, [dir.path().join("a.Swift.png"), dir.path().join("c.swiftshader.png")]);
    }

    #[test]
    fn errors_name_the_file_key_and_line() {
        let dir = tempfile::tempdir().unwrap();
        let e = Suite::load(dir.path()).unwrap_err().to_string();
        assert!(e.contains("no scene files (NAME.toml) in the suite folder"), "{e}");

        // A scene's own problem breaks that scene alone: the others are still cases.
        std::fs::write(dir.path().join("b.toml"), SCENE).unwrap();
        let broken = |dir: &Path| {
            let suite = Suite::load(dir).unwrap();
            assert_eq!(suite.cases.iter().map(|c| c.name.as_str()).collect::<Vec<_>>(), ["b"]);
            let [b] = &suite.broken[..] else { panic!("{:?}", suite.broken) };
            assert_eq!((b.name.as_str(), &b.golden_path), ("a", &dir.join("a.png")));
            b.errors.join("\n")
        };
        std::fs::write(dir.path().join("a.toml"), format!("{SCENE}[regres]\nmax_abs = 1\n")).unwrap();
        let e = broken(dir.path());
        assert!(e.contains("a.toml:9: unknown key regres"), "{e}");

        std::fs::write(dir.path().join("a.toml"), format!("{SCENE}[regress]\nmax_abs = 1\nignore_mask = \"m.png\"\n"))
            .unwrap();
        let e = broken(dir.path());
        assert!(e.contains("a.toml:11: ignore_mask ") && e.contains("m.png: cannot read"), "{e}");

        image::RgbaImage::new(4, 4).save(dir.path().join("m.png")).unwrap();
        let e = broken(dir.path());
        assert!(e.ends_with("m.png: 4x4 but the scene is 8x6"), "{e}");

        // The suite file's problems are the suite's.
        std::fs::write(dir.path().join("regress.toml"), "[scenes.c]\nmax_abs = 1\n").unwrap();
        let e = Suite::load(dir.path()).unwrap_err().to_string();
        assert!(e.contains("[scenes.c] names no scene of the suite"), "{e}");
    }
}
