//! View and projection matrices: the cube-face table, reversed-Z projections and
//! the near/far planes derived from the scene's bounds. Pure math, no Vulkan.

use crate::scene::{Aabb, Camera};
use glam::{DMat4, DVec3, DVec4};

/// Vulkan's cube faces in layer order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CubeFace {
    PosX,
    NegX,
    PosY,
    NegY,
    PosZ,
    NegZ,
}

/// Every cube face, as a mask (bit f: face f in Vulkan's order).
pub const ALL_FACES: u8 = 0b11_1111;

/// The face size of mip `level` of a `size` cube.
pub fn level_size(size: u32, level: u32) -> u32 {
    (size >> level).max(1)
}

impl CubeFace {
    pub const ALL: [CubeFace; 6] = [Self::PosX, Self::NegX, Self::PosY, Self::NegY, Self::PosZ, Self::NegZ];

    pub fn layer(self) -> u32 {
        self as u32
    }

    /// Its bit in a face mask.
    pub fn bit(self) -> u8 {
        1 << self as u8
    }

    pub fn label(self) -> &'static str {
        ["+X", "-X", "+Y", "-Y", "+Z", "-Z"][self as usize]
    }

    /// (forward, up) for a right-handed look-to with a Y-up, unflipped 90 degree
    /// projection, so that the face image matches `texture(samplerCube, dir)`
    /// (see shared/FACTS.md, checked against the spec's face selection table).
    pub fn forward_up(self) -> (DVec3, DVec3) {
        match self {
            Self::PosX => (DVec3::X, DVec3::NEG_Y),
            Self::NegX => (DVec3::NEG_X, DVec3::NEG_Y),
            Self::PosY => (DVec3::Y, DVec3::Z),
            Self::NegY => (DVec3::NEG_Y, DVec3::NEG_Z),
            Self::PosZ => (DVec3::Z, DVec3::NEG_Y),
            Self::NegZ => (DVec3::NEG_Z, DVec3::NEG_Y),
        }
    }

    /// Rotation-only world-to-view of this face for a camera at the origin.
    pub fn world_to_view(self) -> DMat4 {
        let (f, u) = self.forward_up();
        DMat4::look_to_rh(DVec3::ZERO, f, u)
    }
}

/// Near and far planes of a camera at `eye` that must see everything in `bounds`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthRange {
    pub near: f64,
    pub far: f64,
}

/// Ratio far/near allowed at most; reversed-Z D32F keeps its precision far
/// beyond this, but it bounds what a degenerate scene can ask for.
const MAX_DEPTH_RATIO: f64 = 1e7;

impl DepthRange {
    /// The main camera looking along unit `forward`: far reaches the farthest
    /// corner of the scene, near is the smallest view depth of any corner (a
    /// linear function over a box is smallest at a corner; the distance to the
    /// box would be too far for points off the view axis), or a fraction of far
    /// when part of the scene is beside or behind the eye.
    pub fn for_camera(eye: DVec3, forward: DVec3, scene: &Aabb) -> DepthRange {
        let far = scene.farthest_distance(eye) * 1.01;
        let nearest_depth = (0..8)
            .map(|i| {
                let corner = DVec3::new(
                    if i & 1 == 0 { scene.min.x } else { scene.max.x },
                    if i & 2 == 0 { scene.min.y } else { scene.max.y },
                    if i & 4 == 0 { scene.min.z } else { scene.max.z },
                );
                (corner - eye).dot(forward)
            })
            .fold(f64::INFINITY, f64::min);
        let near = (nearest_depth * 0.99).max(far / MAX_DEPTH_RATIO * 10.0);
        DepthRange { near, far }
    }

    /// A probe at the centre of `reflector`: anything outside the reflector's box
    /// lies farther than its smallest half extent along the face's axis (a point in
    /// the +X face has x >= |y|, |z|, and being outside the box means x, |y| or |z|
    /// is beyond its half extent), so a near plane below that clips nothing outside.
    pub fn for_probe(reflector: &Aabb, scene: &Aabb) -> DepthRange {
        // At the centre the box's side decides alone (its offset is exactly 0).
        DepthRange::for_probe_at(reflector, reflector.center(), f64::INFINITY, scene)
    }

    /// A probe at `centre` inside `reflector`'s box, where every point outside
    /// the reflector lies at least `clear` from it: outside the box a point
    /// lies beyond the box's nearest side from `centre` along the face's axis
    /// (as for `for_probe`), inside the box but outside the reflector at least
    /// `clear` away, so at a depth of at least `clear` / sqrt(3) along the
    /// face's axis; half the smaller of the two clips neither.
    pub fn for_probe_at(reflector: &Aabb, centre: DVec3, clear: f64, scene: &Aabb) -> DepthRange {
        let far = scene.farthest_distance(centre) * 1.01;
        let side = (reflector.half_extent() - (centre - reflector.center()).abs()).min_element();
        let near = (side.min(clear) * 0.5).max(far / MAX_DEPTH_RATIO);
        DepthRange { near, far }
    }
}

/// Reversed-Z perspective, right-handed view space looking down -Z, clip depth
/// 1 at `near` and 0 at `far`, Y up (not flipped for Vulkan: the main pass flips
/// with a negative viewport height instead, the probe faces are not flipped).
pub fn view_to_clip(fov_y_rad: f64, aspect: f64, depth: DepthRange) -> DMat4 {
    let f = 1.0 / (fov_y_rad * 0.5).tan();
    let DepthRange { near, far } = depth;
    let a = near / (far - near);
    let b = near * far / (far - near);
    DMat4::from_cols(
        DVec4::new(f / aspect, 0.0, 0.0, 0.0),
        DVec4::new(0.0, f, 0.0, 0.0),
        DVec4::new(0.0, 0.0, a, -1.0),
        DVec4::new(0.0, 0.0, b, 0.0),
    )
}

/// Rotation-only world-to-view of the scene camera (the eye is the origin of
/// the camera-relative world the main pass draws in).
pub fn camera_world_to_view(c: &Camera) -> DMat4 {
    DMat4::look_at_rh(DVec3::ZERO, c.target - c.eye, c.up)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::env::cube_face_coords;

    /// Where a view-space point lands on a face image, as (x, y) in [0, 1] with y down
    /// (row 0 is the first row in memory): the unflipped projection puts NDC -1 at row 0.
    fn face_uv(face: CubeFace, d: DVec3) -> Option<(f64, f64)> {
        let clip = view_to_clip(std::f64::consts::FRAC_PI_2, 1.0, DepthRange { near: 0.1, far: 10.0 })
            * face.world_to_view()
            * d.extend(1.0);
        if clip.w <= 0.0 {
            return None;
        }
        let ndc = clip.truncate() / clip.w;
        if ndc.x.abs() > 1.0 || ndc.y.abs() > 1.0 {
            return None;
        }
        Some((ndc.x * 0.5 + 0.5, ndc.y * 0.5 + 0.5))
    }

    #[test]
    fn face_images_match_cube_sampling() {
        // Fibonacci directions: each must land, on the face Vulkan selects for it,
        // at the texel Vulkan's (s, t) names.
        let n = 5000;
        for i in 0..n {
            let y = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let r = (1.0 - y * y).sqrt();
            let phi = i as f64 * 2.399_963_229_728_653;
            let d = DVec3::new(r * phi.cos(), y, r * phi.sin());
            let (face, s, t) = cube_face_coords(d);
            let (u, v) = face_uv(CubeFace::ALL[face], d).expect("direction inside its face frustum");
            assert!(
                (u - (s * 0.5 + 0.5)).abs() < 1e-9,
                "face {face} dir {d}: u {u} vs s {s}"
            );
            assert!(
                (v - (t * 0.5 + 0.5)).abs() < 1e-9,
                "face {face} dir {d}: v {v} vs t {t}"
            );
        }
    }

    #[test]
    fn reversed_z_maps_near_to_one_and_far_to_zero() {
        let depth = DepthRange { near: 0.5, far: 200.0 };
        let p = view_to_clip(1.0, 1.5, depth);
        let at = |dist: f64| {
            let c = p * DVec4::new(0.0, 0.0, -dist, 1.0);
            c.z / c.w
        };
        assert!((at(0.5) - 1.0).abs() < 1e-12);
        assert!(at(200.0).abs() < 1e-12);
        assert!(at(10.0) > at(20.0), "depth decreases with distance");
    }

    #[test]
    fn a_moved_probes_near_plane_clips_nothing_outside_the_box_or_farther_than_clear() {
        let reflector = Aabb {
            min: DVec3::splat(-1.0),
            max: DVec3::splat(1.0),
        };
        let scene = Aabb {
            min: DVec3::splat(-50.0),
            max: DVec3::splat(50.0),
        };
        let centre = DVec3::new(0.5, 0.0, 0.2);
        let range = DepthRange::for_probe_at(&reflector, centre, 0.5, &scene);
        let depth = |p: DVec3| {
            let (face, _, _) = cube_face_coords((p - centre).normalize());
            -CubeFace::ALL[face].world_to_view().transform_point3(p - centre).z
        };
        // Just past the box's near side (0.5 away), and points 0.5 from the
        // centre in every direction (the worst: along a cube diagonal).
        let mut points = vec![DVec3::new(1.01, 0.0, 0.2)];
        for i in 0..8 {
            let corner = DVec3::new(
                if i & 1 == 0 { -1.0 } else { 1.0 },
                if i & 2 == 0 { -1.0 } else { 1.0 },
                if i & 4 == 0 { -1.0 } else { 1.0 },
            );
            points.push(centre + corner.normalize() * 0.5);
        }
        for p in points {
            assert!(
                depth(p) > range.near,
                "{p} at depth {} clipped by near {}",
                depth(p),
                range.near
            );
        }
        assert!(range.far > scene.farthest_distance(centre));
        // Whichever is nearer decides: `clear` inside the box, the box's side
        // past it.
        let tight = DepthRange::for_probe_at(&reflector, DVec3::ZERO, 0.3, &scene);
        assert!(tight.near <= 0.3 / 3f64.sqrt(), "near {}", tight.near);
        let edge = DVec3::new(0.8, 0.0, 0.0);
        let beside = DepthRange::for_probe_at(&reflector, edge, 0.5, &scene);
        let (face, _, _) = cube_face_coords(DVec3::X);
        let wall = -CubeFace::ALL[face]
            .world_to_view()
            .transform_point3(DVec3::new(0.21, 0.0, 0.0))
            .z;
        assert!(
            wall > beside.near,
            "the box's side at {wall} clipped by near {}",
            beside.near
        );
        // The far plane is reached from where the probe is: in a scene hardly
        // larger than the box, from its edge the far corner is 2.62 away, from
        // its centre 2.08.
        let small = Aabb {
            min: DVec3::splat(-1.2),
            max: DVec3::splat(1.2),
        };
        let reach = DepthRange::for_probe_at(&reflector, edge, 0.5, &small).far;
        assert!(reach > small.farthest_distance(edge), "far {reach}");
        // Unmoved and clear of nothing nearer than the box, it is for_probe's:
        // half the box's half extent.
        assert_eq!(DepthRange::for_probe(&reflector, &scene).near, 0.5);
        assert_eq!(
            DepthRange::for_probe_at(&reflector, DVec3::ZERO, 1.0, &scene),
            DepthRange::for_probe(&reflector, &scene)
        );
    }

    #[test]
    fn probe_near_plane_clips_nothing_outside_the_reflector() {
        let reflector = Aabb {
            min: DVec3::new(-1.0, -0.2, -3.0),
            max: DVec3::new(1.0, 0.2, 3.0),
        };
        let scene = Aabb {
            min: DVec3::splat(-50.0),
            max: DVec3::splat(50.0),
        };
        let range = DepthRange::for_probe(&reflector, &scene);
        // Points just outside the box on every side, seen by the face that holds them.
        for p in [
            DVec3::new(0.0, 0.21, 0.0),
            DVec3::new(1.01, 0.0, 0.0),
            DVec3::new(0.0, 0.0, -3.01),
        ] {
            let (face, _, _) = cube_face_coords(p.normalize());
            let view = CubeFace::ALL[face].world_to_view().transform_point3(p);
            assert!(
                -view.z > range.near,
                "{p} at depth {} clipped by near {}",
                -view.z,
                range.near
            );
        }
        assert!(range.far > scene.farthest_distance(DVec3::ZERO));
    }

    #[test]
    fn camera_near_plane_clips_nothing_in_the_scene() {
        let scene = Aabb {
            min: DVec3::new(-5.0, 0.0, -5.0),
            max: DVec3::new(5.0, 3.0, 5.0),
        };
        let eye = DVec3::new(0.0, 2.0, 20.0);
        let forward = (DVec3::new(3.0, 0.0, 0.0) - eye).normalize();
        let range = DepthRange::for_camera(eye, forward, &scene);
        // Every corner lies between the planes, including the ones off the axis
        // that are nearer in depth than the box is in distance.
        for i in 0..8 {
            let c = DVec3::new(
                if i & 1 == 0 { -5.0 } else { 5.0 },
                if i & 2 == 0 { 0.0 } else { 3.0 },
                if i & 4 == 0 { -5.0 } else { 5.0 },
            );
            let depth = (c - eye).dot(forward);
            assert!(
                depth > range.near && depth < range.far,
                "corner {c} at depth {depth}: {range:?}"
            );
        }
        assert!(range.near < scene.distance_to(eye), "{range:?}");
        let inside = DepthRange::for_camera(DVec3::new(0.0, 1.0, 0.0), DVec3::NEG_Z, &scene);
        assert!(inside.near > 0.0 && inside.near < 1e-4, "{inside:?}");
    }
}
