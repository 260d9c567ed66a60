//! The lookups against the ray-traced reference on scenes/room.toml (objects
//! near a mirror in a closed room): each must beat the infinite lookup where it
//! is meant to. Validation on.

mod common;
use common::*;
use cubeflect::metrics::{compare, Metrics};
use cubeflect::reference::render_reference;
use cubeflect::render::LookupCounts;
use cubeflect::scene::{Lookup, ProbeCenter, RenderOverrides, Scene};
use glam::DVec3;
use image::RgbImage;

fn room(lookup: &str) -> Scene {
    let o = RenderOverrides {
        width: Some(200),
        height: Some(150),
        ssaa: Some(1),
        cube_size: Some(128),
        lookup: Some(lookup.into()),
        ..Default::default()
    };
    load(&repo().join("scenes/room.toml"), &o)
}

fn slab(o: DVec3, d: DVec3, lo: DVec3, hi: DVec3) -> bool {
    meets_box(o, d, (lo, hi), f64::INFINITY)
}

/// Masks of the mirror's pixels (a margin inside its silhouette) and of those
/// whose exact reflection sees the room's walls, floor or ceiling rather than
/// one of the objects.
fn masks(scene: &Scene) -> (RgbImage, RgbImage, usize, usize) {
    let cam = Pinhole::new(scene);
    let mirror = scene.objects.iter().find(|o| o.name == "mirror").unwrap();
    let (c, r) = (mirror.bounds.center(), mirror.bounds.half_extent().x);
    let things: Vec<_> = scene
        .objects
        .iter()
        .filter(|o| !o.name.ends_with("wall") && !["floor", "ceiling", "mirror"].contains(&o.name.as_str()))
        .map(|o| o.bounds)
        .collect();
    let (w, h) = (scene.render.width, scene.render.height);
    let (mut inside, mut walls) = (RgbImage::new(w, h), RgbImage::new(w, h));
    let (mut n_in, mut n_walls) = (0, 0);
    for y in 0..h {
        for x in 0..w {
            let d = cam.ray(x, y);
            let Some(t) = hit_sphere(cam.eye(), d, c, r * 0.94) else {
                continue;
            };
            inside.put_pixel(x, y, image::Rgb([255; 3]));
            n_in += 1;
            let t = hit_sphere(cam.eye(), d, c, r).unwrap_or(t);
            let p = cam.eye() + d * t;
            let refl = reflect(d, (p - c).normalize());
            if !things.iter().any(|b| slab(p, refl, b.min - 0.05, b.max + 0.05)) {
                walls.put_pixel(x, y, image::Rgb([255; 3]));
                n_walls += 1;
            }
        }
    }
    (inside, walls, n_in, n_walls)
}

#[test]
fn box_and_distance_lookups_beat_infinite_against_the_reference() {
    // Like with like: each lookup 4x supersampled against 64 spp (a render
    // at one sample a pixel against a smooth reference scores its aliasing:
    // there the probe's filtering put distance ahead of trace).
    let supersampled_room = |lookup: &str| {
        let mut s = room(lookup);
        s.render.ssaa = 4;
        s
    };
    let base = supersampled_room("infinite");
    let device = device();
    let reference = render_reference(&device, &base, 64).unwrap().image.to_srgb8();
    device.check_validation().unwrap();
    let (inside, walls, n_in, n_walls) = masks(&base);
    assert!(
        n_in > 1500 && n_walls > 300,
        "{n_in} mirror pixels, {n_walls} see walls"
    );
    let measure_scene = |scene: &Scene| -> (Metrics, Metrics) {
        let img = render(scene).to_srgb8();
        (
            compare(&img, &reference, Some(&inside)).unwrap(),
            compare(&img, &reference, Some(&walls)).unwrap(),
        )
    };
    let measure = |lookup: &str| measure_scene(&supersampled_room(lookup));
    let (inf_in, inf_walls) = measure("infinite");
    let (box_in, box_walls) = measure("box");
    let (dist_in, _) = measure("distance");
    let (trace_in, _) = measure("trace");
    // With the probe at the ball's centre (`center = "bounds"`), where box
    // and distance had it before they moved it toward the camera as hybrid
    // does (the plan's cube_probe_centre).
    let (box_centred, _) = measure_scene(&at_bounds_centres(supersampled_room("box")));
    let (dist_centred, _) = measure_scene(&at_bounds_centres(supersampled_room("distance")));
    // Measured on lavapipe (Mesa 25.0.7) at 200x150, ssaa 4, RMSE inside
    // the mirror: infinite 0.188, box 0.045, distance 0.024, trace 0.009; on
    // the walls: infinite 0.156, box 0.015. With the probe at the ball's
    // centre: box 0.086, distance 0.053.
    eprintln!(
        "inside the mirror: infinite {:.4}, box {:.4}, distance {:.4}, trace {:.4}; walls: infinite {:.4}, box {:.4}; \
         probe at the centre: box {:.4}, distance {:.4}",
        inf_in.rmse,
        box_in.rmse,
        dist_in.rmse,
        trace_in.rmse,
        inf_walls.rmse,
        box_walls.rmse,
        box_centred.rmse,
        dist_centred.rmse
    );
    assert!(
        dist_in.rmse <= 0.5 * inf_in.rmse && box_in.rmse <= 0.5 * inf_in.rmse,
        "distance {}, box {} vs infinite {}",
        dist_in.rmse,
        box_in.rmse,
        inf_in.rmse
    );
    assert!(
        box_in.rmse < 0.7 * box_centred.rmse && dist_in.rmse < 0.7 * dist_centred.rmse,
        "moved toward the camera: box {} (at the centre {}), distance {} ({})",
        box_in.rmse,
        box_centred.rmse,
        dist_in.rmse,
        dist_centred.rmse
    );
    assert!(
        box_walls.rmse < inf_walls.rmse,
        "box {} vs infinite {} on the walls",
        box_walls.rmse,
        inf_walls.rmse
    );
    assert!(
        trace_in.rmse < dist_in.rmse,
        "trace {} vs distance {}",
        trace_in.rmse,
        dist_in.rmse
    );
}

#[test]
fn tracing_matches_the_reference_inside_the_mirror() {
    // Up to the rasterized primary hit, lookup "trace" is the reference; both
    // antialiased alike (4x4 supersampling, 16 samples).
    let mut scene = room("trace");
    scene.render.ssaa = 4;
    let device = device();
    let reference = render_reference(&device, &scene, 16).unwrap().image.to_srgb8();
    let traced = render(&scene).to_srgb8();
    let (inside, _, _, _) = masks(&scene);
    let m = compare(&traced, &reference, Some(&inside)).unwrap();
    assert!(m.rmse < 0.04 && m.ssim > 0.9, "{m:?}");
}

/// `scene` rendered with `lookup` (validation on): the picture and the share
/// of mirror pixels that traced their ray.
fn shade(scene: &Scene, lookup: Lookup) -> (RgbImage, Option<f64>) {
    let frame = frame_with(scene, lookup);
    (frame.image().to_srgb8(), frame.lookups.traced_fraction())
}

/// `shade`'s picture scored inside the mirrors against a reference picture
/// and its mask (`reference_in_mirrors`): its PSNR, and the share traced.
fn psnr_in_mirrors(scene: &Scene, lookup: Lookup, (image, mask): (&RgbImage, &RgbImage)) -> (f64, Option<f64>) {
    let (img, traced) = shade(scene, lookup);
    (compare(&img, image, Some(mask)).unwrap().psnr, traced)
}

/// 160x120, 4x supersampled, cube 128: the README's bench settings.
fn supersampled_overrides() -> RenderOverrides {
    RenderOverrides {
        width: Some(160),
        height: Some(120),
        ssaa: Some(4),
        cube_size: Some(128),
        ..Default::default()
    }
}

fn supersampled(path: &str) -> Scene {
    load(&repo().join(path), &supersampled_overrides())
}

/// `scene` with every mirror's probe at its bounds' centre (`[object.probe]
/// center = "bounds"`), not moved toward the camera.
fn at_bounds_centres(mut scene: Scene) -> Scene {
    for o in &mut scene.objects {
        o.probe_center = ProbeCenter::Bounds;
    }
    scene
}

#[test]
fn hybrid_comes_within_a_db_of_tracing_inside_the_mirrors() {
    // Against the reference at 64 spp, inside the mirrors (the reference's
    // own mask), like with like: 160x120, 4x supersampled, each scene at its
    // own cube size (256). The room (objects near a mirror in a closed room),
    // the default scene, two mirror spheres with a box between them on a
    // textured floor. Each with how far ahead of distance hybrid must be
    // (measured minus 1), the most of the mirror pixels it may trace
    // (measured plus 1.5 points), and whether it must beat trace: on the
    // textured floors at grazing angles the probe shows the texture filtered,
    // trace samples it once per ray, and the reference averages it.
    // At cube 128 the room measures 37.86 dB (2.8% traced) against trace's
    // 38.05: the probe's texels blur the checker floor that rays resolve.
    // Each probe is moved toward the camera (the plan's cube_probe_centre),
    // for distance as for hybrid; the figures with it at the ball's centre
    // are in brackets.
    for (path, over_distance, most_traced, beats_trace) in [
        // Measured: hybrid 38.30 dB (2.3% traced), trace 38.05, distance 32.63
        // (25.99 with its probe at the centre; hybrid 38.06 dB and 6.8%;
        // 38.01 dB and 7.2% before jump_cell).
        ("scenes/room.toml", 4.6, 0.038, true),
        // Measured: hybrid 38.56 dB (1.9% traced), trace 37.46, distance 28.07
        // (25.73 with its probe at the centre; hybrid 38.42 dB and 3.4%; 5.5%
        // before the march stopped where its ray leaves the scene's bounds,
        // scene_exit; 38.36 dB and 5.7% before jump_cell).
        ("scenes/default.toml", 9.4, 0.034, true),
        // Measured: hybrid 38.59 dB (0.9% traced), trace 37.79, distance 32.09
        // (28.94 with its probe at the centre; hybrid 38.61 dB and 1.4%; 1.5%
        // before scene_exit; 38.60 dB and 1.7% before jump_cell).
        ("scenes/two_mirrors.toml", 5.5, 0.024, true),
    ] {
        let mut scene = supersampled(path);
        scene.render.cube_size = 256;
        let (image, mask) = reference_in_mirrors(&device(), &scene, 64);
        let psnr = |lookup: Lookup| psnr_in_mirrors(&scene, lookup, (&image, &mask));
        let (hybrid, traced) = psnr(Lookup::Hybrid);
        let (trace, _) = psnr(Lookup::Trace);
        let (distance, _) = psnr(Lookup::Distance);
        eprintln!(
            "{path}: in-mirror PSNR hybrid {hybrid:.2} dB ({traced:?} traced), trace {trace:.2}, distance {distance:.2}"
        );
        assert!(
            hybrid >= trace - 1.0,
            "{path}: hybrid {hybrid} dB against trace {trace} dB"
        );
        if beats_trace {
            assert!(hybrid > trace, "{path}: hybrid {hybrid} dB against trace {trace} dB");
        }
        assert!(
            hybrid >= distance + over_distance,
            "{path}: hybrid {hybrid} dB against distance {distance} dB"
        );
        let traced = traced.expect("mirrors in view");
        assert!(
            traced > 0.0 && traced < most_traced,
            "{path}: {traced} traced: the probe answers all but what it cannot see"
        );
    }
}

#[test]
fn a_probe_moved_toward_the_camera_traces_under_5_percent_where_its_centre_traced_more() {
    // Issue 20's target: at most 5% of the mirror pixels traced on the room,
    // default and two_mirrors (160x120, ssaa 4, cube 128, as the README's
    // bench). A mirror pixel traces where its ray passes behind something
    // the probe centre sees in front, into what that centre cannot see; the
    // points the camera sees on a ball face it, and moving the probe toward
    // them (the plan's cube_probe_centre) hides less from it. Measured: the
    // room 7.23% -> 2.62%, default 3.72% -> 2.04%, two_mirrors 1.66% ->
    // 1.15%; with outlines traced where a texel is over half a pixel's
    // footprint (march.glsl's HIT_AT_OUTLINE), 7.63% -> 2.83%, 4.19% ->
    // 2.43% and 1.90% -> 1.42%. The room is over 5% with its probe at the ball's centre, and
    // each scene traces less with it moved: a placement that did not move
    // the probe fails both.
    for (path, centred_over) in [
        ("scenes/room.toml", Some(0.07)),
        ("scenes/default.toml", None),
        ("scenes/two_mirrors.toml", None),
    ] {
        let scene = supersampled(path);
        let centred = at_bounds_centres(scene.clone());
        let moved = shade(&scene, Lookup::Hybrid).1.expect("mirrors in view");
        let at_centre = shade(&centred, Lookup::Hybrid).1.expect("mirrors in view");
        eprintln!("{path}: {moved} of the mirror pixels traced, {at_centre} with the probe at the centre");
        assert!(moved < 0.05, "{path}: {moved} traced");
        assert!(
            moved < 0.8 * at_centre,
            "{path}: {moved} traced, {at_centre} at the centre"
        );
        if let Some(over) = centred_over {
            assert!(at_centre > over, "{path}: {at_centre} traced at the centre");
        }
    }
}

#[test]
fn a_probe_too_coarse_for_its_pixels_is_traced_where_it_blurs_bringing_obj_within_a_db_of_trace() {
    // scenes/obj.toml's mirror is a cube: its flat faces show the checkered
    // floor beside them magnified, each probe texel over several of the
    // pixels that show it, and the probe blurs the checker's edges that a
    // traced ray keeps sharp. Hybrid traces where a texel, at what the ray
    // meets, is wider than `texel_pixels` (1.5) of the pixel's footprints
    // there and what the probe shows changes within a texel (march.glsl's
    // probe_too_coarse). Measured (160x120, ssaa 4, cube 128): 38.39 dB in
    // the mirror, 37.7% of its pixels traced (30.9% for coarseness); with
    // the test off (texel_pixels 0) 26.60 dB and 6.8%; trace 38.42 dB.
    // texel_pixels 3 traces 18.4% for coarseness; at 1.5 with the floor's
    // checker taken out, 9.3% (the knot's and the floor's outlines, the
    // point light's falloff). Counting any change within a texel (no
    // COARSE_CHANGE) traced 56.8% for coarseness, plain floor or not.
    let scene = supersampled("scenes/obj.toml");
    let (image, mask) = reference_in_mirrors(&device(), &scene, 64);
    let run = |scene: &Scene, texel_pixels: f64, lookup: Lookup| {
        let mut s = scene.clone();
        s.render.texel_pixels = texel_pixels;
        let frame = frame_with(&s, lookup);
        let psnr = compare(&frame.image().to_srgb8(), &image, Some(&mask)).unwrap().psnr;
        let c = frame.lookups;
        let share = |n: usize| n as f64 / c.mirror_pixels.max(1) as f64;
        (psnr, share(c.traced_pixels), share(c.traced_why[5]))
    };
    let (trace, _, _) = run(&scene, 1.5, Lookup::Trace);
    let (hybrid, traced, coarse) = run(&scene, 1.5, Lookup::Hybrid);
    let (off, off_traced, off_coarse) = run(&scene, 0.0, Lookup::Hybrid);
    let (_, _, wider) = run(&scene, 3.0, Lookup::Hybrid);
    // The floor without its checker: the probe's blur of a plain floor is
    // what a ray sees, and only outlines (the knot's, the floor's edge) trace.
    let plain = {
        let text = std::fs::read_to_string(repo().join("scenes/obj.toml")).unwrap();
        let text = text.replace("texture = \"assets/checker.png\", ", "");
        assert!(!text.contains("checker"), "the floor's texture is taken out");
        scene_text("obj.toml", &text, &supersampled_overrides())
    };
    let (_, _, plain_coarse) = run(&plain, 1.5, Lookup::Hybrid);
    eprintln!(
        "obj: trace {trace:.2} dB; hybrid {hybrid:.2} dB ({traced:.4} traced, {coarse:.4} for coarseness), \
         off {off:.2} dB ({off_traced:.4}); texel_pixels 3: {wider:.4} for coarseness; plain floor {plain_coarse:.4}"
    );
    assert!(hybrid >= trace - 1.0, "hybrid {hybrid} dB against trace {trace}");
    assert!(
        off < trace - 5.0,
        "with the test off {off} dB against trace {trace}: the probe blurs the floor"
    );
    assert_eq!(off_coarse, 0.0, "texel_pixels 0 never traces for coarseness");
    assert!(
        coarse > 0.27 && traced < 0.5,
        "{traced} traced, {coarse} for coarseness"
    );
    assert!(
        wider > 0.05 && wider < 0.75 * coarse,
        "texel_pixels 3 traces less: {wider} against {coarse}"
    );
    assert!(
        plain_coarse < 0.5 * coarse,
        "a plain floor: {plain_coarse} against {coarse}"
    );
    // A ball's curvature spreads its rays: at what they meet, each pixel's
    // footprint is wider than a texel, and only a few at outlines trace for
    // coarseness, even at texel_pixels 1 (measured: default 141 of 23064,
    // the room 69, two_mirrors 171; a cone that left out the spread of the
    // reflected directions traced 2593 of default's).
    for path in ["scenes/default.toml", "scenes/room.toml", "scenes/two_mirrors.toml"] {
        let mut s = supersampled(path);
        s.render.texel_pixels = 1.0;
        let c = frame_with(&s, Lookup::Hybrid).lookups;
        eprintln!(
            "{path}: {} of {} traced for coarseness",
            c.traced_why[5], c.mirror_pixels
        );
        assert!(c.mirror_pixels > 10_000, "{path}: {c:?}");
        assert!(
            (c.traced_why[5] as f64) < 0.01 * c.mirror_pixels as f64,
            "{path}: {c:?}"
        );
    }
}

#[test]
fn a_probe_at_a_smaller_mip_level_is_judged_coarse_by_that_level_s_texels() {
    // cube_size "auto" renders a probe into a mip level of the largest cube
    // (a ball 4 away at 160x120, ssaa 4: level 1, a 128 side of the 256
    // image), and probe_too_coarse must size its texels and step to its
    // neighbours at that level, not at level 0. At texel_pixels 0.5
    // (measured): the auto probe traces 2590 pixels for coarseness, exactly
    // what a 128 cube traces; a 256 cube traces 40, and the auto probe with
    // its texels taken from level 0 (a build that did) 61.
    let text = "[camera]\neye = [0.0, 1.6, 5.0]\ntarget = [0.0, 0.8, 0.0]\nfov_y = 50.0\n\
                [render]\ncube_size = \"auto\"\ntexel_pixels = 0.5\nlookup = \"hybrid\"\n\
                [[light]]\nkind = \"point\"\nposition = [1.0, 3.0, 2.0]\nintensity = 6.0\n\
                [[object]]\nname = \"floor\"\nmesh = \"plane\"\nscale = 5.0\n\
                material = { kind = \"lambert\", texture = \"assets/checker.png\" }\n\
                [[object]]\nname = \"ball\"\nmesh = \"sphere\"\ntranslate = [0.0, 1.0, 0.0]\n\
                material = { kind = \"mirror\" }\n";
    let overrides = RenderOverrides {
        cube_size: None,
        ..supersampled_overrides()
    };
    let auto = scene_text("mip_coarse.toml", text, &overrides);
    assert!(auto.render.cube_auto && auto.render.cube_size == 256);
    let level = cubeflect::render::plan::FramePlan::new(&auto).probes[0].level;
    assert_eq!(level, 1, "the ball's probe is a 128 side of the 256 cube");
    let coarse = |scene: &Scene| {
        let c = frame_with(scene, Lookup::Hybrid).lookups;
        assert!(c.mirror_pixels > 30_000, "{c:?}");
        c.traced_why[5]
    };
    let fixed = |size: u32| {
        let mut s = auto.clone();
        s.render.cube_auto = false;
        s.render.cube_size = size;
        coarse(&s)
    };
    let (at_level, as_128, as_256) = (coarse(&auto), fixed(128), fixed(256));
    eprintln!("traced for coarseness: auto (level 1) {at_level}, cube 128 {as_128}, cube 256 {as_256}");
    assert!(as_128 > 1000 && as_128 > 10 * as_256, "128: {as_128}, 256: {as_256}");
    assert_eq!(at_level, as_128, "level 1 of 256 is judged as a 128 cube");
}

#[test]
fn an_outline_is_traced_where_a_texel_is_over_half_a_footprint_bringing_env_color_within_a_db_of_trace() {
    // scenes/env_color.toml at cube 128: the ball shows the floor's far edge
    // against the environment and the matte ball's outline, which the probe
    // knows to half a texel (jump_cell), at about a texel a pixel. Where the
    // march meets a surface in a cell where the depth jumps, hybrid traces
    // once a texel is over a third of texel_pixels footprints (and the
    // probe changes within it). Measured (160x120, ssaa 4): 53.26 dB in the
    // mirror, 1.06% traced; without the outline rule 52.02 dB, 0.65%;
    // trace 53.22 dB.
    let scene = supersampled("scenes/env_color.toml");
    let (image, mask) = reference_in_mirrors(&device(), &scene, 64);
    let psnr = |lookup: Lookup| psnr_in_mirrors(&scene, lookup, (&image, &mask));
    let (hybrid, traced) = psnr(Lookup::Hybrid);
    let (trace, _) = psnr(Lookup::Trace);
    eprintln!("env_color: hybrid {hybrid:.2} dB ({traced:?} traced), trace {trace:.2} dB");
    // Measured 0.04 dB over trace; 1.20 under it without the outline rule.
    assert!(hybrid >= trace - 0.5, "hybrid {hybrid} dB against trace {trace}");
    let traced = traced.expect("mirrors in view");
    assert!(
        traced > 0.009 && traced < 0.014,
        "{traced} traced: the outlines (0.65% without the rule), and only those"
    );
}

#[test]
fn hybrid_against_trace_on_four_shipped_scenes_within_stated_bounds() {
    // Hybrid against trace directly, inside the mirrors (pixels trace shades
    // as mirrors). The smallest in-mirror PSNR per scene; each measured value
    // is in the comment, the bound between it and the fault it separates
    // (below). The gap is widest where
    // mirrors show a fine texture at grazing angles (the probe resolves it
    // at its own resolution, the ray at the texture's).
    // Each also against `distance` (against trace too): hybrid must beat it by
    // the margin given, about the measured one minus 1 dB.
    // The share traced is bounded too, measured plus 0.4 points (0.3 on
    // two_mirrors): on the room, default and two_mirrors under what was
    // traced before the march split the cells where the depth jumps
    // (jump_cell; then 7.9%, 6.5% and 1.9%; facing_mirrors 6.8%, whose traced
    // pixels are mostly mirrors met), on default and facing_mirrors under
    // what was traced before the march stopped where its ray leaves the
    // scene's bounds (scene_exit; 5.7% and 6.7%): a hybrid that traced
    // everything would match trace exactly. The picture's bounds were first
    // set 2 dB under the measured value, but on the room and facing_mirrors
    // over what they were before
    // (44.33 and 59.59 dB; facing_mirrors 58.02 with the split but a hit's
    // colour blended across the outline, as bilinear filtering has it, not
    // taken from its own side: onto_side). Default and two_mirrors are 0.4
    // and 0.5 dB further from trace than before (41.48 and 40.85 dB), and
    // as close to the reference (hybrid_comes_within_a_db_of_tracing_...).
    // The probe differs most from trace on the textured floors at grazing
    // angles (default, two_mirrors), where it shows the texture filtered at
    // its own resolution and trace samples it once per ray: against the
    // reference there hybrid is the closer of the two
    // (hybrid_comes_within_a_db_of_tracing_inside_the_mirrors checks it).
    // The march's old fault, horizon rays passed as sky, measured 31.82 and
    // 29.51 dB here on default and two_mirrors: under these bounds.
    // Default's and two_mirrors' bounds hold what the march asks where its
    // ray leaves the scene's bounds (exit_answer): answering the
    // environment there whatever the ray passed behind measured 40.74 dB on
    // default (rays meeting the floor within a texel of its far edge), and
    // two_mirrors was at 40.37 before the exit traced the 38 pixels the
    // march had passed as sky at an outline. facing_mirrors' holds the
    // rule that a ray which passed an outline at or past the near surface's
    // depth is not answered at the bounds (jump_cell's grazed): without it
    // 63.51 dB, rays within a texel of the lamp's outline answered as sky
    // (then 0.7 dB under the measured value; see below for today's).
    // two_mirrors' share bound (1.97%) is now over what the march traced
    // before jump_cell (1.9%); its PSNR bound separates that march.
    // Every figure here was measured with each probe at its mirror's bounds'
    // centre, and the faults they separate too, so the probes stay there
    // (`center = "bounds"`); hybrid_comes_within_a_db_of_tracing_... and
    // a_probe_moved_toward_the_camera_traces_under_5_percent_... take the
    // shipped scenes as they are, their probes moved toward the camera.
    // Since hybrid traces outlines where a texel is over half a pixel's
    // footprint (march.glsl's HIT_AT_OUTLINE), measured 46.06, 41.47, 41.01
    // and 66.16 dB, the shares the same; the faults measured again then:
    // exit_answer answering the sky wherever the ray leaves the bounds,
    // default 41.11 and two_mirrors 40.60 dB (the room 45.91); grazed
    // ignored, facing_mirrors 64.41. The bounds sit between: 41.3, 40.8,
    // 65.3 (the room's 45.5). What traced for coarseness has a bound of its
    // own, measured plus 0.4 points: 0.40, 0.46, 0.23 and 0.07% of the
    // mirror pixels.
    for (path, bound, over_distance, most_traced, most_coarse) in [
        // With levels of detail in the probes (trace's rays meet the full
        // meshes), before jump_cell: room 44.33 (45.17 without), facing_mirrors
        // 59.59 (62.39).
        ("scenes/room.toml", 45.5, 18.8, 0.076, 0.008), // measured 45.96, 7.2%; distance 26.17
        ("scenes/default.toml", 41.3, 14.2, 0.042, 0.0086), // measured 41.07, 3.7% (5.7% before scene_exit); distance 25.82
        ("scenes/two_mirrors.toml", 40.8, 10.3, 0.0197, 0.0063), // measured 40.78 (40.37 before scene_exit), 1.7%; distance 29.09
        ("scenes/facing_mirrors.toml", 65.3, 30.9, 0.064, 0.0047), // measured 64.88 (63.86 before scene_exit), 6.0% (6.7%); distance 31.94
    ] {
        let scene = at_bounds_centres(supersampled(path));
        let (traced, all) = shade(&scene, Lookup::Trace);
        assert_eq!(all, Some(1.0), "{path}: trace traces every mirror pixel");
        let frame = frame_with(&scene, Lookup::Hybrid);
        let hybrid = frame.image().to_srgb8();
        // The share bounds are the other reasons' (they were set before
        // hybrid traced where its probe is too coarse, and catch those
        // reasons' faults): what traced for coarseness is left out.
        let c = frame.lookups;
        let share = c
            .traced_fraction()
            .map(|f| f - c.traced_why[5] as f64 / c.mirror_pixels as f64);
        let (distance, _) = shade(&scene, Lookup::Distance);
        // The mirror pixels: where trace marks them (the image's alpha is
        // dropped at output; render the mask from the reference's geometry).
        let device = device();
        let mask = render_reference(&device, &scene, 4).unwrap().mirror_mask();
        let m = compare(&hybrid, &traced, Some(&mask)).unwrap();
        let d = compare(&distance, &traced, Some(&mask)).unwrap();
        let coarse = c.traced_why[5] as f64 / c.mirror_pixels as f64;
        eprintln!(
            "{path}: against trace inside the mirrors, hybrid {:.2} dB ({share:?} traced, {coarse:.4} for coarseness), \
             distance {:.2} dB",
            m.psnr, d.psnr
        );
        assert!(m.psnr >= bound, "{path}: {:.2} dB < {bound}", m.psnr);
        let share = share.expect("mirrors in view");
        assert!(share < most_traced, "{path}: {share} of the mirror pixels traced");
        assert!(
            coarse < most_coarse,
            "{path}: {coarse} of the mirror pixels traced for coarseness"
        );
        assert!(
            m.psnr >= d.psnr + over_distance,
            "{path}: hybrid {:.2} dB, distance {:.2} dB",
            m.psnr,
            d.psnr
        );
    }
}

#[test]
fn the_conversion_flags_the_cells_a_silhouette_crosses_and_no_others() {
    // A square plate 1 in front of a probe, a wall behind it, both facing
    // it: in the probe's -Z face each cell whose four texels all see the
    // plate, or all the wall, is smooth; each whose texels see both straddles
    // the plate's outline and is flagged, so that a ray crossing the surface
    // there traces. With the wall at 3 the outline's jump in inverse depth is
    // 2/3 of the plate's, at 1.25 it is 0.2: a tolerance past about 6 texel
    // angles (three times the shipped one) leaves that outline smooth.
    // Catches a conversion that flags nothing (rays behind the plate would
    // take the wall's colour) and one that flags by slant or distance alone;
    // with `cube_size = "auto"` the probe renders at a coarser level into the
    // first texels of the shared depth image, which catches a conversion
    // that reads that image at mip 0's coordinates. The probe stays at the
    // mirror's centre (`center = "bounds"`), where the texels' rays start.
    for (wall, auto) in [(3.0, false), (1.25, false), (3.0, true)] {
        let text = format!(
            "[camera]\neye = [0.0, 0.0, 1.5]\ntarget = [0.0, 0.0, 0.0]\n\
             [[object]]\nmesh = \"sphere\"\nscale = 0.05\nmaterial = {{ kind = \"mirror\" }}\nprobe = {{ center = \"bounds\" }}\n\
             [[object]]\nmesh = \"plane\"\ntranslate = [0.2, 0.1, -1.0]\nrotate = [90.0, 0.0, 0.0]\nscale = 0.4\n\
             material = {{ kind = \"unlit\" }}\n\
             [[object]]\nmesh = \"plane\"\ntranslate = [0.0, 0.0, -{wall}]\nrotate = [90.0, 0.0, 0.0]\nscale = 8.0\n\
             material = {{ kind = \"unlit\" }}\n"
        );
        let o = RenderOverrides {
            width: Some(32),
            height: Some(24),
            cube_size: (!auto).then_some(64),
            cube_auto: auto,
            lookup: Some("hybrid".into()),
            ..Default::default()
        };
        let scene = scene_text("plate.toml", &text, &o);
        let device = device();
        let mut renderer = cubeflect::render::Renderer::new(&device, &scene).unwrap_or_else(|e| panic!("{e}"));
        renderer.render(&scene).unwrap_or_else(|e| panic!("{e}"));
        let cells = renderer.read_distance_pyramid(0, 0, true).unwrap().unwrap();
        device.check_validation().unwrap();
        let level = renderer.probe_level(0);
        assert_eq!(level > 0, auto, "the probe's level: {level}");
        let side = (renderer.probe_size() >> level) as usize;
        let centre = scene.objects[0].bounds.center();
        // Whether texel (i, j)'s ray meets the plate ([0.2 +- 0.4] x [0.1 +- 0.4] at z = -1).
        let plate = |i: usize, j: usize| {
            let d = texel_ray(5, (i, j), side);
            let p = centre + d * ((-1.0 - centre.z) / d.z);
            (p.x - 0.2).abs() < 0.4 && (p.y - 0.1).abs() < 0.4
        };
        let (mut straddling, mut flagged_wrongly, mut missed) = (0, 0, 0);
        for j in 0..side - 1 {
            for i in 0..side - 1 {
                let seen = [(0, 0), (1, 0), (0, 1), (1, 1)].map(|(di, dj)| plate(i + di, j + dj));
                let mixed = seen.iter().any(|&p| p) && !seen.iter().all(|&p| p);
                let flagged = cells[5][j * side + i] < 0.0;
                straddling += usize::from(mixed);
                missed += usize::from(mixed && !flagged);
                flagged_wrongly += usize::from(!mixed && flagged);
            }
        }
        eprintln!(
            "wall at {wall}, {side} texels: {straddling} cells straddle the plate's outline; {missed} not flagged, {flagged_wrongly} flagged off it"
        );
        // About 1.6 face widths of outline: 97 cells at 64 texels.
        assert!(straddling > side, "the plate's outline crosses {straddling} cells");
        assert_eq!(missed, 0, "wall at {wall}: cells across the outline left smooth");
        assert_eq!(flagged_wrongly, 0, "wall at {wall}: cells on one plane flagged");
    }
}

/// The six walls of a closed room, as (outward axis, the rotation that turns
/// the built-in plane, facing +Y, to face the room's inside).
const INWARD_WALLS: [([f64; 3], &str); 6] = [
    ([0.0, -1.0, 0.0], "[0.0, 0.0, 0.0]"),
    ([0.0, 1.0, 0.0], "[180.0, 0.0, 0.0]"),
    ([-1.0, 0.0, 0.0], "[0.0, 0.0, -90.0]"),
    ([1.0, 0.0, 0.0], "[0.0, 0.0, 90.0]"),
    ([0.0, 0.0, -1.0], "[90.0, 0.0, 0.0]"),
    ([0.0, 0.0, 1.0], "[-90.0, 0.0, 0.0]"),
];

/// A plane object in the scene format.
fn wall(translate: [f64; 3], rotate: &str, scale: &str, material: &str) -> String {
    format!(
        "[[object]]\nmesh = \"plane\"\ntranslate = [{}, {}, {}]\nrotate = {rotate}\nscale = {scale}\nmaterial = {material}\n",
        translate[0], translate[1], translate[2]
    )
}

#[test]
fn hybrid_traces_only_where_the_probe_cannot_answer() {
    // A mirror ball alone in a closed room: everything its rays meet, the
    // probe centre sees too, and the walls are planes, which the march's
    // interpolated surface holds exactly: it answers every pixel and agrees
    // with tracing. A box beside the ball hides part of the room from the
    // probe centre: the rays that pass behind it trace, and only those. The
    // probe is kept at the ball's centre (`center = "bounds"`), from where
    // this test works out what it sees.
    let room = |with_box: bool| {
        let mut text = String::from(
            "[camera]\neye = [0.0, 0.5, 3.0]\ntarget = [0.0, 0.0, 0.0]\n[environment]\ncolor = [0.0, 0.0, 0.0]\n",
        );
        for (i, (axis, rotate)) in INWARD_WALLS.iter().enumerate() {
            // Walls 2 from the centre, the +Z one 4 (the camera stands there).
            let t = axis.map(|a| a * if axis[2] > 0.0 { 4.0 } else { 2.0 });
            let color = format!("[{}, 0.5, {}]", 0.1 + 0.15 * i as f64, 0.9 - 0.15 * i as f64);
            text += &wall(
                t,
                rotate,
                "[2.0, 1.0, 4.0]",
                &format!("{{ kind = \"unlit\", color = {color} }}"),
            );
        }
        text += "[[object]]\nname = \"ball\"\nmesh = \"sphere\"\nscale = 0.6\nmaterial = { kind = \"mirror\" }\n\
                 probe = { center = \"bounds\" }\n";
        if with_box {
            text += "[[object]]\nmesh = \"cube\"\ntranslate = [1.0, 0.0, 0.6]\nscale = 0.25\n\
                     material = { kind = \"unlit\", color = [1.0, 1.0, 0.0] }\n";
        }
        let o = RenderOverrides {
            width: Some(96),
            height: Some(72),
            ssaa: Some(2),
            cube_size: Some(128),
            ..Default::default()
        };
        scene_text("closed.toml", &text, &o)
    };
    let (empty_frame, boxed_frame) = (
        frame_with(&room(false), Lookup::Hybrid),
        frame_with(&room(true), Lookup::Hybrid),
    );
    let (hybrid, empty) = (empty_frame.image().to_srgb8(), empty_frame.lookups.traced_fraction());
    let (traced, _) = shade(&room(false), Lookup::Trace);
    let (hybrid_boxed, boxed) = (boxed_frame.image().to_srgb8(), boxed_frame.lookups.traced_fraction());
    let (traced_boxed, _) = shade(&room(true), Lookup::Trace);
    let (empty, boxed) = (empty.unwrap(), boxed.unwrap());
    // Where the traced pixels are, by the test's own geometry: a mirror pixel
    // whose reflected ray meets a wall at a point the probe centre sees
    // behind the box cannot be answered by the probe. Catches a hybrid that
    // traces as many pixels as it should but the wrong ones.
    let places = hidden_by_the_box(&room(true), &empty_frame, &boxed_frame);
    // Measured: 9 of 9 surely hidden pixels traced (the box hides little of
    // the room), and 45 of the 45 pixels the box made traced near it (46 of
    // 46 before the march split the cells where the depth jumps).
    eprintln!("{places:?}");
    let (hidden_traced, hidden) = places.hidden;
    assert!(hidden >= 8, "rays behind the box: {hidden}");
    assert!(
        hidden_traced + 1 >= hidden,
        "of {hidden} mirror pixels whose rays pass behind the box, only {hidden_traced} traced"
    );
    let (new_near_box, new) = places.newly_traced;
    assert!(
        new > 0 && new_near_box as f64 >= 0.95 * new as f64,
        "of {new} pixels the box made traced, only {new_near_box} reflect a ray that passes behind or near it"
    );
    let device = device();
    let mask = render_reference(&device, &room(false), 4).unwrap().mirror_mask();
    let agree = compare(&hybrid, &traced, Some(&mask)).unwrap().psnr;
    // With the box, what the probe cannot see is traced: still what a ray sees.
    let boxed_mask = render_reference(&device, &room(true), 4).unwrap().mirror_mask();
    let agree_boxed = compare(&hybrid_boxed, &traced_boxed, Some(&boxed_mask)).unwrap().psnr;
    // Measured on Mesa 25.0.7: nothing traced in the empty room, 1.17% with
    // the box; hybrid against trace inside the mirror 49.87 dB empty and
    // 44.93 dB with the box (42.95 before the split at depth jumps, 36.90
    // before the march solved each cell's patch exactly and flagged
    // silhouettes at the conversion).
    eprintln!(
        "traced: empty room {empty:.4}, with a box {boxed:.4}; against trace {agree:.2} dB empty, {agree_boxed:.2} dB with the box"
    );
    assert!(agree_boxed > 44.0, "with the box: {agree_boxed} dB against trace");
    assert!(empty < 0.002, "an empty room: {empty} of the mirror traced");
    assert!(agree > 46.0, "what the probe answers is what a ray sees: {agree} dB");
    assert!(
        boxed > empty + 0.004,
        "the box hides some of the room: {boxed} against {empty}"
    );
}

/// Where hybrid traced in the closed room with the box, by the test's
/// geometry (the ball of radius 0.6 at the origin, the box [0.75, 1.25] x
/// [-0.25, 0.25] x [0.35, 0.85], the walls at x, y = +-2, z = -2 and 4).
#[derive(Debug)]
struct TracedPlaces {
    /// (traced, all) mirror pixels whose reflected ray meets a wall at a
    /// point the probe centre sees behind the box (shrunk by 0.03: surely).
    hidden: (usize, usize),
    /// (near the box, all) pixels traced with the box and not without it:
    /// near means the reflected ray, or the probe centre's line to where it
    /// meets a wall, passes within 0.1 of the box.
    newly_traced: (usize, usize),
}

fn hidden_by_the_box(
    scene: &Scene,
    empty: &cubeflect::render::Frame,
    boxed: &cubeflect::render::Frame,
) -> TracedPlaces {
    let cam = Pinhole::new(scene);
    let ssaa = scene.render.ssaa as f64;
    let (centre, half) = (DVec3::new(1.0, 0.0, 0.6), 0.25);
    let near_box =
        |o: DVec3, d: DVec3, margin: f64| meets_box(o, d, (centre - (half + margin), centre + (half + margin)), 1.0);
    let (room_lo, room_hi) = (DVec3::new(-2.0, -2.0, -2.0), DVec3::new(2.0, 2.0, 4.0));
    let traced = |f: &cubeflect::render::Frame, i: usize| LookupCounts::is_traced(f.rgba[i * 4 + 3]);
    let mut places = TracedPlaces {
        hidden: (0, 0),
        newly_traced: (0, 0),
    };
    for sy in 0..boxed.height {
        for sx in 0..boxed.width {
            let i = (sy * boxed.width + sx) as usize;
            let d = cam.ray_through((sx as f64 + 0.5) / ssaa, (sy as f64 + 0.5) / ssaa);
            // Inside the ball's silhouette (the mesh is a tessellated sphere)
            // and not behind the box as the camera sees it.
            let Some(t) = hit_sphere(cam.eye(), d, DVec3::ZERO, 0.58) else {
                continue;
            };
            if near_box(cam.eye(), d * t, 0.03) {
                continue;
            }
            let p = cam.eye() + d * t;
            let r = reflect(d, p.normalize());
            // Where the reflected ray leaves the room (the box aside).
            let exit = ((room_hi - p) / r).max((room_lo - p) / r).min_element();
            let wall = p + r * exit;
            let direct = near_box(p, r * exit, 0.1);
            let hidden_surely = !near_box(p, r * exit, 0.03) && near_box(DVec3::ZERO, wall, -0.03);
            let hidden_maybe = near_box(DVec3::ZERO, wall, 0.1);
            if hidden_surely {
                places.hidden.1 += 1;
                places.hidden.0 += traced(boxed, i) as usize;
            }
            if traced(boxed, i) && !traced(empty, i) {
                places.newly_traced.1 += 1;
                places.newly_traced.0 += (direct || hidden_maybe) as usize;
            }
        }
    }
    places
}

/// Vulkan's cube faces: the direction of face coordinates (u, v) on face f
/// is M + u A + v B (the face selection table, FACTS.md).
const FACE_AXES: [([f64; 3], [f64; 3], [f64; 3]); 6] = [
    ([1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, -1.0, 0.0]),
    ([-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]),
    ([0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
    ([0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]),
    ([0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]),
    ([0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]),
];

/// The (unnormalised) direction through the centre of texel (i, j) of face
/// `face` of a cube of `side` texels: M + u A + v B (FACE_AXES).
fn texel_ray(face: usize, (i, j): (usize, usize), side: usize) -> DVec3 {
    let (m, a, b) = FACE_AXES[face];
    let u = (i as f64 + 0.5) / side as f64 * 2.0 - 1.0;
    let v = (j as f64 + 0.5) / side as f64 * 2.0 - 1.0;
    DVec3::from(m) + DVec3::from(a) * u + DVec3::from(b) * v
}

/// Where the ray c + t d first meets a wall of the cube x, y, z = +-s that
/// holds c: (t, the wall as 2 axis + whether the positive side).
fn first_wall(c: DVec3, d: DVec3, s: f64) -> (f64, usize) {
    (0..3)
        .filter(|&k| d[k] != 0.0)
        .map(|k| {
            (
                ((if d[k] > 0.0 { s } else { -s }) - c[k]) / d[k],
                2 * k + usize::from(d[k] > 0.0),
            )
        })
        .fold((f64::INFINITY, 0), |x, y| if y.0 < x.0 { y } else { x })
}

#[test]
fn stored_distances_keep_their_precision_from_small_to_large_scenes() {
    // A probe off the centre of a closed cube of half size s: every texel of
    // every face stores the distance from the probe centre to the wall its
    // ray meets first, worked out here from the face table; R32F keeps it
    // to a few ulps however large or small s is. The pyramid's next level
    // holds the min and max of each texel's four and their neighbours. The
    // probe is kept at the ball's centre (`center = "bounds"`).
    for s in [1e-3, 1.0, 1e3, 1e5] {
        let centre = DVec3::new(0.3, 0.2, -0.1) * s;
        let mut text = format!("[camera]\neye = [0.0, 0.0, {}]\ntarget = [0.0, 0.0, 0.0]\n", 0.7 * s);
        for (axis, rotate) in INWARD_WALLS {
            let scale = format!("{}", s * 1.01);
            text += &wall(axis.map(|a| a * s), rotate, &scale, "{ kind = \"unlit\" }");
        }
        text += &format!(
            "[[object]]\nmesh = \"sphere\"\ntranslate = [{}, {}, {}]\nscale = {}\nmaterial = {{ kind = \"mirror\" }}\n\
             probe = {{ center = \"bounds\" }}\n",
            centre.x,
            centre.y,
            centre.z,
            0.1 * s
        );
        let o = RenderOverrides {
            width: Some(32),
            height: Some(24),
            cube_size: Some(32),
            lookup: Some("hybrid".into()),
            ..Default::default()
        };
        let scene = scene_text("cube_room.toml", &text, &o);
        let c = scene.objects[6].bounds.center();
        let device = device();
        let mut renderer = cubeflect::render::Renderer::new(&device, &scene).unwrap_or_else(|e| panic!("{e}"));
        renderer.render(&scene).unwrap_or_else(|e| panic!("{e}"));
        let faces = renderer.read_distances(0).unwrap().expect("hybrid keeps distances");
        let (lo, hi) = (
            renderer.read_distance_pyramid(0, 1, false).unwrap().unwrap(),
            renderer.read_distance_pyramid(0, 1, true).unwrap().unwrap(),
        );
        let cells = renderer.read_distance_pyramid(0, 0, true).unwrap().unwrap();
        device.check_validation().unwrap();
        let side = 32usize;
        // Each cell whose four texels see one wall (seen at up to about 60
        // degrees from this off-centre probe) is one smooth surface (a positive sign at the base of the max pyramid).
        let wall_of = |f: usize, i: usize, j: usize| first_wall(c, texel_ray(f, (i, j), side), s).1;
        let mut one_wall = 0;
        for (f, cells) in cells.iter().enumerate() {
            for j in 0..side - 1 {
                for i in 0..side - 1 {
                    let w = wall_of(f, i, j);
                    if [(1, 0), (0, 1), (1, 1)]
                        .iter()
                        .all(|&(di, dj)| wall_of(f, i + di, j + dj) == w)
                    {
                        one_wall += 1;
                        let flag = cells[j * side + i];
                        assert!(
                            flag >= 0.0,
                            "scale {s:e}: face {f} cell ({i}, {j}) on one wall flagged {flag}"
                        );
                    }
                }
            }
        }
        assert!(one_wall > 5000, "{one_wall} cells on one wall");
        let mut worst: f64 = 0.0;
        for f in 0..6 {
            for j in 0..side {
                for i in 0..side {
                    let d = texel_ray(f, (i, j), side);
                    // The first wall: the smallest positive crossing of x, y or z = +-s.
                    let (t, _) = first_wall(c, d, s);
                    let want = t * d.length();
                    let got = faces[f][j * side + i] as f64;
                    worst = worst.max((got - want).abs() / want);
                }
            }
            // Level 1 against level 0: min and max over the 4 x 4 block.
            for j in 0..side / 2 {
                for i in 0..side / 2 {
                    let block = (2 * j).saturating_sub(1)..(2 * j + 3).min(side);
                    let cols = (2 * i).saturating_sub(1)..(2 * i + 3).min(side);
                    let values: Vec<f32> = block
                        .flat_map(|y| cols.clone().map(move |x| (x, y)))
                        .map(|(x, y)| faces[f][y * side + x])
                        .collect();
                    let min = values.iter().copied().fold(f32::INFINITY, f32::min);
                    let max = values.iter().copied().fold(0.0, f32::max);
                    assert_eq!(
                        lo[f][j * side / 2 + i],
                        min,
                        "scale {s:e}, face {f}, level 1 min at ({i}, {j})"
                    );
                    assert_eq!(
                        hi[f][j * side / 2 + i],
                        max,
                        "scale {s:e}, face {f}, level 1 max at ({i}, {j})"
                    );
                }
            }
        }
        // Measured: 3.1e-7 at 1e-3, 3.2e-7 at 1, 3.3e-7 at 1e3, 2.3e-7 at
        // 1e5 (float's epsilon is 1.2e-7; half floats would give ~5e-4).
        eprintln!("scale {s:e}: largest relative distance error {worst:.2e}");
        assert!(worst < 1e-6, "scale {s:e}: relative error {worst:e}");
    }
}

#[test]
fn hybrid_answers_rays_that_leave_the_scene_past_what_they_passed_behind() {
    // A mirror ball beside a post, under a sky: rays from the ball's side
    // pass the post into what the probe centre sees behind it. With nothing
    // there but the sky (the post is the scene's end on that side), the
    // march answers them where they leave the scene's bounds (march.glsl's
    // scene_exit and exit_answer); with a backdrop behind the post they meet
    // it where the probe centre cannot see, and must still be traced. The
    // probe is kept at the ball's centre (`center = "bounds"`), from where
    // this test works out what it sees.
    let scene = |backdrop: bool| {
        let mut text = String::from(
            "[camera]\neye = [0.0, 0.4, 3.0]\ntarget = [0.0, 0.0, 0.0]\nfov_y = 30.0\n\
             [environment]\nequirect = \"assets/sky.png\"\n\
             [[object]]\nname = \"ball\"\nmesh = \"sphere\"\nscale = 0.6\nmaterial = { kind = \"mirror\" }\n\
             probe = { center = \"bounds\" }\n\
             [[object]]\nname = \"post\"\nmesh = \"cube\"\ntranslate = [-1.2, 0.2, 0.4]\nscale = [0.15, 0.6, 0.15]\n\
             material = { kind = \"unlit\", color = [0.9, 0.3, 0.2] }\n",
        );
        if backdrop {
            text += &wall(
                [-3.0, 0.0, 0.0],
                "[0.0, 0.0, -90.0]",
                "[6.0, 1.0, 6.0]",
                "{ kind = \"unlit\", texture = \"assets/checker.png\", color = [0.2, 0.5, 0.9] }",
            );
        }
        let o = RenderOverrides {
            width: Some(96),
            height: Some(72),
            ssaa: Some(2),
            cube_size: Some(128),
            ..Default::default()
        };
        scene_text("exit.toml", &text, &o)
    };
    // By the test's geometry: the sub-pixels inside the ball whose reflected
    // ray misses the post (by 0.05) but reaches a point the ball's centre
    // sees behind it (the post shrunk by 0.05, three texels of the probe at
    // the post: surely hidden, not at its outline, which the probe knows to
    // a texel) before the backdrop's plane (x = -3), and meets that plane
    // within the backdrop's square.
    let (lo, hi) = (DVec3::new(-1.35, -0.4, 0.25), DVec3::new(-1.05, 0.8, 0.55));
    let meets = |o: DVec3, d: DVec3, margin: f64| meets_box(o, d, (lo - margin, hi + margin), 1.0);
    let hidden_pixels = |frame: &cubeflect::render::Frame, scene: &Scene| {
        let cam = Pinhole::new(scene);
        let ssaa = scene.render.ssaa as f64;
        let (mut traced, mut all) = (0, 0);
        for sy in 0..frame.height {
            for sx in 0..frame.width {
                let d = cam.ray_through((sx as f64 + 0.5) / ssaa, (sy as f64 + 0.5) / ssaa);
                let Some(t) = hit_sphere(cam.eye(), d, DVec3::ZERO, 0.58) else {
                    continue;
                };
                let p = cam.eye() + d * t;
                let r = reflect(d, p.normalize());
                if r.x >= -1e-3 || meets(p, r * 40.0, 0.05) {
                    continue;
                }
                let to_backdrop = (-3.0 - p.x) / r.x;
                let behind = (1..=400).any(|k| meets(DVec3::ZERO, p + r * (to_backdrop * k as f64 / 400.0), -0.05));
                let on_backdrop = (p + r * to_backdrop).abs().max_element() < 5.9;
                if behind && on_backdrop {
                    all += 1;
                    let i = (sy * frame.width + sx) as usize;
                    traced += usize::from(LookupCounts::is_traced(frame.rgba[i * 4 + 3]));
                }
            }
        }
        (traced, all)
    };
    let device = device();
    for backdrop in [false, true] {
        let s = scene(backdrop);
        let frame = frame_with(&s, Lookup::Hybrid);
        let (traced, all) = hidden_pixels(&frame, &s);
        let hybrid = frame.image().to_srgb8();
        let (trace, _) = shade(&s, Lookup::Trace);
        let mask = render_reference(&device, &s, 4).unwrap().mirror_mask();
        let agree = compare(&hybrid, &trace, Some(&mask)).unwrap().psnr;
        eprintln!(
            "backdrop {backdrop}: {traced} of {all} rays passing behind the post traced ({:?} by reason); \
             against trace {agree:.2} dB",
            frame.lookups.traced_why
        );
        // Measured: 0 of 78 traced without the backdrop (67 of 78 before the
        // march stopped at the bounds), 78 of 78 with it.
        assert!(all >= 60, "backdrop {backdrop}: only {all} rays pass behind the post");
        if backdrop {
            assert!(
                traced as f64 >= 0.95 * all as f64,
                "{traced} of {all} rays that meet the backdrop behind the post traced"
            );
        } else {
            assert!(
                traced as f64 <= 0.1 * all as f64,
                "{traced} of {all} rays that pass behind the post into the sky traced"
            );
        }
        // Measured 45.55 dB without the backdrop (44.86 before the march
        // stopped at the bounds: what it answers there is what trace sees)
        // and 37.48 with it (the checker at the probe's resolution).
        let bound = if backdrop { 35.5 } else { 43.5 };
        assert!(agree > bound, "backdrop {backdrop}: {agree} dB against trace");
    }
    device.check_validation().unwrap();
}
