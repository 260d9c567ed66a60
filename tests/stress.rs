//! Numerical stability on the GPU, validation on: one scene moved far from
//! the origin and scaled from the very small to the very large renders the
//! same picture with every lookup; rendering twice gives the same bits.

mod common;
use common::*;
use cubeflect::output::LinearImage;
use cubeflect::render::Renderer;
use cubeflect::scene::{Lookup, Scene, Strategy};

/// A mirror sphere and a flat floor mirror (a cube probe and a planar one)
/// among lit objects, a point light among them: every position offset by
/// `offset` (camera included) and every length scaled by `scale` (the point
/// light's intensity by scale^2, so that what it lights stays as bright).
fn scene(offset: f64, scale: f64, lookup: Lookup) -> Scene {
    let p = |x: f64, y: f64, z: f64| {
        format!(
            "[{:?}, {:?}, {:?}]",
            offset + x * scale,
            offset + y * scale,
            offset + z * scale
        )
    };
    let s = |v: f64| format!("{:?}", v * scale);
    let ground_scale = format!("[{}, 1.0, {}]", s(8.0), s(8.0));
    let floor_scale = format!("[{}, 1.0, {}]", s(1.5), s(1.5));
    let text = format!(
        r#"
        [camera]
        eye = {eye}
        target = {target}
        fov_y = 45.0
        [render]
        width = 96
        height = 72
        cube_size = 64
        bounces = 2
        [environment]
        color = [0.3, 0.5, 0.8]
        [[light]]
        kind = "directional"
        direction = [-0.4, -1.0, -0.5]
        [[light]]
        kind = "point"
        position = {light}
        intensity = {intensity:?}
        [[object]]
        name = "ground"
        mesh = "plane"
        translate = {ground}
        scale = {ground_scale}
        material = {{ kind = "lambert", color = [0.6, 0.6, 0.55] }}
        [[object]]
        name = "floor mirror"
        mesh = "plane"
        translate = {floor}
        scale = {floor_scale}
        material = {{ kind = "mirror", tint = [0.9, 0.9, 0.9] }}
        [[object]]
        name = "ball"
        mesh = "sphere"
        translate = {ball}
        scale = {ball_scale}
        material = {{ kind = "mirror" }}
        [[object]]
        name = "red box"
        mesh = "cube"
        translate = {red}
        rotate = [0.0, 30.0, 0.0]
        scale = {box_scale}
        material = {{ kind = "lambert", color = [0.85, 0.12, 0.1] }}
        [[object]]
        name = "green box"
        mesh = "cube"
        translate = {green}
        scale = {box_scale}
        material = {{ kind = "unlit", color = [0.1, 0.7, 0.2] }}
        "#,
        eye = p(0.5, 2.0, 6.0),
        target = p(0.0, 0.6, 0.0),
        light = p(1.0, 3.0, 2.0),
        intensity = 4.0 * scale * scale,
        ground = p(0.0, -0.01, 0.0),
        ground_scale = ground_scale,
        floor = p(-1.0, 0.0, 0.5),
        floor_scale = floor_scale,
        ball = p(1.0, 1.0, 0.0),
        ball_scale = s(0.8),
        red = p(-1.2, 0.5, -1.5),
        green = p(2.2, 0.4, 1.0),
        box_scale = s(0.4),
    );
    let mut scene = scene_text("stress.toml", &text, &small());
    scene.render.lookup = lookup;
    scene
}

fn psnr(a: &LinearImage, b: &LinearImage) -> f64 {
    cubeflect::metrics::compare(&a.to_srgb8(), &b.to_srgb8(), None)
        .unwrap()
        .psnr
}

const LOOKUPS: [Lookup; 5] = [
    Lookup::Infinite,
    Lookup::Box,
    Lookup::Distance,
    Lookup::Hybrid,
    Lookup::Trace,
];

#[test]
fn far_from_the_origin_the_picture_stays_the_same_with_every_lookup() {
    // Measured: identical pictures (infinite dB) at 1e3, 1e5 and 1e7 with
    // every lookup; at 1e12 infinite / box / distance / hybrid / trace
    // 84.6 / 84.0 / 83.2 / 88.8 / 91.0 dB.
    for lookup in LOOKUPS {
        let base = render(&scene(0.0, 1.0, lookup));
        for offset in [1e3, 1e5, 1e7, 1e12] {
            let moved = render(&scene(offset, 1.0, lookup));
            let db = psnr(&moved, &base);
            eprintln!("{lookup:?} offset {offset:e}: {db:.2} dB");
            // The issue asks 50 dB; measured 83.2 and above, the bar is 70.
            assert!(db >= 70.0, "{lookup:?} at {offset:e} from the origin: {db:.2} dB");
        }
    }
}

#[test]
fn from_a_micrometre_to_a_thousand_kilometres_the_picture_stays_the_same() {
    // Measured: identical pictures (infinite dB) at every scale with every
    // lookup but these: 95.7 dB for infinite at 1e6, box at 1e-6 and 1e3,
    // distance at 1e3 (box at 1e-6, 1e3 and 1e6 before box and distance
    // moved their probes toward the camera), and hybrid 76.2 dB at
    // every scale, one pixel 7/255 apart (the same figures at all four): at
    // scale 1 a cell whose smoothness test sits on its
    // tolerance is flagged where it is not at the others (or the reverse),
    // so a ray crossing it near an outline traces at one and takes the
    // probe's interpolated answer at the other. (With the probe at the
    // ball's bounds' centre, before it moved toward the camera, hybrid was
    // identical at 1e-3, 1/255 apart at 1e3, and 58.8 dB at 1e-6 and 1e6,
    // one pixel 58/255 apart.) Before probes stored distances in scene
    // diagonals, 1e6 gave 47.7 dB: past 65504 units the half-float
    // distances overflowed (the floor mirror seen in the ball showed the sky).
    for lookup in LOOKUPS {
        let base = render(&scene(0.0, 1.0, lookup));
        for scale in [1e-6, 1e-3, 1e3, 1e6] {
            let scaled = render(&scene(0.0, scale, lookup));
            let db = psnr(&scaled, &base);
            eprintln!("{lookup:?} scale {scale:e}: {db:.2} dB");
            if lookup == Lookup::Hybrid {
                let d = max_difference(&scaled, &base);
                assert!(d <= 8, "hybrid scaled by {scale:e}: a pixel {d}/255 apart");
            }
            assert!(db >= 70.0, "{lookup:?} scaled by {scale:e}: {db:.2} dB");
        }
    }
}

#[test]
fn rendering_twice_gives_the_same_bits_with_every_strategy_and_lookup() {
    for strategy in [Strategy::PerFace, Strategy::Multiview, Strategy::Layered] {
        for lookup in LOOKUPS {
            let mut s = scene(0.0, 1.0, lookup);
            s.render.strategy = strategy;
            // Asked for: refused, not swapped, where the device lacks it.
            s.render.origin.strategy_chosen = true;
            let device = device();
            let run = || {
                let mut renderer = Renderer::new(&device, &s).unwrap_or_else(|e| panic!("{e}"));
                let first = renderer.render(&s).unwrap_or_else(|e| panic!("{e}"));
                // And the same renderer again, from its probes' second frame.
                renderer.forget_probes();
                let again = renderer.render(&s).unwrap_or_else(|e| panic!("{e}"));
                (first.rgba, again.rgba)
            };
            let (a, a2) = run();
            let (b, _) = run();
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert!(bits(&a) == bits(&b), "{strategy:?} {lookup:?}: two renderers differ");
            assert!(
                bits(&a) == bits(&a2),
                "{strategy:?} {lookup:?}: a frame rendered again differs"
            );
            device.check_validation().unwrap_or_else(|e| panic!("{e}"));
        }
    }
}

/// A floor and a few lit objects around whatever `mirrors` adds.
fn awkward(camera: &str, mirrors: &str, bounces: u32) -> String {
    format!(
        "{camera}\n[render]\nwidth = 64\nheight = 48\ncube_size = 32\nbounces = {bounces}\n\
         [environment]\ncolor = [0.3, 0.5, 0.8]\n\
         [[light]]\nkind = \"point\"\nposition = [1.0, 3.0, 2.0]\nintensity = 5.0\n\
         [[object]]\nmesh = \"plane\"\ntranslate = [0.0, -1.5, 0.0]\nscale = 6.0\nmaterial = {{ kind = \"lambert\", color = [0.6, 0.6, 0.5] }}\n\
         [[object]]\nmesh = \"cube\"\ntranslate = [-2.5, -1.0, -1.0]\nscale = 0.5\nmaterial = {{ kind = \"lambert\", color = [0.8, 0.1, 0.1] }}\n\
         {mirrors}"
    )
}

fn mirror(mesh: &str, at: [f64; 3], scale: f64, extra: &str) -> String {
    format!("[[object]]\nmesh = \"{mesh}\"\ntranslate = {at:?}\nscale = {scale:?}\nmaterial = {{ kind = \"mirror\" }}\n{extra}\n")
}

#[test]
fn awkward_geometry_renders_finite_pictures_with_every_lookup() {
    let look = |eye: [f64; 3], target: [f64; 3]| format!("[camera]\neye = {eye:?}\ntarget = {target:?}\nfov_y = 50.0");
    let dir = tempfile::tempdir().unwrap();
    // Degenerate triangles (repeated and collinear vertices) and zero normals.
    let obj = dir.path().join("degenerate.obj");
    std::fs::write(
        &obj,
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 2 0 0\nvn 0 0 0\nvn 0 0 1\n\
         f 1//1 2//1 3//1\nf 1//2 1//2 2//2\nf 1//2 2//2 4//2\nf 1//1 2//2 3//1\n",
    )
    .unwrap();
    // A mirror covering one pixel: centred on the ray through pixel (32, 24),
    // 26 units out, with a radius of 0.6 of a pixel there (the next pixel
    // centres are a whole pixel away).
    let one_pixel = {
        let camera = look([0.0, 0.0, 6.0], [0.0, 0.0, 0.0]);
        let plain = scene_text("awkward.toml", &awkward(&camera, "", 2), &Default::default());
        let cam = Pinhole::new(&plain);
        let (d, distance) = (cam.ray(32, 24), 26.0);
        let pixel = cam.ray(33, 24).angle_between(d);
        let centre = cam.eye() + d * distance;
        awkward(
            &camera,
            &mirror("sphere", centre.to_array(), 0.6 * pixel * distance, ""),
            2,
        )
    };
    let cases = [
        (
            "two mirrors nearly touching",
            awkward(
                &look([0.0, 1.0, 6.0], [0.0, 0.0, 0.0]),
                &(mirror("sphere", [-1.0000001, 0.0, 0.0], 1.0, "")
                    + &mirror("sphere", [1.0000001, 0.0, 0.0], 1.0, "")),
                3,
            ),
        ),
        // A hair: 1e-4 of the mirror's radius, 1e-5 of the scene (nearer
        // than far / 1e6 the near plane clips: reversed-Z D32 keeps its
        // precision over that range, src/gpu_scene/camera.rs).
        (
            "the camera a hair outside a mirror",
            awkward(
                &look([0.0, 0.0, 1.0001], [0.0, 0.0, -5.0]),
                &mirror("sphere", [0.0, 0.0, 0.0], 1.0, ""),
                2,
            ),
        ),
        ("a mirror one pixel wide", one_pixel),
        (
            "a mirror filling the view",
            awkward(
                &look([0.0, 0.0, 1.2], [0.0, 0.0, 0.0]),
                &mirror("sphere", [0.0, 0.0, 0.0], 1.0, ""),
                2,
            ),
        ),
        (
            "a mirror inside another's bounds",
            awkward(
                &look([0.0, 1.0, 6.0], [0.0, 0.0, 0.0]),
                &(mirror("sphere", [0.0, 0.0, 0.0], 1.5, "") + &mirror("sphere", [1.2, 1.2, 0.0], 0.2, "")),
                3,
            ),
        ),
        (
            "a plane mirror with a cube probe on its own surface",
            awkward(
                &look([0.0, 2.0, 5.0], [0.0, 0.0, 0.0]),
                &mirror("plane", [0.0, -1.0, 0.0], 2.0, "probe = { kind = \"cube\" }"),
                2,
            ),
        ),
        (
            "an OBJ mirror of degenerate triangles and zero normals",
            awkward(
                &look([0.5, 0.5, 4.0], [0.5, 0.5, 0.0]),
                &mirror(&obj.display().to_string(), [0.0, 0.0, 0.0], 1.0, ""),
                2,
            ),
        ),
        (
            // Its normal matrix holds 1e39, beyond f32 (frame_data scales it;
            // lavapipe happens to render it finite even unscaled).
            "a mirror sphere flattened by 1e-39 into a disc",
            awkward(
                &look([0.0, 2.0, 3.0], [0.0, 0.0, 0.0]),
                "[[object]]\nmesh = \"sphere\"\nscale = [1.0, 1e-39, 1.0]\nmaterial = { kind = \"mirror\" }\n",
                2,
            ),
        ),
        (
            "32 bounces between untinted mirrors",
            awkward(
                &look([0.0, 0.5, 1.0], [2.0, 0.0, 0.0]),
                &(mirror("sphere", [-2.0, 0.0, 0.0], 1.0, "") + &mirror("sphere", [2.0, 0.0, 0.0], 1.0, "")),
                32,
            ),
        ),
    ];
    for (what, text) in &cases {
        for lookup in LOOKUPS {
            let mut scene = scene_text("awkward.toml", text, &Default::default());
            scene.render.lookup = lookup;
            let device = device();
            let mut renderer = Renderer::new(&device, &scene).unwrap_or_else(|e| panic!("{what}, {lookup:?}: {e}"));
            // `render` refuses a frame with NaN or infinity, naming the pixel.
            let frame = renderer
                .render(&scene)
                .unwrap_or_else(|e| panic!("{what}, {lookup:?}: {e}"));
            device
                .check_validation()
                .unwrap_or_else(|e| panic!("{what}, {lookup:?}: {e}"));
            // Checked here too, not only by `render`: every value of the
            // frame (colour, and the lookup flags in alpha) is finite.
            // Catches a `render` whose own NaN and infinity check was lost,
            // and (below) a one-pixel mirror that no longer reaches a pixel,
            // which the old test exempted.
            if let Some(i) = frame.rgba.iter().position(|v| !v.is_finite()) {
                panic!(
                    "{what}, {lookup:?}: value {} of pixel {} is {}",
                    i % 4,
                    i / 4,
                    frame.rgba[i]
                );
            }
            assert!(
                frame.lookups.mirror_pixels > 0,
                "{what}, {lookup:?}: the mirror is in view"
            );
            if what.contains("one pixel") {
                // One sample a pixel: the mirror covers its pixel's centre
                // and no other (the next centres are a pixel away).
                assert_eq!(scene.render.ssaa, 1);
                assert_eq!(frame.lookups.mirror_pixels, 1, "{what}, {lookup:?}");
            }
        }
    }
}

#[test]
fn a_millimetre_mirror_in_a_kilometre_scene_traces_its_own_reflections() {
    // Two mirror spheres of 1 mm radius 3 mm apart, seen from 2 cm; with a
    // far-off plane the scene is a kilometre across. A reflected ray that
    // started 1e-5 scene diagonals (1 cm) off the surface would pass the
    // other sphere: its reflection in each would vanish. The picture must
    // not depend on that far plane (whose back is all anything sees).
    let text = |far: bool| {
        let mut t = String::from(
            "[camera]\neye = [0.0, 0.004, 0.02]\ntarget = [0.0, 0.0, 0.0]\nfov_y = 30.0\n\
             [render]\nbounces = 2\n[environment]\ncolor = [0.3, 0.5, 0.8]\n\
             [[object]]\nmesh = \"sphere\"\ntranslate = [-0.0015, 0.0, 0.0]\nscale = 0.001\nmaterial = { kind = \"mirror\" }\n\
             [[object]]\nmesh = \"sphere\"\ntranslate = [0.0015, 0.0, 0.0]\nscale = 0.001\nmaterial = { kind = \"mirror\", tint = [1.0, 0.6, 0.6] }\n\
             [[object]]\nmesh = \"cube\"\ntranslate = [0.0, -0.004, 0.0]\nscale = 0.002\nmaterial = { kind = \"unlit\", color = [0.1, 0.8, 0.2] }\n",
        );
        if far {
            // A kilometre below, facing down: its back is all anything sees, and
            // backs are not drawn or hit.
            t.push_str("[[object]]\nmesh = \"plane\"\ntranslate = [0.0, -1000.0, 0.0]\nrotate = [180.0, 0.0, 0.0]\nscale = 10.0\nmaterial = { kind = \"unlit\" }\n");
        }
        t
    };
    let near = scene_text("mm.toml", &text(false), &small());
    // The spheres' reflections of each other are in the picture: moving the
    // second one away changes it (else losing them would go unnoticed).
    let apart = scene_text(
        "mm.toml",
        &text(false).replace("translate = [0.0015, 0.0, 0.0]", "translate = [0.0015, 0.0, -0.5]"),
        &small(),
    );
    let mut traced = near.clone();
    traced.render.lookup = Lookup::Trace;
    let mut traced_apart = apart.clone();
    traced_apart.render.lookup = Lookup::Trace;
    // Over the left sphere only (its disc from the test's own ray-sphere
    // geometry), not the right one that moved.
    let (a, b) = (render(&traced).to_srgb8(), render(&traced_apart).to_srgb8());
    let cam = Pinhole::new(&near);
    let centre = glam::DVec3::new(-0.0015, 0.0, 0.0);
    let left = image::RgbImage::from_fn(a.width(), a.height(), |x, y| {
        image::Rgb(
            [if hit_sphere(cam.eye(), cam.ray(x, y), centre, 0.00095).is_some() {
                255
            } else {
                0
            }; 3],
        )
    });
    let moved = cubeflect::metrics::compare(&a, &b, Some(&left)).unwrap().psnr;
    // Measured 28.3 dB.
    eprintln!("the second sphere moved away, over the left sphere: {moved:.2} dB");
    assert!(moved < 40.0, "the spheres barely show in each other: {moved:.2} dB");
    let far = scene_text("mm.toml", &text(true), &small());
    assert!((far.bounds().max - far.bounds().min).length() > 1000.0);
    for lookup in [Lookup::Trace, Lookup::Hybrid] {
        let (mut a, mut b) = (near.clone(), far.clone());
        a.render.lookup = lookup;
        b.render.lookup = lookup;
        let db = psnr(&render(&b), &render(&a));
        // Measured: identical (infinite dB) with both; with the offset of
        // 1e-5 scene diagonals trace gave 33.5 dB.
        eprintln!("{lookup:?}: {db:.2} dB");
        assert!(db >= 45.0, "{lookup:?}: the far plane changed the mirrors: {db:.2} dB");
    }
}
