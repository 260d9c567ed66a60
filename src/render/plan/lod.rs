//! Which level of detail each draw uses (src/scene/lod.rs makes the levels).
//!
//! A level's error bound e (mesh units) becomes e * a in the world, a the
//! object's largest scale (its largest singular value). Seen from a view
//! origin at distance d from the object's bounds it subtends at most
//! e * a / d radians. The draw takes the coarsest level where that stays
//! under `LOD_TEXELS` of the smallest angle between neighbouring texels (or
//! pixels) anywhere in the view. For a pinhole image whose plane lies at
//! distance 1 with texels w wide, a step along x at (x, y) turns the ray by
//! w sqrt(1 + y^2) / (1 + x^2 + y^2), least at a corner or an edge's middle:
//! for a 90 degree cube face of side s, (2 / s) sqrt(2) / 3 at its corners.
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

/// The smallest angle (radians) between neighbouring texels of a 90 degree
/// cube face of side `side`: at its corners.
pub fn face_texel_angle(side: u32) -> f64 {
    pinhole_step_angle(2.0 / side.max(1) as f64, 1.0, 1.0)
}

/// The smallest angle between neighbouring pixels of a pinhole view:
/// `height` pixels over `fov_y` degrees at `aspect` (width / height).
pub fn view_pixel_angle(fov_y: f64, height: u32, aspect: f64) -> f64 {
    let ty = (fov_y.to_radians() / 2.0).tan();
    pinhole_step_angle(2.0 * ty / height.max(1) as f64, ty * aspect, ty)
}

/// The least turn of a step `w` on the image plane at distance 1 over the
/// rectangle |x| <= tx, |y| <= ty: a step along x turns the ray by
/// w sqrt(1 + y^2) / (1 + x^2 + y^2), falling with |x| and, in y, rising then
/// falling, so least where x = tx and y is 0 or ty (and the same along y).
fn pinhole_step_angle(w: f64, tx: f64, ty: f64) -> f64 {
    let along = |a: f64, b: f64| {
        let at = |y: f64| (1.0 + y * y).sqrt() / (1.0 + a * a + y * y);
        at(0.0).min(at(b))
    };
    w * along(tx, ty).min(along(ty, tx))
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
        // The texel angle measured over a 256 face (`smallest_turn`).
        let angle = LOD_TEXELS * smallest_turn(256, 256, 1.0, 1.0);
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
        // 160x120 at 60 degrees; the eye (0, 1, 6) is nearest the far
        // ball's box at (0, 0.4, -60.6).
        let ty = (30f64).to_radians().tan();
        let pixel = smallest_turn(160, 120, ty * 4.0 / 3.0, ty);
        let far_from_eye = (0.6f64 * 0.6 + 66.6 * 66.6).sqrt();
        assert_eq!(main(2).lod, coarsest_under(&s, 2, far_from_eye, LOD_PIXELS * pixel));
    }

    #[test]
    fn a_planar_probe_draws_at_a_quarter_of_its_pixel() {
        // A floor mirror seen from 6 away, a ball 30 beyond it: its planar
        // probe (the camera mirrored, 160x120 at 60 degrees) draws the ball
        // at the level a quarter pixel allows from the mirrored eye.
        let text = "[camera]\neye = [0.0, 3.0, 6.0]\ntarget = [0.0, 0.0, 0.0]\nfov_y = 60.0\n\
            [render]\nwidth = 160\nheight = 120\nbounces = 1\n\
            [[object]]\nname = \"floor\"\nmesh = \"plane\"\nscale = 40.0\nmaterial = { kind = \"mirror\" }\n\
            [[object]]\nname = \"far\"\nmesh = \"sphere\"\ntranslate = [0.0, 1.0, -30.0]\nscale = 0.4\n\
            material = { kind = \"lambert\" }\n";
        let s = Scene::parse(Path::new("planar.toml"), text, &RenderOverrides::default()).unwrap();
        let plan = FramePlan::new(&s);
        assert!(plan.probes[0].planar.is_some());
        let draw = plan.rounds[0].renders[0].draws.iter().find(|d| d.object == 1).unwrap();
        // The mirrored eye (0, -3, 6) is nearest the ball's box at (0, 0.6, -29.6).
        let distance = (3.6f64 * 3.6 + 35.6 * 35.6).sqrt();
        let ty = (30f64).to_radians().tan();
        let pixel = smallest_turn(160, 120, ty * 4.0 / 3.0, ty);
        let want = coarsest_under(&s, 1, distance, LOD_PIXELS * pixel);
        assert_eq!(draw.lod, want);
        assert!(want > 0, "far enough for a coarser level");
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
        // Against the turn between neighbouring texel centres of a 256
        // face, measured at every texel of it: never less, and the least of
        // them within 1% (at the corners).
        let s = 256;
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b;
        assert!(close(face_texel_angle(s), smallest_turn(s, s, 1.0, 1.0)));
        // A 90 degree square view is that face.
        assert!(close(view_pixel_angle(90.0, 256, 1.0), face_texel_angle(256)));
        // A wide view: 16:9 at 50 degrees, 180 pixels high.
        let ty = (25f64).to_radians().tan();
        assert!(close(
            view_pixel_angle(50.0, 180, 16.0 / 9.0),
            smallest_turn(320, 180, ty * 16.0 / 9.0, ty)
        ));
    }

    /// The least turn between horizontally or vertically neighbouring pixel
    /// centres of a `w` x `h` image over |x| <= tx, |y| <= ty, measured;
    /// asserted no less than the formula's and within 1% of it, which it returns.
    fn smallest_turn(w: u32, h: u32, tx: f64, ty: f64) -> f64 {
        let dir = |i: u32, j: u32| {
            let x = ((i as f64 + 0.5) / w as f64 * 2.0 - 1.0) * tx;
            let y = ((j as f64 + 0.5) / h as f64 * 2.0 - 1.0) * ty;
            DVec3::new(x, y, 1.0).normalize()
        };
        let mut least = f64::INFINITY;
        for j in 0..h - 1 {
            for i in 0..w - 1 {
                least = least.min(dir(i, j).angle_between(dir(i + 1, j)));
                least = least.min(dir(i, j).angle_between(dir(i, j + 1)));
            }
        }
        let formula = pinhole_step_angle(2.0 * ty / h as f64, tx, ty);
        assert!(formula <= least && least <= formula * 1.01, "{formula} against {least}");
        formula
    }
}
