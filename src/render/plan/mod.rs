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

pub mod faces;
pub mod mirror;
pub mod sizing;

use crate::gpu_scene::camera::{level_size, CubeFace, DepthRange};
use crate::scene::{Aabb, Lookup, Scene, UpdateMode};
use faces::{flat_mirror, flat_mirror_faces, visible_from_camera, FlatMirror};
use glam::DVec3;
use mirror::{main_viewer, mirrored_camera, probe_plane, PlanarCamera, Plane};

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

pub use crate::gpu_scene::camera::ALL_FACES;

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
    /// A planar probe (src/render/plan/mirror.rs): one image from the camera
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
        .map(|&l| 4.0 / level_size(scene.render.cube_size, l) as f64)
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

/// A probe per reflector (in scene order): a cube at its bounds' centre, or
/// a planar probe where its plane and camera say so, each at its mip level.
fn place_probes(scene: &Scene, reflectors: &[usize]) -> Vec<ProbePlan> {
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
            }
        })
        .collect()
}

/// Each probe's faces that anything samples, and after how many rounds it
/// is stable (from which other reflectors those faces see).
fn see_each_other(scene: &Scene, probes: &mut [ProbePlan], no_skip: bool) {
    let faces = needed_faces(scene, probes, no_skip);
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
}

/// Each planar probe's footprint: the texels its viewer samples, when no
/// other probe sees the mirror.
fn planar_footprints(scene: &Scene, probes: &mut [ProbePlan]) {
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

/// How many bounce rounds the frame renders, and why it stops there.
fn count_rounds(scene: &Scene, probes: &[ProbePlan], reflectors: usize, no_skip: bool) -> (u32, Stop) {
    let bounces = scene.render.bounces;
    let needed = probes
        .iter()
        .filter(|p| p.faces != 0)
        .map(|p| p.stable_after.unwrap_or(u32::MAX))
        .max()
        .unwrap_or(0);
    // --no-skip renders every round `bounces` asks for, even those that
    // cannot change the picture (the reference the round count is checked
    // against).
    let round_count = if no_skip && needed > 0 {
        bounces
    } else {
        bounces.min(needed)
    };
    let traced = scene.render.lookup == Lookup::Trace;
    let stop = match (bounces, reflectors) {
        (0, _) => Stop::NoBounces,
        (_, 0) => Stop::NoMirrors,
        _ if traced => Stop::Traced,
        _ if needed == 0 => Stop::Unseen,
        _ if round_count < bounces => Stop::Stable,
        _ => Stop::AllRounds,
    };
    (if traced { 0 } else { round_count }, stop)
}

/// Where object `i`'s reflection comes from in a pass reading `read_slot`
/// (None: the environment).
fn probe_reflection(scene: &Scene, probes: &[ProbePlan], i: usize, read_slot: Option<usize>) -> Reflection {
    let probe_of = probes.iter().position(|p| p.reflector == i);
    match (scene.objects[i].is_reflector(), probe_of) {
        (false, _) => Reflection::None,
        (true, Some(q)) if read_slot.is_some() => Reflection::Probe(q),
        (true, _) => Reflection::Environment,
    }
}

/// The rounds and their probe renders (only the faces `due` this frame),
/// and how many renders a frame reusing nothing would make.
fn plan_rounds(
    scene: &Scene,
    probes: &[ProbePlan],
    options: &PlanOptions,
    due: &[Due],
    round_count: u32,
) -> (Vec<Round>, usize) {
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
                    .filter(|(i, _)| *i != probe.reflector)
                    .map(|(i, o)| Draw {
                        object: i,
                        reflection: probe_reflection(scene, probes, i, read_slot),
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
    (rounds, planned_renders)
}

/// The main pass draws every object; its mirrors trace, sample the last
/// round's probes, or show the environment.
fn main_draws(scene: &Scene, probes: &[ProbePlan], traced: bool, main_read_slot: Option<usize>) -> Vec<Draw> {
    let bounces = scene.render.bounces;
    (0..scene.objects.len())
        .map(|i| Draw {
            object: i,
            reflection: match probe_reflection(scene, probes, i, main_read_slot) {
                Reflection::None => Reflection::None,
                _ if traced && bounces > 0 => Reflection::Trace(bounces - 1),
                r => r,
            },
            faces: ALL_FACES,
        })
        .collect()
}

/// What the probe images hold once `rounds` have run: each face rendered
/// records its inputs and slots, the others keep what earlier frames left.
fn history_after(
    probes: &[ProbePlan],
    rounds: &[Round],
    options: &PlanOptions,
    inputs: &[[FaceInputs; 6]],
) -> ProbeHistory {
    let kept = options.history_for(probes.len());
    ProbeHistory {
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
    }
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

    /// The plan of one frame: place the probes, find the faces anything
    /// samples and how many rounds change the picture, then what each round
    /// renders (less what earlier frames left that is still right), the main
    /// pass's draws, and what the probes will hold.
    pub fn with_options(scene: &Scene, options: &PlanOptions) -> FramePlan {
        let bounces = scene.render.bounces;
        let reflectors: Vec<usize> = scene.reflectors().collect();
        let mut probes = place_probes(scene, &reflectors);
        see_each_other(scene, &mut probes, options.no_skip);
        if !options.no_skip {
            planar_footprints(scene, &mut probes);
        }
        let (round_count, stop) = count_rounds(scene, &probes, reflectors.len(), options.no_skip);
        let traced = scene.render.lookup == Lookup::Trace;
        if bounces == 0 || traced {
            probes.clear();
        }
        let inputs = face_inputs(scene, &probes);
        let due = faces_this_frame(scene, &probes, options, &inputs, round_count);
        let (mut rounds, planned_renders) = plan_rounds(scene, &probes, options, &due, round_count);
        let main_read_slot = rounds.last().map(|r| r.write_slot);
        let main_draws = main_draws(scene, &probes, traced, main_read_slot);
        let planned_rounds = rounds.len();
        let reused = planned_renders > 0 && rounds.iter().all(|r| r.renders.is_empty());
        if reused {
            rounds.clear();
        }
        let history = history_after(&probes, &rounds, options, &inputs);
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
                    None => (level_size(self.cube_size, probe.level) as u64).pow(2),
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
mod tests;
