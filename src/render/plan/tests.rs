//! The frame plan's rules: probes, faces, rounds, reuse and planar probes.

use super::rounds::stable_after;
use super::*;
use crate::scene::Aabb;
use crate::scene::{RenderOverrides, Scene};
use glam::DVec3;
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

#[test]
fn a_changed_probe_budget_keeps_every_face_s_inputs_and_a_changed_size_does_not() {
    // The budget picks the faces a frame renders; what each face shows does
    // not depend on it, so its stored image stays valid.
    let plain = scene(TWO_MIRRORS, 1);
    let inputs = |s: &Scene| {
        let plan = FramePlan::with_options(
            s,
            &PlanOptions {
                no_skip: true,
                history: None,
                frame: 0,
            },
        );
        let faces = face_inputs(s, &plan.probes);
        faces.iter().flatten().map(|f| f.inputs()).collect::<Vec<u64>>()
    };
    let mut budgeted = plain.clone();
    budgeted.render.probe_budget = Some(6);
    assert_eq!(inputs(&plain).len(), 12, "two cube probes");
    assert_eq!(inputs(&plain), inputs(&budgeted));
    let mut larger = plain.clone();
    larger.render.cube_size *= 2;
    let (a, b) = (inputs(&plain), inputs(&larger));
    assert!(
        a.iter().zip(&b).all(|(x, y)| x != y),
        "a new cube size changes every face"
    );
}

#[test]
fn a_mirror_that_traces_itself_spends_what_trace_would_have_left_at_its_depth() {
    // A mirror ball beside the concave corner, 4 bounces, 4 rounds: in the
    // main pass the corner has 3 reflections after its own; in the ball's
    // probe, round k of 4, it is 4 - k + 2 reflections deep, so 4 - that
    // remain; in round 1 it shows the environment and traces nothing. The
    // ball (convex) never traces itself, nor does anything with lookup
    // "trace" or `--no-self`.
    let text = r#"
        [camera]
        eye = [1.6, 0.6, 0.8]
        target = [0.0, 0.0, 3.0]
        [[object]]
        name = "corner"
        mesh = "scenes/assets/corner.obj"
        material = { kind = "mirror" }
        [[object]]
        name = "ball"
        mesh = "sphere"
        translate = [0.0, 0.0, 3.0]
        material = { kind = "mirror" }
    "#;
    let s = scene(text, 4);
    let plan = FramePlan::new(&s);
    assert_eq!(plan.rounds.len(), 4);
    let corner_main = plan.main_draws.iter().find(|d| d.object == 0).unwrap();
    assert_eq!(corner_main.self_trace, Some(3));
    assert!(plan
        .main_draws
        .iter()
        .find(|d| d.object == 1)
        .unwrap()
        .self_trace
        .is_none());
    let ball_probe = plan.probes.iter().position(|p| p.reflector == 1).unwrap();
    let mut seen = Vec::new();
    for (round, render) in plan.renders().filter(|(_, r)| r.probe == ball_probe) {
        let corner = render.draws.iter().find(|d| d.object == 0).unwrap();
        seen.push((round.number, corner.self_trace));
    }
    assert_eq!(seen, [(1, None), (2, Some(0)), (3, Some(1)), (4, Some(2))]);
    for o in [
        RenderOverrides {
            lookup: Some("trace".into()),
            ..Default::default()
        },
        RenderOverrides {
            no_self: true,
            ..Default::default()
        },
    ] {
        let s = Scene::parse(Path::new("plan.toml"), text, &o).unwrap();
        let plan = FramePlan::new(&s);
        let mut draws = plan
            .main_draws
            .iter()
            .chain(plan.renders().flat_map(|(_, r)| r.draws.iter()));
        assert!(draws.all(|d| d.self_trace.is_none()), "{o:?}");
    }
}

#[test]
fn a_mirror_in_a_probe_face_is_as_deep_as_the_round_whose_picture_is_final() {
    use super::rounds::face_depth;
    // A probe in a cycle of mirrors changes every round: its last round is
    // what the main pass sees, so round k of 4 is 4 - k + 2 deep.
    let cycle: Vec<u32> = (1..=4).map(|k| face_depth(None, false, k, 4)).collect();
    assert_eq!(cycle, [5, 4, 3, 2]);
    // Stable after 2 rounds: round 2 is final, and so is every later one
    // (the same picture, with or without skipping them).
    let stable: Vec<u32> = (1..=5).map(|k| face_depth(Some(2), false, k, 5)).collect();
    assert_eq!(stable, [3, 2, 2, 2, 2]);
    // Stable after more rounds than run: the last one is final.
    assert_eq!(face_depth(Some(9), false, 1, 3), 4);
    // With converge the rounds that run are not known: every face is final.
    assert_eq!(face_depth(None, true, 1, 8), 2);
}

/// TWO_MIRRORS with lookup `lookup`, and `probe` as the left mirror's probe keys.
fn two_mirrors_with(lookup: &str, probe: &str) -> Scene {
    let text = TWO_MIRRORS.replacen(
        "name = \"left\"",
        &format!("name = \"left\"\n        probe = {{ {probe} }}"),
        1,
    );
    scene(&format!("{text}\n[render]\nlookup = \"{lookup}\"\n"), 1)
}

#[test]
fn a_hybrid_convex_mirrors_probe_moves_toward_the_camera_and_stays_inside_it() {
    let s = two_mirrors_with("hybrid", "");
    let plan = FramePlan::new(&s);
    let (c, eye) = (DVec3::new(-2.0, 0.0, 0.0), s.camera.eye);
    let moved = plan.probes[0].centre - c;
    // Half the distance to the sphere's nearest face plane (its vertices lie
    // on the unit sphere, its faces a little inside it: measured 0.4997; by
    // the nearest vertex it would be 0.5).
    assert!(
        (0.49..=0.4999).contains(&moved.length()),
        "moved {moved} ({})",
        moved.length()
    );
    let angle = moved.angle_between(eye - c).to_degrees();
    assert!(angle < 17.7, "{angle} degrees off the way to the camera");
    assert!(angle > 1.0, "snapped to a fixed direction, not the camera's own");
    // Nothing outside the sphere is nearer than half a radius: the near plane
    // is under that along every face's axis (a distance d is at least
    // d / sqrt(3) along the axis of the face that holds it).
    // Set from what is left clear of the moved centre, half of that
    // distance (measured 0.2498; from the box's side alone it would be 0.28).
    let near = plan.probes[0].depth.near;
    assert!(near > 0.24 && near <= 0.25, "near {near}");
    // The far plane reaches the scene's farthest corner from where it is.
    let farthest = s.bounds().farthest_distance(plan.probes[0].centre);
    assert!(plan.probes[0].depth.far > farthest, "far {}", plan.probes[0].depth.far);
    // The same direction for every camera in its cell.
    let mut nudged = s.clone();
    nudged.camera.eye.x += 0.2;
    assert_eq!(FramePlan::new(&nudged).probes[0].centre, plan.probes[0].centre);
    // A mirroring transform winds the faces back; the sphere is the same.
    let mut mirrored = s.clone();
    let flip = glam::DMat4::from_scale(DVec3::new(-1.0, 1.0, 1.0));
    mirrored.objects[0].object_to_world = glam::DMat4::from_translation(c) * flip;
    let again = FramePlan::new(&mirrored).probes[0].centre;
    assert!((again - plan.probes[0].centre).length() < 1e-6, "{again}");
}

#[test]
fn a_probe_moves_by_the_distance_to_the_nearest_face_not_by_the_bounds() {
    // An ellipsoid (semi-axes 1, 0.5, 1) turned 45 degrees about z: its
    // bounds (the turned corners of its mesh's) have a smallest half extent
    // of 1, the distance from its centre to its nearest face plane is just
    // under 0.5 (a move by the bounds measured 0.5). The probe moves half
    // of the latter and stays inside: in the mesh's own space (the unit
    // sphere) the moved centre is at most 0.25 / 0.5 from the middle.
    let text = r#"
        [camera]
        eye = [0.0, 2.0, 8.0]
        target = [0.0, 0.0, 0.0]
        [render]
        lookup = "hybrid"
        [[object]]
        name = "ellipsoid"
        mesh = "sphere"
        rotate = [0.0, 0.0, 45.0]
        scale = [1.0, 0.5, 1.0]
        material = { kind = "mirror" }
        [[object]]
        name = "box"
        mesh = "cube"
        translate = [3.0, 0.0, 0.0]
        scale = 0.5
        material = { kind = "unlit" }
    "#;
    let s = scene(text, 1);
    let o = &s.objects[0];
    assert!(o.bounds.half_extent().min_element() > 0.99);
    let plan = FramePlan::new(&s);
    let moved = plan.probes[0].centre - o.bounds.center();
    assert!(
        (0.24..=0.25).contains(&moved.length()),
        "moved {moved} ({})",
        moved.length()
    );
    let own = o.object_to_world.inverse().transform_point3(plan.probes[0].centre);
    assert!(own.length() < 0.51, "{own} in the mesh's own space");
}

#[test]
fn infinite_and_center_bounds_keep_the_probe_at_the_bounds_centre() {
    let centre = |s: &Scene| FramePlan::new(s).probes[0].centre;
    let c = DVec3::new(-2.0, 0.0, 0.0);
    // The environment map as the textbook makes it: at the mirror's centre.
    assert_eq!(centre(&two_mirrors_with("infinite", "")), c);
    // The lookups that place what they show by its distance from the probe
    // move it, each as hybrid does, unless the scene says "bounds".
    let moved = centre(&two_mirrors_with("hybrid", ""));
    assert_ne!(moved, c);
    for lookup in ["box", "distance", "hybrid"] {
        assert_eq!(
            centre(&two_mirrors_with(lookup, "center = \"auto\"")),
            moved,
            "{lookup}"
        );
        assert_eq!(centre(&two_mirrors_with(lookup, "center = \"bounds\"")), c, "{lookup}");
    }
    // Each of the three keeps it where it must not move.
    for lookup in ["box", "distance", "hybrid"] {
        // A mirror that may see itself keeps it (the self test's word).
        let mut seeing = two_mirrors_with(lookup, "");
        seeing.objects[0].self_sight = Some(crate::scene::SelfSight::MaySee("a test".into()));
        assert_eq!(centre(&seeing), c, "{lookup}");
        // So does a probe whose faces may keep what they hold when it would move.
        for probe in ["update = \"once\"", "update = { every = 3 }", "slice = \"faces\""] {
            assert_eq!(centre(&two_mirrors_with(lookup, probe)), c, "{lookup}, {probe}");
        }
        // "always" renders it whole every frame: it moves.
        assert_ne!(centre(&two_mirrors_with(lookup, "update = \"always\"")), c, "{lookup}");
        // A camera inside the mirror's inscribed ball: nowhere to move toward.
        let mut inside = two_mirrors_with(lookup, "");
        // 0.73 from the centre: past where the probe would move to (0.5),
        // inside the inscribed ball (0.9995).
        inside.camera.eye = c + DVec3::new(0.6, 0.3, 0.3);
        inside.camera.target = c + DVec3::new(0.6, 0.3, -5.0);
        assert_eq!(centre(&inside), c, "{lookup}");
        let mut budget = two_mirrors_with(lookup, "");
        budget.render.probe_budget = Some(6);
        assert_eq!(centre(&budget), c, "{lookup}: a probe budget");
    }
    let bounds = two_mirrors_with("hybrid", "center = \"bounds\"");
    assert_eq!(
        FramePlan::new(&bounds).probes[0].depth,
        crate::gpu_scene::camera::DepthRange::for_probe(&bounds.objects[0].bounds, &bounds.bounds())
    );
    // A concave mirror (the torus, which sees itself) keeps its centre too.
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    for lookup in ["box", "distance", "hybrid"] {
        let o = RenderOverrides {
            lookup: Some(lookup.into()),
            ..Default::default()
        };
        let torus = Scene::load(&repo.join("scenes/torus.toml"), &o).unwrap();
        let plan = FramePlan::new(&torus);
        let mirror = plan.probes[0].reflector;
        assert_eq!(plan.probes[0].centre, torus.objects[mirror].bounds.center(), "{lookup}");
    }
}

#[test]
fn a_hybrid_probe_is_kept_while_the_camera_moves_within_a_direction_and_moves_past_it() {
    let s = two_mirrors_with("hybrid", "");
    let first = FramePlan::new(&s);
    let keep = PlanOptions {
        no_skip: false,
        history: Some(first.history.clone()),
        frame: 1,
    };
    // Under a degree, as seen from either mirror.
    let mut nudged = s.clone();
    nudged.camera.eye.x += 0.1;
    assert!(FramePlan::with_options(&nudged, &keep).reused);
    // Seen from above, the probe moves up and is rendered again.
    let mut above = s.clone();
    above.camera.eye = DVec3::new(-2.0, 8.0, 0.5);
    let plan = FramePlan::with_options(&above, &keep);
    assert!(!plan.reused);
    let up = (plan.probes[0].centre - DVec3::new(-2.0, 0.0, 0.0)).normalize();
    assert!(up.y > 0.95, "moved along {up}");
    // Whole: its faces that show the other mirror too, and the other
    // probe's faces that show this one (the place it is seen from moved).
    let rendered = |p: usize| {
        plan.renders()
            .filter(|(_, r)| r.probe == p)
            .fold(0u8, |faces, (_, r)| faces | r.faces)
    };
    assert_eq!(rendered(0), plan.probes[0].faces);
    let showing_left = plan.probes[1].faces & faces_meeting(plan.probes[1].centre, &above.objects[0].bounds);
    assert_ne!(showing_left, 0);
    assert_eq!(rendered(1) & showing_left, showing_left);
}

#[test]
fn snapped_directions_are_unit_and_within_18_degrees_of_any_direction() {
    use super::placement::snapped_direction;
    let mut seen = std::collections::BTreeSet::new();
    let mut x = 12345u64;
    let mut next = || {
        x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (x >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    for _ in 0..20000 {
        let d = DVec3::new(next(), next(), next());
        if d.length() < 1e-3 {
            continue;
        }
        let s = snapped_direction(d);
        assert!((s.length() - 1.0).abs() < 1e-12);
        let angle = s.angle_between(d).to_degrees();
        assert!(angle < 17.7, "{d} snapped {angle} degrees away to {s}");
        seen.insert(s.to_array().map(f64::to_bits));
    }
    assert_eq!(seen.len(), 98);
}
