//! Planar probes on the GPU, validation on: a flat mirror rendered from the
//! mirrored camera against the ray-traced reference and against `trace`,
//! nothing behind the mirror leaking in, bounces across planar and cube
//! probes, and skipping that follows the camera.

mod common;
use common::*;
use cubeflect::metrics::compare;
use cubeflect::reference::render_reference;
use cubeflect::render::{Frame, Renderer};
use cubeflect::scene::{Lookup, Orbit, ProbeKind, RenderOverrides, Scene};
use glam::DVec3;
use image::RgbImage;

fn supersampled() -> RenderOverrides {
    RenderOverrides {
        width: Some(160),
        height: Some(120),
        ssaa: Some(4),
        cube_size: Some(128),
        ..Default::default()
    }
}

/// `scene` with `lookup`, one frame (validation on): the picture and the frame.
fn shade(scene: &Scene, lookup: Lookup) -> (RgbImage, Frame) {
    let frame = frame_with(scene, lookup);
    (frame.image().to_srgb8(), frame)
}

/// In-mirror PSNR of `lookup` and of `trace` against the 64 spp reference
/// (its own mirror mask), like with like: the same size, 4x supersampled.
fn against_reference(scene: &Scene, lookups: &[Lookup]) -> Vec<f64> {
    let (image, mask) = reference_in_mirrors(&device(), scene, 64);
    lookups
        .iter()
        .map(|&l| compare(&shade(scene, l).0, &image, Some(&mask)).unwrap().psnr)
        .collect()
}

#[test]
fn the_floor_mirrors_planar_probe_comes_within_a_db_of_tracing() {
    let scene = load(&repo().join("scenes/floor_mirror.toml"), &supersampled());
    let plan = cubeflect::render::plan::FramePlan::new(&scene);
    assert!(
        plan.probes[0].planar.is_some(),
        "the flat floor mirror gets a planar probe"
    );
    let psnr = against_reference(&scene, &[Lookup::Distance, Lookup::Trace]);
    let (planar, trace) = (psnr[0], psnr[1]);
    // The same floor as a cube probe, the best cube lookup but hybrid: the
    // ball a few tenths above the probe centre is what cubes get wrong.
    let mut cube = scene.clone();
    cube.objects[1].probe_kind = ProbeKind::Cube;
    let cube_psnr = against_reference(&cube, &[Lookup::Distance])[0];
    // Measured: planar 48.86 dB, trace 48.88 dB, the cube with distance
    // 15.19 dB.
    eprintln!("in-mirror PSNR: planar {planar:.2} dB, trace {trace:.2} dB, cube (distance) {cube_psnr:.2} dB");
    assert!(planar >= trace - 1.0, "planar {planar} dB against trace {trace} dB");
    assert!(
        planar >= cube_psnr + 10.0,
        "planar {planar} dB against a cube's {cube_psnr} dB"
    );
}

/// A floor mirror with a bright cube half below it: its upper half stands
/// on the mirror and is reflected; its lower half lies between the mirror
/// and the mirrored eye, where only the oblique near plane keeps it out of
/// the planar probe.
const STRADDLING: &str = r#"
    [camera]
    eye = [0.0, 1.5, 5.0]
    target = [0.0, 0.0, 0.0]
    [environment]
    color = [0.3, 0.5, 0.8]
    [[light]]
    kind = "directional"
    direction = [-0.3, -1.0, -0.5]
    [[object]]
    name = "floor mirror"
    mesh = "plane"
    scale = 3.0
    material = { kind = "mirror" }
    [[object]]
    name = "straddling cube"
    mesh = "cube"
    translate = [0.4, -0.4, -0.6]
    scale = 0.6
    material = { kind = "unlit", color = [1.0, 0.0, 1.0] }
    [[object]]
    name = "ball"
    mesh = "sphere"
    translate = [-0.8, 0.5, 0.3]
    scale = 0.4
    material = { kind = "lambert", color = [0.9, 0.8, 0.2] }
"#;

#[test]
fn nothing_behind_the_mirror_leaks_into_the_planar_probe() {
    // Full detail: trace tests the rays against the full mesh, and a level
    // of detail moves the ball's silhouette by up to a quarter pixel in the
    // planar probe (43.20 dB with it), which is not what this test is about.
    let o = RenderOverrides {
        no_lod: true,
        ..small()
    };
    let scene = scene_text("straddling.toml", STRADDLING, &o);
    let plan = cubeflect::render::plan::FramePlan::new(&scene);
    assert!(plan.probes[0].planar.is_some(), "the floor mirror gets a planar probe");
    let (planar, _) = shade(&scene, Lookup::Infinite);
    let (traced, frame) = shade(&scene, Lookup::Trace);
    let mask = render_reference(&device(), &scene, 1).unwrap().mirror_mask();
    let m = compare(&planar, &traced, Some(&mask)).unwrap();
    // Measured 78.52 dB; with the plain near plane (the part below the
    // mirror drawn into the probe) 25.09 dB.
    eprintln!("planar against trace inside the mirror: {:.2} dB", m.psnr);
    assert!(m.psnr >= 45.0, "{:.2} dB", m.psnr);
    assert!(frame.lookups.mirror_pixels > 1000);
}

/// Two facing planar mirrors (walls) with a ball between them, and a mirror
/// ball on a planar floor mirror: reflections of reflections across kinds.
const ACROSS_KINDS: &str = r#"
    [camera]
    eye = [0.6, 1.4, 3.2]
    target = [0.0, 0.6, 0.0]
    fov_y = 60.0
    [environment]
    color = [0.3, 0.5, 0.8]
    [[light]]
    kind = "directional"
    direction = [-0.3, -1.0, -0.5]
    [[object]]
    name = "floor mirror"
    mesh = "plane"
    scale = 2.0
    material = { kind = "mirror", tint = [0.8, 0.8, 0.8] }
    [[object]]
    name = "left wall mirror"
    mesh = "plane"
    translate = [-2.0, 1.0, 0.0]
    rotate = [0.0, 0.0, -90.0]
    scale = 1.0
    material = { kind = "mirror", tint = [0.9, 0.8, 0.8] }
    [[object]]
    name = "right wall mirror"
    mesh = "plane"
    translate = [2.0, 1.0, 0.0]
    rotate = [0.0, 0.0, 90.0]
    scale = 1.0
    material = { kind = "mirror", tint = [0.8, 0.8, 0.9] }
    [[object]]
    name = "mirror ball"
    mesh = "sphere"
    translate = [0.5, 0.5, -0.5]
    scale = 0.45
    material = { kind = "mirror" }
    [[object]]
    name = "red cube"
    mesh = "cube"
    translate = [-0.6, 0.35, 0.2]
    scale = 0.35
    material = { kind = "lambert", color = [0.9, 0.15, 0.1] }
"#;

/// `scene` (validation on) with probes (`lookup` for the cubes) and traced,
/// at each bounce count, inside the mirrors (the reference's mask).
fn probes_and_trace(scene: &mut Scene, lookup: Lookup, bounces: &[u32]) -> (Vec<RgbImage>, Vec<RgbImage>, RgbImage) {
    let mask = render_reference(&device(), scene, 1).unwrap().mirror_mask();
    let (mut probes, mut traced) = (Vec::new(), Vec::new());
    for &b in bounces {
        scene.render.bounces = b;
        let (image, frame) = shade(scene, lookup);
        assert_eq!(frame.rounds.run, b as usize, "the mirrors see each other");
        probes.push(image);
        traced.push(shade(scene, Lookup::Trace).0);
    }
    (probes, traced, mask)
}

fn psnr(a: &RgbImage, b: &RgbImage, mask: &RgbImage) -> f64 {
    compare(a, b, Some(mask)).unwrap().psnr
}

#[test]
fn bounces_cross_planar_and_cube_probes() {
    let mut scene = scene_text("across.toml", ACROSS_KINDS, &small());
    let plan = cubeflect::render::plan::FramePlan::new(&scene);
    let planar: Vec<bool> = plan.probes.iter().map(|p| p.planar.is_some()).collect();
    assert_eq!(planar, [true, true, true, false]);
    // The cubes with distance, and with hybrid (whose probe faces mark
    // mirrors with a negative distance, in the planar images too).
    for (lookup, least_one, least_four, least_gain) in [
        // Measured: 48.64 / 29.00 dB; where deeper reflections show (449
        // pixels) 14.89 dB with four rounds against 13.31 with one (41.76 /
        // 28.78, 14.93 against 13.30 with the ball's probe at its centre,
        // before distance moved it toward the camera).
        (Lookup::Distance, 47.0, 27.0, 1.0),
        // Measured: 48.27 / 29.22 dB; 15.31 against 13.30. (55.59 dB at one
        // bounce before the march split cells where the depth jumps; 52.02
        // when this bound was first set, before later march work.) The split
        // answers the rays that crossed such a cell's skin and traced. It
        // takes the outline to lie halfway between the texel centres: the ray
        // of one pixel, (89, 59), which passes beside the red cube, meets it
        // there, 139 codes off trace; the other pixels are checked apart
        // (outliers, HYBRID_REST).
        (Lookup::Hybrid, 46.5, 27.5, 1.2),
    ] {
        let (probes, traced, mask) = probes_and_trace(&mut scene, lookup, &[1, 4]);
        let one = psnr(&probes[0], &traced[0], &mask);
        let four = psnr(&probes[1], &traced[1], &mask);
        let deeper = deeper_mask(&traced, &mask);
        let rounds = psnr(&probes[1], &traced[1], &deeper.0);
        let no_rounds = psnr(&probes[0], &traced[1], &deeper.0);
        // The walls in each other, the ball in the floor and the floor in
        // the ball come from the other probes' earlier rounds; a view a
        // planar probe was not mirrored from searches its image, and misses
        // what its camera does not see.
        eprintln!(
            "{lookup:?}: inside the mirrors against trace: 1 bounce {one:.2} dB, 4 bounces {four:.2} dB; \
             where deeper reflections show ({} pixels): 4 rounds {rounds:.2} dB, 1 round {no_rounds:.2} dB",
            deeper.1
        );
        assert!(deeper.1 > 300, "{} pixels show deeper reflections", deeper.1);
        assert!(one >= least_one, "{lookup:?}, 1 bounce: {one:.2} dB");
        if lookup == Lookup::Hybrid {
            // What the lower bound lets through is the outline's guess and
            // no more: a pixel or two far off, the rest close to trace.
            let (far, rest) = outliers(&probes[0], &traced[0], &mask, 32);
            eprintln!(
                "hybrid, 1 bounce: {} pixels more than 32 codes off trace; the rest {rest:.2} dB",
                far.len()
            );
            assert!(far.len() <= 2, "pixels far off trace: {far:?}");
            assert!(
                rest >= HYBRID_REST,
                "hybrid, 1 bounce, but for those pixels: {rest:.2} dB"
            );
        }
        assert!(four >= least_four, "{lookup:?}, 4 bounces: {four:.2} dB");
        assert!(
            rounds >= no_rounds + least_gain,
            "{lookup:?}: the rounds must add what trace's extra reflections show: {rounds:.2} against {no_rounds:.2} dB"
        );
    }
}

/// In `mask`, the pixels of `a` more than `codes` off `b` in some channel,
/// and the PSNR over the others.
fn outliers(a: &RgbImage, b: &RgbImage, mask: &RgbImage, codes: u8) -> (Vec<(u32, u32)>, f64) {
    let (mut far, mut sum, mut n) = (Vec::new(), 0.0, 0usize);
    for (x, y, m) in mask.enumerate_pixels() {
        if m[0] == 0 {
            continue;
        }
        let (p, q) = (a.get_pixel(x, y), b.get_pixel(x, y));
        if (0..3).any(|c| p[c].abs_diff(q[c]) > codes) {
            far.push((x, y));
            continue;
        }
        for c in 0..3 {
            sum += ((p[c] as f64 - q[c] as f64) / 255.0).powi(2);
        }
        n += 3;
    }
    (far, -10.0 * (sum / n as f64).log10())
}

/// Hybrid at one bounce against trace over the mirror pixels but the few
/// far off: measured 56.97 dB (one pixel far off).
const HYBRID_REST: f64 = 55.0;

/// Mirror pixels whose traced colour changes by more than 8/255 from the
/// first bounce count to the second: where deeper reflections show (and how many).
fn deeper_mask(traced: &[RgbImage], mask: &RgbImage) -> (RgbImage, usize) {
    let mut deeper = RgbImage::new(mask.width(), mask.height());
    let mut n = 0;
    for (x, y, m) in mask.enumerate_pixels() {
        let (a, b) = (traced[0].get_pixel(x, y), traced[1].get_pixel(x, y));
        if m[0] > 0 && (0..3).any(|c| a[c].abs_diff(b[c]) > 8) {
            deeper.put_pixel(x, y, image::Rgb([255; 3]));
            n += 1;
        }
    }
    (deeper, n)
}

/// Two facing planar mirrors with a ball between them; the camera between
/// them sees one, and the other (behind it) in it.
const FACING: &str = r#"
    [camera]
    eye = [0.8, 1.2, 2.5]
    target = [0.0, 1.0, -3.0]
    fov_y = 50.0
    [environment]
    color = [0.3, 0.5, 0.8]
    [[light]]
    kind = "directional"
    direction = [-0.3, -1.0, -0.5]
    [[object]]
    name = "floor"
    mesh = "plane"
    scale = 6.0
    material = { kind = "lambert", texture = "assets/checker.png", color = [0.7, 0.7, 0.7] }
    [[object]]
    name = "back mirror"
    mesh = "plane"
    translate = [0.0, 1.2, -3.0]
    rotate = [90.0, 0.0, 0.0]
    scale = [2.0, 1.0, 1.1]
    material = { kind = "mirror", tint = [0.9, 0.9, 0.9] }
    [[object]]
    name = "front mirror"
    mesh = "plane"
    translate = [0.0, 1.2, 3.0]
    rotate = [-90.0, 0.0, 0.0]
    scale = [2.0, 1.0, 1.1]
    material = { kind = "mirror", tint = [0.9, 0.9, 0.9] }
    [[object]]
    name = "ball"
    mesh = "sphere"
    translate = [-0.5, 0.8, 0.0]
    scale = 0.5
    material = { kind = "lambert", color = [0.9, 0.3, 0.1] }
"#;

#[test]
fn facing_planar_mirrors_show_reflections_of_reflections() {
    let mut scene = scene_text("facing_planar.toml", FACING, &small());
    let plan = cubeflect::render::plan::FramePlan::new(&scene);
    let viewers: Vec<Option<usize>> = plan.probes.iter().map(|p| p.planar.unwrap().viewer).collect();
    assert_eq!(
        viewers,
        [None, Some(0)],
        "the mirror behind the camera is rendered for the other's camera"
    );
    let (probes, traced, mask) = probes_and_trace(&mut scene, Lookup::Distance, &[1, 4]);
    let (deeper, n) = deeper_mask(&traced, &mask);
    let four = psnr(&probes[1], &traced[1], &mask);
    let rounds = psnr(&probes[1], &traced[1], &deeper);
    let no_rounds = psnr(&probes[0], &traced[1], &deeper);
    eprintln!(
        "inside the mirrors against trace at 4 bounces: {four:.2} dB; where deeper reflections show \
         ({n} pixels): 4 rounds {rounds:.2} dB, 1 round {no_rounds:.2} dB"
    );
    // Measured: 21.17 dB over the mirrors (one sample a pixel: the tunnel of
    // checkers aliases differently in probe and ray); 575 pixels, 17.04 dB
    // with four rounds against 12.67 dB with one. Before the mirror behind
    // the camera was rendered for the other's camera, it showed the sky.
    assert!(n > 500, "{n} pixels show deeper reflections");
    assert!(four >= 19.5, "{four:.2} dB");
    assert!(
        rounds >= no_rounds + 3.0,
        "the rounds must add what trace's extra reflections show: {rounds:.2} against {no_rounds:.2} dB"
    );
}

#[test]
fn a_planar_probe_re_renders_when_the_camera_moves_and_matches_no_skip() {
    let mut scene = load(&repo().join("scenes/floor_mirror.toml"), &small());
    scene.camera.orbit = Some(Orbit {
        center: DVec3::ZERO,
        axis: DVec3::Y,
        period: 4.0,
        phase: 0.0,
    });
    scene.camera.base_eye = scene.camera.eye;
    // Two frames at one pose, then two more poses.
    let times = [0.0, 0.0, 0.5, 1.0];
    let run = |scene: &Scene, no_skip: bool| {
        let device = device();
        let mut s = scene.clone();
        s.render.no_skip = no_skip;
        let mut renderer = Renderer::new(&device, &s).unwrap_or_else(|e| panic!("{e}"));
        let mut out = Vec::new();
        renderer
            .render_sequence(&mut s, &times, 2, |_, f| {
                out.push(f);
                Ok(())
            })
            .unwrap_or_else(|e| panic!("{e}"));
        device.check_validation().unwrap_or_else(|e| panic!("{e}"));
        out
    };
    let (skip, all) = (run(&scene, false), run(&scene, true));
    // At half the output's resolution the planar image is filtered: the
    // footprint's margin must still cover the bilinear lookups.
    scene.render.planar_scale = 0.5;
    let (half_skip, half_all) = (run(&scene, false), run(&scene, true));
    let rendered: Vec<usize> = half_skip.iter().map(|f| f.faces_rendered).collect();
    assert_eq!(rendered, [1, 0, 1, 1]);
    let half = (scene.render.planar_extent().0 * scene.render.planar_extent().1) as u64;
    assert!(
        half_skip[0].work.texels_rendered < half * 3 / 4,
        "{:?}",
        half_skip[0].work
    );
    for (i, (a, b)) in half_skip.iter().zip(&half_all).enumerate() {
        let d = max_difference(&a.image(), &b.image());
        assert!(d <= 1, "planar_scale 0.5, frame {i}: differs by {d}/255 from --no-skip");
    }
    let rendered: Vec<usize> = skip.iter().map(|f| f.faces_rendered).collect();
    assert_eq!(
        rendered,
        [1, 0, 1, 1],
        "the planar image follows the camera, and only it"
    );
    // Only the mirror's footprint is rendered; --no-skip renders it all.
    let full = (scene.render.width * scene.render.height) as u64;
    assert_eq!(all[0].work.texels_rendered, full * all[0].rounds.run as u64);
    assert!(skip[0].work.texels_rendered < full * 3 / 4, "{:?}", skip[0].work);
    for (i, (a, b)) in skip.iter().zip(&all).enumerate() {
        let d = max_difference(&a.image(), &b.image());
        assert!(d <= 1, "frame {i}: differs by {d}/255 from --no-skip");
    }
    assert!(
        max_difference(&skip[0].image(), &skip[3].image()) > 8,
        "the camera moved"
    );
}
