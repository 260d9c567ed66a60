//! Which level of detail each draw uses (src/scene/lod.rs makes the levels).
//!
//! A level's error bound e (mesh units) becomes e * a in the world, a the
//! object's largest scale (its largest singular value). Seen from a view
//! origin at distance d from the object's bounds it subtends at most
//! e * a / d radians. The draw takes the coarsest level where that stays
//! under `LOD_TEXELS` of the smallest angle a texel (or pixel) of the view
//! spans anywhere in it. That angle, for a pinhole image whose plane lies at
//! distance 1 with texels w wide, is w / (1 + x^2 + y^2) at its corner
//! (x, y): for a 90 degree cube face of side s, (2 / s) / 3.
//!
//! Mirrors are always drawn at level 0: what they show follows their
//! normals, which a coarser level changes more than its positions.

use super::sizing::singular_values;
use crate::scene::{Object, Scene};
use glam::{DMat3, DVec3};

/// A probe draw's projected error stays under this many texels.
pub const LOD_TEXELS: f64 = 1.0;
/// A main-view draw's stays under this many (supersampled) pixels: a
/// coarser tessellation lies inside the finer one, so its error shrinks
/// every silhouette the same way and shows over the whole image.
/// Planar probes too: they are seen one texel a pixel, as the main view.
pub const LOD_PIXELS: f64 = 0.25;

/// The smallest angle (radians) a texel of a 90 degree cube face of side
/// `side` spans: at its corners.
pub fn face_texel_angle(side: u32) -> f64 {
    2.0 / side.max(1) as f64 / 3.0
}

/// The smallest angle a pixel of a pinhole view spans: `height` pixels over
/// `fov_y` degrees at `aspect` (width / height), at its corners.
pub fn view_pixel_angle(fov_y: f64, height: u32, aspect: f64) -> f64 {
    let ty = (fov_y.to_radians() / 2.0).tan();
    let tx = ty * aspect;
    2.0 * ty / height.max(1) as f64 / (1.0 + tx * tx + ty * ty)
}

/// The level object `o` is drawn at from `origin`, where a texel spans at
/// least `texel_angle` radians, its error held under `texels` of them (0
/// with `no_lod`, or when the origin is inside its bounds).
pub fn level_for(scene: &Scene, o: &Object, origin: DVec3, (texels, texel_angle): (f64, f64)) -> u8 {
    level_within(scene, o, origin, texels * texel_angle)
}

/// The coarsest level of `o` whose error, seen from `origin`, subtends at
/// most `angle`.
fn level_within(scene: &Scene, o: &Object, origin: DVec3, angle: f64) -> u8 {
    if scene.render.no_lod || o.is_reflector() {
        return 0;
    }
    let distance = o.bounds.distance_to(origin);
    let [_, _, largest] = singular_values(DMat3::from_mat4(o.object_to_world));
    let allowed = angle * distance;
    let mesh = &scene.meshes[o.mesh];
    if !(allowed > 0.0 && largest.is_finite()) {
        return 0;
    }
    mesh.level_errors()
        .enumerate()
        .take_while(|&(_, e)| e * largest <= allowed)
        .last()
        .map_or(0, |(l, _)| l as u8)
}

/// The main camera's (and a planar probe's, which is it mirrored) smallest
/// pixel angle.
pub fn main_pixel_angle(scene: &Scene, height: u32) -> f64 {
    let r = &scene.render;
    view_pixel_angle(scene.camera.fov_y, height, r.width as f64 / r.height as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::plan::{FramePlan, Reflection};
    use crate::scene::{RenderOverrides, Scene};
    use std::path::Path;

    /// A mirror ball at the origin (probe 256), a lambert ball 0.6 from its
    /// surface and one 60 away, seen by the camera from 6 away.
    fn scene(no_lod: bool) -> Scene {
        let text = "[camera]\neye = [0.0, 1.0, 6.0]\ntarget = [0.0, 0.0, 0.0]\nfov_y = 60.0\n\
            [render]\nwidth = 160\nheight = 120\ncube_size = 256\nbounces = 1\nlookup = \"distance\"\n\
            [[object]]\nname = \"ball\"\nmesh = \"sphere\"\nmaterial = { kind = \"mirror\" }\n\
            [[object]]\nname = \"near\"\nmesh = \"sphere\"\ntranslate = [2.0, 0.0, 0.0]\nscale = 0.4\nmaterial = { kind = \"lambert\" }\n\
            [[object]]\nname = \"far\"\nmesh = \"sphere\"\ntranslate = [0.0, 0.0, -61.0]\nscale = 0.4\nmaterial = { kind = \"lambert\" }\n";
        let o = RenderOverrides {
            no_lod,
            ..Default::default()
        };
        Scene::parse(Path::new("lod.toml"), text, &o).unwrap()
    }

    /// The level whose error, at `scale` and `distance`, is the last under
    /// one texel of `angle`: computed from the mesh's bounds directly.
    fn coarsest_under(scene: &Scene, object: usize, distance: f64, angle: f64) -> u8 {
        let mesh = &scene.meshes[scene.objects[object].mesh];
        let errors: Vec<f64> = mesh.level_errors().collect();
        let l = errors.iter().rposition(|e| e * 0.4 / distance <= angle).unwrap();
        l as u8
    }

    #[test]
    fn a_probe_face_draws_a_far_object_coarse_and_a_near_one_fine() {
        let s = scene(false);
        let plan = FramePlan::new(&s);
        let render = &plan.rounds[0].renders[0];
        let lod_of = |name: &str| {
            let i = s.objects.iter().position(|o| o.name == name).unwrap();
            render.draws.iter().find(|d| d.object == i).unwrap().lod
        };
        let angle = LOD_TEXELS * face_texel_angle(256);
        // The near ball's bounds are 1.6 from the probe's centre, the far
        // one's 60.6.
        let (near, far) = (lod_of("near"), lod_of("far"));
        assert_eq!(near, coarsest_under(&s, 1, 1.6, angle));
        assert_eq!(far, coarsest_under(&s, 2, 60.6, angle));
        assert!(far > near + 1, "far {far}, near {near}");
        let levels = s.meshes[s.objects[1].mesh].lods.len() as u8;
        assert!(near + 2 < levels, "a near ball at level {near} of {levels}");
        // The main view: the mirror at full detail whatever its distance.
        let main = |i: usize| plan.main_draws.iter().find(|d| d.object == i).unwrap();
        assert_eq!(main(0).lod, 0);
        assert!(matches!(main(0).reflection, Reflection::Probe(_)));
        let pixel = main_pixel_angle(&s, 120);
        let far_from_eye = s.objects[2].bounds.distance_to(s.camera.eye);
        assert_eq!(main(2).lod, coarsest_under(&s, 2, far_from_eye, LOD_PIXELS * pixel));
    }

    #[test]
    fn no_lod_draws_everything_at_full_detail() {
        let s = scene(true);
        let plan = FramePlan::new(&s);
        let draws = plan.rounds.iter().flat_map(|r| &r.renders).flat_map(|r| &r.draws);
        assert!(draws.chain(&plan.main_draws).all(|d| d.lod == 0));
    }

    #[test]
    fn a_texel_spans_least_at_the_corners_of_its_view() {
        // A face of side 2: texels 1 wide on the plane at distance 1. At the
        // corner (1, 1) a step of 1 turns the ray by at least 1/3 rad.
        assert_eq!(face_texel_angle(2), 1.0 / 3.0);
        // A 90 degree square view of 2 pixels is that face.
        assert!((view_pixel_angle(90.0, 2, 1.0) - 1.0 / 3.0).abs() < 1e-12);
        // Against the exact turn between neighbouring texel centres of a
        // 256 face, everywhere on it: never less.
        let s = 256;
        let dir = |i: u32, j: u32| {
            let c = |k: u32| (k as f64 + 0.5) / s as f64 * 2.0 - 1.0;
            DVec3::new(c(i), c(j), 1.0).normalize()
        };
        for (i, j) in [(0, 0), (0, 128), (128, 128), (254, 3)] {
            let turn = dir(i, j).angle_between(dir(i + 1, j));
            assert!(turn >= face_texel_angle(s), "({i}, {j}): {turn}");
        }
    }
}
