//! Which cube faces of which probes anything samples, bounded conservatively
//! from each reflector's shape and from who looks at it (pure CPU, used by the
//! frame plan). An over-estimate only costs time; an under-estimate would be a
//! wrong picture, so every bound here errs on the side of more faces.
//!
//! A mirror pixel at x looked at from a point e (the eye, or another probe's
//! centre) samples its probe in the reflected direction r (lookup "infinite"),
//! or in directions from the probe centre c to points x + t r, t >= 0 (lookups
//! "box" and "distance" search along the ray). For a flat mirror the reflected
//! rays are the rays from the mirrored viewer e' through the mirror, so r lies
//! in the cone spanned by the directions from e' to the mirror's vertices, and
//! the points x + t r in the cone spanned by those and by the vertices seen
//! from c. A curved mirror may reflect any direction: all six faces.

use crate::gpu_scene::camera::{camera_world_to_view, view_to_clip, CubeFace};
use crate::gpu_scene::view::main_depth;
use crate::scene::{Aabb, Lookup, Scene};
use glam::{DMat3, DVec3, DVec4};

/// A flat mirror: its world normal (the side it reflects) and world vertices.
#[derive(Debug, Clone, PartialEq)]
pub struct FlatMirror {
    pub normal: DVec3,
    pub points: Vec<DVec3>,
}

/// The object as a flat mirror, when every vertex lies in one plane and every
/// vertex normal is that plane's normal (so the shader reflects off the plane).
pub fn flat_mirror(scene: &Scene, object: usize) -> Option<FlatMirror> {
    let o = &scene.objects[object];
    let mesh = &scene.meshes[o.mesh];
    let first = mesh.vertices.first()?;
    let n = DVec3::from_array(first.normal.map(f64::from)).normalize_or_zero();
    let p0 = DVec3::from_array(first.position.map(f64::from));
    let extent = (mesh.bounds.max - mesh.bounds.min).length().max(1e-12);
    let flat = n != DVec3::ZERO
        && mesh.vertices.iter().all(|v| {
            let p = DVec3::from_array(v.position.map(f64::from));
            let vn = DVec3::from_array(v.normal.map(f64::from)).normalize_or_zero();
            (p - p0).dot(n).abs() <= 1e-6 * extent && vn.dot(n) >= 1.0 - 1e-9
        });
    if !flat {
        return None;
    }
    let normal = (DMat3::from_mat4(o.object_to_world).inverse().transpose() * n).normalize_or_zero();
    let points = mesh
        .vertices
        .iter()
        .map(|v| {
            o.object_to_world
                .transform_point3(DVec3::from_array(v.position.map(f64::from)))
        })
        .collect();
    Some(FlatMirror { normal, points })
}

/// The four edge directions of face `face`'s view pyramid, widened by `margin`
/// (in tangent units) so that a bilinear fetch reaching across a face edge
/// (cube sampling is seamless) still counts the neighbour.
fn face_corners(face: CubeFace, margin: f64) -> [DVec3; 4] {
    let (f, up) = face.forward_up();
    let right = f.cross(up);
    let s = 1.0 + margin;
    [
        f + (right + up) * s,
        f + (right - up) * s,
        f + (-right + up) * s,
        f + (-right - up) * s,
    ]
}

/// True unless a plane through the origin has every generator of `cone` on
/// one side and every corner of the face pyramid on the other (touching
/// allowed): the cones then share no direction but along that plane, and the
/// pyramid was widened by a margin, so the real face shares none. If such a
/// plane exists, one lies at a vertex of the set of them, orthogonal to two
/// generators (of either cone, or one of each): those are the candidates, so
/// a miss only ever adds a face.
fn cone_meets_face(cone: &[DVec3], face: &[DVec3; 4]) -> bool {
    let mut candidates = Vec::new();
    for (i, a) in cone.iter().enumerate() {
        for b in &cone[i + 1..] {
            candidates.push(a.cross(*b));
        }
        for b in face {
            candidates.push(a.cross(*b));
        }
    }
    for (i, a) in face.iter().enumerate() {
        for b in &face[i + 1..] {
            candidates.push(a.cross(*b));
        }
    }
    let tol = 1e-12;
    for w in candidates {
        let len = w.length();
        if len < 1e-12 {
            continue;
        }
        for w in [w / len, -w / len] {
            let cone_side = cone.iter().all(|g| g.dot(w) >= -tol * g.length());
            let face_side = face.iter().all(|g| g.dot(w) <= tol * g.length());
            if cone_side && face_side {
                return false;
            }
        }
    }
    true
}

/// The faces of a probe at `centre` that a flat mirror, looked at from
/// `viewer`, makes its lookup sample. None of them when the viewer is behind
/// the mirror (its back is not drawn).
pub fn flat_mirror_faces(mirror: &FlatMirror, centre: DVec3, viewer: DVec3, lookup: Lookup, margin: f64) -> u8 {
    let side = (viewer - centre).dot(mirror.normal);
    if side <= 0.0 {
        return 0;
    }
    let mirrored = viewer - 2.0 * side * mirror.normal;
    let mut cone: Vec<DVec3> = mirror.points.iter().map(|p| *p - mirrored).collect();
    if lookup != Lookup::Infinite {
        // Points along the reflected rays, seen from the probe centre.
        cone.extend(mirror.points.iter().map(|p| *p - centre).filter(|d| d.length() > 1e-12));
    }
    // The margin must be positive: a pyramid touching the cone along a plane
    // counts as apart.
    let margin = margin.max(1e-6);
    let mut mask = 0;
    for (f, face) in CubeFace::ALL.iter().enumerate() {
        if cone_meets_face(&cone, &face_corners(*face, margin)) {
            mask |= 1 << f;
        }
    }
    mask
}

/// Whether any of `bounds` may be inside the main camera's view: false only
/// when all eight corners lie outside one clip plane.
pub fn visible_from_camera(scene: &Scene, bounds: &Aabb) -> bool {
    let cam = &scene.camera;
    let aspect = scene.render.width as f64 / scene.render.height as f64;
    let world_to_clip = view_to_clip(cam.fov_y.to_radians(), aspect, main_depth(scene)) * camera_world_to_view(cam);
    let corners: Vec<DVec4> = (0..8)
        .map(|i| {
            let c = DVec3::new(
                if i & 1 == 0 { bounds.min.x } else { bounds.max.x },
                if i & 2 == 0 { bounds.min.y } else { bounds.max.y },
                if i & 4 == 0 { bounds.min.z } else { bounds.max.z },
            );
            world_to_clip * (c - cam.eye).extend(1.0)
        })
        .collect();
    let outside = |f: &dyn Fn(&DVec4) -> bool| corners.iter().all(f);
    !(outside(&|p| p.x < -p.w)
        || outside(&|p| p.x > p.w)
        || outside(&|p| p.y < -p.w)
        || outside(&|p| p.y > p.w)
        || outside(&|p| p.z < 0.0)
        || outside(&|p| p.z > p.w))
}

/// The faces of a probe at `centre` whose 90 degree views meet `bounds`. Face
/// +X sees the points with x >= |y| and x >= |z| (relative to the centre); a
/// box holds such a point exactly when its largest x is at least its smallest
/// |y| and its smallest |z| (x, y and z are free to choose apart), likewise for
/// every face. A small margin keeps the test conservative under rounding.
pub fn faces_meeting(centre: DVec3, bounds: &Aabb) -> u8 {
    let lo = bounds.min - centre;
    let hi = bounds.max - centre;
    let margin = 1e-9 * (hi - lo).length().max(1.0);
    // Smallest |v| over [lo, hi] per axis.
    let near = |l: f64, h: f64| {
        if l <= 0.0 && h >= 0.0 {
            0.0
        } else {
            l.abs().min(h.abs())
        }
    };
    let n = [near(lo.x, hi.x), near(lo.y, hi.y), near(lo.z, hi.z)];
    let mut mask = 0;
    for (f, face) in CubeFace::ALL.iter().enumerate() {
        let (forward, _) = face.forward_up();
        let axis = if forward.x != 0.0 {
            0
        } else if forward.y != 0.0 {
            1
        } else {
            2
        };
        // The farthest reach of the box along the face's direction.
        let reach = if forward[axis] > 0.0 { hi[axis] } else { -lo[axis] };
        let others = [(axis + 1) % 3, (axis + 2) % 3];
        if others.iter().all(|&o| reach + margin >= n[o]) && reach + margin >= 0.0 {
            mask |= 1 << f;
        }
    }
    mask
}

#[cfg(test)]
mod tests {
    use super::*;

    fn floor() -> FlatMirror {
        // A 4x4 mirror in y = 0 facing up.
        FlatMirror {
            normal: DVec3::Y,
            points: vec![
                DVec3::new(-2.0, 0.0, -2.0),
                DVec3::new(2.0, 0.0, -2.0),
                DVec3::new(2.0, 0.0, 2.0),
                DVec3::new(-2.0, 0.0, 2.0),
            ],
        }
    }

    #[test]
    fn a_floor_mirror_seen_from_above_samples_only_the_upper_faces() {
        let m = floor();
        // Straight above: the reflected rays go up; infinite lookup: +Y only.
        assert_eq!(
            flat_mirror_faces(&m, DVec3::ZERO, DVec3::new(0.0, 10.0, 0.0), Lookup::Infinite, 0.0),
            0b00_0100
        );
        // Seen from the side and above (+Z, looking down at 45 degrees): +Y
        // and the far side -Z, never the floor's underside.
        let mask = flat_mirror_faces(&m, DVec3::ZERO, DVec3::new(0.0, 3.0, 6.0), Lookup::Infinite, 0.0);
        assert_eq!(mask & 0b00_1000, 0, "-Y is below the mirror: {mask:06b}");
        assert_ne!(mask & 0b10_0000, 0, "the reflection continues to -Z: {mask:06b}");
        // Distance and box lookups search along the rays: the upper half-space, five faces.
        let mask = flat_mirror_faces(&m, DVec3::ZERO, DVec3::new(0.0, 3.0, 6.0), Lookup::Distance, 0.0);
        assert_eq!(mask, 0b11_0111);
        // From below: its back is not drawn, nothing is sampled.
        assert_eq!(
            flat_mirror_faces(&m, DVec3::ZERO, DVec3::new(0.0, -3.0, 0.0), Lookup::Infinite, 0.0),
            0
        );
    }

    #[test]
    fn sampled_faces_cover_every_reflected_direction() {
        // Independent check: reflect rays from the viewer off random points of
        // the mirror, pick the face Vulkan's cube selection would, and demand
        // it in the mask.
        let m = floor();
        let mut seed = 11u64;
        let mut rand = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        let face_of = |d: DVec3| {
            let a = d.abs();
            if a.x >= a.y && a.x >= a.z {
                if d.x > 0.0 {
                    0
                } else {
                    1
                }
            } else if a.y >= a.z {
                if d.y > 0.0 {
                    2
                } else {
                    3
                }
            } else if d.z > 0.0 {
                4
            } else {
                5
            }
        };
        for _ in 0..200 {
            let viewer = DVec3::new(rand() * 8.0, rand().abs() * 6.0 + 0.1, rand() * 8.0);
            let infinite = flat_mirror_faces(&m, DVec3::ZERO, viewer, Lookup::Infinite, 0.0);
            let searched = flat_mirror_faces(&m, DVec3::ZERO, viewer, Lookup::Distance, 0.0);
            for _ in 0..100 {
                let x = DVec3::new(rand() * 2.0, 0.0, rand() * 2.0);
                let v = (x - viewer).normalize();
                let r = v - 2.0 * v.dot(DVec3::Y) * DVec3::Y;
                let f = face_of(r);
                assert!(
                    infinite & (1 << f) != 0,
                    "viewer {viewer:?}: {r:?} is on face {f}, mask {infinite:06b}"
                );
                // The distance search samples points along the ray, from the centre.
                let t = rand().abs() * 20.0;
                let f = face_of(x + r * t);
                assert!(
                    searched & (1 << f) != 0,
                    "viewer {viewer:?}: point at t = {t} on face {f}"
                );
            }
        }
    }

    #[test]
    fn a_mirror_behind_the_camera_is_not_visible() {
        let text = "[camera]\neye = [0.0, 0.0, 5.0]\ntarget = [0.0, 0.0, 0.0]\n[[object]]\nmesh = \"cube\"\nmaterial = { kind = \"unlit\" }\n";
        let scene = Scene::parse(std::path::Path::new("v.toml"), text, &Default::default()).unwrap();
        let ahead = Aabb {
            min: DVec3::splat(-0.5),
            max: DVec3::splat(0.5),
        };
        let behind = Aabb {
            min: DVec3::new(-0.5, -0.5, 8.0),
            max: DVec3::new(0.5, 0.5, 9.0),
        };
        let aside = Aabb {
            min: DVec3::new(40.0, -0.5, -0.5),
            max: DVec3::new(41.0, 0.5, 0.5),
        };
        assert!(visible_from_camera(&scene, &ahead));
        assert!(!visible_from_camera(&scene, &behind));
        assert!(!visible_from_camera(&scene, &aside));
    }

    #[test]
    fn only_flat_meshes_with_one_normal_are_flat_mirrors() {
        let text = "[camera]\neye = [0.0, 0.0, 5.0]\ntarget = [0.0, 0.0, 0.0]\n\
            [[object]]\nmesh = \"plane\"\nrotate = [90.0, 0.0, 0.0]\nmaterial = { kind = \"mirror\" }\n\
            [[object]]\nmesh = \"sphere\"\nmaterial = { kind = \"mirror\" }\n";
        let scene = Scene::parse(std::path::Path::new("f.toml"), text, &Default::default()).unwrap();
        let plane = flat_mirror(&scene, 0).expect("a plane is flat");
        assert!(
            (plane.normal - DVec3::Z).length() < 1e-9,
            "rotated to face +Z: {:?}",
            plane.normal
        );
        assert!(flat_mirror(&scene, 1).is_none(), "a sphere is not flat");
    }
}
