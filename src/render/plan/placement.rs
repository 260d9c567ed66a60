//! Where the probes are: a cube at each reflector's centre (with lookup
//! "hybrid", a closed convex one's moved toward the camera), or a planar
//! probe's mirrored camera and the footprint its viewer samples.

use super::faces::visible_from_camera;
use super::mirror::{main_viewer, mirrored_camera, probe_plane, PlanarCamera, Plane};
use super::sizing;
use super::types::*;
use crate::gpu_scene::camera::DepthRange;
use crate::scene::{Aabb, Lookup, Mesh, ProbeCenter, Scene, SelfSight, UpdateMode};
use glam::{DMat4, DVec3};

/// The texels of an `extent` image (rows top to bottom) that the mirror
/// `object` covers in the view (`eye`, `world_to_clip` relative to it), two
/// texels of margin for the bilinear lookup; None when a vertex lies behind
/// or near the eye (then the whole image).
pub(super) fn footprint(
    scene: &Scene,
    object: usize,
    (eye, world_to_clip): (DVec3, DMat4),
    extent: (u32, u32),
) -> Option<[u32; 4]> {
    let o = &scene.objects[object];
    let (mut lo, mut hi) = (glam::DVec2::splat(f64::INFINITY), glam::DVec2::splat(f64::NEG_INFINITY));
    for v in &scene.meshes[o.mesh].vertices {
        let x = o
            .object_to_world
            .transform_point3(DVec3::from_array(v.position.map(f64::from)));
        let c = world_to_clip * (x - eye).extend(1.0);
        // Behind or at the eye (or NaN): no footprint.
        if c.w.is_nan() || c.w <= 1e-9 * (x - eye).length() {
            return None;
        }
        let p = glam::DVec2::new(c.x / c.w * 0.5 + 0.5, 0.5 - c.y / c.w * 0.5);
        lo = lo.min(p);
        hi = hi.max(p);
    }
    let (w, h) = (extent.0 as f64, extent.1 as f64);
    let x0 = (lo.x * w - 2.0).floor().clamp(0.0, w);
    let y0 = (lo.y * h - 2.0).floor().clamp(0.0, h);
    let x1 = (hi.x * w + 2.0).ceil().clamp(0.0, w);
    let y1 = (hi.y * h + 2.0).ceil().clamp(0.0, h);
    (x1 > x0 && y1 > y0).then_some([x0 as u32, y0 as u32, x1 as u32, y1 as u32])
}

/// Per reflector with a plane, the camera its planar probe is rendered for
/// and that camera mirrored: the main camera when it sees the mirror's
/// front; else the first planar probe already placed whose camera looks at
/// the mirror's front from in front of its own plane (facing mirrors: the
/// one behind the camera is seen in the other); else the main camera.
#[allow(clippy::type_complexity)]
pub(super) fn planar_cameras(
    scene: &Scene,
    reflectors: &[usize],
    planes: &[Option<Plane>],
) -> Vec<Option<(Option<usize>, PlanarCamera)>> {
    let main = main_viewer(scene);
    let bounds = |p: usize| scene.objects[reflectors[p]].bounds;
    let mut cameras: Vec<Option<(Option<usize>, PlanarCamera)>> = vec![None; planes.len()];
    for (p, plane) in planes.iter().enumerate() {
        if let Some(plane) = plane {
            if plane.distance(scene.camera.eye) > 0.0 && visible_from_camera(scene, &bounds(p)) {
                cameras[p] = Some((None, mirrored_camera(scene, plane, main)));
            }
        }
    }
    // Chains of facing mirrors, one link a pass.
    for _ in 0..planes.len() {
        let mut grew = false;
        for p in 0..planes.len() {
            let (Some(plane), None) = (&planes[p], &cameras[p]) else {
                continue;
            };
            let seen_by = (0..planes.len()).find_map(|q| {
                let (Some(qp), Some((_, qc))) = (&planes[q], &cameras[q]) else {
                    return None;
                };
                (q != p && qp.reaches_front(&bounds(p)) && plane.distance(qc.eye) > 0.0).then_some((q, *qc))
            });
            if let Some((q, qc)) = seen_by {
                cameras[p] = Some((Some(q), mirrored_camera(scene, plane, (qc.eye, qc.view))));
                grew = true;
            }
        }
        if !grew {
            break;
        }
    }
    for (p, plane) in planes.iter().enumerate() {
        if let (Some(plane), None) = (plane, &cameras[p]) {
            cameras[p] = Some((None, mirrored_camera(scene, plane, main)));
        }
    }
    cameras
}

/// How far toward the camera a closed convex mirror's cube probe moves with
/// lookup "hybrid", as a share of the distance from its bounds' centre to its
/// nearest face plane. Measured on the room (160x120, ssaa 4, cube 128,
/// in-mirror against 64 spp, the direction not snapped; README): 0, 0.25,
/// 0.5, 0.75 and 0.9 of the way traced 7.2, 4.6, 2.6, 1.5 and 2.2% of the
/// mirror pixels at 37.50, 38.15, 38.13, 37.87 and 36.75 dB.
/// (Snapped to `DIRECTION_STEPS`' directions, 0.5 measures 37.85 dB and
/// 2.6%.)
pub(super) const TOWARD_VIEWER: f64 = 0.5;

/// Steps of the grid whose surface points give the directions a probe may
/// move in: 2, the 98 directions from a 5x5x5 grid's centre to the points on
/// its surface, at most about 18 degrees from any direction. Measured (as
/// `TOWARD_VIEWER`): the room traces 3.8% of its mirror pixels with the 26
/// directions of a 3x3x3 grid, 2.6% with these, and no less with finer ones.
const DIRECTION_STEPS: i32 = 2;

/// The direction the probe moves in: the nearest to `d` of the directions
/// to `DIRECTION_STEPS`' grid surface, so that a camera moving about the
/// mirror moves the probe (and re-renders it) only when it crosses from one
/// direction's cell into another's.
pub(super) fn snapped_direction(d: DVec3) -> DVec3 {
    let (n, m) = (DIRECTION_STEPS, 2 * DIRECTION_STEPS + 1);
    let mut best = (f64::NEG_INFINITY, DVec3::ZERO);
    for i in 0..m * m * m {
        let v = DVec3::new((i % m - n) as f64, ((i / m) % m - n) as f64, (i / (m * m) - n) as f64);
        if v.abs().max_element() != n as f64 {
            continue;
        }
        let v = v.normalize();
        let score = v.dot(d);
        if score > best.0 {
            best = (score, v);
        }
    }
    best.1
}

/// The distance from `c` to the nearest face plane of a closed convex mesh
/// placed by `object_to_world` (its faces wound outward, as the self test
/// asks; a mirroring transform winds them back); 0 or less where `c` is not
/// inside.
fn inradius_about(mesh: &Mesh, object_to_world: &DMat4, c: DVec3) -> f64 {
    let outward = if object_to_world.determinant() < 0.0 { -1.0 } else { 1.0 };
    let world: Vec<DVec3> = mesh
        .vertices
        .iter()
        .map(|v| object_to_world.transform_point3(DVec3::from_array(v.position.map(f64::from))))
        .collect();
    let mut nearest = f64::INFINITY;
    for t in mesh.indices.chunks_exact(3) {
        let (a, b, d) = (world[t[0] as usize], world[t[1] as usize], world[t[2] as usize]);
        let n = (b - a).cross(d - a);
        let area = n.length();
        // Degenerate (or NaN) triangles have no plane.
        let usable = area > 1e-12 * (b - a).length_squared().max((d - a).length_squared());
        if !usable {
            continue;
        }
        nearest = nearest.min(-outward * (n / area).dot(c - a));
    }
    nearest
}

/// Where a mirror's cube probe is rendered from, and its depth range. The
/// centre of its bounds, except with lookups "hybrid", "box" and "distance"
/// for a closed convex mirror (`[object.probe] center = "auto"`): there the
/// probe moves toward the camera by `TOWARD_VIEWER` of the distance to the
/// mirror's nearest face plane, along `snapped_direction`, so it stays
/// inside the mirror. A hybrid mirror's pixel traces where its reflected
/// ray passes behind something the probe centre sees in front, into what
/// that centre cannot see; the points the camera sees on the mirror face
/// it, and the nearer the centre is to them, the less of what they see is
/// hidden from it. "box" and "distance" place what the mirror shows by its
/// distance from the probe centre (a proxy box, the stored distances), and
/// the nearer the centre is to the points the camera sees, the less that
/// guess is off: moved, their in-mirror PSNR rose 0.2 to 6.2 dB on the
/// shipped scenes with balls, 2 to 6 on most (the room's "distance" 26.03
/// -> 32.27 dB at cube 128; README, "Where the probe is"). "infinite" keeps
/// the centre: it is the environment map as the textbook makes it, the
/// baseline the others are measured against. A concave mirror keeps it too (measured: moving the
/// corner's made it trace 13 -> 20% of its pixels), as does a probe whose
/// faces may keep what they hold when it moves (`update = "once"` or
/// `{ every = N }`, `slice = "faces"`, a `probe_budget`): its faces would
/// show the scene from two places.
pub(super) fn cube_probe_centre(scene: &Scene, reflector: usize, bounds: &Aabb) -> (DVec3, DepthRange) {
    let o = &scene.objects[reflector];
    let b = &o.bounds;
    let c = b.center();
    let unmoved = (c, DepthRange::for_probe(b, bounds));
    let convex = matches!(o.self_sight, Some(SelfSight::ClosedConvex));
    let update = o.probe_update;
    let rendered_whole = matches!(update.mode, UpdateMode::OnChange | UpdateMode::Always)
        && !update.slice_faces
        && scene.render.probe_budget.is_none();
    let moves = matches!(scene.render.lookup, Lookup::Hybrid | Lookup::Box | Lookup::Distance);
    if !moves || o.probe_center != ProbeCenter::Auto || !convex || !rendered_whole {
        return unmoved;
    }
    let inradius = inradius_about(&scene.meshes[o.mesh], &o.object_to_world, c);
    let to_eye = scene.camera.eye - c;
    // Not inside (or NaN), or the camera within the inscribed ball (where
    // the move would reach it).
    let movable = inradius > 0.0 && to_eye.length() > inradius;
    if !movable {
        return unmoved;
    }
    let centre = c + snapped_direction(to_eye) * (TOWARD_VIEWER * inradius);
    (
        centre,
        DepthRange::for_probe_at(b, centre, (1.0 - TOWARD_VIEWER) * inradius, bounds),
    )
}

/// A probe per reflector (in scene order): a cube at its bounds' centre (or
/// moved: `cube_probe_centre`), or a planar probe where its plane and camera
/// say so, each at its mip level.
pub(super) fn place_probes(scene: &Scene, reflectors: &[usize]) -> Vec<ProbePlan> {
    let bounds = scene.bounds();
    let levels = sizing::probe_levels_for(scene, reflectors);
    let planes: Vec<Option<Plane>> = reflectors.iter().map(|&r| probe_plane(scene, r)).collect();
    let cameras = planar_cameras(scene, reflectors, &planes);
    let mut planar_count = 0;
    reflectors
        .iter()
        .zip(&levels)
        .zip(planes.iter().zip(&cameras))
        .map(|((&r, &level), (plane, camera))| {
            let b = &scene.objects[r].bounds;
            let planar = plane.zip(*camera).map(|(plane, (viewer, camera))| {
                planar_count += 1;
                PlanarPlan {
                    index: planar_count - 1,
                    plane,
                    viewer,
                    camera,
                    footprint: None,
                }
            });
            let (centre, depth) = match &planar {
                Some(p) => (p.camera.eye, DepthRange::for_probe(b, &bounds)),
                None => cube_probe_centre(scene, r, &bounds),
            };
            ProbePlan {
                reflector: r,
                centre,
                depth,
                stable_after: None,
                faces: 0,
                level: if planar.is_some() { 0 } else { level },
                planar,
                deferred: false,
            }
        })
        .collect()
}

/// Each planar probe's footprint: the texels its viewer samples, when no
/// other probe sees the mirror.
pub(super) fn planar_footprints(scene: &Scene, probes: &mut [ProbePlan]) {
    let bounces = scene.render.bounces;
    let footprints: Vec<Option<[u32; 4]>> = (0..probes.len())
        .map(|p| {
            let planar = probes[p].planar?;
            // Another probe seeing the mirror searches all of its image
            // (from round 2 on: round 1's mirrors show the environment).
            let viewer = planar.viewer;
            let bounds = &scene.objects[probes[p].reflector].bounds;
            let others = bounces >= 2
                && (0..probes.len())
                    .any(|q| q != p && Some(q) != viewer && probes[q].meets(bounds) & probes[q].faces != 0);
            if others {
                return None;
            }
            let view = match viewer.and_then(|q| probes[q].planar) {
                Some(q) => (q.camera.eye, q.camera.world_to_clip),
                None => (
                    scene.camera.eye,
                    crate::gpu_scene::view::GpuView::main_world_to_clip(scene),
                ),
            };
            footprint(scene, probes[p].reflector, view, scene.render.planar_extent())
        })
        .collect();
    for (probe, f) in probes.iter_mut().zip(footprints) {
        if let Some(planar) = &mut probe.planar {
            planar.footprint = f;
        }
    }
}
