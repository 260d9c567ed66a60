//! Frame planning: what must be drawn this frame, decided on the CPU from the
//! scene alone: which probes exist, their cameras, how many bounce rounds run
//! and which probes each round re-renders, which objects each probe draws and
//! where each mirror's reflection comes from. The Vulkan passes only record it.
//!
//! Bounces: round 0 is the environment; in round k every probe that can still
//! change is re-rendered with the other mirrors sampling their round k-1 cubes;
//! the main pass samples the last round. Each probe has two cube images (slots)
//! so a round never reads what it writes.

use crate::gpu_scene::camera::{CubeFace, DepthRange};
use crate::scene::{Lookup, Scene};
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
}

/// One probe re-rendered in one round: all six faces, in Vulkan's layer order.
#[derive(Debug, Clone, PartialEq)]
pub struct ProbeRender {
    /// Index into `FramePlan::probes`.
    pub probe: usize,
    /// Which of the probe's two cube images this round writes.
    pub write_slot: usize,
    /// The objects every face draws (never the reflector itself).
    pub draws: Vec<Draw>,
}

impl ProbeRender {
    pub const FACES: [CubeFace; 6] = CubeFace::ALL;
}

#[derive(Debug, Clone, PartialEq)]
pub struct Round {
    /// 1-based: round k shows k levels of mirror-in-mirror.
    pub number: u32,
    /// Per probe, the slot holding what the previous round left (None: no
    /// content yet; mirrors then show the environment).
    pub read_slots: Vec<Option<usize>>,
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
}

#[derive(Debug, Clone, PartialEq)]
pub struct FramePlan {
    pub bounces: u32,
    pub probes: Vec<ProbePlan>,
    pub rounds: Vec<Round>,
    pub stop: Stop,
    /// Per probe, the slot the main pass samples after the last round.
    pub main_read_slots: Vec<Option<usize>>,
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

impl FramePlan {
    pub fn new(scene: &Scene) -> FramePlan {
        let bounds = scene.bounds();
        let bounces = scene.render.bounces;
        let reflectors: Vec<usize> = scene.reflectors().collect();
        let probe_of = |object: usize| reflectors.iter().position(|&r| r == object);
        // Every probe draws every other object, so it sees every other reflector.
        let sees: Vec<Vec<usize>> = (0..reflectors.len())
            .map(|p| (0..reflectors.len()).filter(|&q| q != p).collect())
            .collect();
        let stable = stable_after(&sees);
        let mut probes: Vec<ProbePlan> = reflectors
            .iter()
            .zip(&stable)
            .map(|(&r, &stable_after)| {
                let b = &scene.objects[r].bounds;
                ProbePlan {
                    reflector: r,
                    centre: b.center(),
                    depth: DepthRange::for_probe(b, &bounds),
                    stable_after,
                }
            })
            .collect();
        let needed = stable.iter().map(|s| s.unwrap_or(u32::MAX)).max().unwrap_or(0);
        let round_count = bounces.min(needed);
        let traced = scene.render.lookup == Lookup::Trace;
        let stop = match (bounces, reflectors.len()) {
            (0, _) => Stop::NoBounces,
            (_, 0) => Stop::NoMirrors,
            _ if traced => Stop::Traced,
            _ if round_count < bounces => Stop::Stable,
            _ => Stop::AllRounds,
        };
        let round_count = if traced { 0 } else { round_count };
        if bounces == 0 || traced {
            probes.clear();
        }

        let mut slots: Vec<Option<usize>> = vec![None; probes.len()];
        let mut rounds = Vec::new();
        for number in 1..=round_count {
            let read_slots = slots.clone();
            let renders: Vec<ProbeRender> = (0..probes.len())
                .filter(|&p| probes[p].stable_after.is_none_or(|s| number <= s))
                .map(|p| ProbeRender {
                    probe: p,
                    write_slot: read_slots[p].map_or(0, |s| 1 - s),
                    draws: scene
                        .objects
                        .iter()
                        .enumerate()
                        // The reflector is never in its own probe: its camera sits inside it.
                        .filter(|(i, _)| *i != probes[p].reflector)
                        .map(|(i, o)| Draw {
                            object: i,
                            reflection: match (o.is_reflector(), probe_of(i)) {
                                (false, _) => Reflection::None,
                                (true, Some(q)) if read_slots[q].is_some() => Reflection::Probe(q),
                                (true, _) => Reflection::Environment,
                            },
                        })
                        .collect(),
                })
                .collect();
            for r in &renders {
                slots[r.probe] = Some(r.write_slot);
            }
            rounds.push(Round {
                number,
                read_slots,
                renders,
            });
        }
        let main_draws = scene
            .objects
            .iter()
            .enumerate()
            .map(|(i, o)| Draw {
                object: i,
                reflection: match (o.is_reflector(), probe_of(i)) {
                    (false, _) => Reflection::None,
                    (true, _) if traced && bounces > 0 => Reflection::Trace(bounces - 1),
                    (true, Some(p)) if slots.get(p).is_some_and(Option::is_some) => Reflection::Probe(p),
                    (true, _) => Reflection::Environment,
                },
            })
            .collect();
        FramePlan {
            bounces,
            probes,
            rounds,
            stop,
            main_read_slots: slots,
            main_draws,
        }
    }

    /// Cube images each probe needs: two once any round writes the second slot.
    pub fn slot_count(&self) -> usize {
        if self.renders().any(|(_, r)| r.write_slot == 1) {
            2
        } else {
            1
        }
    }

    /// The plan's shape: what the GPU objects were made for (which probe each
    /// render writes, in which round and slot).
    pub fn shape(&self) -> Vec<(usize, usize, usize)> {
        self.renders()
            .map(|(r, p)| (r.number as usize, p.probe, p.write_slot))
            .collect()
    }

    /// Cube faces rendered this frame, over all rounds.
    pub fn face_count(&self) -> usize {
        self.rounds.iter().map(|r| r.renders.len() * 6).sum()
    }

    /// Every probe render of the frame in recording order, with its round.
    pub fn renders(&self) -> impl Iterator<Item = (&Round, &ProbeRender)> + '_ {
        self.rounds.iter().flat_map(|r| r.renders.iter().map(move |p| (r, p)))
    }

    /// Per probe, the slot it was last written to after `rounds_done` rounds.
    pub fn slots_after(&self, rounds_done: usize) -> Vec<Option<usize>> {
        match self.rounds.get(rounds_done) {
            Some(next) => next.read_slots.clone(),
            None => self.main_read_slots.clone(),
        }
    }

    /// What the log says about the rounds.
    pub fn describe(&self) -> String {
        let n = self.rounds.len();
        match self.stop {
            Stop::NoBounces => "bounces = 0: no probe rendered, mirrors show the environment".into(),
            Stop::NoMirrors => "no mirror in the scene: no probe rendered".into(),
            Stop::Traced => format!(
                "lookup = trace: no probe rendered, mirror pixels trace up to {} reflection(s)",
                self.bounces
            ),
            Stop::AllRounds => format!("{n} round(s), as bounces = {} asks", self.bounces),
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
            assert_eq!(round.read_slots, vec![None, None]);
            let reflector = plan.probes[render.probe].reflector;
            assert!(
                render.draws.iter().all(|d| d.object != reflector),
                "reflector in its own probe"
            );
            assert_eq!(render.draws.len(), 2);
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
            // Every round costs the same: both probes, all faces, the same draws.
            assert_eq!(round.renders.len(), 2);
            assert!(round.renders.iter().all(|r| r.draws.len() == 2));
            for r in &round.renders {
                assert_ne!(
                    Some(r.write_slot),
                    round.read_slots[r.probe],
                    "a round reads what it writes"
                );
                let other = r.draws.iter().find(|d| d.object != 1).unwrap();
                let expected = if k == 0 {
                    Reflection::Environment
                } else {
                    Reflection::Probe(1 - r.probe)
                };
                assert_eq!(other.reflection, expected, "round {}", round.number);
            }
        }
        assert_eq!(plan.main_read_slots, vec![Some(1), Some(1)]);
        assert_eq!(plan.face_count(), 32 * 12);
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
    fn slots_after_each_round_are_what_the_next_round_reads() {
        let plan = FramePlan::new(&scene(TWO_MIRRORS, 3));
        assert_eq!(plan.slots_after(0), vec![None, None]);
        assert_eq!(plan.slots_after(1), vec![Some(0), Some(0)]);
        assert_eq!(plan.slots_after(2), vec![Some(1), Some(1)]);
        assert_eq!(plan.slots_after(3), plan.main_read_slots);
    }
}
