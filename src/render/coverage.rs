//! Whether a frame's mesh covers every pixel centre, so the colour clear can be
//! skipped: on lavapipe the clear costs about 0.3 ms of a 1024² frame (measured in
//! `bumpmap bench` on the full-frame plane), and a plane that fills the view
//! overwrites every pixel anyway.
//!
//! Only a plane is considered (a closed mesh never covers a whole view from
//! outside, and it needs the depth clear anyway). The test is exact geometry, not a
//! guess: the rays through the four corner pixel centres, pulled 1/16 pixel
//! outward for the rasterizer's rounding, must hit the plane patch within the depth
//! range. All four hit with positive depth, so the whole image rectangle maps onto
//! the plane without crossing its horizon; the map is projective, so it takes the
//! rectangle to a convex quadrilateral, which lies in the convex patch because its
//! corners do; and depth along the plane is monotone between the corners, so every
//! pixel centre's depth is within range too.

use crate::math::camera::PixelCamera;
use crate::math::intersect;
use crate::scene::{MeshSpec, Scene};

/// How far outside the corner pixel centres the rays are cast, in pixels.
const MARGIN_PX: f64 = 1.0 / 16.0;

/// Whether drawing the scene's mesh writes every pixel of the image. A scene whose
/// numbers make no sense (a singular model transform, a degenerate camera: possible
/// in scenes built in code) gets rays that miss, so it is cleared.
pub fn covers_every_pixel(scene: &Scene) -> bool {
    let MeshSpec::Plane { min, max, .. } = scene.mesh else { return false };
    let to_model = scene.model.matrix().inverse();
    if !to_model.is_finite() {
        return false;
    }
    let camera = PixelCamera::new(&scene.camera, scene.width, scene.height);
    let (w, h) = (scene.width as f64, scene.height as f64);
    let (lo, hi) = (0.5 - MARGIN_PX, MARGIN_PX - 0.5);
    let corners = [(lo, lo), (w + hi, lo), (lo, h + hi), (w + hi, h + hi)];
    let (near, far) = (camera.frustum.near, camera.frustum.far);
    corners.iter().all(|&(x, y)| {
        let ray = camera.ray(x, y).transformed(&to_model);
        intersect::plane(min.into(), max.into(), &ray, near.max(f64::MIN_POSITIVE), far).is_some()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A plane `[-1, 1]²` at eye z = −3 seen orthographically over `[-e, e]²`.
    fn full_frame(extent: f64, overrides: &[&str]) -> Scene {
        let text = format!(
            "width = 64\nheight = 48\n[camera]\nprojection = \"orthographic\"\nleft = {}\nright = {extent}\n\
             bottom = {}\ntop = {extent}\n[model]\ntranslate = [0.0, 0.0, -3.0]\n[mesh]\nshape = \"plane\"\n\
             subdivisions = 1\n[bump]\npattern = \"none\"\n[shading]\nmodel = \"ads\"\n",
            -extent, -extent
        );
        let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
        Scene::parse(&text, "test", &overrides).unwrap()
    }

    #[test]
    fn a_plane_that_fills_the_view_covers_every_pixel() {
        // Exactly the view's extent: the corner pixel centres are half a pixel inside.
        assert!(covers_every_pixel(&full_frame(1.0, &[])));
        assert!(covers_every_pixel(&full_frame(0.5, &[])));
        assert!(covers_every_pixel(&full_frame(
            1.0,
            &[
                "model.rotate_deg=[0, 0, 0.01]",
                "camera.left=-0.99",
                "camera.right=0.99",
                "camera.bottom=-0.99",
                "camera.top=0.99"
            ]
        )));
    }

    #[test]
    fn anything_less_is_cleared() {
        // A view 1% larger than the plane still has every pixel centre on it (pixels
        // are 3% of the plane wide here); 5% larger, the outer centres are off it.
        assert!(covers_every_pixel(&full_frame(1.01, &[])));
        assert!(!covers_every_pixel(&full_frame(1.05, &[])));
        // Turned a little: a corner of the view is outside the patch.
        assert!(!covers_every_pixel(&full_frame(1.0, &["model.rotate_deg=[0, 0, 1]"])));
        // Beyond the far plane, or behind the viewer.
        assert!(!covers_every_pixel(&full_frame(1.0, &["camera.far=2.5"])));
        assert!(!covers_every_pixel(&full_frame(1.0, &["model.translate=[0, 0, 3]"])));
        // The default scene's tilted plane shows the background around it; closed meshes never count.
        assert!(!covers_every_pixel(&Scene::default_scene()));
        assert!(!covers_every_pixel(&full_frame(1.0, &["mesh.shape=sphere", "mesh.radius=5"])));
        // A scene built in code with a singular model transform (the parser refuses
        // a zero scale): the plane collapses to a line.
        let mut collapsed = full_frame(1.0, &[]);
        collapsed.model.scale.x = 0.0;
        assert!(!covers_every_pixel(&collapsed));
    }

    #[test]
    fn a_perspective_view_of_a_large_plane_is_covered_until_its_horizon_shows() {
        let text = "[camera]\nfov_y_deg = 40\n[model]\ntranslate = [0, 0, -2]\n[mesh]\nshape = \"plane\"\n\
                    min = [-100, -100]\nmax = [100, 100]\n[bump]\npattern = \"none\"\n[shading]\nmodel = \"ads\"\n";
        let facing = Scene::parse(text, "test", &[]).unwrap();
        assert!(covers_every_pixel(&facing));
        // Tilted by 80° the far edge and the horizon come into view.
        let tilted = Scene::parse(text, "test", &["model.rotate_deg=[-80, 0, 0]".into()]).unwrap();
        assert!(!covers_every_pixel(&tilted));
    }
}
