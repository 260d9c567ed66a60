//! What a frame skips, on the GPU with validation on: every skip gives the
//! picture of `--no-skip` (max difference 1/255) while the counts show less
//! work; still probes are rendered once; many reflectors render.

mod common;
use common::{device, load, max_difference, repo, scene_text, skipped, small};
use cubeflect::output::LinearImage;
use cubeflect::render::{Frame, Renderer};
use cubeflect::scene::{Orbit, Scene};
use glam::DVec3;

/// Frames of `scene` at `times`, skipping (or not) as `no_skip` says.
fn frames(scene: &Scene, times: &[f64], no_skip: bool) -> Vec<Frame> {
    let device = device();
    let mut s = scene.clone();
    s.render.no_skip = no_skip;
    let mut renderer = Renderer::new(&device, &s).unwrap_or_else(|e| panic!("{e}"));
    let mut out = Vec::new();
    renderer
        .render_sequence(&mut s, times, 2, |_, f| {
            out.push(f);
            Ok(())
        })
        .unwrap_or_else(|e| panic!("{e}"));
    device.check_validation().unwrap_or_else(|e| panic!("{e}"));
    out
}

fn shipped() -> Vec<std::path::PathBuf> {
    let mut v: Vec<_> = std::fs::read_dir(repo().join("scenes"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    v
}

#[test]
fn every_skip_gives_the_no_skip_picture_on_every_shipped_scene() {
    let (mut culled_somewhere, mut faces_skipped_somewhere, mut probes_skipped_somewhere) = (false, false, false);
    for path in shipped() {
        let scene = load(&path, &small());
        for strategy in cubeflect::scene::Strategy::ALL {
            let mut s = scene.clone();
            s.render.strategy = strategy;
            let skip = &frames(&s, &[0.0], false)[0];
            let all = &frames(&s, &[0.0], true)[0];
            let d = max_difference(&skip.image(), &all.image());
            assert!(
                d <= 1,
                "{} {}: differs by {d}/255 from --no-skip",
                path.display(),
                strategy.name()
            );
            assert!(skip.work.faces_rendered <= all.work.faces_rendered);
            assert!(skip.work.draws_issued <= all.work.draws_issued);
            assert_eq!(all.work.draws_culled, 0, "--no-skip culls nothing");
            assert_eq!(all.work.faces_skipped, 0, "--no-skip renders every face");
            culled_somewhere |= skip.work.draws_culled > 0 && strategy != cubeflect::scene::Strategy::Multiview;
            faces_skipped_somewhere |= skip.work.faces_skipped > 0;
            probes_skipped_somewhere |= skip.work.probes_rendered < all.work.probes_rendered;
        }
    }
    // scenes/gallery.toml: flat mirrors need few faces, mirrors behind the camera none.
    assert!(faces_skipped_somewhere, "no shipped scene skipped a face");
    assert!(probes_skipped_somewhere, "no shipped scene left an unseen mirror alone");
    assert!(
        culled_somewhere,
        "no shipped scene culled a single draw: culling is off"
    );
}

#[test]
fn a_still_scene_renders_its_probes_once_however_the_camera_moves() {
    let mut scene = load(&repo().join("scenes/two_mirrors.toml"), &small());
    assert!(!scene.is_animated());
    // The eye circles the scene; no object moves.
    scene.camera.orbit = Some(Orbit {
        center: DVec3::ZERO,
        axis: DVec3::Y,
        period: 4.0,
        phase: 0.0,
    });
    scene.camera.base_eye = scene.camera.eye;
    let times = [0.0, 0.5, 1.0, 1.5];
    let skip = frames(&scene, &times, false);
    let all = frames(&scene, &times, true);
    for (i, (a, b)) in skip.iter().zip(&all).enumerate() {
        let d = max_difference(&a.image(), &b.image());
        assert!(d <= 1, "frame {i}: differs by {d}/255 from --no-skip");
        assert!(b.faces_rendered > 0, "--no-skip renders the probes in frame {i}");
        if i == 0 {
            assert_eq!(a.faces_rendered, b.faces_rendered, "frame 0 renders every probe");
        } else {
            assert_eq!(a.faces_rendered, 0, "frame {i} re-rendered a still probe");
            assert!(
                a.rounds.reason.contains("kept from an earlier frame"),
                "{}",
                a.rounds.reason
            );
        }
    }
    assert!(
        max_difference(&skip[0].image(), &skip[2].image()) > 8,
        "the camera moved: the pictures must change"
    );
}

#[test]
fn moving_mirrors_are_rendered_every_frame_and_match_no_skip() {
    let scene = load(&repo().join("scenes/orbit.toml"), &small());
    let times = [0.0, 0.3, 0.6];
    let skip = frames(&scene, &times, false);
    let all = frames(&scene, &times, true);
    for (i, (a, b)) in skip.iter().zip(&all).enumerate() {
        assert!(max_difference(&a.image(), &b.image()) <= 1, "frame {i}");
        assert_eq!(
            a.faces_rendered, b.faces_rendered,
            "frame {i}: a moving scene re-renders"
        );
    }
}

/// `n` x `n` mirror spheres, each above its own floor tile of a distinct colour.
fn tiled_mirrors(n: usize) -> String {
    let mut text = String::from(
        "[camera]\neye = [0.0, 14.0, 16.0]\ntarget = [0.0, 0.0, 0.0]\n[environment]\ncolor = [0.2, 0.3, 0.9]\n",
    );
    for i in 0..n * n {
        let (x, z) = ((i % n) as f64 - n as f64 / 2.0, (i / n) as f64 - n as f64 / 2.0);
        let color = tile_color(i);
        text += &format!(
            "[[object]]\nname = \"tile {i}\"\nmesh = \"plane\"\ntranslate = [{x}, 0.0, {z}]\nscale = 0.45\n\
             material = {{ kind = \"unlit\", color = [{}, {}, {}] }}\n\
             [[object]]\nname = \"mirror {i}\"\nmesh = \"sphere\"\ntranslate = [{x}, 1.0, {z}]\nscale = 0.3\n\
             material = {{ kind = \"mirror\" }}\n",
            color[0], color[1], color[2]
        );
    }
    text
}

#[test]
fn a_moving_object_re_renders_only_the_probe_faces_it_meets() {
    // Nine mirrors over their tiles and a small cube bobbing beside mirror 0
    // (at x = -1.5, z = -1.5). Frame 0 renders every probe; later frames only
    // the faces whose view the cube meets (with two bounces, also those
    // showing a mirror that sees it), and the picture stays the one
    // `--no-skip` gives.
    let mut text = tiled_mirrors(3);
    text += "[[object]]\nname = \"bob\"\nmesh = \"cube\"\ntranslate = [-2.2, 1.0, -1.5]\nscale = 0.1\n\
             material = { kind = \"unlit\", color = [1.0, 1.0, 1.0] }\n[object.animate]\n\
             bob = { amplitude = 0.2, period = 2.0 }\n";
    // Every strategy: each must leave the faces it does not render as they
    // were (a layered pass over some faces once cleared the others).
    let info = device().info.clone();
    let strategies = cubeflect::scene::Strategy::ALL.into_iter().filter(|&s| {
        let refusal = cubeflect::render::limits::strategy_unsupported(&info, s);
        if let Some(why) = &refusal {
            skipped(&format!("{s:?}: {why}"));
        }
        refusal.is_none()
    });
    for (strategy, bounces) in strategies.flat_map(|s| [(s, 1), (s, 2)]) {
        let o = cubeflect::scene::RenderOverrides {
            bounces: Some(bounces),
            strategy: Some(strategy.name().into()),
            ..small()
        };
        let scene = scene_text("bob.toml", &text, &o);
        let times = [0.0, 0.5, 1.0];
        let skip = frames(&scene, &times, false);
        let all = frames(&scene, &times, true);
        for (i, (a, b)) in skip.iter().zip(&all).enumerate() {
            let d = max_difference(&a.image(), &b.image());
            assert!(
                d <= 1,
                "{strategy:?}, bounces {bounces}, frame {i}: differs by {d}/255 from --no-skip"
            );
            assert!(a.faces_rendered > 0, "bounces {bounces}, frame {i}: the cube moved");
        }
        let first = skip[0].faces_rendered;
        eprintln!(
            "bounces {bounces}: faces rendered per frame {:?}",
            skip.iter().map(|f| f.faces_rendered).collect::<Vec<_>>()
        );
        for f in &skip[1..] {
            // Every probe sees the cube, in two or three of its faces (25 of
            // 54 measured with one bounce). With two, every face showing a
            // mirror as well (in rounds 1 and 2: 50 of 108 measured).
            let most = if bounces == 1 { first / 2 } else { first * 3 / 5 };
            assert!(
                f.faces_rendered < most,
                "bounces {bounces}: {} faces re-rendered of {first}",
                f.faces_rendered
            );
        }
    }
}

fn tile_color(i: usize) -> [f64; 3] {
    [0.1 + 0.1 * (i / 8 % 8) as f64, 0.1 + 0.1 * (i % 8) as f64, 0.05]
}

#[test]
fn sixty_four_mirrors_render_each_into_its_own_cube() {
    let o = cubeflect::scene::RenderOverrides {
        cube_size: Some(128),
        bounces: Some(1),
        ..small()
    };
    let mut scene = scene_text("tiles.toml", &tiled_mirrors(8), &o);
    // Per-face passes draw per-face lists (multiview draws their union).
    scene.render.strategy = cubeflect::scene::Strategy::PerFace;
    let device = device();
    let mut renderer = Renderer::new(&device, &scene).unwrap_or_else(|e| panic!("{e}"));
    let frame = renderer.render(&scene).unwrap_or_else(|e| panic!("{e}"));
    device.check_validation().unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(renderer.plan().probes.len(), 64);
    assert_eq!(frame.faces_rendered, 64 * 6);
    // Each probe looks straight down (-Y, face 3) onto its own tile.
    let size = renderer.probe_size() as usize;
    for p in 0..64 {
        let faces = renderer.read_probe(p).unwrap();
        let centre = (size / 2 * size + size / 2) * 4;
        let got = &faces[3][centre..centre + 3];
        let want = tile_color(p);
        for c in 0..3 {
            assert!(
                (got[c] as f64 - want[c]).abs() < 2e-3,
                "probe {p} sees {got:?} below it, its tile is {want:?}"
            );
        }
    }
    // Culling: a tile far off meets few faces of a probe.
    assert!(
        frame.work.draws_culled > frame.work.draws_issued / 2,
        "{:?}",
        frame.work
    );
    let all = frames(&scene, &[0.0], true);
    assert!(max_difference(&frame.image(), &all[0].image()) <= 1);
}

#[test]
fn update_modes_decide_which_frames_render_a_probe() {
    // The orbit scene moves: on-change would render every frame; "once" and
    // "every 2" render what they promise, and the frames still validate.
    let path = repo().join("scenes/orbit.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    for (mode, expect) in [
        ("\"once\"", [true, false, false, false]),
        ("{ every = 2 }", [true, false, true, false]),
    ] {
        let moded = text.replace(
            "material = { kind = \"mirror\"",
            &format!("probe = {{ update = {mode} }}\nmaterial = {{ kind = \"mirror\""),
        );
        assert_ne!(moded, text, "the scene has mirrors to give a mode");
        let scene = scene_text("orbit.toml", &moded, &small());
        let got: Vec<bool> = frames(&scene, &[0.0, 0.25, 0.5, 0.75], false)
            .iter()
            .map(|f| f.faces_rendered > 0)
            .collect();
        assert_eq!(got, expect, "update = {mode}");
    }
}

#[test]
fn the_moving_gallery_matches_no_skip_along_its_walk_with_two_bounces() {
    // Flat panels, spheres and moving objects, with faces grown through the
    // probes that see each mirror (bounces = 2), frame after frame.
    let o = cubeflect::scene::RenderOverrides {
        bounces: Some(2),
        ..small()
    };
    let scene = load(&repo().join("scenes/gallery_moving.toml"), &o);
    let times = [0.0, 3.0, 7.0, 13.0];
    let skip = frames(&scene, &times, false);
    let all = frames(&scene, &times, true);
    for (i, (a, b)) in skip.iter().zip(&all).enumerate() {
        let d = max_difference(&a.image(), &b.image());
        assert!(d <= 1, "t = {}: differs by {d}/255 from --no-skip", times[i]);
        assert!(
            a.work.faces_skipped > 0,
            "t = {}: no face skipped: {:?}",
            times[i],
            a.work
        );
        assert!(
            a.work.draws_issued < b.work.draws_issued / 2,
            "t = {}: {:?}",
            times[i],
            a.work
        );
    }
}

#[test]
fn a_floor_mirror_with_skipped_faces_matches_the_ray_traced_reference() {
    // An independent check of the faces a flat mirror needs: it reflects the
    // sky (infinitely far: the infinite lookup is exact there) and a far box,
    // and the ray tracer knows what it must show. A face wrongly skipped would
    // leave black or stale texels in the mirror.
    let text = r#"
        [camera]
        eye = [0.0, 2.0, 6.0]
        target = [0.0, 0.0, 0.0]
        fov_y = 50.0
        [render]
        width = 160
        height = 120
        cube_size = 128
        strategy = "per-face"
        [environment]
        equirect = "assets/sky.png"
        [[object]]
        name = "floor mirror"
        mesh = "plane"
        scale = 3.0
        material = { kind = "mirror" }
        # A cube probe on purpose: the faces a flat mirror needs (a planar probe is tests/planar.rs).
        probe = { kind = "cube" }
        [[object]]
        mesh = "cube"
        translate = [0.0, 4.0, -40.0]
        scale = 3.0
        material = { kind = "unlit", color = [0.9, 0.1, 0.1] }
    "#;
    let device = device();
    let base = scene_text("floor_mirror.toml", text, &cubeflect::scene::RenderOverrides::default());
    let reference = cubeflect::reference::render_reference(&device, &base, 16).unwrap();
    // Per-face passes skip the faces; multiview narrows its view mask to them.
    for strategy in [
        cubeflect::scene::Strategy::PerFace,
        cubeflect::scene::Strategy::Multiview,
    ] {
        let mut scene = base.clone();
        scene.render.strategy = strategy;
        let mut renderer = Renderer::new(&device, &scene).unwrap_or_else(|e| panic!("{e}"));
        let frame = renderer.render(&scene).unwrap_or_else(|e| panic!("{e}"));
        assert!(
            frame.work.faces_skipped >= 3,
            "{}: a floor mirror seen from above needs few faces: {:?}",
            strategy.name(),
            frame.work
        );
        device.check_validation().unwrap_or_else(|e| panic!("{e}"));
        let m = cubeflect::metrics::compare(&frame.image().to_srgb8(), &reference.image.to_srgb8(), None).unwrap();
        eprintln!("floor mirror ({}) against the reference: {m:?}", strategy.name());
        assert!(m.rmse < 0.03 && m.ssim > 0.9, "{}: {m:?}", strategy.name());
    }
}

/// Per pixel, the largest channel difference in sRGB steps.
fn pixel_differences(a: &LinearImage, b: &LinearImage) -> Vec<u8> {
    let (a, b) = (a.to_srgb8(), b.to_srgb8());
    a.pixels()
        .zip(b.pixels())
        .map(|(p, q)| (0..3).map(|c| p[c].abs_diff(q[c])).max().unwrap_or(0))
        .collect()
}

#[test]
fn auto_cube_sizes_follow_each_mirror_on_screen_and_keep_the_picture() {
    // The gallery: eight flat wall panels (they need the screen's angular
    // resolution: the largest size) and six spheres at several distances.
    let o = cubeflect::scene::RenderOverrides {
        width: Some(320),
        height: Some(180),
        cube_size: None,
        cube_auto: true,
        ..small()
    };
    let auto = load(&repo().join("scenes/gallery.toml"), &o);
    assert!(auto.render.cube_auto && auto.render.cube_size == cubeflect::scene::AUTO_CUBE_MAX);
    let fixed = |size: u32| {
        let mut s = auto.clone();
        s.render.cube_auto = false;
        s.render.cube_size = size;
        s
    };
    let device = device();
    let mut runs = Vec::new();
    for scene in [auto.clone(), fixed(256), fixed(16)] {
        let mut renderer = Renderer::new(&device, &scene).unwrap_or_else(|e| panic!("{e}"));
        let frame = renderer.render(&scene).unwrap_or_else(|e| panic!("{e}"));
        device.check_validation().unwrap_or_else(|e| panic!("{e}"));
        let probes = renderer.plan().probes.len();
        let levels: Vec<u32> = (0..probes).map(|p| renderer.probe_level(p)).collect();
        runs.push((levels, frame.image()));
    }
    let levels = &runs[0].0;
    eprintln!("auto levels {levels:?}");
    // Measured: [0, 0, 0, 0, 0, 0, 0, 0, 4, 4, 4, 3, 2, 0].
    assert!(levels[..8].iter().all(|&l| l == 0), "flat panels: {levels:?}");
    assert!(
        levels[8..].iter().any(|&l| l >= 2),
        "far spheres get smaller probes: {levels:?}"
    );
    // Among the spheres, a nearer one never gets a smaller probe (a deeper level).
    let plan = cubeflect::render::plan::FramePlan::new(&auto);
    let mut spheres: Vec<(f64, u32)> = plan.probes[8..]
        .iter()
        .map(|p| {
            let b = auto.objects[p.reflector].bounds;
            let eye = auto.camera.eye;
            ((eye - eye.clamp(b.min, b.max)).length(), p.level)
        })
        .collect();
    spheres.sort_by(|a, b| a.0.total_cmp(&b.0));
    assert!(
        spheres.windows(2).all(|w| w[0].1 <= w[1].1),
        "levels against distance: {spheres:?}"
    );
    assert!(
        runs[1].0.iter().chain(&runs[2].0).all(|&l| l == 0),
        "fixed sizes have one level"
    );
    // Against the largest size everywhere: measured mean 0.21/255 and 0.42%
    // of pixels over 16/255; with 16 everywhere many times that. A probe
    // sampled at a level it was not rendered into would be black.
    let stats = |d: Vec<u8>| {
        let n = d.len() as f64;
        let mean = d.iter().map(|&x| x as f64).sum::<f64>() / n;
        (mean, d.iter().filter(|&&x| x > 16).count() as f64 / n)
    };
    let (mean, over) = stats(pixel_differences(&runs[0].1, &runs[1].1));
    let (mean16, over16) = stats(pixel_differences(&runs[2].1, &runs[1].1));
    eprintln!(
        "auto against 256: mean {mean:.3}, over 16: {over:.4}; 16 against 256: mean {mean16:.3}, over 16: {over16:.4}"
    );
    assert!(mean < 0.5 && over < 0.01, "auto against 256: mean {mean}, over {over}");
    assert!(
        mean > 0.05,
        "auto must render some probes smaller than 256: mean {mean}"
    );
    assert!(
        over * 4.0 < over16,
        "auto {over} is not much closer to 256 than 16 everywhere ({over16})"
    );
}

#[test]
fn auto_cube_sizes_along_a_camera_path_match_no_skip() {
    // The gallery's camera walks: probes change size as mirrors come closer,
    // and a probe whose size changed is rendered again at its new level.
    let o = cubeflect::scene::RenderOverrides {
        cube_size: None,
        cube_auto: true,
        ..small()
    };
    let scene = load(&repo().join("scenes/gallery.toml"), &o);
    let times = [0.0, 6.0, 12.0];
    let skip = frames(&scene, &times, false);
    let all = frames(&scene, &times, true);
    for (i, (a, b)) in skip.iter().zip(&all).enumerate() {
        let d = max_difference(&a.image(), &b.image());
        assert!(d <= 1, "t = {}: differs by {d}/255 from --no-skip", times[i]);
    }
    // The sizes along the path, as the plan of each frame gives them: some
    // probe must change level, or this test does not test re-sizing.
    let levels: Vec<Vec<u32>> = times
        .iter()
        .map(|&t| {
            let mut posed = scene.clone();
            posed.set_time(t);
            cubeflect::render::plan::FramePlan::new(&posed)
                .probes
                .iter()
                .map(|p| p.level)
                .collect()
        })
        .collect();
    eprintln!("levels along the path {levels:?}");
    assert!(levels.windows(2).any(|w| w[0] != w[1]), "{levels:?}");
}

#[test]
fn hybrid_with_skipping_gives_the_no_skip_picture_on_the_gallery() {
    // Flat wall panels and spheres with lookup "hybrid": the faces the march
    // and its colour fetches reach must be among those the flat mirrors'
    // bound renders (a march returning NaN directions once sampled faces
    // left black, 26/255 off), and unseen mirrors and culled draws must not
    // change the picture either.
    let o = cubeflect::scene::RenderOverrides {
        width: Some(320),
        height: Some(180),
        lookup: Some("hybrid".into()),
        ..small()
    };
    let scene = load(&repo().join("scenes/gallery.toml"), &o);
    let skip = frames(&scene, &[0.0], false);
    let all = frames(&scene, &[0.0], true);
    let d = max_difference(&skip[0].image(), &all[0].image());
    assert!(d <= 1, "hybrid differs by {d}/255 from --no-skip");
    let w = skip[0].work;
    assert!(w.probes_rendered < w.probes_total && w.draws_culled > 0, "{w:?}");
    assert!(
        w.faces_rendered < 6 * w.probes_rendered,
        "a rendered flat mirror skips faces: {w:?}"
    );
}

#[test]
fn a_probe_budget_keeps_the_last_images_and_settles_on_the_unbudgeted_picture() {
    // The moving gallery under 12 faces a frame: every frame within it,
    // validation clean; then the scene stops and the faces left behind come
    // in until none is due, when the picture is the one without a budget.
    let mut scene = load(&repo().join("scenes/gallery_moving.toml"), &small());
    scene.render.cube_size = 32;
    scene.render.probe_budget = Some(12);
    let moving: Vec<f64> = (0..6).map(|i| i as f64 / 12.0).collect();
    let still = vec![0.5; 30];
    let times = [moving.clone(), still].concat();
    let budgeted = frames(&scene, &times, false);
    for (i, f) in budgeted.iter().enumerate() {
        assert!(
            f.work.faces_rendered <= 12,
            "frame {i}: {} faces",
            f.work.faces_rendered
        );
    }
    let rendered: Vec<usize> = budgeted.iter().map(|f| f.work.faces_rendered).collect();
    let settled = rendered[6..]
        .iter()
        .position(|&n| n == 0)
        .expect("every face comes in the end")
        + 6;
    assert!(settled > 7, "the stop leaves faces to catch up: {rendered:?}");
    let mut free = scene.clone();
    free.render.probe_budget = None;
    let unbudgeted = &frames(&free, &[0.5], false)[0];
    let d = max_difference(&budgeted[settled].image(), &unbudgeted.image());
    assert!(d <= 1, "settled at frame {settled}, {d}/255 from the unbudgeted frame");
    // While it moved, the budget kept images: the pictures differed.
    let moving_free = frames(&free, &moving, false);
    let d_moving = max_difference(&budgeted[5].image(), &moving_free[5].image());
    assert!(d_moving > 1, "stale faces show while it moves");
    // Kept, not blanked: close to the fresh frame over the image (measured
    // 51.84 dB; a mirror showing black or the environment where its faces
    // were left would lose far more).
    let psnr = cubeflect::metrics::compare(
        &budgeted[5].image().to_srgb8(),
        &moving_free[5].image().to_srgb8(),
        None,
    )
    .unwrap()
    .psnr;
    eprintln!("budgeted frame 5 against the unbudgeted one: {psnr:.2} dB");
    assert!(psnr >= 40.0, "{psnr:.2} dB: the stale faces are not their last images");
}
