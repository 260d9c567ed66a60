//! A frame budget for probe faces (`[render] probe_budget = { faces = N }`):
//! at most N face renders a frame (a face rendered in two rounds counts
//! twice), spent on the faces that matter most. The others keep their last
//! image and stay due, so they come back the next frame with more weight.
//!
//! - A probe is never shown with a face that holds nothing: the faces of a
//!   probe that holds no content yet (newly in view) and any face needed now
//!   that was never rendered are taken first, the whole probe at once, most
//!   covering mirror first. A probe whose such faces do not fit this frame is
//!   *deferred*: its mirrors show the environment until it fits.
//! - The other due faces are ranked by weight = coverage x change x (1 +
//!   age): coverage, the mirror's share of the screen (a floor for mirrors
//!   seen only in other mirrors); change, 2 when something its view meets
//!   changed since it was rendered and 1 when only its update mode asks for
//!   it; age, frames since the face was last rendered. They are taken in
//!   that order while they fit. Age grows without bound, so every due face
//!   is rendered eventually.

use super::faces::visible_from_camera;
use super::reuse::{Due, FaceInputs};
use super::types::*;
use crate::scene::Scene;

/// The coverage of a mirror nobody sees on screen (only in other mirrors).
const UNSEEN_COVERAGE: f64 = 1e-3;

/// The weight of a due face (see the module's notes).
pub fn face_weight(coverage: f64, changed: bool, age: u64) -> f64 {
    coverage.max(UNSEEN_COVERAGE) * if changed { 2.0 } else { 1.0 } * (1.0 + age as f64)
}

/// The share of the screen the bounds of object `reflector` cover, about:
/// its bounding sphere's projected disc against the screen (0 off screen).
pub fn coverage(scene: &Scene, reflector: usize) -> f64 {
    let o = &scene.objects[reflector];
    if !visible_from_camera(scene, &o.bounds) {
        return 0.0;
    }
    let radius = o.bounds.half_extent().length();
    let distance = (o.bounds.center() - scene.camera.eye).length();
    if distance <= radius {
        return 1.0;
    }
    let r = &scene.render;
    let half = (scene.camera.fov_y.to_radians() / 2.0).tan();
    let screen = 4.0 * half * half * r.width as f64 / r.height as f64;
    // The disc's radius on the image plane at distance 1.
    let disc = radius / (distance * distance - radius * radius).sqrt();
    (std::f64::consts::PI * disc * disc / screen).min(1.0)
}

/// What each round of this frame would render of each probe: (rounds its
/// every-round faces render in, rounds its first-rounds faces render in).
pub type RoundCounts = Vec<(u32, u32)>;

/// Cuts `due` down to `budget` face renders, and marks the probes deferred.
pub(super) fn spend(
    scene: &Scene,
    probes: &mut [ProbePlan],
    options: &PlanOptions,
    (inputs, rounds): (&[[FaceInputs; 6]], &RoundCounts),
    due: &mut [Due],
    budget: u32,
) {
    let history = options.history_for(probes.len());
    let record = |p: usize, f: usize| history.map_or(FaceRecord::default(), |h| h.faces[p][f]);
    let cost = |p: usize, bit: u8| -> u32 {
        let (every, first) = rounds[p];
        if due[p].every_round & bit != 0 {
            every
        } else {
            first
        }
    };
    let coverage: Vec<f64> = probes.iter().map(|p| coverage(scene, p.reflector)).collect();
    let mut left = budget;
    let mut chosen = vec![0u8; probes.len()];
    // Faces with nothing in them, probe by probe, most covering first.
    let mut order: Vec<usize> = (0..probes.len()).collect();
    order.sort_by(|&a, &b| coverage[b].total_cmp(&coverage[a]).then(a.cmp(&b)));
    for &p in &order {
        let due_faces = due[p].every_round | due[p].first_rounds;
        let empty = (0..6)
            .filter(|&f| probes[p].faces & due_faces & (1 << f) != 0 && record(p, f).slots == 0)
            .fold(0u8, |m, f| m | 1 << f);
        if empty == 0 {
            continue;
        }
        // A probe with no content at all renders every face it needs.
        let holds_nothing = (0..6).all(|f| record(p, f).slots == 0);
        let must = if holds_nothing { due_faces } else { empty };
        let needed: u32 = (0..6).filter(|&f| must & (1 << f) != 0).map(|f| cost(p, 1 << f)).sum();
        if needed <= left {
            left -= needed;
            chosen[p] = must;
        } else {
            probes[p].deferred = true;
        }
    }
    // The rest by weight.
    let mut ranked: Vec<(f64, usize, usize)> = Vec::new();
    for p in 0..probes.len() {
        if probes[p].deferred {
            continue;
        }
        let due_faces = due[p].every_round | due[p].first_rounds;
        for (f, now) in inputs[p].iter().enumerate() {
            let bit = 1u8 << f;
            if due_faces & bit == 0 || chosen[p] & bit != 0 {
                continue;
            }
            let r = record(p, f);
            let changed = r.inputs != now.inputs();
            let age = options.frame.saturating_sub(r.frame) + (r.slots == 0) as u64;
            ranked.push((face_weight(coverage[p], changed, age), p, f));
        }
    }
    ranked.sort_by(|a, b| b.0.total_cmp(&a.0).then((a.1, a.2).cmp(&(b.1, b.2))));
    for (_, p, f) in ranked {
        let c = cost(p, 1 << f);
        if c <= left {
            left -= c;
            chosen[p] |= 1 << f;
        }
    }
    for (p, d) in due.iter_mut().enumerate() {
        if probes[p].deferred {
            *d = Due::default();
        } else {
            d.every_round &= chosen[p];
            d.first_rounds &= chosen[p];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::plan::{FramePlan, Reflection};
    use crate::scene::{RenderOverrides, Strategy};
    use std::path::Path;

    fn gallery(budget: Option<i64>) -> Scene {
        let o = RenderOverrides {
            probe_budget: budget,
            ..Default::default()
        };
        Scene::load(
            &Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/gallery_moving.toml"),
            &o,
        )
        .unwrap()
    }

    /// Frames `frames` of `scene` at 12 frames a second from `start`, each
    /// planned with what the one before left; the plans.
    fn run(
        scene: &mut Scene,
        frames: std::ops::Range<u64>,
        start: u64,
        history: &mut Option<ProbeHistory>,
    ) -> Vec<FramePlan> {
        frames
            .map(|i| {
                scene.set_time(start as f64 / 12.0 + i as f64 / 12.0);
                let plan = FramePlan::with_options(
                    scene,
                    &PlanOptions {
                        no_skip: false,
                        history: history.clone(),
                        frame: i,
                    },
                );
                *history = Some(plan.history.clone());
                plan
            })
            .collect()
    }

    #[test]
    fn no_frame_renders_more_faces_than_the_budget_and_every_face_comes_in_the_end() {
        let mut free = gallery(None);
        let mut scene = gallery(Some(12));
        let (mut h_free, mut h) = (None, None);
        let unbounded = run(&mut free, 0..24, 0, &mut h_free);
        let plans = run(&mut scene, 0..24, 0, &mut h);
        let faces = |p: &FramePlan| p.work(Strategy::PerFace, p.rounds.len()).faces_rendered;
        // Without the budget the moving gallery renders more than 12 faces
        // in most frames (the budget has something to cut).
        let over = unbounded.iter().skip(1).filter(|p| faces(p) > 12).count();
        assert!(over >= 12, "only {over} of 23 frames above 12 faces");
        for (i, p) in plans.iter().enumerate() {
            assert!(faces(p) <= 12, "frame {i}: {} faces", faces(p));
        }
        // Then everything stops: the faces left behind are rendered, at
        // most 12 a frame, until every one needed holds what it shows.
        scene.set_time(24.0 / 12.0);
        let mut still = Vec::new();
        for i in 24..80 {
            let plan = FramePlan::with_options(
                &scene,
                &PlanOptions {
                    no_skip: false,
                    history: h.clone(),
                    frame: i,
                },
            );
            h = Some(plan.history.clone());
            still.push(faces(&plan));
        }
        let settled = still
            .iter()
            .position(|&n| n == 0)
            .expect("every face rendered in the end");
        assert!(still[settled..].iter().all(|&n| n == 0), "{still:?}");
        assert!(still[..settled].iter().all(|&n| n > 0 && n <= 12), "{still:?}");
        // A frame with nothing due means every needed face holds content for
        // its current inputs (`faces_this_frame` compares them face by face);
        // and none is left empty:
        let reference = FramePlan::new(&scene);
        let held = h.unwrap();
        for (p, probe) in reference.probes.iter().enumerate() {
            for f in 0..6 {
                if probe.faces & (1 << f) != 0 {
                    assert_ne!(held.faces[p][f].slots, 0, "probe {p} face {f} never rendered");
                }
            }
        }
    }

    /// Four mirror balls orbiting in front of the camera, each larger than
    /// the one before, and a fifth, still, out of view to the right.
    fn orbiting(budget: Option<i64>) -> Scene {
        let mut text = String::from(
            "[camera]\neye = [0.0, 1.0, 0.0]\ntarget = [0.0, 1.0, -5.0]\nfov_y = 60.0\n\
             [render]\nwidth = 160\nheight = 120\ncube_size = 64\n",
        );
        for k in 0..4 {
            text += &format!(
                "[[object]]\nname = \"m{k}\"\nmesh = \"sphere\"\ntranslate = [{}, 1.0, -6.0]\nscale = {}\n\
                 material = {{ kind = \"mirror\" }}\n\
                 animate = {{ orbit = {{ center = [0.0, 1.0, -6.0], axis = [0.0, 1.0, 0.0], period = {} }} }}\n",
                1.0 + k as f64 * 0.7,
                0.3 + 0.15 * k as f64,
                3.0 + k as f64
            );
        }
        text += "[[object]]\nname = \"aside\"\nmesh = \"sphere\"\ntranslate = [8.0, 1.0, -6.0]\n\
                 material = { kind = \"mirror\" }\n\
                 [[object]]\nname = \"floor\"\nmesh = \"plane\"\nscale = 20.0\nmaterial = { kind = \"lambert\" }\n";
        let o = RenderOverrides {
            probe_budget: budget,
            ..Default::default()
        };
        Scene::parse(Path::new("orbiting.toml"), &text, &o).unwrap()
    }

    #[test]
    fn a_probe_newly_in_view_renders_whole_on_its_first_frame() {
        let (mut scene, mut free) = (orbiting(Some(12)), orbiting(None));
        let (mut h, mut h_free) = (None, None);
        let before = run(&mut scene, 0..6, 0, &mut h);
        run(&mut free, 0..6, 0, &mut h_free);
        let aside = scene.objects.iter().position(|o| o.name == "aside").unwrap();
        let probe_of = |p: &FramePlan| p.probes.iter().position(|q| q.reflector == aside).unwrap();
        for p in &before {
            assert_eq!(p.probes[probe_of(p)].faces, 0, "out of view, seen by no probe");
        }
        // The camera turns right: the fifth mirror comes into view while
        // some of the four, still moving, stay in it.
        for s in [&mut scene, &mut free] {
            s.camera.target = glam::DVec3::new(3.0, 1.0, -5.0);
        }
        let plan = &run(&mut scene, 6..7, 0, &mut h)[0];
        let unbudgeted = &run(&mut free, 6..7, 0, &mut h_free)[0];
        let faces = |p: &FramePlan| p.work(Strategy::Multiview, p.rounds.len()).faces_rendered;
        assert!(
            faces(unbudgeted) > 12,
            "the budget binds this frame: {}",
            faces(unbudgeted)
        );
        assert!(faces(plan) <= 12);
        let q = probe_of(plan);
        let probe = &plan.probes[q];
        assert!(probe.faces != 0 && !probe.deferred);
        let rendered = plan.rounds[0].renders.iter().find(|r| r.probe == q).expect("rendered");
        assert_eq!(rendered.faces, probe.faces, "every face it needs, at once");
        // Others in view were cut to make room.
        let cut = plan.probes.iter().enumerate().any(|(p, pp)| {
            p != q
                && pp.faces != 0
                && plan.rounds[0]
                    .renders
                    .iter()
                    .find(|r| r.probe == p)
                    .map_or(0, |r| r.faces)
                    != unbudgeted.rounds[0]
                        .renders
                        .iter()
                        .find(|r| r.probe == p)
                        .map_or(0, |r| r.faces)
        });
        assert!(cut, "no other probe gave way");
        let main = plan.main_draws.iter().find(|d| d.object == aside).unwrap();
        assert_eq!(main.reflection, Reflection::Probe(q));
    }

    #[test]
    fn a_probe_that_does_not_fit_waits_showing_the_environment() {
        // Budget 6: the first frame has five probes to fill, one fits. The
        // mirror covering most of the screen goes first.
        let scene = orbiting(Some(6));
        let plan = FramePlan::new(&scene);
        let in_view: Vec<usize> = (0..plan.probes.len()).filter(|&p| plan.probes[p].faces != 0).collect();
        assert!(in_view.len() >= 2, "{in_view:?}");
        let rendered: Vec<usize> = plan.rounds[0].renders.iter().map(|r| r.probe).collect();
        assert_eq!(rendered.len(), 1, "{rendered:?}");
        let largest = *in_view
            .iter()
            .max_by(|&&a, &&b| {
                coverage(&scene, plan.probes[a].reflector).total_cmp(&coverage(&scene, plan.probes[b].reflector))
            })
            .unwrap();
        // The largest is the last ball, not the first in order.
        assert_ne!(largest, in_view[0], "{in_view:?}");
        assert_eq!(rendered[0], largest);
        for &p in &in_view {
            let draw = plan
                .main_draws
                .iter()
                .find(|d| d.object == plan.probes[p].reflector)
                .unwrap();
            if p == largest {
                assert_eq!(draw.reflection, Reflection::Probe(p));
            } else {
                assert!(plan.probes[p].deferred, "probe {p}");
                assert_eq!(draw.reflection, Reflection::Environment, "probe {p}");
            }
        }
    }

    #[test]
    fn weight_grows_with_coverage_change_and_age() {
        assert!(face_weight(0.2, false, 0) > face_weight(0.1, false, 0));
        assert!(face_weight(0.1, true, 0) > face_weight(0.1, false, 0));
        assert!(face_weight(0.1, false, 3) > face_weight(0.1, false, 2));
        // A mirror seen only in others still gains weight with age.
        assert!(face_weight(0.0, false, 2000) > face_weight(1.0, true, 0));
        // The product the module's notes give, exactly.
        assert_eq!(face_weight(0.1, true, 3), 0.1 * 2.0 * 4.0);
        assert_eq!(face_weight(0.25, false, 0), 0.25);
        assert_eq!(face_weight(0.0, false, 0), UNSEEN_COVERAGE);
    }
}
