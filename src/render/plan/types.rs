//! The plan's data: what a frame draws, round by round, and what the probes
//! hold across frames.

use super::faces::faces_meeting;
use super::mirror::{PlanarCamera, Plane};
use crate::gpu_scene::camera::{CubeFace, DepthRange, ALL_FACES};
use crate::scene::Aabb;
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

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Draw {
    /// Index into `Scene::objects`.
    pub object: usize,
    pub reflection: Reflection,
    /// In a probe render, the faces whose view the object's bounds meet (bit
    /// f: face f); the main pass draws everything (`ALL_FACES`).
    pub faces: u8,
    /// The mesh's level of detail it is drawn at, in every face (0: the
    /// mesh itself; see `lod`).
    pub lod: u8,
    /// A mirror that follows its reflected ray through its own mesh before
    /// its cube probe (issue 21; `self_trace::traces_itself`): the
    /// reflections its hits on itself may spend, as lookup "trace" would
    /// have left them at this depth. None: it does not (no probe to read, a
    /// planar probe, or `traces_itself` says no).
    pub self_trace: Option<u32>,
}

/// One dynamic cubemap: a camera at the reflector's centre (or, lookup
/// "hybrid", moved toward the main camera inside it: `centre`).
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
    /// `probe_budget`: it holds nothing yet and did not fit this frame's
    /// budget; its mirror shows the environment (src/render/plan/budget.rs).
    pub deferred: bool,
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
    /// The frame that rendered it last.
    pub frame: u64,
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
    pub(super) fn history_for(&self, probes: usize) -> Option<&ProbeHistory> {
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
