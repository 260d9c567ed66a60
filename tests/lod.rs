//! Levels of detail: probes and the main view draw far objects coarse. The
//! picture against `--no-lod` and against the reference, and the triangles
//! each pass drew. Validation on.

mod common;
use common::*;
use cubeflect::metrics::compare;
use cubeflect::render::{Frame, Renderer};
use cubeflect::scene::{RenderOverrides, Scene};
use std::fmt::Write as _;

/// A mirror ball on a checker floor among 24 lambert balls on three rings,
/// 2.5, 6 and 14 from it: the probe sees most of them small.
fn crowd(lookup: &str, no_lod: bool) -> Scene {
    let mut text = String::from(
        "[camera]\neye = [0.0, 2.0, 5.0]\ntarget = [0.0, 0.6, 0.0]\nfov_y = 50.0\n\
         [render]\nwidth = 160\nheight = 120\nbounces = 1\n\
         [environment]\ncolor = [0.3, 0.35, 0.45]\n\
         [[light]]\nkind = \"point\"\nposition = [2.0, 6.0, 3.0]\nintensity = 40.0\n\
         [[object]]\nname = \"floor\"\nmesh = \"plane\"\nscale = 20.0\n\
         material = { kind = \"lambert\", texture = \"assets/checker.png\" }\n\
         [[object]]\nname = \"mirror\"\nmesh = \"sphere\"\ntranslate = [0.0, 1.0, 0.0]\n\
         material = { kind = \"mirror\" }\n",
    );
    for (ring, radius) in [2.5f64, 6.0, 14.0].into_iter().enumerate() {
        for k in 0..8 {
            let a = (k as f64 + 0.5 * ring as f64) * std::f64::consts::TAU / 8.0;
            let size = 0.35 + 0.25 * ring as f64;
            let colour = [0.2 + 0.1 * k as f64, 0.9 - 0.1 * k as f64, 0.3 + 0.2 * ring as f64];
            let _ = write!(
                text,
                "[[object]]\nname = \"ball {ring} {k}\"\nmesh = \"sphere\"\n\
                 translate = [{:.4}, {size}, {:.4}]\nscale = {size}\n\
                 material = {{ kind = \"lambert\", color = [{:.2}, {:.2}, {:.2}] }}\n",
                radius * a.cos(),
                radius * a.sin(),
                colour[0],
                colour[1],
                colour[2]
            );
        }
    }
    let o = RenderOverrides {
        ssaa: Some(4),
        cube_size: Some(128),
        lookup: Some(lookup.into()),
        no_lod,
        ..Default::default()
    };
    scene_text("crowd.toml", &text, &o)
}

/// One frame, validation clean.
fn frame(scene: &Scene) -> Frame {
    let device = device();
    let mut renderer = Renderer::new(&device, scene).unwrap_or_else(|e| panic!("{e}"));
    let frame = renderer.render(scene).unwrap_or_else(|e| panic!("{e}"));
    device.check_validation().unwrap_or_else(|e| panic!("{e}"));
    frame
}

/// The triangles the frame's probe passes and its main pass drew.
fn triangles(f: &Frame) -> (u64, u64) {
    use cubeflect::render::frame::passes::PassKind;
    let sum = |keep: &dyn Fn(PassKind) -> bool| {
        f.timing
            .passes
            .iter()
            .filter(|p| keep(p.kind))
            .map(|p| p.triangles)
            .sum::<u64>()
    };
    (
        sum(&|k| k != PassKind::Round && k != PassKind::Main),
        sum(&|k| k == PassKind::Main),
    )
}

#[test]
fn lod_draws_fewer_triangles_for_the_picture_of_no_lod_and_the_same_error() {
    // Measured (both lookups, each ball's probe moved toward the camera):
    // the probe drew 29 460 of 2 322 444 triangles (1.3%), the main view
    // 115 382 of 403 202 (29%); LOD against no-lod 55.22 and 55.54 dB;
    // in-mirror 34.89 dB against 34.49 (distance), 39.77 against 39.56
    // (hybrid). (With distance's probe at the centre: 27 276 triangles,
    // 31.69 against 31.59 dB.) A level finer or coarser everywhere (about
    // twice or half the triangles) falls outside the triangle bounds.
    let device = device();
    let reference_scene = crowd("distance", false);
    let (image, mask) = reference_in_mirrors(&device, &reference_scene, 64);
    for lookup in ["distance", "hybrid"] {
        let (full, lod) = (frame(&crowd(lookup, true)), frame(&crowd(lookup, false)));
        let ((full_probe, full_main), (lod_probe, lod_main)) = (triangles(&full), triangles(&lod));
        let (a, b) = (full.image().to_srgb8(), lod.image().to_srgb8());
        let whole = compare(&a, &b, None).unwrap().psnr;
        let in_mirror = |img| compare(img, &image, Some(&mask)).unwrap().psnr;
        let (err_full, err_lod) = (in_mirror(&a), in_mirror(&b));
        eprintln!(
            "{lookup}: probe triangles {lod_probe} of {full_probe}, main {lod_main} of {full_main}; \
             LOD against no-lod {whole:.2} dB; in-mirror against the reference {err_lod:.2} dB (no-lod {err_full:.2})"
        );
        let share = |lod: u64, full: u64| lod as f64 / full as f64;
        assert!(
            (0.008..0.018).contains(&share(lod_probe, full_probe)),
            "{lookup}: the probe drew {lod_probe} of {full_probe} triangles"
        );
        assert!(
            (0.2..0.4).contains(&share(lod_main, full_main)),
            "{lookup}: main {lod_main} of {full_main}"
        );
        assert!(whole >= 52.0, "{lookup}: LOD against no-lod {whole:.2} dB");
        assert!(
            err_lod >= err_full - 0.3,
            "{lookup}: in-mirror {err_lod:.2} dB with LOD, {err_full:.2} without"
        );
    }
}

#[test]
fn each_pass_counts_the_triangles_of_the_levels_the_plan_chose() {
    use cubeflect::render::frame::passes::PassKind;
    use cubeflect::render::plan::FramePlan;
    for strategy in ["per-face", "multiview", "layered"] {
        let mut scene = crowd("distance", false);
        scene.render.strategy = cubeflect::scene::Strategy::parse(strategy).unwrap();
        let f = frame(&scene);
        let plan = FramePlan::new(&scene);
        let render = &plan.rounds[0].renders[0];
        let level_triangles = |d: &cubeflect::render::plan::Draw| {
            scene.meshes[scene.objects[d.object].mesh].level_triangles(d.lod as usize) as u64
        };
        // Every face draws what meets it; multiview's one pass draws all of
        // its calls into each of its views.
        let want: u64 = match strategy {
            "multiview" => render.draws.iter().map(level_triangles).sum::<u64>() * 6,
            _ => render
                .draws
                .iter()
                .map(|d| level_triangles(d) * d.faces.count_ones() as u64)
                .sum(),
        };
        let probe: u64 = f
            .timing
            .passes
            .iter()
            .filter(|p| matches!(p.kind, PassKind::Face | PassKind::Probe))
            .map(|p| p.triangles)
            .sum();
        assert_eq!(probe, want, "{strategy}");
        let main: u64 = plan.main_draws.iter().map(level_triangles).sum();
        assert_eq!(triangles(&f).1, main, "{strategy}: the main pass");
    }
}
