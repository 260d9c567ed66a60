//! Planar probes' cameras, pure CPU (f64): a flat mirror's reflection is
//! rendered once from its viewer's camera mirrored in the mirror's plane, with
//! an oblique near plane on the mirror so nothing behind it is drawn.

use crate::gpu_scene::camera::{camera_world_to_view, view_to_clip, DepthRange};
use crate::scene::{Aabb, ProbeKind, Scene};
use glam::{DMat3, DMat4, DVec3, DVec4};

/// A mirror's plane in world space: the points x with normal . (x - point) = 0,
/// reflecting on the side `normal` points to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    pub normal: DVec3,
    pub point: DVec3,
}

impl Plane {
    /// Signed distance of `x` from the plane (positive on the reflecting side).
    pub fn distance(&self, x: DVec3) -> f64 {
        self.normal.dot(x - self.point)
    }

    /// `x` mirrored in the plane.
    pub fn mirror(&self, x: DVec3) -> DVec3 {
        x - 2.0 * self.distance(x) * self.normal
    }

    /// The Householder reflection I - 2 n n^T: a direction mirrored.
    pub fn householder(&self) -> DMat3 {
        let n = self.normal;
        DMat3::IDENTITY - 2.0 * DMat3::from_cols(n * n.x, n * n.y, n * n.z)
    }

    /// Whether any point of `bounds` lies strictly on the reflecting side.
    pub fn reaches_front(&self, bounds: &Aabb) -> bool {
        let n = self.normal;
        let far = DVec3::new(
            if n.x >= 0.0 { bounds.max.x } else { bounds.min.x },
            if n.y >= 0.0 { bounds.max.y } else { bounds.min.y },
            if n.z >= 0.0 { bounds.max.z } else { bounds.min.z },
        );
        self.distance(far) > 0.0
    }
}

/// Object `object`'s probe plane when it gets a planar probe: `kind =
/// "planar"` (a flat mesh, checked when the scene was read; the plane faces
/// where its triangles' winding says), or `"auto"` on a flat mirror whose
/// normals are its plane's (`faces::flat_mirror`) and that is not rough.
/// None: a cube probe.
pub fn probe_plane(scene: &Scene, object: usize) -> Option<Plane> {
    let o = &scene.objects[object];
    match o.probe_kind {
        ProbeKind::Cube => None,
        // A rough flat mirror takes a cube probe: only cubes are prefiltered.
        ProbeKind::Auto if o.material.roughness > 0.0 => None,
        ProbeKind::Auto => super::faces::flat_mirror(scene, object).map(|m| Plane {
            normal: m.normal,
            point: m.points[0],
        }),
        ProbeKind::Planar => {
            let (n, c) = scene.meshes[o.mesh].flat_plane().ok()?;
            let normal = (DMat3::from_mat4(o.object_to_world).inverse().transpose() * n).normalize_or_zero();
            (normal != DVec3::ZERO).then(|| Plane {
                normal,
                point: o.object_to_world.transform_point3(c),
            })
        }
    }
}

/// The planar probe's camera: the camera it serves (`viewer`'s eye and
/// world-to-view rotation; the main camera's, or another planar probe's)
/// mirrored in `plane`. Returns its eye (the view origin its draws are
/// relative to), its world-to-view (the viewer's times H: a reflection more),
/// its world-to-clip (for positions relative to that eye) with the near plane
/// on the mirror, and the same without the oblique near plane (whose inverse
/// the sky unprojects with: the oblique matrix sends some directions' near
/// points behind the eye).
///
/// The mirrored world seen from the viewer's eye e is the real world seen
/// from e' = mirror(e) through H = I - 2 n n^T: a point x appears where
/// mirror(x) does, and mirror(x) - e = H (x - e'). So world-to-view is V H
/// with V the viewer's; each H flips handedness (front faces turn
/// clockwise, and back with the next). A point on the mirror projects
/// exactly where the viewer sees it.
pub fn mirrored_camera(scene: &Scene, plane: &Plane, (viewer_eye, viewer_view): (DVec3, DMat3)) -> PlanarCamera {
    let cam = &scene.camera;
    let eye = plane.mirror(viewer_eye);
    let aspect = scene.render.width as f64 / scene.render.height as f64;
    let fov = cam.fov_y.to_radians();
    let view = viewer_view * plane.householder();
    let forward = -view.row(2);
    let depth = DepthRange::for_camera(eye, forward, &scene.bounds());
    let base = view_to_clip(fov, aspect, depth);
    // The mirror plane in this view space: n_v . v - h >= 0 in front, h the
    // distance of the mirrored eye behind the mirror.
    let h = -plane.distance(eye);
    let n_v = view * plane.normal;
    let oblique = oblique_near(base, n_v.extend(-h), fov, aspect);
    let view4 = DMat4::from_mat3(view);
    PlanarCamera {
        eye,
        view,
        world_to_clip: oblique * view4,
        without_oblique: base * view4,
    }
}

/// A planar probe's camera (`mirrored_camera`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanarCamera {
    pub eye: DVec3,
    /// World-to-view rotation and reflections (determinant -1 after an odd
    /// number of reflections: front faces are then clockwise).
    pub view: DMat3,
    pub world_to_clip: DMat4,
    pub without_oblique: DMat4,
}

/// The main camera's eye and world-to-view rotation.
pub fn main_viewer(scene: &Scene) -> (DVec3, DMat3) {
    (scene.camera.eye, DMat3::from_mat4(camera_world_to_view(&scene.camera)))
}

/// `projection` (reversed Z, `view_to_clip`'s) with its near plane moved onto
/// the view-space plane `c` (c . (v, 1) >= 0 is kept), Lengyel's oblique near
/// plane for reversed Z. Clip z becomes w - a (c . v): depth 1 on the plane,
/// and with a = the cosine of the frustum's half-diagonal angle, depth stays
/// at or above 0 over the whole frustum (c . v <= |v| <= depth / a there), so
/// nothing in front of the mirror is far-clipped. Rows x, y and w are unchanged.
pub fn oblique_near(projection: DMat4, c: DVec4, fov_y: f64, aspect: f64) -> DMat4 {
    let c = c / c.truncate().length();
    let t = (fov_y * 0.5).tan();
    let a = 1.0 / (1.0 + t * t * (1.0 + aspect * aspect)).sqrt();
    let mut rows = projection.transpose();
    rows.z_axis = rows.w_axis - c * a;
    rows.transpose()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::RenderOverrides;
    use std::path::Path;

    fn scene(eye: [f64; 3], target: [f64; 3]) -> Scene {
        let text = format!(
            "[camera]\neye = {eye:?}\ntarget = {target:?}\nfov_y = 50.0\n[render]\nwidth = 160\nheight = 100\n\
             [[object]]\nmesh = \"plane\"\nscale = 3.0\nmaterial = {{ kind = \"mirror\" }}\n\
             [[object]]\nmesh = \"sphere\"\ntranslate = [0.3, 0.6, -0.2]\nscale = 0.5\nmaterial = {{ kind = \"lambert\" }}\n"
        );
        Scene::parse(Path::new("planar.toml"), &text, &RenderOverrides::default()).unwrap()
    }

    fn ndc(m: DMat4, x: DVec3) -> DVec3 {
        let c = m * x.extend(1.0);
        c.truncate() / c.w
    }

    #[test]
    fn a_point_on_the_mirror_projects_where_the_main_camera_sees_it() {
        let s = scene([1.0, 2.5, 4.0], [-0.5, 0.0, 0.0]);
        let plane = probe_plane(&s, 0).expect("the plane mesh gets a planar probe");
        assert!((plane.normal - DVec3::Y).length() < 1e-12);
        let c = mirrored_camera(&s, &plane, main_viewer(&s));
        let (eye, oblique, base) = (c.eye, c.world_to_clip, c.without_oblique);
        assert!((eye - DVec3::new(1.0, -2.5, 4.0)).length() < 1e-12);
        assert!(c.view.determinant() < 0.0, "one reflection");
        let main = crate::gpu_scene::view::GpuView::main(&s).world_to_clip.as_dmat4();
        for x in [
            DVec3::new(0.7, 0.0, -1.1),
            DVec3::new(-2.0, 0.0, 1.5),
            DVec3::new(0.0, 0.0, 0.0),
        ] {
            let seen = ndc(main, x - s.camera.eye);
            for m in [oblique, base] {
                let p = ndc(m, x - eye);
                assert!((p.truncate() - seen.truncate()).length() < 1e-6, "{p} against {seen}");
            }
            // On the mirror: the oblique near plane, depth 1.
            assert!((ndc(oblique, x - eye).z - 1.0).abs() < 1e-9);
        }
    }

    #[test]
    fn the_oblique_near_plane_keeps_what_is_in_front_and_clips_what_is_behind() {
        let s = scene([1.0, 2.5, 4.0], [-0.5, 0.0, 0.0]);
        let plane = probe_plane(&s, 0).unwrap();
        let c = mirrored_camera(&s, &plane, main_viewer(&s));
        let (eye, oblique) = (c.eye, c.world_to_clip);
        // The sphere above the mirror, seen in it: a real point x appears
        // where its mirror image does; depth within [0, 1] (kept).
        let front = DVec3::new(0.3, 0.6, -0.2);
        let z = ndc(oblique, front - eye).z;
        assert!(z > 0.0 && z < 1.0, "in front of the mirror: depth {z}");
        // Below the mirror (between it and the mirrored eye): depth above 1, clipped.
        let behind = DVec3::new(0.3, -0.4, -0.2);
        let clip = oblique * (behind - eye).extend(1.0);
        assert!(clip.z > clip.w, "behind the mirror must fail z <= w: {clip}");
        // Far away in front (the frustum's corner direction): depth stays >= 0.
        let corner = c.without_oblique.inverse() * DVec4::new(1.0, 1.0, 0.5, 1.0);
        let dir = (corner.truncate() / corner.w).normalize();
        let far = eye + dir * 1e4;
        let c = oblique * (far - eye).extend(1.0);
        assert!(c.z >= 0.0 && c.w > 0.0, "far corner depth {}", c.z / c.w);
    }

    #[test]
    fn only_flat_meshes_with_the_planes_normals_get_a_plane_by_default() {
        let s = scene([0.0, 3.0, 3.0], [0.0, 0.0, 0.0]);
        assert!(probe_plane(&s, 0).is_some());
        let text = "[camera]\neye = [0.0, 0.0, 5.0]\ntarget = [0.0, 0.0, 0.0]\n\
                    [[object]]\nmesh = \"sphere\"\nmaterial = { kind = \"mirror\" }\n\
                    [[object]]\nmesh = \"plane\"\nmaterial = { kind = \"mirror\" }\nprobe = { kind = \"cube\" }\n";
        let s = Scene::parse(Path::new("k.toml"), text, &RenderOverrides::default()).unwrap();
        assert_eq!(probe_plane(&s, 0), None, "a sphere is curved");
        assert_eq!(probe_plane(&s, 1), None, "kind = \"cube\" asks for a cube");
    }
}
