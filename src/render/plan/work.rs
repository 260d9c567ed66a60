//! The work counts of a plan and what the log says about its rounds.

use super::types::*;
use crate::gpu_scene::camera::level_size;

impl FramePlan {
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
