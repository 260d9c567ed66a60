//! Bounce rounds: which faces anything samples, when each probe is stable,
//! how many rounds change the picture, and what each round and the main
//! pass draw.

use super::faces::{flat_mirror, flat_mirror_faces, visible_from_camera, FlatMirror};
use super::lod;
use super::reuse::Due;
use super::self_trace::self_trace;
use super::types::*;
use crate::gpu_scene::camera::{level_size, ALL_FACES};
use crate::scene::{Aabb, Lookup, Scene};
use glam::DVec3;

/// Rounds after which probe `p` cannot change, from which reflectors each probe
/// sees: 1 when it sees none, else one more than the slowest one it sees;
/// None on a cycle.
pub(super) fn stable_after(sees: &[Vec<usize>]) -> Vec<Option<u32>> {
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

/// Per reflector, the faces of its probe that anything samples this frame: the
/// main camera's view of it, then (bounces >= 2) every probe whose rendered
/// faces meet it, until nothing grows. `no_skip`: every face of every probe.
pub(super) fn needed_faces(scene: &Scene, probes: &[ProbePlan], no_skip: bool) -> Vec<u8> {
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

/// Each probe's faces that anything samples, and after how many rounds it
/// is stable (from which other reflectors those faces see).
pub(super) fn see_each_other(scene: &Scene, probes: &mut [ProbePlan], no_skip: bool) {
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

/// How many bounce rounds the frame renders, and why it stops there.
pub(super) fn count_rounds(scene: &Scene, probes: &[ProbePlan], reflectors: usize, no_skip: bool) -> (u32, Stop) {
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
pub(super) fn probe_reflection(scene: &Scene, probes: &[ProbePlan], i: usize, read_slot: Option<usize>) -> Reflection {
    let probe_of = probes.iter().position(|p| p.reflector == i);
    match (scene.objects[i].is_reflector(), probe_of) {
        (false, _) => Reflection::None,
        (true, Some(q)) if read_slot.is_some() && !probes[q].deferred => Reflection::Probe(q),
        (true, _) => Reflection::Environment,
    }
}

/// How many reflections deep a mirror drawn in a probe's faces of round
/// `number` (of `round_count`) is, where the main pass sees that probe's
/// mirror directly: 2 in the round whose content is final, one more for
/// each round before it. The content is final in the last round, or for a
/// probe stable after s rounds in round s (rounds s and s + 1 then draw
/// the same, and both slots hold it; so do later rounds under `--no-skip`,
/// whose picture must be the one skipping gives). With `converge` the
/// rounds that run are not known in advance: every face counts as final.
pub(super) fn face_depth(stable_after: Option<u32>, converge: bool, number: u32, round_count: u32) -> u32 {
    let last = stable_after.map_or(round_count, |s| s.min(round_count));
    if converge {
        2
    } else {
        2 + last.saturating_sub(number)
    }
}

/// Whether round `number` renders `probe` (it is sampled, and can still change).
pub(super) fn needs_round(probe: &ProbePlan, number: u32, no_skip: bool) -> bool {
    probe.faces != 0 && (no_skip || probe.stable_after.is_none_or(|s| number <= s + 1))
}

/// Per probe, the rounds of `round_count` its every-round faces render in,
/// and those its first-rounds faces do (`Due`).
pub(super) fn round_counts(probes: &[ProbePlan], round_count: u32, no_skip: bool) -> Vec<(u32, u32)> {
    probes
        .iter()
        .map(|p| {
            let count = |last: u32| (1..=last).filter(|&n| needs_round(p, n, no_skip)).count() as u32;
            (count(round_count), count(round_count.min(2)))
        })
        .collect()
}

/// The rounds and their probe renders (only the faces `due` this frame),
/// and how many renders a frame reusing nothing would make.
pub(super) fn plan_rounds(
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
        let needs_round = |p: usize| needs_round(&probes[p], number, options.no_skip);
        planned_renders += (0..probes.len()).filter(|&p| needs_round(p)).count();
        let renders: Vec<ProbeRender> = (0..probes.len())
            .filter(|&p| needs_round(p))
            .filter_map(|p| {
                let d = due[p];
                let rendered = d.every_round | if number <= 2 { d.first_rounds } else { 0 };
                let probe = &probes[p];
                let texel_angle = match probe.planar {
                    Some(_) => (
                        lod::LOD_PIXELS,
                        lod::main_pixel_angle(scene, scene.render.planar_extent().1),
                    ),
                    None => (
                        lod::LOD_TEXELS,
                        lod::face_texel_angle(level_size(scene.render.cube_size, probe.level)),
                    ),
                };
                let draws: Vec<Draw> = scene
                    .objects
                    .iter()
                    .enumerate()
                    // The reflector is never in its own probe: its camera sits inside it.
                    .filter(|(i, _)| *i != probe.reflector)
                    .map(|(i, o)| {
                        let reflection = probe_reflection(scene, probes, i, read_slot);
                        let converge = scene.render.converge.is_some();
                        let depth = face_depth(probe.stable_after, converge, number, round_count);
                        Draw {
                            object: i,
                            reflection,
                            faces: if options.no_skip {
                                probe.all_faces()
                            } else {
                                probe.meets(&o.bounds) & rendered
                            },
                            lod: lod::level_for(scene, o, probe.centre, texel_angle),
                            self_trace: self_trace(scene, probes, i, reflection, depth),
                        }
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
pub(super) fn main_draws(
    scene: &Scene,
    probes: &[ProbePlan],
    traced: bool,
    main_read_slot: Option<usize>,
) -> Vec<Draw> {
    let bounces = scene.render.bounces;
    let pixel_angle = (
        lod::LOD_PIXELS,
        lod::main_pixel_angle(scene, scene.render.height * scene.render.ssaa),
    );
    (0..scene.objects.len())
        .map(|i| {
            let reflection = match probe_reflection(scene, probes, i, main_read_slot) {
                Reflection::None => Reflection::None,
                _ if traced && bounces > 0 => Reflection::Trace(bounces - 1),
                r => r,
            };
            Draw {
                object: i,
                reflection,
                faces: ALL_FACES,
                lod: lod::level_for(scene, &scene.objects[i], scene.camera.eye, pixel_angle),
                self_trace: self_trace(scene, probes, i, reflection, 1),
            }
        })
        .collect()
}
