//! A scene written back as a scene file, with every key resolved: what
//! `bumpmap scene` prints. Parsing the text gives the same scene back (tested).

use super::assets::{AssetPath, MeshFormat, Sampling};
use super::parse::show_pick;
use super::{BumpPattern, Light, MeshSpec, Projection, Scene, ShadingModel};
use crate::asset::normal_map::{Channels, Green};
use crate::asset::sampler::{Filter, Wrap};
use crate::asset::TangentMode;
use glam::DVec3;
use std::fmt::Write as _;

/// A float as TOML reads it back exactly (Rust's shortest round-trip form).
fn f(v: f64) -> String {
    let s = format!("{v:?}");
    if s.contains(['.', 'e', 'i', 'n']) {
        s
    } else {
        format!("{s}.0")
    }
}

fn arr(v: &[f64]) -> String {
    format!("[{}]", v.iter().map(|&x| f(x)).collect::<Vec<_>>().join(", "))
}

fn v3(v: DVec3) -> String {
    arr(&v.to_array())
}

/// A TOML basic string: `"`, `\` and control characters escaped.
fn string(s: &str) -> String {
    let mut o = String::from('"');
    for c in s.chars() {
        match c {
            '"' => o.push_str("\\\""),
            '\\' => o.push_str("\\\\"),
            c if c.is_control() => o.push_str(&format!("\\u{:04X}", c as u32)),
            c => o.push(c),
        }
    }
    o.push('"');
    o
}

/// A file key's value: the path as the scene wrote it.
fn path(p: &AssetPath) -> String {
    string(&p.written)
}

fn sampling(o: &mut String, s: &Sampling) -> std::fmt::Result {
    let filter = match s.filter {
        Filter::Linear => "linear",
        Filter::Nearest => "nearest",
    };
    let wrap = match s.wrap {
        Wrap::ClampToEdge => "clamp",
        _ => "repeat",
    };
    writeln!(o, "filter = \"{filter}\"\nwrap = \"{wrap}\"\nmipmaps = {}", s.mipmaps)
}

impl Scene {
    /// The scene as a TOML scene file, every key present.
    pub fn to_toml(&self) -> String {
        let mut o = String::new();
        let _ = self.write(&mut o);
        o
    }

    fn write(&self, o: &mut String) -> std::fmt::Result {
        writeln!(o, "width = {}\nheight = {}", self.width, self.height)?;
        writeln!(o, "convention = {:?}\nbackground = {}", self.convention.name(), v3(self.background))?;
        writeln!(o, "\n[camera]")?;
        match self.camera.projection {
            Projection::Perspective { fov_y_deg } => {
                writeln!(o, "projection = \"perspective\"\nfov_y_deg = {}", f(fov_y_deg))?
            }
            Projection::Orthographic { left, right, bottom, top } => writeln!(
                o,
                "projection = \"orthographic\"\nleft = {}\nright = {}\nbottom = {}\ntop = {}",
                f(left),
                f(right),
                f(bottom),
                f(top)
            )?,
        }
        writeln!(o, "near = {}\nfar = {}", f(self.camera.near), f(self.camera.far))?;
        let m = &self.model;
        writeln!(o, "\n[model]\ntranslate = {}\nrotate_deg = {}", v3(m.translate), v3(m.rotate_deg))?;
        writeln!(o, "scale = {}", v3(m.scale))?;
        writeln!(o, "\n[mesh]")?;
        match &self.mesh {
            MeshSpec::Plane { min, max, subdivisions } => {
                writeln!(o, "shape = \"plane\"\nmin = {}\nmax = {}\nsubdivisions = {subdivisions}", arr(min), arr(max))?
            }
            MeshSpec::Sphere { radius, segments } => {
                writeln!(o, "shape = \"sphere\"\nradius = {}\nsegments = {segments:?}", f(*radius))?
            }
            MeshSpec::Torus { major_radius, minor_radius, segments } => writeln!(
                o,
                "shape = \"torus\"\nmajor_radius = {}\nminor_radius = {}\nsegments = {segments:?}",
                f(*major_radius),
                f(*minor_radius)
            )?,
            MeshSpec::File(file) => {
                writeln!(o, "shape = {:?}\npath = {}", file.format.name(), path(&file.path))?;
                if file.format == MeshFormat::Gltf {
                    if let Some(scene) = &file.scene {
                        writeln!(o, "scene = {}", show_pick(Some(scene)))?;
                    }
                    if let Some(node) = &file.node {
                        writeln!(o, "node = {}", show_pick(Some(node)))?;
                    }
                    writeln!(o, "texcoord = {}", file.texcoord)?;
                }
                let tangents = match file.tangents {
                    TangentMode::Auto => "auto",
                    TangentMode::Mikktspace => "mikktspace",
                    TangentMode::File => "file",
                };
                writeln!(o, "tangents = \"{tangents}\"")?
            }
        }
        let (kind, position) = match self.light {
            Light::Point { position } => ("point", position),
            Light::Directional { direction } => ("directional", direction),
        };
        writeln!(o, "\n[light]\nkind = \"{kind}\"\nposition = {}", v3(position))?;
        writeln!(o, "\n[bump]\npattern = {:?}", self.bump.name())?;
        match self.bump {
            BumpPattern::None => {}
            BumpPattern::RipplePlanar { amplitude, period, angle_deg, time } => writeln!(
                o,
                "amplitude = {}\nperiod = {}\nangle_deg = {}\ntime = {}",
                f(amplitude),
                f(period),
                f(angle_deg),
                f(time)
            )?,
            BumpPattern::RippleRadial { amplitude, period, center, time } => writeln!(
                o,
                "amplitude = {}\nperiod = {}\ncenter = {}\ntime = {}",
                f(amplitude),
                f(period),
                arr(&center),
                f(time)
            )?,
            BumpPattern::OrangeBook { density, size } => writeln!(o, "density = {}\nsize = {}", f(density), f(size))?,
            BumpPattern::NormalMap(ref map) => {
                if let Some(image) = &map.image {
                    writeln!(o, "image = {}", path(image))?;
                }
                let e = &map.encoding;
                let green = if e.green == Green::Down { "down" } else { "up" };
                let channels = if e.channels == Channels::Xy { "xy" } else { "xyz" };
                writeln!(o, "scale = {}\ngreen = \"{green}\"\nchannels = \"{channels}\"", f(e.scale))?;
                sampling(o, &map.sampling)?
            }
            BumpPattern::HeightMap(ref map) => {
                writeln!(o, "image = {}\namplitude = {}", path(&map.image), f(map.amplitude))?;
                sampling(o, &map.sampling)?
            }
        }
        let s = &self.shading;
        writeln!(
            o,
            "\n[shading]\nmodel = {:?}\ncolor = {}\nrenormalize = {}",
            s.model.name(),
            v3(s.color),
            s.renormalize
        )?;
        if let Some(image) = &s.color_image {
            writeln!(o, "color_image = {}", path(image))?;
        }
        match s.model {
            ShadingModel::Ads => writeln!(
                o,
                "specular_color = {}\nka = {}\nkd = {}\nks = {}\nshininess = {}",
                v3(s.specular_color),
                f(s.ka),
                f(s.kd),
                f(s.ks),
                f(s.shininess)
            ),
            ShadingModel::OrangeBook => writeln!(
                o,
                "specular_factor = {}\nspecular_exponent = {}",
                f(s.specular_factor),
                f(s.specular_exponent)
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_shipped_scene_round_trips_through_its_toml() {
        let mut paths: Vec<_> = std::fs::read_dir("scenes").unwrap().map(|e| e.unwrap().path()).collect();
        paths.sort();
        assert!(paths.len() >= 5);
        for path in paths {
            let scene = Scene::load(&path, &[]).unwrap();
            let text = scene.to_toml();
            // Read from where the scene file is: paths are relative to it.
            let origin = path.display().to_string();
            let back = Scene::parse(&text, &origin, &[]).unwrap_or_else(|e| panic!("{origin}: {e}\n{text}"));
            assert_eq!(Scene { origins: Default::default(), ..back }, Scene { origins: Default::default(), ..scene });
        }
    }

    #[test]
    fn every_variant_round_trips_and_shows_its_resolved_defaults() {
        let base = crate::scene::DEFAULT_SCENE_TOML;
        for overrides in [
            &["camera.projection=orthographic", "mesh.shape=torus", "bump.pattern=orange-book"][..],
            &["mesh.shape=sphere", "light.kind=directional", "bump.pattern=ripple-planar", "shading.model=orange-book"],
            &["bump.pattern=none", "model.scale=2", "bump.time=0.1"][..1],
        ] {
            let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
            let scene = Scene::parse(base, "default", &overrides).unwrap();
            let text = scene.to_toml();
            let back = Scene::parse(&text, "printed", &[]).unwrap_or_else(|e| panic!("{e}\n{text}"));
            assert_eq!(back.mesh, scene.mesh);
            assert_eq!(back.to_toml(), text);
        }
        let torus = Scene::parse(base, "default", &["mesh.shape=torus".into()]).unwrap().to_toml();
        assert!(torus.contains("major_radius = 1.0\nminor_radius = 0.25\nsegments = [64, 32]"), "{torus}");
    }
}
