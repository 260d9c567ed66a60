//! Frame planning: what must be drawn this frame, decided on the CPU from the
//! scene and what earlier frames left in the probes (`PlanOptions`): which
//! probes exist, their cameras, which faces anything samples, how many bounce rounds run
//! and which probes each round re-renders, which objects each probe face draws
//! and where each mirror's reflection comes from. Every skip is decided here;
//! the Vulkan passes only record what the plan says.
//!
//! Bounces: round 0 is the environment; in round k every probe that can still
//! change is re-rendered with the other mirrors sampling their round k-1 cubes;
//! the main pass samples the last round. Each probe has two cube images
//! (slots) and every round writes one slot of all the probes it renders while
//! reading the other (round k writes slot (k-1) % 2), so a round never samples
//! what it writes. A probe that is stable after s rounds is rendered in rounds
//! 1..=s+1: both of its slots then hold its final content.

use super::faces::{flat_mirror, flat_mirror_faces, visible_from_camera, FlatMirror};
use super::planar::{main_viewer, mirrored_camera, probe_plane, PlanarCamera, Plane};
use crate::gpu_scene::camera::{CubeFace, DepthRange};
use crate::scene::{Aabb, Lookup, Scene, UpdateMode};
use glam::DVec3;

/// Where a mirror's reflected light comes from in one pass.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reflection {
    /// Not a mirror.
    None,
    /// The environment in the reflected direction (no bounce left).
    Environment,
    /// The cubemap of probe `n` (index into `FramePlan::probes`), as the
    /// previous round left it.
    Probe(usize),
    /// Trace the reflected ray through the scene, with this many more
    /// reflections allowed (lookup "trace": no probes).
    Trace(u32),
}

/// Every cube face, as a mask (bit f: face f in Vulkan's order).
pub const ALL_FACES: u8 = 0b11_1111;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Draw {
    /// Index into `Scene::objects`.
    pub object: usize,
    pub reflection: Reflection,
    /// In a probe render, the faces whose view the object's bounds meet (bit
    /// f: face f); the main pass draws everything (`ALL_FACES`).
    pub faces: u8,
}

/// One dynamic cubemap: a camera at the reflector's centre.
#[derive(Debug, Clone, PartialEq)]
pub struct ProbePlan {
    /// Index into `Scene::objects` of the reflector that samples this probe.
    pub reflector: usize,
    /// Centre of the reflector's world bounds: the probe's camera position.
    pub centre: DVec3,
    pub depth: DepthRange,
    /// Rounds after which more rounds cannot change this probe (None: never,
    /// it sees a cycle of mirrors).
    pub stable_after: Option<u32>,
    /// The faces anything samples this frame (0: nobody sees the reflector,
    /// the probe is not updated).
    pub faces: u8,
    /// The mip level of the probe array it renders into and is sampled at
    /// (0 unless `cube_size = "auto"`, see `sizing`).
    pub level: u32,
    /// A planar probe (src/render/planar.rs): one image from the camera
    /// mirrored in the plane, whose eye is `centre`, and only face bit 0.
    pub planar: Option<PlanarPlan>,
}

/// What a planar probe is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanarPlan {
    /// Its index among the planar probes (its layer in a slot's images).
    pub index: usize,
    pub plane: Plane,
    /// The camera it is rendered for, mirrored: None the main camera (when
    /// it sees the mirror's front, or nobody does), else the planar probe
    /// (plan index) whose image shows the mirror's front: two facing
    /// mirrors, the one behind the camera seen in the other.
    pub viewer: Option<usize>,
    pub camera: PlanarCamera,
    /// The texels to render, `[x0, y0, x1, y1)` in the planar image: the
    /// mirror's footprint in its viewer's view with a margin, when only that
    /// view samples it (the others search the whole image). None: all of it.
    pub footprint: Option<[u32; 4]>,
}

impl ProbePlan {
    /// The faces of this probe whose view may show something in `bounds`:
    /// for a cube the faces whose 90 degree views meet them, for a planar
    /// probe its one image (bit 0) when they reach in front of the mirror.
    pub fn meets(&self, bounds: &Aabb) -> u8 {
        match &self.planar {
            Some(p) => p.plane.reaches_front(bounds) as u8,
            None => faces_meeting(self.centre, bounds),
        }
    }

    /// Every face it has: six, or the one image of a planar probe.
    pub fn all_faces(&self) -> u8 {
        if self.planar.is_some() {
            1
        } else {
            ALL_FACES
        }
    }
}

/// One probe re-rendered in one round: its six faces, in Vulkan's layer order.
#[derive(Debug, Clone, PartialEq)]
pub struct ProbeRender {
    /// Index into `FramePlan::probes`.
    pub probe: usize,
    /// The faces rendered (bit f: face f); the others keep what they held.
    pub faces: u8,
    /// The objects some face draws (never the reflector itself), each with
    /// the faces it meets.
    pub draws: Vec<Draw>,
}

impl ProbeRender {
    pub const FACES: [CubeFace; 6] = CubeFace::ALL;

    /// Draws over the six faces: an object once per face it meets.
    pub fn face_draws(&self) -> usize {
        self.draws.iter().map(|d| d.faces.count_ones() as usize).sum()
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Round {
    /// 1-based: round k shows k levels of mirror-in-mirror.
    pub number: u32,
    /// The slot holding what the previous round left (None in round 1: no
    /// content yet; mirrors then show the environment).
    pub read_slot: Option<usize>,
    /// The slot every render of this round writes.
    pub write_slot: usize,
    pub renders: Vec<ProbeRender>,
}

/// Why the rounds stop where they do.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stop {
    /// `bounces = 0`: plain environment mapping.
    NoBounces,
    /// No mirror in the scene.
    NoMirrors,
    /// All `bounces` rounds are needed (the mirrors see each other).
    AllRounds,
    /// Fewer rounds than `bounces` give the same picture.
    Stable,
    /// `lookup = "trace"`: mirrors trace their rays, no probe is rendered.
    Traced,
    /// No reflector is in view, nor seen by a probe that is: none is updated.
    Unseen,
}

/// The work of one frame: probe renders (a probe in a round), cube faces, and
/// draws as object-and-face pairs (the main pass counts an object once).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Work {
    /// Probe renders a frame that skips nothing would make.
    pub probes_total: usize,
    pub probes_rendered: usize,
    pub faces_rendered: usize,
    pub faces_skipped: usize,
    /// Texels of the faces rendered (each face at its probe's size).
    pub texels_rendered: u64,
    pub draws_issued: usize,
    pub draws_culled: usize,
}

/// What one probe face holds from earlier frames.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FaceRecord {
    /// The signature of the inputs it was rendered for (`face_inputs`).
    pub inputs: u64,
    /// The slots holding that content (bit s: slot s; 0: never rendered).
    pub slots: u8,
}

/// What the probe images hold from earlier frames: per probe and face, the
/// inputs its content was rendered for and the slots holding it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ProbeHistory {
    pub faces: Vec<[FaceRecord; 6]>,
    /// Per probe, the frame that last rendered it.
    pub last_rendered: Vec<Option<u64>>,
}

/// What a plan may skip.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct PlanOptions {
    /// Render everything (`--no-skip`): no culling, no reuse.
    pub no_skip: bool,
    /// What the probes hold, when an earlier frame rendered them.
    pub history: Option<ProbeHistory>,
    /// This frame's number (update modes count frames).
    pub frame: u64,
}

impl PlanOptions {
    /// The history, when it is one of a scene with `probes` probes.
    fn history_for(&self, probes: usize) -> Option<&ProbeHistory> {
        self.history
            .as_ref()
            .filter(|h| h.faces.len() == probes && h.last_rendered.len() == probes)
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct FramePlan {
    pub bounces: u32,
    /// The face size of probe level 0.
    pub cube_size: u32,
    /// The image size of every planar probe.
    pub planar_extent: (u32, u32),
    pub probes: Vec<ProbePlan>,
    /// The rounds to render this frame (none when the probes are reused).
    pub rounds: Vec<Round>,
    /// Rounds the probes' content needs; equals `rounds.len()` unless reused.
    pub planned_rounds: usize,
    /// The probes hold this frame's content already: an earlier frame
    /// rendered them for the same inputs (nothing they see has moved).
    pub reused: bool,
    /// What the probes hold once this frame has run.
    pub history: ProbeHistory,
    pub stop: Stop,
    /// The slot the main pass samples after the last round.
    pub main_read_slot: Option<usize>,
    pub main_draws: Vec<Draw>,
}

/// Rounds after which probe `p` cannot change, from which reflectors each probe
/// sees: 1 when it sees none, else one more than the slowest one it sees;
/// None on a cycle.
fn stable_after(sees: &[Vec<usize>]) -> Vec<Option<u32>> {
    fn visit(p: usize, sees: &[Vec<usize>], state: &mut [u8], memo: &mut [Option<u32>]) -> Option<u32> {
        match state[p] {
            2 => return memo[p],
            1 => return None, // on the current path: a cycle
            _ => {}
        }
        state[p] = 1;
        let mut result = Some(1);
        for &q in &sees[p] {
            result = match (result, visit(q, sees, state, memo)) {
                (Some(a), Some(b)) => Some(a.max(b + 1)),
                _ => None,
            };
        }
        state[p] = 2;
        memo[p] = result;
        result
    }
    let mut state = vec![0u8; sees.len()];
    let mut memo = vec![None; sees.len()];
    (0..sees.len()).map(|p| visit(p, sees, &mut state, &mut memo)).collect()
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

/// Per reflector, the faces of its probe that anything samples this frame: the
/// main camera's view of it, then (bounces >= 2) every probe whose rendered
/// faces meet it, until nothing grows. `no_skip`: every face of every probe.
fn needed_faces(scene: &Scene, probes: &[ProbePlan], no_skip: bool) -> Vec<u8> {
    if no_skip {
        return probes.iter().map(ProbePlan::all_faces).collect();
    }
    let reflectors: Vec<usize> = probes.iter().map(|p| p.reflector).collect();
    let levels: Vec<u32> = probes.iter().map(|p| p.level).collect();
    let lookup = scene.render.lookup;
    // Bilinear fetches reach a texel or two across a face edge.
    let margin: Vec<f64> = levels
        .iter()
        .map(|&l| 4.0 / super::probe::level_size(scene.render.cube_size, l) as f64)
        .collect();
    let bounds: Vec<Aabb> = reflectors.iter().map(|&r| scene.objects[r].bounds).collect();
    // Where each probe's camera is: a cube's centre, a planar probe's mirrored eye.
    let centres: Vec<DVec3> = probes.iter().map(|p| p.centre).collect();
    let flat: Vec<Option<FlatMirror>> = reflectors.iter().map(|&r| flat_mirror(scene, r)).collect();
    let seen_from = |p: usize, viewer: DVec3| match (&probes[p].planar, &flat[p]) {
        // A planar probe is needed whenever its mirror's front is seen.
        (Some(planar), _) => (planar.plane.distance(viewer) > 0.0) as u8,
        (None, Some(m)) => flat_mirror_faces(m, centres[p], viewer, lookup, margin[p]),
        (None, None) => ALL_FACES,
    };
    let mut faces: Vec<u8> = (0..reflectors.len())
        .map(|p| {
            if visible_from_camera(scene, &bounds[p]) {
                seen_from(p, scene.camera.eye)
            } else {
                0
            }
        })
        .collect();
    if scene.render.bounces >= 2 {
        loop {
            let mut grew = false;
            for q in 0..reflectors.len() {
                for p in 0..reflectors.len() {
                    if p != q && probes[q].meets(&bounds[p]) & faces[q] != 0 {
                        let more = faces[p] | seen_from(p, centres[q]);
                        grew |= more != faces[p];
                        faces[p] = more;
                    }
                }
            }
            if !grew {
                break;
            }
        }
    }
    faces
}

/// The texels of an `extent` image (rows top to bottom) that the mirror
/// `object` covers in the view (`eye`, `world_to_clip` relative to it), two
/// texels of margin for the bilinear lookup; None when a vertex lies behind
/// or near the eye (then the whole image).
fn footprint(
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
fn planar_cameras(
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

/// What a probe face's content depends on, as a signature to compare across
/// frames. An *independent* face meets no other reflector: its content is a
/// function of the objects its view meets (poses and materials), the probe's
/// own pose and depth range, and the settings, and it is the same in every
/// round. A *dependent* face shows other mirrors, whose content follows every
/// pose in the scene through the rounds: its signature covers all objects.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct FaceInputs {
    inputs: u64,
    independent: bool,
}

fn signature(parts: &[u64]) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    parts.hash(&mut h);
    h.finish()
}

/// The environment's signature: its colour, or its images' bytes hashed
/// directly (formatting half a million bytes every frame would cost more
/// than the plan).
fn environment_signature(env: &crate::scene::Environment) -> u64 {
    use crate::scene::Environment;
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    match env {
        Environment::Color(c) => c.to_array().map(f64::to_bits).hash(&mut h),
        Environment::Equirect(image) => (image.width, image.height, &image.rgba8).hash(&mut h),
        Environment::Faces(faces) => {
            for image in faces {
                (image.width, image.height, &image.rgba8).hash(&mut h);
            }
        }
    }
    h.finish()
}

fn debug_signature(value: &impl std::fmt::Debug) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    format!("{value:?}").hash(&mut h);
    h.finish()
}

/// Per probe and face, what its content depends on (see `FaceInputs`). The
/// camera is not among the inputs: probe content does not depend on it.
fn face_inputs(scene: &Scene, probes: &[ProbePlan]) -> Vec<[FaceInputs; 6]> {
    // Materials, lights and the environment are fixed for a renderer's life;
    // hashing them with the settings keeps a changed one from being missed.
    let settings = signature(&[
        debug_signature(&scene.render),
        environment_signature(&scene.environment),
        debug_signature(&scene.lights),
    ]);
    let objects: Vec<u64> = scene.objects.iter().map(debug_signature).collect();
    // Every probe's level too: a mirror in view shows its probe at its level.
    let levels: Vec<u64> = probes.iter().map(|p| p.level as u64).collect();
    // A planar probe follows the camera, and so does any face showing its mirror.
    let camera = if probes.iter().any(|p| p.planar.is_some()) {
        debug_signature(&(
            scene.camera.eye,
            scene.camera.target,
            scene.camera.up,
            scene.camera.fov_y,
        ))
    } else {
        0
    };
    let everything = signature(&[&[settings, u64::MAX, camera][..], &objects, &levels].concat());
    probes
        .iter()
        .map(|probe| {
            let own = [
                settings,
                probe.reflector as u64,
                objects[probe.reflector],
                probe.depth.near.to_bits(),
                probe.depth.far.to_bits(),
                probe.level as u64,
                probe.centre.x.to_bits(),
                probe.centre.y.to_bits(),
                probe.centre.z.to_bits(),
                if probe.planar.is_some() { camera } else { 0 },
                debug_signature(&probe.planar.map(|p| p.footprint)),
            ];
            let mut parts: [Vec<u64>; 6] = std::array::from_fn(|_| own.to_vec());
            let mut independent = [true; 6];
            for (i, o) in scene.objects.iter().enumerate() {
                if i == probe.reflector {
                    continue;
                }
                let meets = probe.meets(&o.bounds);
                for f in 0..6 {
                    if meets & (1 << f) != 0 {
                        parts[f].extend([i as u64, objects[i]]);
                        independent[f] &= !o.is_reflector();
                    }
                }
            }
            std::array::from_fn(|f| FaceInputs {
                inputs: if independent[f] {
                    signature(&parts[f])
                } else {
                    everything
                },
                independent: independent[f],
            })
        })
        .collect()
}

/// The faces of one probe a frame renders, by how many rounds they need.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
struct Due {
    /// Rendered in every round the probe needs (they show other mirrors).
    every_round: u8,
    /// The same in every round: rendered in the first two only (one per
    /// slot), or the first when there is one.
    first_rounds: u8,
}

/// Per probe, the faces to render this frame. Static probes stay: content does
/// not depend on the camera, so "on-change" faces (the default) are rendered
/// when they are needed now and do not hold content for their current inputs.
/// An independent face is decided alone. Dependent faces read the other
/// probes' rounds of the same frame, so they are rendered together: all of
/// them when any one is due. The other modes trade that exactness for time:
/// "always" every frame, "once" the first time, "every N" N frames after the
/// last; `slice = "faces"` one face a frame in turn after the first render.
fn faces_this_frame(
    scene: &Scene,
    probes: &[ProbePlan],
    options: &PlanOptions,
    inputs: &[[FaceInputs; 6]],
    round_count: u32,
) -> Vec<Due> {
    if options.no_skip {
        return probes
            .iter()
            .map(|p| Due {
                every_round: p.all_faces(),
                first_rounds: 0,
            })
            .collect();
    }
    let history = options.history_for(probes.len());
    let last = |p: usize| history.and_then(|h| h.last_rendered[p]);
    // The slots a face's content is read from this frame.
    let wanted_slots = if round_count >= 2 { 0b11 } else { 0b01 };
    let held = |p: usize, f: usize| {
        history.is_some_and(|h| {
            let r = h.faces[p][f];
            r.inputs == inputs[p][f].inputs && r.slots & wanted_slots == wanted_slots
        })
    };
    let mask = |p: usize, independent: bool| {
        (0..6)
            .filter(|&f| inputs[p][f].independent == independent)
            .fold(0u8, |m, f| m | 1 << f)
    };
    let stale = |p: usize| (0..6).filter(|&f| !held(p, f)).fold(0u8, |m, f| m | 1 << f);
    let on_change = |p: usize| scene.objects[probes[p].reflector].probe_update.mode == UpdateMode::OnChange;
    let dependent_due = (0..probes.len()).any(|p| on_change(p) && probes[p].faces & mask(p, false) & stale(p) != 0);
    let frame = options.frame;
    (0..probes.len())
        .map(|p| {
            let probe = &probes[p];
            let update = scene.objects[probe.reflector].probe_update;
            let faces = match update.mode {
                UpdateMode::OnChange => {
                    let dependent = if dependent_due { mask(p, false) } else { 0 };
                    probe.faces & (dependent | (mask(p, true) & stale(p)))
                }
                UpdateMode::Always => probe.faces,
                UpdateMode::Once if last(p).is_none() => probe.faces,
                UpdateMode::Every(n) if last(p).is_none_or(|l| frame >= l + n as u64) => probe.faces,
                _ => 0,
            };
            let faces = match update.slice_faces && last(p).is_some() {
                true => faces & (1 << (frame % 6)),
                false => faces,
            };
            Due {
                every_round: faces & mask(p, false),
                first_rounds: faces & mask(p, true),
            }
        })
        .collect()
}

impl FramePlan {
    /// The plan with every skip on and no earlier frame to reuse.
    pub fn new(scene: &Scene) -> FramePlan {
        FramePlan::with_options(
            scene,
            &PlanOptions {
                no_skip: scene.render.no_skip,
                history: None,
                frame: 0,
            },
        )
    }

    pub fn with_options(scene: &Scene, options: &PlanOptions) -> FramePlan {
        let bounds = scene.bounds();
        let bounces = scene.render.bounces;
        let reflectors: Vec<usize> = scene.reflectors().collect();
        let probe_of = |object: usize| reflectors.iter().position(|&r| r == object);
        let levels = super::sizing::probe_levels_for(scene, &reflectors);
        let planes: Vec<Option<Plane>> = reflectors.iter().map(|&r| probe_plane(scene, r)).collect();
        let cameras = planar_cameras(scene, &reflectors, &planes);
        let mut planar_count = 0;
        let mut probes: Vec<ProbePlan> = reflectors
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
                }
            })
            .collect();
        let faces = needed_faces(scene, &probes, options.no_skip);
        // Probe q sees reflector p when p meets a face of q that is rendered.
        let sees: Vec<Vec<usize>> = (0..probes.len())
            .map(|q| {
                (0..probes.len())
                    .filter(|&p| p != q && probes[q].meets(&scene.objects[probes[p].reflector].bounds) & faces[q] != 0)
                    .collect()
            })
            .collect();
        let stable = stable_after(&sees);
        for ((probe, faces), stable_after) in probes.iter_mut().zip(faces).zip(stable) {
            probe.faces = faces;
            probe.stable_after = stable_after;
        }
        if !options.no_skip {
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
        let needed = probes
            .iter()
            .filter(|p| p.faces != 0)
            .map(|p| p.stable_after.unwrap_or(u32::MAX))
            .max()
            .unwrap_or(0);
        // --no-skip renders every round `bounces` asks for, even those that
        // cannot change the picture (the reference the round count is checked
        // against).
        let round_count = if options.no_skip && needed > 0 {
            bounces
        } else {
            bounces.min(needed)
        };
        let traced = scene.render.lookup == Lookup::Trace;
        let stop = match (bounces, reflectors.len()) {
            (0, _) => Stop::NoBounces,
            (_, 0) => Stop::NoMirrors,
            _ if traced => Stop::Traced,
            _ if needed == 0 => Stop::Unseen,
            _ if round_count < bounces => Stop::Stable,
            _ => Stop::AllRounds,
        };
        let round_count = if traced { 0 } else { round_count };
        if bounces == 0 || traced {
            probes.clear();
        }

        let inputs = face_inputs(scene, &probes);
        let due = faces_this_frame(scene, &probes, options, &inputs, round_count);
        let mut rounds = Vec::new();
        let mut planned_renders = 0;
        for number in 1..=round_count {
            let read_slot = (number >= 2).then_some(number as usize % 2);
            let needs_round = |p: usize| {
                probes[p].faces != 0 && (options.no_skip || probes[p].stable_after.is_none_or(|s| number <= s + 1))
            };
            planned_renders += (0..probes.len()).filter(|&p| needs_round(p)).count();
            let renders: Vec<ProbeRender> = (0..probes.len())
                .filter(|&p| needs_round(p))
                .filter_map(|p| {
                    let d = due[p];
                    let rendered = d.every_round | if number <= 2 { d.first_rounds } else { 0 };
                    let probe = &probes[p];
                    let draws: Vec<Draw> = scene
                        .objects
                        .iter()
                        .enumerate()
                        // The reflector is never in its own probe: its camera sits inside it.
                        .filter(|(i, _)| *i != probes[p].reflector)
                        .map(|(i, o)| Draw {
                            object: i,
                            reflection: match (o.is_reflector(), probe_of(i)) {
                                (false, _) => Reflection::None,
                                (true, Some(q)) if read_slot.is_some() => Reflection::Probe(q),
                                (true, _) => Reflection::Environment,
                            },
                            faces: if options.no_skip {
                                probe.all_faces()
                            } else {
                                probe.meets(&o.bounds) & rendered
                            },
                        })
                        // An object no face sees is not drawn at all.
                        .filter(|d| d.faces != 0)
                        .collect();
                    (rendered != 0).then_some(ProbeRender {
                        probe: p,
                        faces: rendered,
                        draws,
                    })
                })
                .collect();
            rounds.push(Round {
                number,
                read_slot,
                write_slot: (number as usize - 1) % 2,
                renders,
            });
        }
        let main_read_slot = rounds.last().map(|r| r.write_slot);
        let main_draws = scene
            .objects
            .iter()
            .enumerate()
            .map(|(i, o)| Draw {
                object: i,
                reflection: match (o.is_reflector(), probe_of(i)) {
                    (false, _) => Reflection::None,
                    (true, _) if traced && bounces > 0 => Reflection::Trace(bounces - 1),
                    (true, Some(p)) if main_read_slot.is_some() => Reflection::Probe(p),
                    (true, _) => Reflection::Environment,
                },
                faces: ALL_FACES,
            })
            .collect();
        let planned_rounds = rounds.len();
        let reused = planned_renders > 0 && rounds.iter().all(|r| r.renders.is_empty());
        if reused {
            rounds.clear();
        }
        let kept = options.history_for(probes.len());
        let history = ProbeHistory {
            faces: (0..probes.len())
                .map(|p| {
                    std::array::from_fn(|f| {
                        let slots = rounds
                            .iter()
                            .filter(|r| r.renders.iter().any(|x| x.probe == p && x.faces & (1 << f) != 0))
                            .fold(0u8, |m, r| m | 1 << r.write_slot);
                        match (slots, kept) {
                            (0, Some(h)) => h.faces[p][f],
                            (0, None) => FaceRecord::default(),
                            _ => FaceRecord {
                                inputs: inputs[p][f].inputs,
                                slots,
                            },
                        }
                    })
                })
                .collect(),
            last_rendered: (0..probes.len())
                .map(|p| {
                    if rounds.iter().any(|r| r.renders.iter().any(|x| x.probe == p)) {
                        Some(options.frame)
                    } else {
                        kept.and_then(|h| h.last_rendered[p])
                    }
                })
                .collect(),
        };
        FramePlan {
            bounces,
            cube_size: scene.render.cube_size,
            planar_extent: scene.render.planar_extent(),
            probes,
            rounds,
            planned_rounds,
            reused,
            history,
            stop,
            main_read_slot,
            main_draws,
        }
    }

    /// Probes that are planar (each a layer of the planar images per slot).
    pub fn planar_count(&self) -> usize {
        self.probes.iter().filter(|p| p.planar.is_some()).count()
    }

    /// Cube images each probe needs: two once a second round runs.
    pub fn slot_count(&self) -> usize {
        if self.planned_rounds >= 2 {
            2
        } else {
            1
        }
    }

    /// Cube faces rendered this frame, over all rounds.
    pub fn face_count(&self) -> usize {
        self.work(crate::scene::Strategy::PerFace, self.rounds.len())
            .faces_rendered
    }

    /// Every probe render of the frame in recording order, with its round.
    pub fn renders(&self) -> impl Iterator<Item = (&Round, &ProbeRender)> + '_ {
        self.rounds.iter().flat_map(|r| r.renders.iter().map(move |p| (r, p)))
    }

    /// What this frame renders and skips against a frame that skips nothing,
    /// when its first `rounds_run` rounds run (fewer with `converge`), for
    /// probes drawn with `strategy` (multiview draws an object into every
    /// face of its pass once it meets any).
    pub fn work(&self, strategy: crate::scene::Strategy, rounds_run: usize) -> Work {
        let objects = self.main_draws.len();
        // A frame that skips nothing renders every probe in every round it needs.
        let total = self.probes.len() * self.planned_rounds;
        // Faces a frame that skips nothing renders: six a cube, one a planar probe.
        let total_faces: usize = self
            .probes
            .iter()
            .map(|p| p.all_faces().count_ones() as usize)
            .sum::<usize>()
            * self.planned_rounds;
        let renders = || self.rounds[..rounds_run].iter().flat_map(|r| r.renders.iter());
        let rendered = renders().count();
        let faces: usize = renders().map(|r| r.faces.count_ones() as usize).sum();
        let texels: u64 = renders()
            .map(|r| {
                let probe = &self.probes[r.probe];
                let texels = match probe.planar {
                    Some(PlanarPlan {
                        footprint: Some([x0, y0, x1, y1]),
                        ..
                    }) => (x1 - x0) as u64 * (y1 - y0) as u64,
                    Some(_) => self.planar_extent.0 as u64 * self.planar_extent.1 as u64,
                    None => (super::probe::level_size(self.cube_size, probe.level) as u64).pow(2),
                };
                r.faces.count_ones() as u64 * texels
            })
            .sum();
        let mut issued = objects;
        let mut candidates = objects;
        for r in renders() {
            candidates += objects.saturating_sub(1) * self.probes[r.probe].all_faces().count_ones() as usize;
            issued += match strategy {
                crate::scene::Strategy::Multiview => r.draws.len() * r.faces.count_ones() as usize,
                _ => r.face_draws(),
            };
        }
        Work {
            probes_total: total,
            probes_rendered: rendered,
            faces_rendered: faces,
            faces_skipped: total_faces - faces,
            texels_rendered: texels,
            draws_issued: issued,
            draws_culled: candidates - issued,
        }
    }

    /// What the log says about the rounds.
    pub fn describe(&self) -> String {
        if self.reused {
            return format!(
                "{} probe(s) kept from an earlier frame: nothing they see moved, so their {} round(s) were not rendered again",
                self.probes.len(),
                self.planned_rounds
            );
        }
        let n = self.rounds.len();
        match self.stop {
            Stop::NoBounces => "bounces = 0: no probe rendered, mirrors show the environment".into(),
            Stop::NoMirrors => "no mirror in the scene: no probe rendered".into(),
            Stop::Traced => format!(
                "lookup = trace: no probe rendered, mirror pixels trace up to {} reflection(s)",
                self.bounces
            ),
            Stop::AllRounds => format!("{n} round(s), as bounces = {} asks", self.bounces),
            Stop::Unseen => "no mirror is in view: no probe rendered".into(),
            Stop::Stable if self.probes.len() == 1 => format!(
                "{n} round(s) of bounces = {}: a single reflector, so later rounds would be identical",
                self.bounces
            ),
            Stop::Stable => format!(
                "{n} round(s) of bounces = {}: no reflector sees another, so later rounds would be identical",
                self.bounces
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{RenderOverrides, Scene};
    use std::path::Path;

    fn scene(text: &str, bounces: i64) -> Scene {
        let o = RenderOverrides {
            bounces: Some(bounces),
            ..Default::default()
        };
        Scene::parse(Path::new("plan.toml"), text, &o).unwrap()
    }

    const TWO_MIRRORS: &str = r#"
        [camera]
        eye = [0.0, 0.0, 8.0]
        target = [0.0, 0.0, 0.0]
        [[object]]
        name = "left"
        mesh = "sphere"
        translate = [-2.0, 0.0, 0.0]
        material = { kind = "mirror" }
        [[object]]
        name = "box"
        mesh = "cube"
        scale = 0.5
        material = { kind = "unlit", color = [1.0, 0.0, 0.0] }
        [[object]]
        name = "right"
        mesh = "sphere"
        translate = [2.0, 1.0, 0.0]
        material = { kind = "mirror" }
    "#;

    #[test]
    fn one_bounce_renders_each_probe_once_without_itself() {
        let plan = FramePlan::new(&scene(TWO_MIRRORS, 1));
        assert_eq!(plan.probes.len(), 2);
        assert_eq!(plan.rounds.len(), 1);
        assert_eq!(plan.face_count(), 12);
        for (round, render) in plan.renders() {
            assert_eq!(round.read_slot, None);
            let reflector = plan.probes[render.probe].reflector;
            assert!(
                render.draws.iter().all(|d| d.object != reflector),
                "reflector in its own probe"
            );
            assert_eq!(render.draws.len(), 2);
            assert!(render.draws.iter().all(|d| d.faces != 0));
            for d in &render.draws {
                let expected = if d.object == 1 {
                    Reflection::None
                } else {
                    Reflection::Environment
                };
                assert_eq!(
                    d.reflection, expected,
                    "with one bounce another mirror shows the environment"
                );
            }
        }
        assert_eq!(plan.probes[1].centre, DVec3::new(2.0, 1.0, 0.0));
        assert_eq!(
            plan.main_draws.iter().map(|d| d.reflection).collect::<Vec<_>>(),
            vec![Reflection::Probe(0), Reflection::None, Reflection::Probe(1)]
        );
        assert_eq!(plan.stop, Stop::AllRounds);
    }

    #[test]
    fn zero_bounces_renders_no_probe() {
        let plan = FramePlan::new(&scene(TWO_MIRRORS, 0));
        assert!(plan.probes.is_empty() && plan.rounds.is_empty());
        assert_eq!(plan.stop, Stop::NoBounces);
        assert_eq!(plan.main_draws[0].reflection, Reflection::Environment);
        assert_eq!(plan.main_draws[2].reflection, Reflection::Environment);
    }

    #[test]
    fn facing_mirrors_run_every_round_ping_ponging_slots() {
        let plan = FramePlan::new(&scene(TWO_MIRRORS, 32));
        assert_eq!(plan.rounds.len(), 32);
        assert_eq!(plan.stop, Stop::AllRounds);
        for (k, round) in plan.rounds.iter().enumerate() {
            assert_eq!(round.renders.len(), 2);
            assert_ne!(Some(round.write_slot), round.read_slot, "a round reads what it writes");
            for r in &round.renders {
                let other = r.draws.iter().find(|d| d.object != 1).unwrap();
                let expected = if k == 0 {
                    Reflection::Environment
                } else {
                    Reflection::Probe(1 - r.probe)
                };
                assert_eq!(other.reflection, expected, "round {}", round.number);
            }
        }
        assert_eq!(plan.main_read_slot, Some(1));
        // Each probe's +X or -X face sees the other mirror; its five other
        // faces show the same in every round: one render per slot is enough.
        for round in &plan.rounds {
            let wanted = if round.number <= 2 {
                [ALL_FACES; 2]
            } else {
                [0b01, 0b10]
            };
            let faces: Vec<u8> = round.renders.iter().map(|r| r.faces).collect();
            assert_eq!(faces, wanted, "round {}", round.number);
        }
        assert_eq!(plan.face_count(), 2 * 12 + 30 * 2);
        let all = FramePlan::with_options(
            &scene(TWO_MIRRORS, 32),
            &PlanOptions {
                no_skip: true,
                history: None,
                frame: 0,
            },
        );
        assert_eq!(all.face_count(), 32 * 12, "--no-skip renders every face in every round");
    }

    #[test]
    fn a_single_reflector_needs_one_round() {
        let text = TWO_MIRRORS.replace(
            "kind = \"mirror\" }\n        [[object]]\n        name = \"box\"",
            "kind = \"unlit\" }\n        [[object]]\n        name = \"box\"",
        );
        let plan = FramePlan::new(&scene(&text, 18));
        assert_eq!(plan.probes.len(), 1);
        assert_eq!(plan.rounds.len(), 1);
        assert_eq!(plan.stop, Stop::Stable);
        assert!(plan.describe().contains("a single reflector"), "{}", plan.describe());
        assert_eq!(plan.main_draws[2].reflection, Reflection::Probe(0));
    }

    #[test]
    fn tracing_renders_no_probe() {
        let mut s = scene(TWO_MIRRORS, 3);
        s.render.lookup = Lookup::Trace;
        let plan = FramePlan::new(&s);
        assert!(plan.probes.is_empty() && plan.rounds.is_empty());
        assert_eq!(plan.stop, Stop::Traced);
        assert_eq!(plan.main_draws[0].reflection, Reflection::Trace(2));
        assert_eq!(plan.main_draws[1].reflection, Reflection::None);
    }

    #[test]
    fn stability_follows_what_each_probe_sees() {
        // 0 sees 1, 1 sees 2, 2 sees nothing: stable after 3, 2, 1 rounds.
        assert_eq!(
            stable_after(&[vec![1], vec![2], vec![]]),
            vec![Some(3), Some(2), Some(1)]
        );
        // A cycle between 0 and 1 never settles; 2 watching them neither.
        assert_eq!(stable_after(&[vec![1], vec![0], vec![0]]), vec![None, None, None]);
    }

    #[test]
    fn each_round_reads_the_slot_the_round_before_wrote() {
        let plan = FramePlan::new(&scene(TWO_MIRRORS, 3));
        let slots: Vec<_> = plan.rounds.iter().map(|r| (r.read_slot, r.write_slot)).collect();
        assert_eq!(slots, vec![(None, 0), (Some(0), 1), (Some(1), 0)]);
        assert_eq!(plan.main_read_slot, Some(0));
    }

    #[test]
    fn faces_meeting_follows_the_face_pyramids() {
        let c = DVec3::ZERO;
        let unit = |x: f64, y: f64, z: f64| Aabb {
            min: DVec3::new(x, y, z) - 0.1,
            max: DVec3::new(x, y, z) + 0.1,
        };
        // Straight along each axis: that face only.
        assert_eq!(faces_meeting(c, &unit(5.0, 0.0, 0.0)), 0b00_0001);
        assert_eq!(faces_meeting(c, &unit(-5.0, 0.0, 0.0)), 0b00_0010);
        assert_eq!(faces_meeting(c, &unit(0.0, 5.0, 0.0)), 0b00_0100);
        assert_eq!(faces_meeting(c, &unit(0.0, -5.0, 0.0)), 0b00_1000);
        assert_eq!(faces_meeting(c, &unit(0.0, 0.0, 5.0)), 0b01_0000);
        assert_eq!(faces_meeting(c, &unit(0.0, 0.0, -5.0)), 0b10_0000);
        // On the +X/+Y edge: both faces.
        assert_eq!(faces_meeting(c, &unit(5.0, 5.0, 0.0)), 0b00_0101);
        // A box around the probe: every face.
        let around = Aabb {
            min: DVec3::splat(-1.0),
            max: DVec3::splat(1.0),
        };
        assert_eq!(faces_meeting(c, &around), ALL_FACES);
        // A floor under the probe, wide: -Y and the four side faces.
        let floor = Aabb {
            min: DVec3::new(-10.0, -1.01, -10.0),
            max: DVec3::new(10.0, -0.99, 10.0),
        };
        assert_eq!(faces_meeting(c, &floor), ALL_FACES & !0b00_0100);
    }

    #[test]
    fn faces_meeting_agrees_with_the_cube_face_of_every_point() {
        // Independent check: the face Vulkan's selection picks for random points
        // in a box must be in the box's mask.
        let mut seed = 7u64;
        let mut rand = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        for _ in 0..300 {
            let c = DVec3::new(rand(), rand(), rand()) * 3.0;
            let a = DVec3::new(rand(), rand(), rand()) * 5.0;
            let b = a + DVec3::new(rand().abs(), rand().abs(), rand().abs()) * 2.0;
            let bounds = Aabb { min: a, max: b };
            let mask = faces_meeting(c, &bounds);
            for _ in 0..50 {
                let t = DVec3::new(rand().abs(), rand().abs(), rand().abs());
                let d = a + (b - a) * t - c;
                let (ax, ay, az) = (d.x.abs(), d.y.abs(), d.z.abs());
                let face = if ax >= ay && ax >= az {
                    if d.x > 0.0 {
                        0
                    } else {
                        1
                    }
                } else if ay >= az {
                    if d.y > 0.0 {
                        2
                    } else {
                        3
                    }
                } else if d.z > 0.0 {
                    4
                } else {
                    5
                };
                assert!(
                    mask & (1 << face) != 0,
                    "point {d:?} is on face {face}, mask {mask:06b}"
                );
            }
        }
    }

    #[test]
    fn probes_are_reused_when_no_pose_changed_and_never_without_skipping() {
        let s = scene(TWO_MIRRORS, 2);
        let first = FramePlan::new(&s);
        assert!(!first.reused && first.rounds.len() == 2);
        let keep = |no_skip: bool| PlanOptions {
            no_skip,
            history: Some(first.history.clone()),
            frame: 1,
        };
        let again = FramePlan::with_options(&s, &keep(false));
        assert!(again.reused && again.rounds.is_empty());
        assert_eq!(again.main_read_slot, first.main_read_slot);
        assert_eq!(
            again.main_draws, first.main_draws,
            "the main pass samples the kept probes"
        );
        assert_eq!(
            (again.probes.len(), again.planned_rounds),
            (first.probes.len(), first.planned_rounds)
        );
        assert_eq!(again.history, first.history);
        let forced = FramePlan::with_options(&s, &keep(true));
        assert!(!forced.reused && forced.rounds.len() == 2);
        // A moved object: re-render.
        let mut moved = s.clone();
        moved.objects[1].object_to_world.w_axis.x += 0.5;
        let plan = FramePlan::with_options(&moved, &keep(false));
        assert!(!plan.reused && plan.rounds.len() == 2);
        // A moved camera alone does not count (spheres: every face is needed anyway).
        let mut looked = s.clone();
        looked.camera.eye.x += 3.0;
        assert!(FramePlan::with_options(&looked, &keep(false)).reused);
    }

    #[test]
    fn a_moved_object_re_renders_the_faces_that_meet_it_and_those_showing_mirrors() {
        let text = r#"
            [camera]
            eye = [-5.0, 0.0, 30.0]
            target = [-5.0, 0.0, 0.0]
            [[object]]
            name = "a"
            mesh = "sphere"
            material = { kind = "mirror" }
            [[object]]
            name = "b"
            mesh = "sphere"
            translate = [-10.0, 0.0, 0.0]
            material = { kind = "mirror" }
            [[object]]
            name = "east"
            mesh = "cube"
            translate = [5.0, 0.0, 0.0]
            scale = 0.3
            material = { kind = "unlit" }
            [[object]]
            name = "south"
            mesh = "cube"
            translate = [0.0, 0.0, 5.0]
            scale = 0.3
            material = { kind = "unlit" }
        "#;
        let s = scene(text, 2);
        let first = FramePlan::new(&s);
        assert!(first.probes.iter().all(|p| p.faces == ALL_FACES));
        let next = |s: &Scene| {
            let plan = FramePlan::with_options(
                s,
                &PlanOptions {
                    no_skip: false,
                    history: Some(first.history.clone()),
                    frame: 1,
                },
            );
            let mut faces = [0u8; 2];
            for (_, r) in plan.renders() {
                faces[r.probe] |= r.faces;
            }
            faces
        };
        assert_eq!(next(&s), [0, 0], "nothing moved");
        // "east" moves within a's +X face. From b it is in +X, beside a.
        let mut moved = s.clone();
        moved.objects[2].object_to_world.w_axis.y += 0.5;
        moved.objects[2].bounds.min.y += 0.5;
        moved.objects[2].bounds.max.y += 0.5;
        assert_eq!(
            next(&moved),
            [0b00_0011, 0b00_0001],
            "a: +X (meets east) and -X (shows b); b: +X (shows a); the other faces keep their content"
        );
        // "south" moves, and only a sees it apart from b's +X face: a's +Z
        // face and the faces showing mirrors.
        let mut moved = s.clone();
        moved.objects[3].object_to_world.w_axis.x += 0.5;
        moved.objects[3].bounds.min.x += 0.5;
        moved.objects[3].bounds.max.x += 0.5;
        assert_eq!(next(&moved), [0b01_0010, 0b00_0001]);
    }

    #[test]
    fn update_modes_re_render_on_their_own_schedule() {
        let probe = |name: &str, x: f64, probe: &str| {
            format!(
                "[[object]]\nname = \"{name}\"\nmesh = \"sphere\"\ntranslate = [{x}, 0.0, 0.0]\nscale = 0.4\n\
                 material = {{ kind = \"mirror\" }}\n[object.probe]\n{probe}\n"
            )
        };
        let mut text = String::from("[camera]\neye = [0.0, 0.0, 12.0]\ntarget = [0.0, 0.0, 0.0]\n");
        text += &probe("still", -4.0, "update = \"on-change\"");
        text += &probe("always", -2.0, "update = \"always\"");
        text += &probe("once", 0.0, "update = \"once\"");
        text += &probe("every3", 2.0, "update = { every = 3 }");
        text += &probe("sliced", 4.0, "update = \"always\"\nslice = \"faces\"");
        let s = scene(&text, 1);
        let mut history = None;
        let mut seen: Vec<Vec<u8>> = Vec::new();
        for frame in 0..7 {
            let plan = FramePlan::with_options(
                &s,
                &PlanOptions {
                    no_skip: false,
                    history: history.clone(),
                    frame,
                },
            );
            let mut faces = vec![0u8; 5];
            for (_, r) in plan.renders() {
                faces[r.probe] |= r.faces;
            }
            seen.push(faces);
            history = Some(plan.history);
        }
        let rendered = |p: usize| (0..7).filter(|&f| seen[f][p] != 0).collect::<Vec<_>>();
        assert_eq!(rendered(0), vec![0], "on-change, nothing moves: frame 0 only");
        assert_eq!(rendered(1), (0..7).collect::<Vec<_>>(), "always");
        assert_eq!(rendered(2), vec![0], "once");
        assert_eq!(rendered(3), vec![0, 3, 6], "every 3 frames");
        assert_eq!(seen[0][4], ALL_FACES, "a sliced probe renders whole the first time");
        for f in 1..7 {
            assert_eq!(seen[f as usize][4], 1 << (f % 6), "frame {f}: one face in turn");
        }
        // Without skipping every probe renders every frame, whatever its mode.
        let plan = FramePlan::with_options(
            &s,
            &PlanOptions {
                no_skip: true,
                history,
                frame: 7,
            },
        );
        assert_eq!(plan.renders().count(), 5);
    }

    #[test]
    fn bad_update_modes_name_the_file_and_line() {
        let base = "[camera]\neye = [0.0, 0.0, 5.0]\ntarget = [0.0, 0.0, 0.0]\n[[object]]\nmesh = \"sphere\"\nmaterial = { kind = \"mirror\" }\n[object.probe]\n";
        for (probe, wanted) in [
            ("update = \"sometimes\"", "unknown update \"sometimes\""),
            (
                "update = { every = 0 }",
                "update every must be 1 to 100000 frames, got 0",
            ),
            ("slice = \"rows\"", "unknown slice \"rows\""),
        ] {
            let e = Scene::parse(
                Path::new("u.toml"),
                &format!("{base}{probe}\n"),
                &RenderOverrides::default(),
            )
            .unwrap_err()
            .to_string();
            assert!(e.contains("u.toml:8:") && e.contains(wanted), "{e}");
        }
    }

    #[test]
    fn faces_grow_from_the_camera_through_the_probes_that_see_a_mirror() {
        // A flat mirror in front of the camera facing it, and a flat mirror
        // behind the camera facing the first: the camera never sees the second,
        // but with two bounces the first one's probe does.
        let text = r#"
            [camera]
            eye = [0.0, 0.0, 0.0]
            target = [0.0, 0.0, -1.0]
            fov_y = 40.0
            [[object]]
            name = "ahead"
            mesh = "plane"
            translate = [0.0, 0.0, -5.0]
            rotate = [90.0, 0.0, 0.0]
            material = { kind = "mirror" }
            probe = { kind = "cube" }
            [[object]]
            name = "behind"
            mesh = "plane"
            translate = [0.0, 0.0, 5.0]
            rotate = [-90.0, 0.0, 0.0]
            material = { kind = "mirror" }
            probe = { kind = "cube" }
            [[object]]
            mesh = "cube"
            translate = [3.0, 0.0, 0.0]
            scale = 0.3
            material = { kind = "unlit" }
        "#;
        let one = FramePlan::new(&scene(text, 1));
        let ahead = one.probes[0].faces;
        assert!(
            ahead != 0 && ahead != ALL_FACES,
            "a flat mirror in view needs some faces: {ahead:06b}"
        );
        assert_eq!(ahead & 0b10_0000, 0, "it faces +Z: its probe's -Z face is behind it");
        assert_eq!(
            one.probes[1].faces, 0,
            "one bounce: nothing samples the mirror behind the camera"
        );
        assert_eq!(one.renders().count(), 1);
        let two = FramePlan::new(&scene(text, 2));
        assert_ne!(
            two.probes[1].faces, 0,
            "two bounces: the probe ahead sees the mirror behind"
        );
        assert!(two.renders().any(|(_, r)| r.probe == 1));
        // Without skipping, every face of both.
        let all = FramePlan::with_options(
            &scene(text, 2),
            &PlanOptions {
                no_skip: true,
                history: None,
                frame: 0,
            },
        );
        assert!(all.probes.iter().all(|p| p.faces == ALL_FACES));
    }

    /// A floor mirror with a ball on it, a mirror ball beside, and a cube
    /// below the mirror (behind it: no probe of the mirror may draw it).
    const FLOOR: &str = r#"
        [camera]
        eye = [0.0, 2.0, 6.0]
        target = [0.0, 0.3, 0.0]
        [[object]]
        name = "floor mirror"
        mesh = "plane"
        scale = 3.0
        material = { kind = "mirror" }
        [[object]]
        name = "ball"
        mesh = "sphere"
        translate = [0.0, 0.8, 0.0]
        scale = 0.5
        material = { kind = "lambert" }
        [[object]]
        name = "mirror ball"
        mesh = "sphere"
        translate = [1.5, 0.6, 0.5]
        scale = 0.5
        material = { kind = "mirror" }
        [[object]]
        name = "below"
        mesh = "cube"
        translate = [0.0, -1.0, 0.0]
        scale = 0.5
        material = { kind = "unlit" }
    "#;

    #[test]
    fn a_flat_mirror_gets_a_planar_probe_that_draws_only_what_is_in_front() {
        let s = scene(FLOOR, 2);
        let plan = FramePlan::new(&s);
        assert_eq!(plan.probes.len(), 2);
        let floor = &plan.probes[0];
        let planar = floor.planar.expect("the flat floor mirror gets a planar probe");
        assert_eq!(planar.index, 0);
        assert_eq!(
            floor.centre,
            DVec3::new(0.0, -2.0, 6.0),
            "the eye mirrored in the floor"
        );
        assert_eq!(floor.faces, 1, "one image");
        assert!(plan.probes[1].planar.is_none(), "the curved mirror keeps its cube");
        // Rounds 1 and 2: the two mirrors see each other.
        assert_eq!(plan.rounds.len(), 2);
        for (round, render) in plan.renders().filter(|(_, r)| r.probe == 0) {
            assert_eq!(render.faces, 1);
            let drawn: Vec<&str> = render.draws.iter().map(|d| s.objects[d.object].name.as_str()).collect();
            assert_eq!(drawn, ["ball", "mirror ball"], "round {}", round.number);
        }
        // The cube probe sees the planar mirror below it; the planar probe
        // counts one face a render in the work.
        let work = plan.work(crate::scene::Strategy::PerFace, 2);
        assert_eq!(work.probes_total, 4);
        let cube_faces: usize = plan
            .renders()
            .filter(|(_, r)| r.probe == 1)
            .map(|(_, r)| r.faces.count_ones() as usize)
            .sum();
        assert_eq!(work.faces_rendered, 2 + cube_faces);
        assert_eq!(work.faces_skipped, 2 * 7 - work.faces_rendered);
        // Exactly: two planar images (no footprint: the cube sees the floor
        // from round 2) and the cube's faces at cube_size texels a side.
        let (w, h) = s.render.planar_extent();
        let side = s.render.cube_size as u64;
        assert_eq!(
            work.texels_rendered,
            2 * w as u64 * h as u64 + cube_faces as u64 * side * side
        );
    }

    #[test]
    fn a_planar_probe_follows_the_camera_and_is_not_rendered_from_behind() {
        let s = scene(FLOOR, 1);
        let first = FramePlan::new(&s);
        let keep = PlanOptions {
            no_skip: false,
            history: Some(first.history.clone()),
            frame: 1,
        };
        assert!(FramePlan::with_options(&s, &keep).reused, "nothing moved");
        // The camera moves: the planar probe re-renders, and so do the cube
        // probe's faces that show the planar mirror (what a mirror shows is
        // followed conservatively, as if a bounce read it), not the others.
        let mut moved = s.clone();
        moved.camera.eye += DVec3::new(0.5, 0.0, 0.0);
        let again = FramePlan::with_options(&moved, &keep);
        let rendered: Vec<(usize, u8)> = again.renders().map(|(_, r)| (r.probe, r.faces)).collect();
        let floor = &s.objects[0].bounds;
        let showing_floor = again.probes[1].faces & faces_meeting(again.probes[1].centre, floor);
        assert_eq!(rendered, [(0, 1), (1, showing_floor)]);
        assert_ne!(showing_floor, ALL_FACES, "the face looking up shows no mirror");
        assert_eq!(again.probes[0].centre, DVec3::new(0.5, -2.0, 6.0));
        // From below the floor its front is not seen: not rendered.
        let mut below = s.clone();
        below.camera.eye = DVec3::new(0.0, -2.0, 6.0);
        let plan = FramePlan::with_options(&below, &PlanOptions::default());
        assert_eq!(plan.probes[0].faces, 0);
        assert!(plan.renders().all(|(_, r)| r.probe != 0));
    }

    #[test]
    fn a_planar_probe_renders_only_its_mirrors_footprint_unless_a_probe_sees_it() {
        // FLOOR without the mirror ball: only the camera looks at the floor.
        let alone = FLOOR.replace(
            "kind = \"mirror\" }\n        [[object]]\n        name = \"below\"",
            "kind = \"lambert\" }\n        [[object]]\n        name = \"below\"",
        );
        let s = scene(&alone, 1);
        let plan = FramePlan::new(&s);
        assert_eq!(plan.probes.len(), 1);
        let planar = plan.probes[0].planar.unwrap();
        let [x0, y0, x1, y1] = planar.footprint.expect("only the camera sees the floor mirror");
        let (w, h) = s.render.planar_extent();
        assert!(x1 <= w && y1 <= h && x0 < x1 && y0 < y1);
        // The mirror's corners, projected here independently of `footprint`.
        let view = crate::gpu_scene::view::GpuView::main_world_to_clip(&s);
        // Through the main camera and through the planar probe's own camera
        // (a corner lies on the mirror: both put it in the same place).
        let cameras = [(s.camera.eye, view), (planar.camera.eye, planar.camera.world_to_clip)];
        for ((eye, m), corner) in cameras
            .into_iter()
            .flat_map(|c| [[-3.0, 0.0, -3.0], [3.0, 0.0, -3.0], [-3.0, 0.0, 3.0], [3.0, 0.0, 3.0]].map(|k| (c, k)))
        {
            let c = m * (DVec3::from_array(corner) - eye).extend(1.0);
            let (u, v) = ((c.x / c.w * 0.5 + 0.5) * w as f64, (0.5 - c.y / c.w * 0.5) * h as f64);
            // Off the image, or inside the footprint with a texel to spare.
            let covered = |a: f64, lo: u32, hi: u32, side: u32| {
                !(0.0..=side as f64).contains(&a) || (lo as f64 + 1.0..=hi as f64 - 1.0).contains(&a)
            };
            assert!(
                covered(u, x0, x1, w) && covered(v, y0, y1, h),
                "corner {corner:?} at ({u}, {v}) outside {:?}",
                planar.footprint
            );
        }
        assert!(
            ((x1 - x0) * (y1 - y0)) < w * h * 3 / 4,
            "the floor seen from above covers part of the view: {:?} of {w}x{h}",
            planar.footprint
        );
        let work = plan.work(crate::scene::Strategy::PerFace, 1);
        assert_eq!(work.texels_rendered, ((x1 - x0) * (y1 - y0)) as u64);
        // The mirror ball's cube sees the floor and, from round 2 on,
        // searches all of its image; in one bounce it shows the environment.
        let both = FramePlan::new(&scene(FLOOR, 2));
        assert_eq!(both.probes[0].planar.unwrap().footprint, None);
        let one = FramePlan::new(&scene(FLOOR, 1));
        assert!(one.probes[0].planar.unwrap().footprint.is_some());
        // --no-skip renders all of it.
        let mut all = s.clone();
        all.render.no_skip = true;
        assert_eq!(FramePlan::new(&all).probes[0].planar.unwrap().footprint, None);
    }

    #[test]
    fn of_two_facing_planar_mirrors_the_one_behind_the_camera_is_rendered_for_the_others_camera() {
        let text = r#"
            [camera]
            eye = [0.5, 1.0, 2.0]
            target = [0.0, 1.0, -3.0]
            [[object]]
            name = "back mirror"
            mesh = "plane"
            translate = [0.0, 1.0, -3.0]
            rotate = [90.0, 0.0, 0.0]
            material = { kind = "mirror" }
            [[object]]
            name = "front mirror"
            mesh = "plane"
            translate = [0.0, 1.0, 3.0]
            rotate = [-90.0, 0.0, 0.0]
            material = { kind = "mirror" }
        "#;
        let s = scene(text, 3);
        let plan = FramePlan::new(&s);
        let (back, front) = (plan.probes[0].planar.unwrap(), plan.probes[1].planar.unwrap());
        assert_eq!((back.viewer, front.viewer), (None, Some(0)));
        // The back mirror's camera: the eye mirrored in z = -3, seeing
        // through one reflection; the front one's: that mirrored in z = 3.
        assert!((back.camera.eye - DVec3::new(0.5, 1.0, -8.0)).length() < 1e-9);
        assert!((front.camera.eye - DVec3::new(0.5, 1.0, 14.0)).length() < 1e-9);
        assert!(back.camera.view.determinant() < 0.0 && front.camera.view.determinant() > 0.0);
        // A point on the front mirror projects in its image where the back
        // mirror's camera sees it.
        let x = DVec3::new(0.3, 1.2, 3.0);
        let ndc = |m: glam::DMat4, eye: DVec3| {
            let c = m * (x - eye).extend(1.0);
            glam::DVec2::new(c.x / c.w, c.y / c.w)
        };
        let seen = ndc(back.camera.world_to_clip, back.camera.eye);
        let stored = ndc(front.camera.world_to_clip, front.camera.eye);
        assert!((seen - stored).length() < 1e-9, "{seen} against {stored}");
        // Both are needed, and each round renders both (they see each other).
        assert_eq!((plan.probes[0].faces, plan.probes[1].faces), (1, 1));
        assert_eq!(plan.rounds.len(), 3);
        assert!(plan.rounds.iter().all(|r| r.renders.len() == 2));
    }
}
