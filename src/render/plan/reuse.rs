//! Reuse across frames: what each probe face's content depends on (a
//! signature of its inputs), which faces a frame must render under each
//! update mode, and what the probes hold afterwards.

use super::types::*;
use crate::scene::{Scene, UpdateMode};

/// What a probe face's content depends on, as a signature to compare across
/// frames. An *independent* face meets no other reflector: its content is a
/// function of the objects its view meets (poses and materials), the probe's
/// own pose and depth range, and the settings, and it is the same in every
/// round. A *dependent* face shows other mirrors, whose content follows every
/// pose in the scene through the rounds: its signature covers all objects.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct FaceInputs {
    inputs: u64,
    independent: bool,
}

impl FaceInputs {
    /// The signature.
    pub(super) fn inputs(&self) -> u64 {
        self.inputs
    }
}

pub(super) fn signature(parts: &[u64]) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    parts.hash(&mut h);
    h.finish()
}

/// The environment's signature: its colour, or its images' bytes hashed
/// directly (formatting half a million bytes every frame would cost more
/// than the plan).
pub(super) fn environment_signature(env: &crate::scene::Environment) -> u64 {
    use crate::scene::Environment;
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    match env {
        Environment::Color(c) => c.to_array().map(f64::to_bits).hash(&mut h),
        Environment::Equirect(image) => (image.width, image.height, &image.texels).hash(&mut h),
        Environment::Faces(faces) => {
            for image in faces {
                (image.width, image.height, &image.texels).hash(&mut h);
            }
        }
    }
    h.finish()
}

pub(super) fn debug_signature(value: &impl std::fmt::Debug) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    format!("{value:?}").hash(&mut h);
    h.finish()
}

/// Per probe and face, what its content depends on (see `FaceInputs`). The
/// camera is not among the inputs but through where the probes are (a
/// hybrid probe moves toward it: placement's `cube_probe_centre`) and the
/// planar probes, which follow it.
pub(super) fn face_inputs(scene: &Scene, probes: &[ProbePlan]) -> Vec<[FaceInputs; 6]> {
    // Materials, lights and the environment are fixed for a renderer's life;
    // hashing them with the settings keeps a changed one from being missed.
    // The probe budget decides which faces render this frame, not what a
    // face shows: a changed budget keeps every face's image.
    let render = crate::scene::RenderSettings {
        probe_budget: None,
        ..scene.render.clone()
    };
    let settings = signature(&[
        debug_signature(&render),
        environment_signature(&scene.environment),
        debug_signature(&scene.lights),
    ]);
    let objects: Vec<u64> = scene.objects.iter().map(debug_signature).collect();
    // Every probe's level and place too: a mirror in view shows its probe at
    // its level, as seen from its centre.
    let places: Vec<u64> = probes
        .iter()
        .flat_map(|p| {
            [
                p.level as u64,
                p.centre.x.to_bits(),
                p.centre.y.to_bits(),
                p.centre.z.to_bits(),
                p.depth.near.to_bits(),
                p.depth.far.to_bits(),
            ]
        })
        .collect();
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
    let everything = signature(&[&[settings, u64::MAX, camera][..], &objects, &places].concat());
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
pub(super) struct Due {
    /// Rendered in every round the probe needs (they show other mirrors).
    pub(super) every_round: u8,
    /// The same in every round: rendered in the first two only (one per
    /// slot), or the first when there is one.
    pub(super) first_rounds: u8,
}

/// Per probe, the faces to render this frame. Static probes stay: content does
/// not depend on the camera, so "on-change" faces (the default) are rendered
/// when they are needed now and do not hold content for their current inputs.
/// An independent face is decided alone. Dependent faces read the other
/// probes' rounds of the same frame, so they are rendered together: all of
/// them when any one is due. The other modes trade that exactness for time:
/// "always" every frame, "once" the first time, "every N" N frames after the
/// last; `slice = "faces"` one face a frame in turn after the first render.
pub(super) fn faces_this_frame(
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

/// What the probe images hold once `rounds` have run: each face rendered
/// records its inputs and slots, the others keep what earlier frames left.
pub(super) fn history_after(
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
                            frame: options.frame,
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
