//! Where the probes are: a cube at each reflector's centre, or a planar
//! probe's mirrored camera and the footprint its viewer samples.

use super::faces::visible_from_camera;
use super::mirror::{main_viewer, mirrored_camera, probe_plane, PlanarCamera, Plane};
use super::sizing;
use super::types::*;
use crate::gpu_scene::camera::DepthRange;
use crate::scene::Scene;
use glam::DVec3;

/// The texels of an `extent` image (rows top to bottom) that the mirror
/// `object` covers in the view (`eye`, `world_to_clip` relative to it), two
/// texels of margin for the bilinear lookup; None when a vertex lies behind
/// or near the eye (then the whole image).
pub(super) fn footprint(
    scene: &Scene,
    object: usize,
    (eye, world_to_clip): (DVec3, glam::DMat4),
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

/// A probe per reflector (in scene order): a cube at its bounds' centre, or
/// a planar probe where its plane and camera say so, each at its mip level.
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
            ProbePlan {
                reflector: r,
                centre: planar.map_or(b.center(), |p| p.camera.eye),
                depth: DepthRange::for_probe(b, &bounds),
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
