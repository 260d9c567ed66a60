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

pub mod budget;
pub mod faces;
pub mod lod;
pub mod mirror;
mod placement;
mod reuse;
mod rounds;
pub mod self_trace;
pub mod sizing;
mod types;
mod work;

pub use crate::gpu_scene::camera::ALL_FACES;
pub use faces::faces_meeting;
pub use types::{
    Draw, FaceRecord, FramePlan, PlanOptions, PlanarPlan, ProbeHistory, ProbePlan, ProbeRender, Reflection, Round,
    Stop, Work,
};

use crate::scene::{Lookup, Scene};
use placement::{place_probes, planar_footprints};
use reuse::{face_inputs, faces_this_frame, history_after};
use rounds::{count_rounds, main_draws, plan_rounds, round_counts, see_each_other};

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
        let mut due = faces_this_frame(scene, &probes, options, &inputs, round_count);
        if let Some(budget) = scene.render.probe_budget.filter(|_| !options.no_skip) {
            let rounds = round_counts(&probes, round_count, options.no_skip);
            budget::spend(scene, &mut probes, options, (&inputs, &rounds), &mut due, budget);
        }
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
}

#[cfg(test)]
mod tests;
