//! Warnings about a scene that renders, but not as the user likely meant: a periodic
//! bump pattern that does not tile across the seam of a closed mesh, where the
//! surface's (s, t) wraps from 1 back to 0 (the sphere around its axis; the torus
//! around its axis and around its tube), so the pattern jumps along a visible line.

use super::{BumpPattern, MeshSpec, Scene};

/// Whether `x` is a whole number, to within rounding of the decimal inputs.
fn is_whole(x: f64) -> bool {
    (x - x.round()).abs() <= 1e-6 * x.abs().max(1.0)
}

impl Scene {
    /// Warnings that do not stop the scene from rendering, for the command line to
    /// show (`log::warn`).
    pub fn warnings(&self) -> Vec<String> {
        let (shape, seams): (&str, &[(&str, bool)]) = match self.mesh {
            MeshSpec::Plane { .. } => return Vec::new(),
            MeshSpec::Sphere { .. } => ("sphere", &[("s", true)]),
            MeshSpec::Torus { .. } => ("torus", &[("s", true), ("t", false)]),
            // A mesh file's seams are its UV islands' edges, which it knows.
            MeshSpec::File(_) => return Vec::new(),
        };
        let mut out = Vec::new();
        for &(param, along_s) in seams {
            let seam = format!("the {shape}'s seam where {param} wraps from 1 to 0");
            match self.bump {
                // A map wraps as its image does: seams are the image's business.
                BumpPattern::None | BumpPattern::NormalMap(_) | BumpPattern::HeightMap(_) => {}
                BumpPattern::RipplePlanar { period, angle_deg, .. } => {
                    // The phase 2π·w/P, w = −s·sinΘ + t·cosΘ, changes by 2π·sinΘ/P over
                    // one turn in s and by 2π·cosΘ/P over one turn in t.
                    let (sin, cos) = angle_deg.to_radians().sin_cos();
                    let (name, turns) = if along_s { ("sin", sin.abs() / period) } else { ("cos", cos.abs() / period) };
                    if !is_whole(turns) {
                        out.push(format!(
                            "bump.period = {period} and bump.angle_deg = {angle_deg} do not tile across {seam}: \
                             {name}(angle)/period = {turns:.4} is not a whole number, so the ripple jumps there; \
                             choose them so that sin(angle)/period and cos(angle)/period are whole numbers"
                        ));
                    }
                }
                BumpPattern::RippleRadial { .. } => out.push(format!(
                    "bump.pattern = \"ripple-radial\" does not tile across {seam}: its rings are centred in (s, t), \
                     so they jump there; use a plane, or ripple-planar"
                )),
                BumpPattern::OrangeBook { density, .. } => {
                    if !is_whole(density) {
                        out.push(format!(
                            "bump.density = {density} does not tile across {seam}: a fraction of a bump cell \
                             meets the next cell's start; use a whole number"
                        ));
                    }
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene(mesh: &str, bump: &str) -> Scene {
        let text = format!("[mesh]\n{mesh}\n[bump]\n{bump}\n[shading]\nmodel = \"ads\"\n");
        Scene::parse(&text, "t.toml", &[]).unwrap()
    }

    #[test]
    fn planar_ripples_tile_when_sin_and_cos_over_period_are_whole() {
        let torus = "shape = \"torus\"";
        // Θ = 0, P = 1/16: cos/P = 16, sin/P = 0.
        assert!(scene(torus, "pattern = \"ripple-planar\"\nperiod = 0.0625").warnings().is_empty());
        // Θ = 45°, P = 1/(12√2): both are 12.
        let tiles = "pattern = \"ripple-planar\"\nangle_deg = 45.0\nperiod = 0.0589255650988789";
        assert!(scene(torus, tiles).warnings().is_empty(), "{:?}", scene(torus, tiles).warnings());
        // Θ = 45°, P = 1/16: both are 16/√2 = 11.3137.
        let w = scene(torus, "pattern = \"ripple-planar\"\nangle_deg = 45.0\nperiod = 0.0625").warnings();
        assert_eq!(w.len(), 2, "{w:?}");
        assert!(w[0].contains("s wraps") && w[0].contains("sin(angle)/period = 11.3137"), "{}", w[0]);
        assert!(w[1].contains("t wraps") && w[1].contains("cos(angle)/period = 11.3137"), "{}", w[1]);
    }

    #[test]
    fn a_sphere_has_one_seam_and_a_plane_none() {
        let w = scene("shape = \"sphere\"", "pattern = \"orange-book\"\ndensity = 4.5").warnings();
        assert_eq!(w.len(), 1);
        assert!(w[0].contains("bump.density = 4.5") && w[0].contains("sphere's seam where s wraps"), "{}", w[0]);
        assert!(scene("shape = \"sphere\"", "pattern = \"orange-book\"\ndensity = 16").warnings().is_empty());
        assert!(scene("shape = \"plane\"", "pattern = \"ripple-radial\"").warnings().is_empty());
        assert_eq!(scene("shape = \"torus\"", "pattern = \"ripple-radial\"").warnings().len(), 2);
    }
}
