//! What must be true of the pictures: every cube face is oriented so that the
//! mirror shows what lies in the reflected direction, a reflector is absent
//! from its own probe, an object between two mirrors shows in both, and the
//! environment kinds agree. All on the Vulkan device with validation on.

mod common;
use common::*;
use cubeflect::scene::RenderOverrides;
use glam::DVec3;

fn dominant(c: [f32; 3]) -> [bool; 3] {
    c.map(|v| v > 0.5)
}

/// What the probe at the origin sees along unit direction `r` in an axes-style
/// scene of axis-aligned unlit boxes: the nearest box's colour and index.
fn cast(scene: &cubeflect::scene::Scene, r: DVec3) -> Option<(usize, [bool; 3])> {
    let mut best: Option<(f64, usize)> = None;
    for (i, o) in scene.objects.iter().enumerate() {
        if o.is_reflector() {
            continue;
        }
        let (lo, hi) = ((o.bounds.min / r), (o.bounds.max / r));
        let t_near = lo.min(hi).max_element();
        let t_far = lo.max(hi).min_element();
        if t_near <= t_far && t_far > 0.0 && best.is_none_or(|(t, _)| t_near < t) {
            best = Some((t_near, i));
        }
    }
    best.map(|(_, i)| (i, scene.objects[i].material.color.to_array().map(|c| c > 0.5)))
}

#[test]
fn each_face_shows_what_lies_in_its_direction() {
    // scenes/axes.toml: a unit mirror sphere at the origin, a coloured box in each
    // axis direction and an off-centre white marker in front of each. The test
    // casts each mirror pixel's reflected ray from the probe centre through the
    // boxes itself and expects the colour it finds there.
    let scene = load(&repo().join("scenes/axes.toml"), &RenderOverrides::default());
    let image = render(&scene);
    let cam = Pinhole::new(&scene);
    let mut checked = vec![0usize; scene.objects.len()];
    for y in 0..image.height {
        for x in 0..image.width {
            let d = cam.ray(x, y);
            let Some(t) = hit_sphere(cam.eye(), d, DVec3::ZERO, 1.0) else {
                continue;
            };
            let n = (cam.eye() + d * t).normalize();
            // Stay away from the silhouette, where a pixel mixes sphere and background.
            if n.dot(-d) < 0.3 {
                continue;
            }
            let r = reflect(d, n);
            // Only where the answer is the same 3 degrees around (no box edge near).
            let (u, v) = (r.any_orthonormal_pair().0, r.any_orthonormal_pair().1);
            let s = 3f64.to_radians().tan();
            let around = [r + u * s, r - u * s, r + v * s, r - v * s].map(|q| cast(&scene, q.normalize()));
            let here = cast(&scene, r);
            if around.iter().any(|a| *a != here) {
                continue;
            }
            let got = image.pixel(x, y);
            let expected = here.map_or([false; 3], |h| h.1);
            let name = here.map_or("the black environment", |h| scene.objects[h.0].name.as_str());
            assert_eq!(
                dominant(got),
                expected,
                "pixel ({x}, {y}) reflects {r:.3} toward {name} but shows {got:?}"
            );
            if let Some((i, _)) = here {
                checked[i] += 1;
            }
        }
    }
    for (o, n) in scene.objects.iter().zip(&checked).skip(1) {
        let least = if o.name.ends_with("marker") { 2 } else { 10 };
        assert!(*n >= least, "only {n} pixels reflect toward {}: {checked:?}", o.name);
    }
}

const OCTAHEDRA: &str = "o left\nv -1.0 0 0\nv -2.0 0 0\nv -1.5 0.5 0\nv -1.5 -0.5 0\nv -1.5 0 0.5\nv -1.5 0 -0.5\n\
f 1 3 5\nf 5 3 2\nf 2 3 6\nf 6 3 1\nf 1 5 4\nf 5 2 4\nf 2 6 4\nf 6 1 4\n\
o right\nv 2.0 0 0\nv 1.0 0 0\nv 1.5 0.5 0\nv 1.5 -0.5 0\nv 1.5 0 0.5\nv 1.5 0 -0.5\n\
f 7 9 11\nf 11 9 8\nf 8 9 12\nf 12 9 7\nf 7 11 10\nf 11 8 10\nf 8 12 10\nf 12 7 10\n";

#[test]
fn a_reflector_is_absent_from_its_own_probe() {
    // The mirror is two octahedra at x = -1.5 and x = +1.5 (one OBJ, two models),
    // so from its probe's centre, the origin, its own right half would hide the
    // green box behind it. A magenta ball of another object at x = -1.5 proves
    // that things that close do show.
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("pair.obj"), OCTAHEDRA).unwrap();
    let text = r#"
        [camera]
        eye = [0.0, 0.0, 6.0]
        target = [0.0, 0.0, 0.0]
        [render]
        width = 64
        height = 64
        cube_size = 32
        [[object]]
        name = "pair"
        mesh = "pair.obj"
        material = { kind = "mirror" }
        [[object]]
        name = "green box"
        mesh = "cube"
        translate = [8.0, 0.0, 0.0]
        material = { kind = "unlit", color = [0.0, 1.0, 0.0] }
        [[object]]
        name = "magenta ball"
        mesh = "sphere"
        translate = [-1.5, 0.0, 0.0]
        scale = 0.3
        material = { kind = "unlit", color = [1.0, 0.0, 1.0] }
    "#;
    let scene = cubeflect::scene::Scene::parse(&dir.path().join("s.toml"), text, &RenderOverrides::default()).unwrap();
    assert_eq!(scene.objects[0].bounds.center(), DVec3::ZERO);
    let (device, renderer, _) = render_with_renderer(&scene);
    let faces = renderer.read_probe(0).unwrap();
    device.check_validation().unwrap();
    let size = renderer.probe_size() as usize;
    let centre = |face: usize| {
        let i = ((size / 2) * size + size / 2) * 4;
        [faces[face][i], faces[face][i + 1], faces[face][i + 2]]
    };
    assert_eq!(
        dominant(centre(0)),
        [false, true, false],
        "+X face centre: {:?}",
        centre(0)
    );
    assert_eq!(
        dominant(centre(1)),
        [true, false, true],
        "-X face centre: {:?}",
        centre(1)
    );
}

#[test]
fn an_object_between_two_mirrors_shows_in_both() {
    let scene = load(&repo().join("scenes/two_mirrors.toml"), &small());
    let cam = Pinhole::new(&scene);
    let red_in = |image: &cubeflect::output::LinearImage, centre: DVec3| {
        let mut n = 0;
        for y in 0..image.height {
            for x in 0..image.width {
                if hit_sphere(cam.eye(), cam.ray(x, y), centre, 0.98).is_some() {
                    let [r, g, b] = image.pixel(x, y);
                    if r > 0.25 && g < 0.1 && b < 0.1 {
                        n += 1;
                    }
                }
            }
        }
        n
    };
    let left = DVec3::new(-2.0, 1.0, 0.0);
    let right = DVec3::new(2.0, 1.0, 0.0);
    let image = render(&scene);
    assert!(
        red_in(&image, left) >= 5,
        "left mirror shows the box in {} pixels",
        red_in(&image, left)
    );
    assert!(
        red_in(&image, right) >= 5,
        "right mirror shows the box in {} pixels",
        red_in(&image, right)
    );
    // With no bounce left the mirrors show only the environment: no red at all.
    let env_only = load(
        &repo().join("scenes/two_mirrors.toml"),
        &RenderOverrides {
            bounces: Some(0),
            ..small()
        },
    );
    let image = render(&env_only);
    assert_eq!((red_in(&image, left), red_in(&image, right)), (0, 0));
}

#[test]
fn zero_bounces_is_environment_mapping() {
    // A mirror sphere in a constant environment shows exactly that colour (times
    // its tint) with no bounce, even with a red box beside it.
    let text = r#"
        [camera]
        eye = [0.0, 0.0, 4.0]
        target = [0.0, 0.0, 0.0]
        [render]
        width = 48
        height = 48
        bounces = 0
        [environment]
        color = [0.2, 0.4, 0.8]
        [[object]]
        mesh = "sphere"
        material = { kind = "mirror", tint = [0.5, 1.0, 1.0] }
        [[object]]
        mesh = "cube"
        translate = [1.6, 0.0, 0.5]
        scale = 0.3
        material = { kind = "unlit", color = [1.0, 0.0, 0.0] }
    "#;
    let scene = scene_text("env.toml", text, &RenderOverrides::default());
    let image = render(&scene);
    let cam = Pinhole::new(&scene);
    let mut n = 0;
    for y in 0..image.height {
        for x in 0..image.width {
            if hit_sphere(cam.eye(), cam.ray(x, y), DVec3::ZERO, 0.95).is_some() {
                let p = image.pixel(x, y);
                let want = [0.1, 0.4, 0.8];
                assert!(
                    p.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-3),
                    "({x}, {y}): {p:?}"
                );
                n += 1;
            }
        }
    }
    assert!(n > 100, "{n} mirror pixels checked");
}

#[test]
fn cube_face_and_lat_long_environments_agree() {
    // Both environments are made from one sky function (scenes/assets/make_assets.py).
    let faces = render(&load(&repo().join("scenes/env_faces.toml"), &small()));
    let latlong = render(&load(&repo().join("scenes/env_equirect.toml"), &small()));
    let (a, b) = (faces.to_srgb8(), latlong.to_srgb8());
    let mut worst = 0u8;
    let mut off = 0;
    for (p, q) in a.pixels().zip(b.pixels()) {
        let d = (0..3).map(|c| p[c].abs_diff(q[c])).max().unwrap();
        worst = worst.max(d);
        if d > 8 {
            off += 1;
        }
    }
    assert!(
        off * 100 < a.len() / 3,
        "{off} pixels differ by more than 8/255 (worst {worst})"
    );
}

#[test]
fn supersampling_filters_in_linear_space() {
    // A 2x supersampled render, box-filtered, matches a plain render's colours
    // where the image is smooth; its edges blend.
    let base = load(&repo().join("scenes/env_color.toml"), &small());
    let ss = load(
        &repo().join("scenes/env_color.toml"),
        &RenderOverrides {
            ssaa: Some(2),
            ..small()
        },
    );
    let a = render(&base);
    let b = render(&ss);
    assert_eq!((a.width, a.height), (b.width, b.height));
    // The top-left corner is sky in both: the constant environment exactly.
    assert_eq!(a.pixel(0, 0), [0.9, 0.6, 0.3]);
    assert_eq!(b.pixel(0, 0), [0.9, 0.6, 0.3]);
    let differing = a
        .rgb
        .iter()
        .zip(&b.rgb)
        .filter(|(p, q)| p.iter().zip(q.iter()).any(|(x, y)| (x - y).abs() > 0.02))
        .count();
    assert!(differing > 0, "supersampling changed nothing");
    assert!(
        differing * 10 < a.rgb.len(),
        "{differing} pixels differ: more than the edges"
    );
    // An edge that covers exactly half of a pixel column: a white unlit wall
    // on black whose left edge projects to x = 10.5 pixels (42 of the 4x
    // supersampled ones, midway between subpixel centres). Box-filtered in
    // linear space that column is 0.5; filtered in sRGB it would be 0.21.
    let x_edge = (2.0 * 10.5 / 64.0 - 1.0) * (64.0 / 48.0);
    let text = format!(
        "[camera]\neye = [0.0, 0.0, 0.0]\ntarget = [0.0, 0.0, -1.0]\nfov_y = 90.0\n\
         [render]\nwidth = 64\nheight = 48\nssaa = 4\n\
         [[object]]\nmesh = \"plane\"\ntranslate = [{:?}, 0.0, -1.0]\nrotate = [90.0, 0.0, 0.0]\nscale = 5.0\n\
         material = {{ kind = \"unlit\", color = [1.0, 1.0, 1.0] }}\n",
        x_edge + 5.0
    );
    let edge = render(&scene_text("edge.toml", &text, &RenderOverrides::default()));
    for y in 4..44 {
        assert_eq!(edge.pixel(9, y), [0.0; 3], "row {y}: left of the edge");
        assert_eq!(edge.pixel(11, y), [1.0; 3], "row {y}: right of the edge");
        let half = edge.pixel(10, y);
        assert!(
            half.iter().all(|c| (c - 0.5).abs() < 1e-6),
            "row {y}: the half-covered column is {half:?}"
        );
    }
}
