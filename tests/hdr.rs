//! HDR in and out (issue 22, part 1): an HDR environment reaches an `.exr`
//! output unclamped and a PNG through the tone map; `compare` scores EXR on
//! linear values. Every render runs with validation on.

mod common;

use common::{cubeflect, load};
use cubeflect::scene::RenderOverrides;
use std::path::Path;
use std::process::Output;

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A sky of radiance 0.25 at the horizon rising to 8 straight up, a ground
/// of 0.3, written as OpenEXR: most of what the camera sees of it is above 1.
fn write_sky(path: &Path) {
    let (w, h) = (128u32, 64u32);
    let img = image::Rgb32FImage::from_fn(w, h, |_, y| {
        let up = (std::f32::consts::PI * (y as f32 + 0.5) / h as f32).cos();
        let v = if up > 0.0 { 0.25 + 7.75 * up * up } else { 0.3 };
        image::Rgb([v, v * 0.9, v * 0.8])
    });
    image::DynamicImage::ImageRgb32F(img).save(path).unwrap();
}

const SCENE: &str = r#"[camera]
eye = [0.0, 0.6, 4.0]
target = [0.0, 1.2, 0.0]

[render]
width = 64
height = 48
cube_size = 32

[environment]
equirect = "sky.exr"

[[object]]
name = "ball"
mesh = "sphere"
material = { kind = "mirror" }

[[object]]
name = "floor"
mesh = "plane"
translate = [0.0, -1.0, 0.0]
scale = 3.0
material = { kind = "lambert", color = [0.6, 0.6, 0.6] }
"#;

/// The test's own sRGB encoding of a value already in [0, 1].
fn srgb8(x: f64) -> u8 {
    let s = if x <= 0.003_130_8 {
        x * 12.92
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    };
    (s * 255.0 + 0.5).floor() as u8
}

/// `render SCENE FLAGS --out PNG --dump-probes OUT` in `dir`, which must
/// succeed: the names of the files it dumped.
fn dump_probes(dir: &Path, scene: &Path, flags: &[&str], png: &Path, out: &Path) -> Vec<String> {
    let mut args = vec!["render", scene.to_str().unwrap()];
    args.extend_from_slice(flags);
    args.extend(["--out", png.to_str().unwrap(), "--dump-probes", out.to_str().unwrap()]);
    let o = cubeflect(&args, dir);
    assert!(o.status.success(), "{}", stderr(&o));
    file_names(out)
}

/// The names of the files in `dir`, sorted.
fn file_names(dir: &Path) -> Vec<String> {
    let mut files: Vec<String> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    files
}

fn read_exr(path: &Path) -> image::Rgb32FImage {
    image::open(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .to_rgb32f()
}

#[test]
fn an_hdr_environment_reaches_the_exr_unclamped_and_the_png_through_the_tone_map() {
    let dir = tempfile::tempdir().unwrap();
    write_sky(&dir.path().join("sky.exr"));
    let scene_path = dir.path().join("hdr.toml");
    std::fs::write(&scene_path, SCENE).unwrap();
    let path = |n: &str| dir.path().join(n).to_str().unwrap().to_owned();
    let render = |out: &str, flags: &[&str]| {
        let scene = scene_path.to_str().unwrap();
        let mut args = vec!["render", scene, "--out", out];
        args.extend_from_slice(flags);
        let o = cubeflect(&args, dir.path());
        assert!(o.status.success(), "{flags:?}: {}", stderr(&o));
    };
    render(&path("a.exr"), &[]);
    render(&path("clamp.png"), &[]);
    render(&path("aces.png"), &["--tonemap", "aces", "--exposure", "-1"]);
    render(&path("aces.exr"), &["--tonemap", "aces", "--exposure", "-1"]);

    // The EXR holds the renderer's own linear picture, value for value.
    let linear = common::render(&load(&scene_path, &RenderOverrides::default()));
    let exr = read_exr(&dir.path().join("a.exr"));
    assert_eq!(exr.dimensions(), (linear.width, linear.height));
    let from_file: Vec<[f32; 3]> = exr.pixels().map(|p| p.0).collect();
    assert!(
        from_file == linear.rgb,
        "the EXR differs from the linear picture rendered"
    );
    // Exposure and tone map are for 8-bit outputs: the EXR is the same.
    let toned = read_exr(&dir.path().join("aces.exr"));
    assert!(toned == exr, "the EXR took the tone map");
    // Above 1 where the camera sees the sky, in the mirror too (the ball is
    // in the middle of the picture).
    let top = linear.pixel(linear.width / 2, 0);
    assert!(top[0] > 2.0, "the sky at the top reaches the EXR at {top:?}");
    let bright = linear.rgb.iter().filter(|p| p[0] > 1.0).count();
    assert!(bright > linear.rgb.len() / 10, "{bright} pixels above 1");
    // The mirror shows it unclamped too: every ball pixel (the test's own
    // rays) whose reflection looks well up at the sky.
    let scene = load(&scene_path, &RenderOverrides::default());
    let pinhole = common::Pinhole::new(&scene);
    let mut up = 0;
    for y in 0..linear.height {
        for x in 0..linear.width {
            let d = pinhole.ray(x, y);
            let Some(t) = common::hit_sphere(pinhole.eye(), d, glam::DVec3::ZERO, 1.0) else {
                continue;
            };
            let r = common::reflect(d, (pinhole.eye() + d * t).normalize());
            if r.y > 0.7 {
                let c = linear.pixel(x, y)[0];
                assert!(c > 1.5, "ball pixel ({x}, {y}) reflecting {r} is {c}");
                up += 1;
            }
        }
    }
    assert!(up > 20, "{up} ball pixels look up");

    // PNG, by default: clamped, then sRGB, every pixel.
    let clamp = image::open(dir.path().join("clamp.png")).unwrap().to_rgb8();
    let aces = image::open(dir.path().join("aces.png")).unwrap().to_rgb8();
    for (i, p) in linear.rgb.iter().enumerate() {
        let (x, y) = (i as u32 % linear.width, i as u32 / linear.width);
        let want: [u8; 3] = p.map(|c| srgb8((c as f64).clamp(0.0, 1.0)));
        assert_eq!(clamp.get_pixel(x, y).0, want, "clamp at ({x}, {y}) of {p:?}");
        // ACES (Narkowicz's fit) of the picture one stop down.
        let want: [u8; 3] = p.map(|c| {
            let v = c as f64 * 0.5;
            srgb8(((v * (2.51 * v + 0.03)) / (v * (2.43 * v + 0.59) + 0.14)).clamp(0.0, 1.0))
        });
        let got = aces.get_pixel(x, y).0;
        assert!(
            got.iter().zip(want).all(|(g, w)| g.abs_diff(w) <= 1),
            "aces at ({x}, {y}) of {p:?}: {got:?}, want {want:?}"
        );
    }
    let (top_clamped, top_mapped) = (clamp.get_pixel(32, 0).0[0], aces.get_pixel(32, 0).0[0]);
    assert_eq!(top_clamped, 255, "clamp saturates the bright sky");
    assert!(top_mapped < 250, "the tone map keeps it below white: {top_mapped}");
}

#[test]
fn compare_scores_exr_on_linear_values() {
    let dir = tempfile::tempdir().unwrap();
    write_sky(&dir.path().join("sky.exr"));
    let scene_path = dir.path().join("hdr.toml");
    std::fs::write(&scene_path, SCENE).unwrap();
    let path = |n: &str| dir.path().join(n).to_str().unwrap().to_owned();
    let scene = scene_path.to_str().unwrap();
    for (out, flags) in [
        ("a.exr", vec![]),
        ("b.exr", vec!["--lookup", "box"]),
        ("a.png", vec![]),
        ("b.png", vec!["--lookup", "box"]),
    ] {
        let o = cubeflect(
            &[&["render", scene, "--out", &path(out)][..], &flags].concat(),
            dir.path(),
        );
        assert!(o.status.success(), "{out}: {}", stderr(&o));
    }
    let compare = |a: &str, b: &str, extra: &[&str]| -> serde_json::Value {
        let pa = path(a);
        let pb = path(b);
        let o = cubeflect(&[&["compare", &pa, &pb, "--json"][..], extra].concat(), dir.path());
        assert!(o.status.success(), "{}", stderr(&o));
        serde_json::from_slice(&o.stdout).unwrap()
    };
    let same = compare("a.exr", "a.exr", &[]);
    assert_eq!(
        (same["rmse"].as_f64(), same["space"].as_str()),
        (Some(0.0), Some("linear"))
    );
    assert!(same["psnr"].is_null(), "{same}");
    assert!(same["flip_space"].as_str().unwrap().contains("no HDR-FLIP"), "{same}");
    // The RMSE of the linear values, computed here from the files.
    let (a, b) = (read_exr(&dir.path().join("a.exr")), read_exr(&dir.path().join("b.exr")));
    let sq: f64 = a
        .pixels()
        .zip(b.pixels())
        .flat_map(|(p, q)| (0..3).map(move |c| (p.0[c] as f64 - q.0[c] as f64).powi(2)))
        .sum();
    let want = (sq / (3 * a.width() * a.height()) as f64).sqrt();
    let got = compare("a.exr", "b.exr", &[]);
    assert_eq!(got["space"], "linear");
    let rmse = got["rmse"].as_f64().unwrap();
    assert!(
        want > 1e-3 && (rmse - want).abs() < 1e-9 * want.max(1.0),
        "rmse {rmse}, want {want}"
    );
    // Two PNGs are scored on their codes, as before; --linear decodes them.
    let png = compare("a.png", "b.png", &[]);
    assert_eq!(png["space"], "srgb8");
    let decoded = compare("a.png", "b.png", &["--linear"]);
    assert_eq!(decoded["space"], "linear");
    assert_ne!(png["rmse"], decoded["rmse"]);
    // The RMSE of the PNGs' codes decoded by the sRGB curve, here.
    let srgb = |c: u8| {
        let c = c as f64 / 255.0;
        if c <= 0.04045 {
            c / 12.92
        } else {
            ((c + 0.055) / 1.055).powf(2.4)
        }
    };
    let png = |n: &str| image::open(dir.path().join(n)).unwrap().to_rgb8();
    let (pa, pb) = (png("a.png"), png("b.png"));
    let sq: f64 = pa
        .pixels()
        .zip(pb.pixels())
        .flat_map(|(p, q)| (0..3).map(move |c| (srgb(p.0[c]) - srgb(q.0[c])).powi(2)))
        .sum();
    let want_png = (sq / (3 * pa.width() * pa.height()) as f64).sqrt();
    let got_png = decoded["rmse"].as_f64().unwrap();
    assert!(
        (got_png - want_png).abs() < 1e-6 * want_png.max(1e-3),
        "rmse {got_png}, want {want_png}"
    );
    // The PNG clamps what the EXR keeps: its linear error is smaller.
    assert!(decoded["rmse"].as_f64().unwrap() < rmse, "{decoded} vs {got}");
}

#[test]
fn dump_probes_writes_each_face_in_vulkans_order_with_its_distance() {
    // A mirror ball at the origin in an HDR cube environment whose face i
    // has radiance 10 (i + 1), and an unlit cube whose near side is the
    // plane x = 2.5: the probe's +X face sees the cube, the others the
    // environment face of their own direction.
    let dir = tempfile::tempdir().unwrap();
    let names = ["px", "nx", "py", "ny", "pz", "nz"];
    for (i, n) in names.iter().enumerate() {
        let img = image::Rgb32FImage::from_pixel(16, 16, image::Rgb([10.0 * (i + 1) as f32; 3]));
        image::DynamicImage::ImageRgb32F(img)
            .save(dir.path().join(format!("{n}.exr")))
            .unwrap();
    }
    let faces: Vec<String> = names.iter().map(|n| format!("\"{n}.exr\"")).collect();
    let scene = dir.path().join("s.toml");
    std::fs::write(
        &scene,
        format!(
            "[camera]\neye = [0.0, 0.0, 4.0]\ntarget = [0.0, 0.0, 0.0]\n[render]\nwidth = 32\nheight = 24\n\
             cube_size = 32\nlookup = \"distance\"\n[environment]\nfaces = [{}]\n\
             [[object]]\nname = \"the ball\"\nmesh = \"sphere\"\nmaterial = {{ kind = \"mirror\" }}\n\
             [[object]]\nname = \"box\"\nmesh = \"cube\"\ntranslate = [3.5, 0.0, 0.0]\n\
             material = {{ kind = \"unlit\", color = [0.8, 0.4, 0.2] }}\n",
            faces.join(", ")
        ),
    )
    .unwrap();
    let out = dir.path().join("dump");
    let files = dump_probes(dir.path(), &scene, &[], &dir.path().join("s.png"), &out);
    assert_eq!(files.len(), 12, "six faces and six distances: {files:?}");
    // The centre texel of each face (side 32: texels 15 and 16 straddle it).
    let centre = |name: &str| read_exr(&out.join(name)).get_pixel(16, 16).0;
    for (i, n) in names.iter().enumerate() {
        let colour = centre(&format!("probe00_the_ball_round1_{i}_{n}.exr"));
        let distance = centre(&format!("probe00_the_ball_round1_{i}_{n}_distance.exr"))[0];
        if i == 0 {
            assert_eq!(
                colour,
                [0.8f32, 0.4, 0.2].map(|c| half::f16::from_f32(c).to_f32()),
                "+X sees the box"
            );
            assert!(
                (distance - 2.5).abs() < 0.01,
                "+X: the box's near side at 2.5, got {distance}"
            );
        } else {
            assert_eq!(
                colour,
                [10.0 * (i + 1) as f32; 3],
                "face {i} ({n}) sees its own direction, unclamped"
            );
            assert_eq!(distance, f32::INFINITY, "face {i}: nothing but the environment");
        }
    }
    // A file where the folder should be is refused before any work.
    let o = cubeflect(
        &[
            "render",
            scene.to_str().unwrap(),
            "--out",
            dir.path().join("t.png").to_str().unwrap(),
            "--dump-probes",
            scene.to_str().unwrap(),
        ],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("is a file, expected a folder"), "{}", stderr(&o));
    assert!(!dir.path().join("t.png").exists());
}

/// scenes/two_mirrors.toml without its red box. With the box, what each
/// probe sees of the other mirror is its upper cap, whose reflections go up
/// to the constant sky: round 2 then equals round 1 but for half-float
/// rounding (of the right mirror's tint). Without it each sees the other
/// whole, the floor and the first mirror in it.
fn open_mirrors() -> String {
    let text = std::fs::read_to_string(common::repo().join("scenes/two_mirrors.toml")).unwrap();
    let at = text
        .find("[[object]]\nname = \"red box\"")
        .expect("two_mirrors has its box");
    let end = text[at + 1..].find("[[object]]").map_or(text.len(), |e| at + 1 + e);
    format!("{}{}", &text[..at], &text[end..])
}

#[test]
fn dump_probes_names_every_round_of_every_probe_from_the_command_line() {
    // The two mirrors at 2 bounces and lookup "box" (no distances), seeing
    // each other whole (open_mirrors): each mirror's probe in round 1 and in
    // round 2, six faces each, named by probe, reflector (its space made
    // safe), round, face and side; round 2 shows each mirror in the other
    // as round 1's probe, not as the environment would look there.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("dump");
    let scene = dir.path().join("open.toml");
    let assets = common::repo().join("scenes/assets/");
    std::fs::write(&scene, open_mirrors().replace("assets/", assets.to_str().unwrap())).unwrap();
    let flags = [
        "--width",
        "48",
        "--height",
        "36",
        "--ssaa",
        "1",
        "--cube-size",
        "16",
        "--bounces",
        "2",
        "--lookup",
        "box",
        "--no-skip",
    ];
    let files = dump_probes(dir.path(), &scene, &flags, &dir.path().join("t.png"), &out);
    let sides = ["px", "nx", "py", "ny", "pz", "nz"];
    let mut expected = Vec::new();
    for (p, name) in [(0, "left_mirror"), (1, "right_mirror")] {
        for round in [1, 2] {
            for (f, side) in sides.iter().enumerate() {
                expected.push(format!("probe{p:02}_{name}_round{round}_{f}_{side}.exr"));
            }
        }
    }
    expected.sort();
    assert_eq!(files, expected);
    // Each mirror's face towards the other (+X of the left one, -X of the
    // right one) changes by more than half-float rounding.
    for (p, name, face) in [(0, "left_mirror", "0_px"), (1, "right_mirror", "1_nx")] {
        let read = |round: u32| read_exr(&out.join(format!("probe{p:02}_{name}_round{round}_{face}.exr")));
        let (one, two) = (read(1), read(2));
        let most = one
            .pixels()
            .zip(two.pixels())
            .flat_map(|(a, b)| (0..3).map(move |c| (a[c] - b[c]).abs()))
            .fold(0.0f32, f32::max);
        assert!(most > 0.1, "probe {p}: round 2's face {face} is round 1's (by {most})");
    }
}

#[test]
fn dump_probes_writes_a_planar_probe_as_the_main_view_samples_it() {
    // scenes/floor_mirror.toml at 64x48 with a second flat mirror, a wall
    // at its far edge, and 2 bounces: each mirror has a planar probe, one
    // image with the main view's rows, and they see each other, so each is
    // rendered in round 1 (slot 0) and round 2 (slot 1). Where the main
    // view shows the floor mirror it is the mirror's tint (0.9) times round
    // 2's texel at the same pixel; where the eye mirrored in the floor
    // (y = 0) sees the ball through the mirror, the distance file holds
    // how far.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("dump");
    let png = dir.path().join("f.png");
    let assets = common::repo().join("scenes/assets/");
    let text = std::fs::read_to_string(common::repo().join("scenes/floor_mirror.toml"))
        .unwrap()
        .replace("assets/", assets.to_str().unwrap())
        + "[[object]]\nname = \"wall mirror\"\nmesh = \"plane\"\ntranslate = [0.0, 1.5, -3.0]\n\
           rotate = [90.0, 0.0, 0.0]\nscale = [3.0, 1.0, 1.5]\nmaterial = { kind = \"mirror\", tint = [0.8, 0.9, 1.0] }\n";
    let scene_path = dir.path().join("two_flat.toml");
    std::fs::write(&scene_path, &text).unwrap();
    let flags = ["--width", "64", "--height", "48", "--ssaa", "1", "--bounces", "2"];
    let files = dump_probes(dir.path(), &scene_path, &flags, &png, &out);
    let mut expected = Vec::new();
    for (p, name) in [(0, "floor_mirror"), (1, "wall_mirror")] {
        for round in [1, 2] {
            expected.push(format!("probe{p:02}_{name}_round{round}_planar.exr"));
            expected.push(format!("probe{p:02}_{name}_round{round}_planar_distance.exr"));
        }
    }
    expected.sort();
    assert_eq!(files, expected);
    // Round 2 shows each mirror in the other as round 1 left it, round 1
    // as the environment: each probe's two images differ.
    for (p, name) in [(0, "floor_mirror"), (1, "wall_mirror")] {
        let round = |r: u32| read_exr(&out.join(format!("probe{p:02}_{name}_round{r}_planar.exr")));
        assert!(round(1) != round(2), "{name}: round 2 is round 1");
    }
    let stem = "probe00_floor_mirror_round2_planar";
    let (colour, distance) = (
        read_exr(&out.join(format!("{stem}.exr"))),
        read_exr(&out.join(format!("{stem}_distance.exr"))),
    );
    assert_eq!(colour.dimensions(), (64, 48));
    let picture = image::open(&png).unwrap().to_rgb8();
    let scene = load(
        &scene_path,
        &RenderOverrides {
            width: Some(64),
            height: Some(48),
            ..Default::default()
        },
    );
    let cam = common::Pinhole::new(&scene);
    let eye = cam.eye();
    let mirrored = glam::DVec3::new(eye.x, -eye.y, eye.z);
    let ball = (glam::DVec3::new(0.0, 0.8, 0.0), 0.5);
    // What stands on the mirror, with a margin: the small cube and the pillar.
    let boxes = [
        (glam::DVec3::new(1.15, -0.1, 0.35), glam::DVec3::new(2.05, 0.7, 1.25)),
        (glam::DVec3::new(-2.6, -0.1, -2.2), glam::DVec3::new(-1.8, 2.1, -1.4)),
    ];
    let blocked = |o: glam::DVec3, d: glam::DVec3, t_max: f64| {
        common::hit_sphere(o, d, ball.0, ball.1 + 0.05).is_some_and(|t| t < t_max)
            || boxes.iter().any(|&b| common::meets_box(o, d, b, t_max))
    };
    let (mut mirror, mut matched, mut on_ball, mut near) = (0, 0, 0, 0);
    for y in 0..48 {
        for x in 0..64 {
            let d = cam.ray(x, y);
            if d.y >= 0.0 {
                continue;
            }
            let t = -eye.y / d.y;
            let m = eye + d * t;
            if m.x.abs() > 2.8 || m.z.abs() > 2.8 || blocked(eye, d, t) {
                continue;
            }
            mirror += 1;
            let texel = colour.get_pixel(x, y).0;
            let expect = texel.map(|c| cubeflect::scene::env::linear_to_srgb8(0.9 * c));
            let got = picture.get_pixel(x, y).0;
            matched += usize::from((0..3).all(|c| expect[c].abs_diff(got[c]) <= 1));
            // The mirrored eye's ray through m, meeting the ball well inside
            // its outline (the mesh is a tessellated sphere).
            let r = (m - mirrored).normalize();
            if let Some(s) = common::hit_sphere(mirrored, r, ball.0, ball.1 * 0.9) {
                let exact = common::hit_sphere(mirrored, r, ball.0, ball.1).unwrap_or(s);
                on_ball += 1;
                // The mesh's facets lie inside the sphere, a little farther
                // (measured up to 0.03); from the real eye it would be 0.5
                // nearer, from the mirror 2 or more.
                let off = distance.get_pixel(x, y)[0] as f64 - exact;
                near += usize::from((-0.01..0.06).contains(&off));
            }
        }
    }
    assert!(mirror >= 300, "only {mirror} mirror pixels");
    assert_eq!(
        matched, mirror,
        "the main view's mirror is its tint times the planar texel at its pixel"
    );
    assert!(on_ball >= 20, "only {on_ball} texels see the ball");
    assert_eq!(near, on_ball, "distances from the mirrored eye to the ball");
}

#[test]
fn dump_probes_writes_a_probe_at_the_size_auto_gave_it() {
    // cube_size = "auto" sizes the default scene's probe from its mirror's
    // size on screen (16 to 256): at 64x48 it renders into a coarse level
    // of the array, and its faces are dumped at that level's size, holding
    // what a probe rendered at that size outright holds.
    let dir = tempfile::tempdir().unwrap();
    let scene = common::repo().join("scenes/default.toml");
    let dump = |cube_size: &str| {
        let out = dir.path().join(format!("dump_{cube_size}"));
        let flags = [
            "--width",
            "64",
            "--height",
            "48",
            "--ssaa",
            "1",
            "--cube-size",
            cube_size,
        ];
        let files = dump_probes(dir.path(), &scene, &flags, &dir.path().join("t.png"), &out);
        assert_eq!(files.len(), 6, "{files:?}");
        files
            .iter()
            .map(|f| (f.clone(), read_exr(&out.join(f))))
            .collect::<Vec<_>>()
    };
    let auto = dump("auto");
    let sides: Vec<(u32, u32)> = auto.iter().map(|(_, f)| f.dimensions()).collect();
    let (side, _) = sides[0];
    assert!(
        sides.iter().all(|&d| d == (side, side)),
        "square faces of one size: {sides:?}"
    );
    assert!(
        side.is_power_of_two() && (16..256).contains(&side),
        "a coarse level: {side}"
    );
    let fixed = dump(&side.to_string());
    for ((name, a), (_, b)) in auto.iter().zip(&fixed) {
        let worst = a
            .pixels()
            .zip(b.pixels())
            .flat_map(|(p, q)| (0..3).map(move |c| (p[c] - q[c]).abs()))
            .fold(0.0f32, f32::max);
        assert!(
            worst <= 1e-3,
            "{name}: the auto face differs from cube {side}'s by {worst}"
        );
    }
}

#[test]
fn bench_linear_scores_the_linear_pictures_where_the_default_scores_their_codes() {
    let dir = tempfile::tempdir().unwrap();
    write_sky(&dir.path().join("sky.exr"));
    let scene = dir.path().join("hdr.toml");
    std::fs::write(&scene, SCENE).unwrap();
    let bench = |extra: &[&str]| -> serde_json::Value {
        let json = dir.path().join("b.json");
        let args = [
            "bench",
            scene.to_str().unwrap(),
            "--width",
            "48",
            "--height",
            "36",
            "--spp",
            "2",
            "--ssaa",
            "1",
            "--frames",
            "1",
            "--cube-sizes",
            "32",
            "--lookups",
            "infinite",
            "--json",
            json.to_str().unwrap(),
        ];
        let o = cubeflect(&[&args[..], extra].concat(), dir.path());
        assert!(o.status.success(), "{}", stderr(&o));
        serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap()
    };
    let (codes, linear) = (bench(&[]), bench(&["--linear"]));
    let error = |j: &serde_json::Value| j["rows"][0]["error"].clone();
    assert_eq!(error(&codes)["space"], "srgb8", "{codes}");
    assert_eq!(error(&linear)["space"], "linear", "{linear}");
    // The sky above 1 is clamped away in the codes and kept in linear: the
    // two scores differ.
    let rmse = |j: &serde_json::Value| error(j)["rmse"].as_f64().unwrap();
    assert!((rmse(&codes) - rmse(&linear)).abs() > 1e-4, "{codes} vs {linear}");
    // And the linear score is the RMSE of the two pictures' values, computed
    // here from what render and reference write at the bench's settings.
    let size = ["--width", "48", "--height", "36"];
    let picture = dir.path().join("render.exr");
    let args = [
        "render",
        scene.to_str().unwrap(),
        "--ssaa",
        "1",
        "--cube-size",
        "32",
        "--lookup",
        "infinite",
        "--out",
        picture.to_str().unwrap(),
    ];
    let o = cubeflect(&[&args[..], &size[..]].concat(), dir.path());
    assert!(o.status.success(), "{}", stderr(&o));
    let truth = dir.path().join("reference.exr");
    let args = [
        "reference",
        scene.to_str().unwrap(),
        "--spp",
        "2",
        "--out",
        truth.to_str().unwrap(),
    ];
    let o = cubeflect(&[&args[..], &size[..]].concat(), dir.path());
    assert!(o.status.success(), "{}", stderr(&o));
    let (a, b) = (read_exr(&picture), read_exr(&truth));
    let sum: f64 = a
        .as_raw()
        .iter()
        .zip(b.as_raw())
        .map(|(&x, &y)| (x as f64 - y as f64).powi(2))
        .sum();
    let own = (sum / a.as_raw().len() as f64).sqrt();
    assert!(own > 1e-3, "the pictures differ: {own}");
    assert!(
        (rmse(&linear) - own).abs() <= 1e-5 * own,
        "bench --linear says {}, the pictures' own RMSE is {own}",
        rmse(&linear)
    );
}

/// The solid angle of the part of a cube face from its centre to (s, t)
/// (signed): texel (s0..s1, t0..t1) covers A(s1,t1) - A(s0,t1) - A(s1,t0) + A(s0,t0).
fn cube_area(s: f64, t: f64) -> f64 {
    (s * t).atan2((s * s + t * t + 1.0).sqrt())
}

/// The power a probe's faces hold: every texel's radiance (red) times the
/// solid angle it covers.
fn probe_power(faces: &[Vec<f32>]) -> f64 {
    let mut sum = 0.0;
    for face in faces {
        let side = ((face.len() / 4) as f64).sqrt() as u32;
        for y in 0..side {
            for x in 0..side {
                let c = |i: u32| i as f64 / side as f64 * 2.0 - 1.0;
                let (s0, s1, t0, t1) = (c(x), c(x + 1), c(y), c(y + 1));
                let omega = cube_area(s1, t1) - cube_area(s0, t1) - cube_area(s1, t0) + cube_area(s0, t0);
                sum += face[((y * side + x) * 4) as usize] as f64 * omega;
            }
        }
    }
    sum
}

/// Writes a `w` x `h` lat-long map of a sky at 0.5 and a 2x2-texel sun at
/// `sun` from texel (sx, sy); returns the sun's solid angle, from its rows'
/// polar angles (two columns of 2 pi / w each).
fn write_sun_map(path: &Path, (w, h): (u32, u32), (sx, sy): (u32, u32), sun: f32) -> f64 {
    use std::f64::consts::PI;
    let img = image::Rgb32FImage::from_fn(w, h, |x, y| {
        let on = (sx..sx + 2).contains(&x) && (sy..sy + 2).contains(&y);
        image::Rgb([if on { sun } else { 0.5 }; 3])
    });
    image::DynamicImage::ImageRgb32F(img).save(path).unwrap();
    let (t0, t1) = (sy as f64 / h as f64 * PI, (sy + 2) as f64 / h as f64 * PI);
    2.0 * (2.0 * PI / w as f64) * (t0.cos() - t1.cos())
}

/// The probe of a mirror ball at the origin under `environment` (a TOML
/// `[environment]` body; its files in `dir`), read back, validation checked.
fn probe_of(dir: &Path, environment: &str) -> Vec<Vec<f32>> {
    let scene = dir.join("s.toml");
    std::fs::write(
        &scene,
        format!(
            "[camera]\neye = [0.0, 0.0, 4.0]\ntarget = [0.0, 0.0, 0.0]\n[render]\nwidth = 32\nheight = 24\n\
             cube_size = 64\n[environment]\n{environment}\n\
             [[object]]\nmesh = \"sphere\"\nmaterial = {{ kind = \"mirror\" }}\n"
        ),
    )
    .unwrap();
    let scene = load(&scene, &RenderOverrides::default());
    let (device, renderer, _) = common::render_with_renderer(&scene);
    let faces = renderer.read_probe(0).unwrap();
    drop(renderer);
    device.check_validation().unwrap_or_else(|e| panic!("{e}"));
    faces
}

#[test]
fn a_probe_holds_a_small_very_bright_suns_whole_power() {
    // A sun of 2x2 texels at 20000 over a sky of 0.5, much smaller than a
    // probe texel (64 a face: 0.03 rad at a face's centre, against 0.006
    // for a texel of the 1024x512 map). Sampled at each probe texel's
    // centre it was hit or missed whole: the probe held 0% to 219% of its
    // power at these places. Read at the mip of each texel's footprint, it
    // keeps it within 15%.
    use std::f64::consts::PI;
    let (w, h, sun) = (1024u32, 512u32, 20000.0f32);
    let sun16 = half::f16::from_f32(sun).to_f64();
    let dir = tempfile::tempdir().unwrap();
    let check = |what: String, faces: &[Vec<f32>], sky_power: f64, sun_power: f64| {
        let got = (probe_power(faces) - sky_power) / sun_power;
        assert!(
            (got - 1.0).abs() <= 0.15,
            "{what}: the probe holds {got:.3} of the sun's power"
        );
    };
    for (sx, sy) in [
        (400u32, 160u32),
        (401, 161),
        (700, 220),
        (130, 90),
        (512, 255),
        (0, 300),
        (1022, 40),
    ] {
        let omega = write_sun_map(&dir.path().join("sun.exr"), (w, h), (sx, sy), sun);
        let faces = probe_of(dir.path(), "equirect = \"sun.exr\"");
        // The sky's power is 0.5 over the rest of the sphere.
        check(
            format!("lat-long, sun at ({sx}, {sy})"),
            &faces,
            0.5 * (4.0 * PI - omega),
            sun16 * omega,
        );
    }
    // Six faces of 256, the sun on +X near its centre and near a corner.
    let names = ["px", "nx", "py", "ny", "pz", "nz"];
    for (sx, sy) in [(127u32, 130u32), (240, 9)] {
        for (i, n) in names.iter().enumerate() {
            let img = image::Rgb32FImage::from_fn(256, 256, |x, y| {
                let on = i == 0 && (sx..sx + 2).contains(&x) && (sy..sy + 2).contains(&y);
                image::Rgb([if on { sun } else { 0.5 }; 3])
            });
            image::DynamicImage::ImageRgb32F(img)
                .save(dir.path().join(format!("{n}.exr")))
                .unwrap();
        }
        let list: Vec<String> = names.iter().map(|n| format!("\"{n}.exr\"")).collect();
        let faces = probe_of(dir.path(), &format!("faces = [{}]", list.join(", ")));
        let c = |i: u32| i as f64 / 256.0 * 2.0 - 1.0;
        let omega = cube_area(c(sx + 2), c(sy + 2)) - cube_area(c(sx), c(sy + 2)) - cube_area(c(sx + 2), c(sy))
            + cube_area(c(sx), c(sy));
        check(
            format!("faces, sun at ({sx}, {sy}) of +X"),
            &faces,
            0.5 * (4.0 * PI - omega),
            sun16 * omega,
        );
    }
}

#[test]
fn a_rough_mirrors_prefiltered_levels_keep_a_small_very_bright_suns_power() {
    // The GGX prefilter gathers each level from the one before with 32
    // samples a texel; its kernel depends only on the angle between the
    // texel's direction and the sample's, so in the limit it moves power
    // and neither makes nor loses it. Measured on lavapipe: every level
    // within 17% of the sun's power in the map; the test allows 20% (and
    // the probe itself 15%, above). Point-sampled, level 0 held 154% at
    // one of these places.
    use std::f64::consts::PI;
    let (w, h, sun) = (1024u32, 512u32, 20000.0f32);
    let sun16 = half::f16::from_f32(sun).to_f64();
    let dir = tempfile::tempdir().unwrap();
    for (sx, sy) in [(400u32, 160u32), (401, 161), (700, 220), (130, 90), (512, 255)] {
        let omega = write_sun_map(&dir.path().join("sun.exr"), (w, h), (sx, sy), sun);
        let scene = dir.path().join("s.toml");
        std::fs::write(
            &scene,
            "[camera]\neye = [0.0, 0.0, 4.0]\ntarget = [0.0, 0.0, 0.0]\n[render]\nwidth = 32\nheight = 24\n\
             cube_size = 128\n[environment]\nequirect = \"sun.exr\"\n\
             [[object]]\nmesh = \"sphere\"\nmaterial = { kind = \"mirror\", roughness = 0.5 }\n",
        )
        .unwrap();
        let scene = load(&scene, &RenderOverrides::default());
        let (device, renderer, _) = common::render_with_renderer(&scene);
        let sky = 0.5 * (4.0 * PI - omega);
        let mut levels = 0;
        while let Some(faces) = renderer.read_prefiltered(0, levels).unwrap() {
            let held = (probe_power(&faces) - sky) / (sun16 * omega);
            assert!(
                (held - 1.0).abs() <= 0.2,
                "sun at ({sx}, {sy}): level {levels} holds {held:.3} of its power"
            );
            levels += 1;
        }
        assert_eq!(levels, 5, "a 128 probe has five roughness bands");
        drop(renderer);
        device.check_validation().unwrap_or_else(|e| panic!("{e}"));
    }
}

#[test]
fn dump_probes_keeps_every_round_each_as_that_round_left_the_probe() {
    // Two facing mirrors at 2 bounces (open_mirrors): round 1 renders each
    // probe with the other mirror showing the environment, round 2 with it
    // showing round 1's probe. The capture keeps both; the last is what the main pass
    // sampled (read_probe after the frame).
    let mut scene = common::scene_text("open_mirrors.toml", &open_mirrors(), &common::small());
    scene.render.bounces = 2;
    scene.render.no_skip = true;
    let device = common::device();
    let mut renderer = cubeflect::render::Renderer::new(&device, &scene).unwrap();
    renderer.capture_rounds(true);
    let frame = renderer.render(&scene).unwrap();
    let probes = renderer.plan().probes.len();
    assert_eq!(probes, 2);
    let rounds: Vec<(usize, usize)> = frame.round_probes.iter().map(|r| (r.round, r.probe)).collect();
    assert_eq!(rounds, [(1, 0), (1, 1), (2, 0), (2, 1)], "each probe in each round");
    for p in 0..probes {
        let (first, last) = (&frame.round_probes[p].faces, &frame.round_probes[2 + p].faces);
        let sampled = renderer.read_probe(p).unwrap();
        assert!(last == &sampled, "probe {p}: the last round is what the frame sampled");
        // The face towards the other mirror (+X of the left one, -X of the
        // right one), which round 2 shows reflecting: more than rounding.
        let face = if p == 0 { 0 } else { 1 };
        let most = first[face]
            .iter()
            .zip(&last[face])
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f32, f32::max);
        assert!(most > 0.1, "probe {p}: round 2 changed face {face} by only {most}");
    }
    drop(renderer);
    // Round 1 is what a frame of one bounce leaves in each probe: the
    // capture read the round's own probes, not another slot.
    let mut one = scene.clone();
    one.render.bounces = 1;
    let mut single = cubeflect::render::Renderer::new(&device, &one).unwrap();
    single.render(&one).unwrap();
    for p in 0..probes {
        let round_one = single.read_probe(p).unwrap();
        assert!(
            frame.round_probes[p].faces == round_one,
            "probe {p}: round 1 of the capture is not what one bounce leaves"
        );
    }
    drop(single);
    device.check_validation().unwrap_or_else(|e| panic!("{e}"));
    // The same picture as without the capture.
    let plain = common::render(&scene);
    assert!(plain == frame.image(), "capturing the rounds changed the picture");
}
