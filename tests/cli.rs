//! The binary as a user runs it: good renders write a PNG; every kind of bad
//! input exits 2 with a message naming the problem and leaves no output file.

mod common;
use common::{cubeflect, repo};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

struct Case {
    dir: tempfile::TempDir,
}

impl Case {
    fn new() -> Case {
        let dir = tempfile::tempdir().unwrap();
        for a in ["checker.png", "knot.obj"] {
            std::fs::copy(repo().join("scenes/assets").join(a), dir.path().join(a)).unwrap();
        }
        Case { dir }
    }

    fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }

    fn write(&self, name: &str, text: &str) -> PathBuf {
        let p = self.path(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    /// Runs `render` on a scene text with extra flags; expects exit 2, a message
    /// containing each of `wanted`, and no output file.
    fn refuses(&self, scene: &str, flags: &[&str], wanted: &[&str]) {
        self.refuses_with(scene, flags, wanted, true)
    }

    /// As `refuses`, without the `--out` flag (sequences name their outputs).
    fn refuses_sequence(&self, scene: &str, flags: &[&str], wanted: &[&str]) {
        self.refuses_with(scene, flags, wanted, false)
    }

    fn refuses_with(&self, scene: &str, flags: &[&str], wanted: &[&str], with_out: bool) {
        let s = self.write("scene.toml", scene);
        let out = self.path("out.png");
        let mut args = vec!["render", s.to_str().unwrap()];
        if with_out {
            args.extend(["--out", out.to_str().unwrap()]);
        }
        args.extend_from_slice(flags);
        let o = cubeflect(&args, self.dir.path());
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{flags:?}: {err}");
        for w in wanted {
            assert!(err.contains(w), "{flags:?}: expected {w:?} in: {err}");
        }
        assert!(!err.contains("panicked"), "{err}");
        assert!(!out.exists(), "{flags:?}: an output file was written");
        let left: Vec<_> = std::fs::read_dir(self.dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.contains("out.png"))
            .collect();
        assert!(left.is_empty(), "temporary files left: {left:?}");
    }
}

const GOOD: &str = r#"[camera]
eye = [0.0, 1.0, 4.0]
target = [0.0, 0.5, 0.0]

[render]
width = 64
height = 48
cube_size = 32

[[object]]
name = "ball"
mesh = "sphere"
material = { kind = "mirror" }

[[object]]
name = "floor"
mesh = "plane"
translate = [0.0, -1.0, 0.0]
scale = 3.0
material = { kind = "lambert", texture = "checker.png" }
"#;

#[test]
fn renders_a_scene_to_the_named_png() {
    let case = Case::new();
    let s = case.write("scene.toml", GOOD);
    let out = case.path("pic.png");
    let o = cubeflect(
        &[
            "render",
            s.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--width",
            "40",
        ],
        case.dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let img = image::open(&out).unwrap();
    assert_eq!((img.width(), img.height()), (40, 48), "--width overrides the scene");
}

#[test]
fn cube_size_auto_renders_and_logs_the_texels_it_rendered() {
    let case = Case::new();
    let s = case.write("scene.toml", GOOD);
    let out = case.path("pic.png");
    let mut texels = Vec::new();
    for size in ["auto", "256"] {
        let o = cubeflect(
            &[
                "render",
                s.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
                "--cube-size",
                size,
                "--validate",
            ],
            case.dir.path(),
        );
        let err = stderr(&o);
        assert!(o.status.success(), "{err}");
        let n: u64 = err
            .split(" texels)")
            .next()
            .and_then(|head| head.rsplit('(').next())
            .and_then(|n| n.parse().ok())
            .unwrap_or_else(|| panic!("no texel count in: {err}"));
        texels.push(n);
    }
    // Worked by hand: the sphere (radius 1, bounds [-1, 1]^3) is 3 from the
    // eye (0, 1, 4) at its nearest; k = 48 / 2 / tan(22.5 deg) = 57.94 pixels
    // a radian; a face needs 2k / (1 + 2 * 3 / 1) = 16.6 texels, so 32 (level
    // 3 of 256), six faces: 6144 texels. At 256: 6 * 256^2.
    assert_eq!(texels, vec![6 * 32 * 32, 6 * 256 * 256], "auto, then 256");
}

#[test]
fn default_output_is_the_scene_stem_in_the_current_folder() {
    let case = Case::new();
    case.write("my_scene.toml", GOOD);
    let o = cubeflect(&["render", "my_scene.toml"], case.dir.path());
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(case.path("my_scene.png").is_file());
}

#[test]
fn renders_every_shipped_scene() {
    let dir = tempfile::tempdir().unwrap();
    for entry in std::fs::read_dir(repo().join("scenes")).unwrap() {
        let p = entry.unwrap().path();
        if p.extension().is_some_and(|e| e == "toml") {
            let out = dir.path().join(p.file_stem().unwrap()).with_extension("png");
            let o = cubeflect(
                &[
                    "render",
                    p.to_str().unwrap(),
                    "--out",
                    out.to_str().unwrap(),
                    "--width",
                    "96",
                    "--height",
                    "72",
                    "--cube-size",
                    "32",
                    "--ssaa",
                    "1",
                    "--validate",
                ],
                dir.path(),
            );
            assert!(o.status.success(), "{}: {}", p.display(), stderr(&o));
            assert!(out.is_file());
        }
    }
}

#[test]
fn info_names_the_device_and_driver() {
    let o = cubeflect(&["info", "--validate"], Path::new("."));
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    for key in [
        "device:",
        "driver:",
        "maxImageDimensionCube:",
        "multiview:",
        "validation: yes",
    ] {
        assert!(text.contains(key), "{key} missing from:\n{text}");
    }
}

#[test]
fn malformed_scenes_exit_2_with_file_line_and_column() {
    let case = Case::new();
    case.refuses("[camera]\neye = [0.0, 1.0,, 4.0]\n", &[], &["scene.toml:2:"]);
    case.refuses(
        &GOOD.replace("name = \"ball\"", "name = \"ball\"\ncolour = 1"),
        &[],
        &["scene.toml:12:1: unknown field `colour`"],
    );
    case.refuses(
        &GOOD.replace("kind = \"mirror\"", "kind = \"chrome\""),
        &[],
        &["unknown material kind \"chrome\""],
    );
    case.refuses("", &[], &["missing field `camera`"]);
}

#[test]
fn missing_and_corrupt_assets_exit_2_naming_the_path() {
    let case = Case::new();
    case.refuses(
        &GOOD.replace("mesh = \"sphere\"", "mesh = \"gone.obj\""),
        &[],
        &["mesh file not found", "gone.obj"],
    );
    case.refuses(
        &GOOD.replace("checker.png", "nothere.png"),
        &[],
        &["texture not found", "nothere.png"],
    );
    case.write("broken.png", "\u{89}PNG but not really");
    case.refuses(&GOOD.replace("checker.png", "broken.png"), &[], &["broken.png"]);
    case.write("broken.obj", "v 0 0 0\nf 1 2 3\n");
    case.refuses(
        &GOOD.replace("mesh = \"sphere\"", "mesh = \"broken.obj\""),
        &[],
        &["broken.obj"],
    );
    let o = cubeflect(&["render", "no_such_scene.toml"], case.dir.path());
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("no_such_scene.toml: cannot read scene file"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn non_finite_and_degenerate_numbers_exit_2() {
    let case = Case::new();
    case.refuses(
        &GOOD.replace("eye = [0.0, 1.0, 4.0]", "eye = [nan, 1.0, 4.0]"),
        &[],
        &["camera eye must be finite"],
    );
    case.refuses(
        &GOOD.replace("scale = 3.0", "scale = 0.0"),
        &[],
        &["scale must be positive"],
    );
    case.refuses(
        &GOOD.replace("scale = 3.0", "scale = [3.0, inf, 3.0]"),
        &[],
        &["scale must be finite"],
    );
}

#[test]
fn absurd_sizes_exit_2_naming_the_limit() {
    let case = Case::new();
    case.refuses(GOOD, &["--width", "0"], &["--width: width must be between 1 and"]);
    // Just above this device's own limits (16384 on lavapipe, 32768 on
    // many GPUs), read from the device the binary will pick.
    let info = &common::device().info;
    let framebuffer = info.max_framebuffer_width.min(info.max_framebuffer_height);
    let cube = info.max_image_dimension_cube.min(framebuffer) + 1;
    let side = info.max_image_dimension_2d.min(framebuffer);
    let (cube_arg, width_arg) = (cube.to_string(), (side / 2 + 1).to_string());
    assert!(
        cube <= 65536 && side / 2 < 65536,
        "limits above the scene format's own: {cube}, {side}"
    );
    case.refuses(
        GOOD,
        &["--cube-size", &cube_arg],
        &[&format!("cube_size {cube} is above this device's limit {}", cube - 1)],
    );
    case.refuses(
        GOOD,
        &["--width", &width_arg, "--ssaa", "2"],
        &[&format!(
            "= {} is above this device's largest image side {side}",
            (side / 2 + 1) * 2
        )],
    );
    case.refuses(GOOD, &["--ssaa", "1000"], &["ssaa must be between 1 and 8"]);
    case.refuses(
        GOOD,
        &["--cube-size", "100", "--lookup", "hybrid"],
        &[
            "--cube-size: lookup \"hybrid\" needs a cube_size that is a power of two",
            "got 100",
        ],
    );
    case.refuses(
        GOOD,
        &["--cube-size", "big"],
        &["--cube-size", "expected a size in texels or \"auto\", got \"big\""],
    );
    case.refuses(
        GOOD,
        &["--bounces", "33"],
        &["bounces must be between 0 and 32, got 33"],
    );
    case.refuses(GOOD, &["--strategy", "magic"], &["unknown strategy \"magic\""]);
    // Twelve 16384-texel probes need 150 GiB, far more than any machine this
    // runs on lends: refused before anything is allocated.
    let mirrors: String = (1..12)
        .map(|i| {
            format!(
                "\n[[object]]\nmesh = \"cube\"\ntranslate = [{}.0, 0.0, 0.0]\nmaterial = {{ kind = \"mirror\" }}\n",
                2 * i
            )
        })
        .collect();
    case.refuses(
        &format!("{GOOD}{mirrors}"),
        &["--cube-size", "16384"],
        &[
            "the render targets need",
            "for 12 probes of cube_size 16384",
            "of memory",
        ],
    );
}

#[test]
fn bad_usage_and_output_paths_exit_2() {
    let case = Case::new();
    case.refuses(GOOD, &["--frobnicate"], &["--frobnicate"]);
    let s = case.write("scene.toml", GOOD);
    let o = cubeflect(
        &["render", s.to_str().unwrap(), "--out", "no/such/dir/x.png"],
        case.dir.path(),
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("folder no/such/dir does not exist"),
        "{}",
        stderr(&o)
    );
    let o = cubeflect(&[], case.dir.path());
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn no_vulkan_device_exits_1_naming_the_packages() {
    let o = Command::new(env!("CARGO_BIN_EXE_cubeflect"))
        .args(["info"])
        .env("VK_DRIVER_FILES", "/nonexistent/icd.json")
        .env("VK_ICD_FILENAMES", "/nonexistent/icd.json")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("mesa-vulkan-drivers"), "{}", stderr(&o));
}

#[test]
fn an_empty_scene_renders_the_environment() {
    let case = Case::new();
    let s = case.write("empty.toml", "[camera]\neye = [0.0, 0.0, 1.0]\ntarget = [0.0, 0.0, 0.0]\n[render]\nwidth = 8\nheight = 8\n[environment]\ncolor = [1.0, 0.0, 0.0]\n");
    let out = case.path("empty.png");
    let o = cubeflect(
        &["render", s.to_str().unwrap(), "--out", out.to_str().unwrap()],
        case.dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let img = image::open(&out).unwrap().to_rgb8();
    assert!(img.pixels().all(|p| p.0 == [255, 0, 0]));
}

#[test]
fn frames_write_a_numbered_sequence_and_a_gif() {
    let case = Case::new();
    let scene = repo().join("scenes/orbit.toml");
    let dir = case.path("seq");
    let gif = case.path("orbit.gif");
    let small = ["--width", "64", "--height", "48", "--cube-size", "32", "--ssaa", "1"];
    let mut args = vec!["render", scene.to_str().unwrap(), "--frames", "3", "--fps", "2"];
    args.extend(["--out-dir", dir.to_str().unwrap(), "--gif", gif.to_str().unwrap()]);
    args.extend(small);
    let o = cubeflect(&args, case.dir.path());
    assert!(o.status.success(), "{}", stderr(&o));
    let frames: Vec<_> = (0..3)
        .map(|i| std::fs::read(dir.join(format!("frame_{i:04}.png"))).unwrap())
        .collect();
    assert!(!dir.join("frame_0003.png").exists());
    assert_ne!(frames[0], frames[1], "the scene moves between frames");
    // One frame at a time writes the same files as two in flight (the default).
    let one = case.path("one");
    let mut args = vec!["render", scene.to_str().unwrap(), "--frames", "3", "--fps", "2"];
    args.extend(["--out-dir", one.to_str().unwrap(), "--frames-in-flight", "1"]);
    args.extend(small);
    let o = cubeflect(&args, case.dir.path());
    assert!(o.status.success(), "{}", stderr(&o));
    for (i, f) in frames.iter().enumerate() {
        assert_eq!(
            &std::fs::read(one.join(format!("frame_{i:04}.png"))).unwrap(),
            f,
            "frame {i}"
        );
    }
    // Frame i shows t = i / fps: frame 2 at 2 fps is the instant t = 1.
    let still = case.path("t1.png");
    let o = render_at_one_second(&case, &scene, &still, &small);
    assert_eq!(std::fs::read(&still).unwrap(), frames[2]);
    // The GIF holds the same three frames.
    let decoded = gif_frames(&gif);
    assert_eq!(decoded.len(), 3);
    assert_eq!(decoded[0].buffer().dimensions(), (64, 48));
    assert_eq!(decoded[0].delay().numer_denom_ms(), (500, 1), "2 fps");
    // The log says how many bounce rounds ran and why.
    assert!(
        stderr(&o).contains("bounces: 2 round(s), as bounces = 2 asks"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn frames_write_a_numbered_exr_sequence_of_the_linear_pictures() {
    // --exr: frame i is the linear picture `render --time t --out X.exr`
    // writes for its instant, float for float; the PNGs are its tone-mapped
    // codes.
    let case = Case::new();
    let scene = repo().join("scenes/orbit.toml");
    let (dir, pngs) = (case.path("exr"), case.path("png"));
    let small = ["--width", "64", "--height", "48", "--cube-size", "32", "--ssaa", "1"];
    let (gif, png_gif) = (case.path("exr.gif"), case.path("png.gif"));
    for (out, exr) in [(&dir, true), (&pngs, false)] {
        let mut args = vec!["render", scene.to_str().unwrap(), "--frames", "3", "--fps", "2"];
        args.extend(["--out-dir", out.to_str().unwrap()]);
        // With a GIF beside each: the same displayed pictures either way.
        if exr {
            args.extend(["--exr", "--gif", gif.to_str().unwrap()]);
        } else {
            args.extend(["--gif", png_gif.to_str().unwrap()]);
        }
        args.extend(small);
        let o = cubeflect(&args, case.dir.path());
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let mut files: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    assert_eq!(files, ["frame_0000.exr", "frame_0001.exr", "frame_0002.exr"]);
    let read = |p: &std::path::Path| cubeflect::output::LinearImage::read(p, "frame").unwrap();
    let frames: Vec<_> = files.iter().map(|f| read(&dir.join(f))).collect();
    assert!(frames.iter().all(|(_, float)| *float), "float files");
    assert!(frames[0].0.rgb != frames[1].0.rgb, "the scene moves between frames");
    let decoded = gif_frames(&gif);
    assert_eq!(decoded.len(), 3, "the GIF beside the EXRs has every frame");
    for (i, (a, b)) in decoded.iter().zip(gif_frames(&png_gif)).enumerate() {
        assert!(a.buffer() == b.buffer(), "GIF frame {i}: the PNG sequence's GIF frame");
    }
    for (i, (frame, _)) in frames.iter().enumerate() {
        let png = image::open(pngs.join(format!("frame_{i:04}.png"))).unwrap().to_rgb8();
        assert!(frame.to_srgb8() == png, "frame {i}: the PNG is the EXR's codes");
    }
    // Frame 2 at 2 fps is the instant t = 1.
    let still = case.path("t1.exr");
    render_at_one_second(&case, &scene, &still, &small);
    assert!(read(&still).0.rgb == frames[2].0.rgb, "frame 2 is the picture at t = 1");
}

#[test]
fn bad_sequence_options_exit_2() {
    let case = Case::new();
    let d = case.path("d");
    let d = d.to_str().unwrap();
    let seq = |flags: &[&str], wanted: &str| case.refuses_sequence(GOOD, flags, &[wanted]);
    seq(&["--frames", "0", "--out-dir", d], "--frames must be between 1 and");
    seq(&["--frames", "2"], "--frames needs --out-dir DIR");
    seq(
        &["--frames", "2", "--frames-in-flight", "0", "--out-dir", d],
        "--frames-in-flight must be between 1 and 2, got 0",
    );
    seq(
        &["--frames", "2", "--frames-in-flight", "3", "--out-dir", d],
        "--frames-in-flight must be between 1 and 2, got 3",
    );
    seq(
        &["--frames", "2", "--fps", "0", "--out-dir", d],
        "--fps must be above 0",
    );
    seq(&["--gif", "x.gif"], "--out-dir, --gif and --exr go with --frames N");
    seq(&["--exr"], "--out-dir, --gif and --exr go with --frames N");
    seq(
        &["--frames", "2", "--exr", "--gif", "x.gif"],
        "--exr names the numbered frames' format: it goes with --out-dir",
    );
    seq(
        &["--frames", "100000", "--width", "4000", "--gif", "x.gif"],
        "--gif: 100000 frames of 4000x48 take",
    );
    seq(
        &["--frames", "2", "--gif", "no/such/dir/x.gif"],
        "folder no/such/dir does not exist",
    );
    case.refuses(
        GOOD,
        &["--frames", "2", "--out-dir", d],
        &["with --frames, name the outputs with --out-dir"],
    );
    case.refuses(GOOD, &["--time", "nan"], &["--time must be a finite number"]);
    case.refuses(GOOD, &["--converge", "-1"], &["converge must be a finite number >= 0"]);
    assert!(!case.path("d").exists(), "no output folder made for a refused run");
}

#[test]
fn every_strategy_renders_from_the_command_line() {
    let case = Case::new();
    let s = case.write("scene.toml", GOOD);
    let mut pictures = Vec::new();
    for strategy in ["per-face", "multiview", "layered"] {
        let out = case.path(&format!("{strategy}.png"));
        let o = cubeflect(
            &[
                "render",
                s.to_str().unwrap(),
                "--strategy",
                strategy,
                "--out",
                out.to_str().unwrap(),
            ],
            case.dir.path(),
        );
        assert!(o.status.success(), "{strategy}: {}", stderr(&o));
        pictures.push(std::fs::read(out).unwrap());
    }
    assert!(
        pictures.windows(2).all(|w| w[0] == w[1]),
        "strategies drew different pictures"
    );
}

#[test]
fn reference_and_compare_from_the_command_line() {
    let case = Case::new();
    let s = case.write("scene.toml", GOOD);
    let (raster, traced, diff) = (case.path("r.png"), case.path("t.png"), case.path("d.png"));
    let o = cubeflect(
        &["render", s.to_str().unwrap(), "--out", raster.to_str().unwrap()],
        case.dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let o = cubeflect(
        &[
            "reference",
            s.to_str().unwrap(),
            "--out",
            traced.to_str().unwrap(),
            "--spp",
            "4",
        ],
        case.dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("traced with 4 sample(s) per pixel"),
        "{}",
        stderr(&o)
    );
    let o = cubeflect(
        &[
            "compare",
            raster.to_str().unwrap(),
            traced.to_str().unwrap(),
            "--json",
            "--diff",
            diff.to_str().unwrap(),
        ],
        case.dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    let j: serde_json::Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"));
    assert!(
        j["rmse"].is_number() && j["ssim"].is_number() && j["flip"].is_number(),
        "{out}"
    );
    assert_eq!(image::open(&diff).unwrap().width(), 64);
    // Bad input: a missing image, images of different sizes, a bad spp.
    let o = cubeflect(&["compare", raster.to_str().unwrap(), "nope.png"], case.dir.path());
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("nope.png: cannot read image"), "{}", stderr(&o));
    let small = case.path("small.png");
    image::RgbImage::new(8, 8).save(&small).unwrap();
    let o = cubeflect(
        &["compare", raster.to_str().unwrap(), small.to_str().unwrap()],
        case.dir.path(),
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("differ in size"), "{}", stderr(&o));
    let o = cubeflect(
        &[
            "reference",
            s.to_str().unwrap(),
            "--spp",
            "0",
            "--out",
            case.path("x.png").to_str().unwrap(),
        ],
        case.dir.path(),
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(!case.path("x.png").exists());
    let o = cubeflect(
        &["reference", s.to_str().unwrap(), "--backend", "magic"],
        case.dir.path(),
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("--backend: unknown \"magic\", expected one of compute, ray-query"),
        "{}",
        stderr(&o)
    );
    let rq = case.path("rq.png");
    let o = cubeflect(
        &[
            "reference",
            s.to_str().unwrap(),
            "--backend",
            "ray-query",
            "--spp",
            "4",
            "--out",
            rq.to_str().unwrap(),
        ],
        case.dir.path(),
    );
    // Lavapipe 25 has ray queries; a device without them refuses with the reason.
    if o.status.success() {
        assert!(stderr(&o).contains("(hardware ray queries)"), "{}", stderr(&o));
        let o = cubeflect(
            &["compare", rq.to_str().unwrap(), traced.to_str().unwrap(), "--json"],
            case.dir.path(),
        );
        let out = String::from_utf8_lossy(&o.stdout);
        let j: serde_json::Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"));
        assert!(j["rmse"].as_f64().is_some_and(|e| e < 0.01), "{out}");
    } else {
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains("has no hardware ray queries"), "{}", stderr(&o));
        // Said in the log (stderr directly: the harness does not capture it).
        use std::io::Write;
        let _ = writeln!(
            std::io::stderr(),
            "SKIPPED reference --backend ray-query against compute: no hardware ray queries; only the refusal was checked"
        );
    }
    let x = case.path("x.png");
    let huge = [
        "reference",
        s.to_str().unwrap(),
        "--width",
        "16384",
        "--height",
        "16384",
        "--out",
        x.to_str().unwrap(),
    ];
    let o = cubeflect(&huge, case.dir.path());
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("maxStorageBufferRange"), "{}", stderr(&o));
    assert!(!x.exists());
}

/// Every frame of the GIF at `path`.
fn gif_frames(path: &Path) -> Vec<image::Frame> {
    use image::AnimationDecoder;
    let file = std::io::BufReader::new(std::fs::File::open(path).unwrap());
    let decoder = image::codecs::gif::GifDecoder::new(file).unwrap();
    decoder.into_frames().collect_frames().unwrap()
}

/// `render SCENE --time 1.0 --out OUT` with `flags`, which must succeed.
fn render_at_one_second(case: &Case, scene: &Path, out: &Path, flags: &[&str]) -> Output {
    let mut args = vec![
        "render",
        scene.to_str().unwrap(),
        "--time",
        "1.0",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(flags);
    let o = cubeflect(&args, case.dir.path());
    assert!(o.status.success(), "{}", stderr(&o));
    o
}

/// A JSON file a command wrote.
fn read_json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// `bench SCENE` at 48x36 against a 2 spp reference, then `flags`.
/// `small_bench` in `case`'s folder with `flags` and `--json`, which must
/// succeed: the JSON it wrote.
fn bench_json(case: &Case, scene: &Path, flags: &[&str]) -> serde_json::Value {
    let json = case.path("bench.json");
    let mut args = flags.to_vec();
    args.extend(["--json", json.to_str().unwrap()]);
    let o = small_bench(scene, &args, case.dir.path());
    assert!(o.status.success(), "{}", stderr(&o));
    read_json(&json)
}

fn small_bench(scene: &Path, flags: &[&str], cwd: &Path) -> Output {
    let mut args = vec![
        "bench",
        scene.to_str().unwrap(),
        "--width",
        "48",
        "--height",
        "36",
        "--spp",
        "2",
    ];
    args.extend_from_slice(flags);
    cubeflect(&args, cwd)
}

#[test]
fn bench_sweeps_and_writes_json_and_a_plot() {
    let case = Case::new();
    let (json, svg) = (case.path("b.json"), case.path("b.svg"));
    let scene = repo().join("scenes/room.toml");
    let o = small_bench(
        &scene,
        &[
            "--frames",
            "1",
            "--cube-sizes",
            "16,32",
            "--strategies",
            "multiview,per-face",
            "--lookups",
            "infinite,trace",
            "--json",
            json.to_str().unwrap(),
            "--plot",
            svg.to_str().unwrap(),
            "--validate",
        ],
        case.dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let table = String::from_utf8_lossy(&o.stdout);
    // 2 strategies x 2 cube sizes of infinite, and trace once.
    assert_eq!(
        table
            .lines()
            .filter(|l| l.contains("room.toml") && !l.starts_with("reference"))
            .count(),
        5,
        "{table}"
    );
    let j = read_json(&json);
    let rows = j["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 5, "{j}");
    // The front, worked out here from the rows' own numbers: a row is on it
    // when no other is at least as fast and at least as accurate inside the
    // mirrors, and better at one.
    let point = |r: &serde_json::Value| {
        (
            r["gpu_ms"]["median"].as_f64().unwrap(),
            r["error"]["rmse_mirror"].as_f64().unwrap(),
        )
    };
    let mut on_front = 0;
    for (i, r) in rows.iter().enumerate() {
        let (t, e) = point(r);
        let dominated = rows
            .iter()
            .enumerate()
            .any(|(k, o)| k != i && point(o).0 <= t && point(o).1 <= e && (point(o).0 < t || point(o).1 < e));
        assert_eq!(r["pareto"].as_bool(), Some(!dominated), "row {i}: {r}");
        on_front += !dominated as usize;
    }
    assert!(
        on_front >= 1 && on_front < rows.len(),
        "{on_front} of {} on the front",
        rows.len()
    );
    // The table marks the same rows.
    let marked = table
        .lines()
        .filter(|l| l.contains("room.toml") && !l.starts_with("reference") && l.contains(" * "))
        .count();
    assert_eq!(marked, on_front, "{table}");
    // Trace is the most accurate here: it is on the front.
    let trace = rows.iter().find(|r| r["lookup"] == "trace").unwrap();
    assert_eq!(trace["pareto"], true, "{trace}");
    for r in rows {
        let t = |k: &str| r["gpu_ms"][k].as_f64().unwrap_or_else(|| panic!("gpu_ms.{k} in {r}"));
        assert!(
            t("min") > 0.0 && t("min") <= t("median") && t("median") <= t("max"),
            "{r}"
        );
        assert_eq!(r["ssaa"], 4, "supersampled by default: {r}");
        // room.toml's mirrors are in view: an in-mirror error exists.
        assert!(r["error"]["psnr_mirror"].as_f64().is_some(), "{r}");
    }
    let reference = &j["references"][0];
    assert!(reference["gpu_ms"].as_f64().is_some_and(|t| t > 0.0), "{reference}");
    let mask = image::open(case.path(reference["mask"].as_str().unwrap()))
        .unwrap()
        .to_luma8();
    let white = mask.pixels().filter(|p| p[0] == 255).count();
    assert!(
        white > 0 && white < mask.pixels().len(),
        "the mask marks some pixels: {white}"
    );
    for r in rows {
        assert_eq!(
            r["error"]["mirror_pixels"].as_u64(),
            Some(white as u64),
            "the in-mirror error is taken over the mask's pixels: {r}"
        );
    }
    let plot = std::fs::read_to_string(&svg).unwrap();
    assert!(
        plot.contains("Pareto front") && plot.contains("RMSE inside the mirrors"),
        "{plot}"
    );
    let o = cubeflect(
        &["bench", scene.to_str().unwrap(), "--lookups", "magic"],
        case.dir.path(),
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--lookups: unknown \"magic\""), "{}", stderr(&o));
}

#[test]
fn settings_for_probes_cost_nothing_without_probes() {
    // Lookup "trace" and bounces = 0 render no probe, so even the largest cube
    // size allocates nothing and is not refused.
    let case = Case::new();
    let s = case.write("scene.toml", GOOD);
    for flags in [["--lookup", "trace"], ["--bounces", "0"]] {
        let out = case.path("p.png");
        let mut args = vec![
            "render",
            s.to_str().unwrap(),
            "--cube-size",
            "16384",
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend(flags);
        let o = cubeflect(&args, case.dir.path());
        assert!(o.status.success(), "{flags:?}: {}", stderr(&o));
        assert!(stderr(&o).contains("0 probe(s), 0 face(s)"), "{}", stderr(&o));
    }
}

#[test]
fn profile_times_every_face_round_and_the_main_pass_whole_and_writes_json_and_a_trace() {
    let case = Case::new();
    let scene = repo().join("scenes/two_mirrors.toml");
    let (json, trace) = (case.path("p.json"), case.path("p.trace.json"));
    let mut args = vec![
        "profile",
        scene.to_str().unwrap(),
        "--frames",
        "3",
        "--strategy",
        "per-face",
    ];
    args.extend(["--width", "64", "--height", "48", "--cube-size", "32", "--bounces", "2"]);
    args.extend(["--json", json.to_str().unwrap(), "--trace", trace.to_str().unwrap()]);
    let o = cubeflect(&args, case.dir.path());
    assert!(o.status.success(), "{}", stderr(&o));
    let table = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(table.contains("probe left mirror round 2 face -Z"), "{table}");
    assert!(table.contains("median ms"), "{table}");
    let j = read_json(&json);
    assert!(j["device"].as_str().is_some_and(|d| !d.is_empty()));
    assert!(j["scene"].as_str().unwrap().ends_with("two_mirrors.toml"));
    let frames = j["frames"].as_array().unwrap();
    assert_eq!(frames.len(), 3);
    let f0 = &frames[0];
    for key in [
        "index", "time", "gpu_ms", "cpu_ms", "rounds", "probes", "faces", "draws", "passes",
    ] {
        assert!(!f0[key].is_null(), "frame key {key} missing: {f0}");
    }
    assert_eq!(f0["rounds"], 2);
    assert_eq!(f0["probes"]["total"], 4, "two probes, two rounds");
    assert_eq!(f0["probes"]["rendered"], 4);
    assert_eq!(f0["faces"]["rendered"], 24);
    assert!(f0["draws"]["culled"].as_u64().unwrap() > 0, "per-face culling: {f0}");
    let passes = f0["passes"].as_array().unwrap();
    let kinds = |k: &str| passes.iter().filter(|p| p["kind"] == k).count();
    assert_eq!(kinds("face"), 24, "every face of both probes in both rounds");
    // The main pass is one figure, its sky included: a stamp inside a render
    // pass cannot split it on a binning rasterizer (a "sky" pass here was the
    // mutation this catches).
    assert_eq!((kinds("round"), kinds("sky"), kinds("main")), (2, 0, 1));
    assert!(passes
        .iter()
        .all(|p| p["gpu_ms"].as_f64().is_some_and(|t| t >= 0.0 && t.is_finite())));
    // The round encloses its faces: its time is at least their sum.
    let sum_faces: f64 = passes
        .iter()
        .filter(|p| p["kind"] == "face" && p["name"].as_str().unwrap().contains("round 1 "))
        .map(|p| p["gpu_ms"].as_f64().unwrap())
        .sum();
    let round1 = passes.iter().find(|p| p["name"] == "round 1").unwrap()["gpu_ms"]
        .as_f64()
        .unwrap();
    assert!(
        round1 + 1e-6 >= sum_faces,
        "round 1 {round1} ms < its faces {sum_faces} ms"
    );
    // The passes chain: each face starts where the one before ended, a round
    // spans its faces, the main pass starts where the last round ended, and
    // it ends the frame.
    let (start, dur) = (
        |p: &serde_json::Value| p["start_ms"].as_f64().unwrap(),
        |p: &serde_json::Value| p["gpu_ms"].as_f64().unwrap(),
    );
    let close = |a: f64, b: f64| (a - b).abs() < 1e-6;
    let faces: Vec<_> = passes.iter().filter(|p| p["kind"] == "face").collect();
    assert!(close(start(faces[0]), 0.0), "the first face starts the frame");
    for w in faces.windows(2) {
        let same_round =
            w[0]["name"].as_str().unwrap().contains("round 1 ") == w[1]["name"].as_str().unwrap().contains("round 1 ");
        if same_round {
            assert!(
                close(start(w[0]) + dur(w[0]), start(w[1])),
                "{} then {}",
                w[0]["name"],
                w[1]["name"]
            );
        }
    }
    let find = |n: &str| passes.iter().find(|p| p["name"] == n).unwrap();
    let (r1, r2, main) = (find("round 1"), find("round 2"), find("main"));
    assert!(close(start(r1), 0.0) && close(start(r1) + dur(r1), start(r2)));
    let last_face = faces.last().unwrap();
    assert!(
        start(last_face) + dur(last_face) <= start(r2) + dur(r2) + 1e-6,
        "round 2 ends after its last face (its own stamp follows the face's)"
    );
    assert!(close(start(main), start(r2) + dur(r2)));
    assert!(
        close(start(main) + dur(main), f0["gpu_ms"].as_f64().unwrap()),
        "main ends the frame"
    );
    // A still scene: the next frames keep their probes.
    assert_eq!(frames[1]["probes"]["rendered"], 0);
    assert_eq!(frames[1]["faces"]["skipped"], 24);
    // The trace: complete events on a GPU and a CPU track, named as in the JSON.
    let t = read_json(&trace);
    let events = t["traceEvents"].as_array().unwrap();
    let complete: Vec<_> = events.iter().filter(|e| e["ph"] == "X").collect();
    assert!(complete
        .iter()
        .any(|e| e["pid"] == 1 && e["name"] == "probe right mirror round 1 face +Y"));
    assert!(complete.iter().any(|e| e["pid"] == 2 && e["name"] == "record frame 0"));
    assert!(complete.iter().all(|e| e["ts"].is_i64() && e["dur"].is_i64()));
    // Multiview says plainly that it has no per-face share.
    let o = cubeflect(
        &[
            "profile",
            scene.to_str().unwrap(),
            "--frames",
            "1",
            "--strategy",
            "multiview",
            "--width",
            "32",
            "--height",
            "24",
            "--cube-size",
            "16",
        ],
        case.dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let table = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(table.contains("a per-face share is not measured"), "{table}");
    assert!(table.contains("probe left mirror round 1 (multiview)"), "{table}");
    // Bad input: exit 2, no file.
    let o = cubeflect(
        &[
            "profile",
            scene.to_str().unwrap(),
            "--frames",
            "0",
            "--json",
            json.to_str().unwrap(),
        ],
        case.dir.path(),
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--frames must be between 1 and"), "{}", stderr(&o));
}

#[test]
fn bench_no_skip_adds_a_row_per_setting_with_the_same_error() {
    let case = Case::new();
    let scene = repo().join("scenes/gallery.toml");
    let args = [
        "--frames",
        "1",
        "--cube-sizes",
        "32",
        "--strategies",
        "per-face",
        "--lookups",
        "infinite",
        "--no-skip",
    ];
    let j = bench_json(&case, &scene, &args);
    let rows = j["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2, "{j}");
    assert_eq!(
        (rows[0]["no_skip"].clone(), rows[1]["no_skip"].clone()),
        (false.into(), true.into())
    );
    let rmse = |r: &serde_json::Value| r["error"]["rmse"].as_f64().unwrap();
    assert!(
        (rmse(&rows[0]) - rmse(&rows[1])).abs() < 1e-3,
        "skipping changed the error: {j}"
    );
    let faces = |r: &serde_json::Value| r["faces"].as_u64().unwrap();
    assert!(
        faces(&rows[0]) < faces(&rows[1]),
        "the gallery's flat panels need fewer faces: {j}"
    );
}

#[test]
fn bench_no_lod_adds_a_row_per_setting_that_draws_more_triangles() {
    let case = Case::new();
    let scene = repo().join("scenes/room.toml");
    let args = [
        "--frames",
        "1",
        "--cube-sizes",
        "32",
        "--lookups",
        "distance",
        "--no-lod",
    ];
    let j = bench_json(&case, &scene, &args);
    let rows = j["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2, "{j}");
    assert_eq!(
        (rows[0]["no_lod"].clone(), rows[1]["no_lod"].clone()),
        (false.into(), true.into())
    );
    let triangles = |r: &serde_json::Value| r["triangles"].as_u64().unwrap();
    assert!(
        triangles(&rows[0]) > 0 && triangles(&rows[0]) < triangles(&rows[1]),
        "the room's green ball draws coarser: {j}"
    );
}

#[test]
fn bench_says_why_it_gives_trace_no_row_where_a_mirror_is_rough() {
    // Trace reflects one sharp ray off a rough mirror: it would be scored
    // against a reference that samples the lobe. The sharp default scene
    // keeps its trace row; made rough, the row goes and stderr says why.
    let case = Case::new();
    let scene = repo().join("scenes/default.toml");
    let lookups = |j: &serde_json::Value| -> Vec<String> {
        let rows = j["rows"].as_array().unwrap();
        rows.iter().map(|r| r["lookup"].as_str().unwrap().to_string()).collect()
    };
    // --no-lod: two trace settings, which must share one message.
    let args = [
        "--frames",
        "1",
        "--cube-sizes",
        "16",
        "--lookups",
        "infinite,trace",
        "--no-lod",
    ];
    assert_eq!(
        lookups(&bench_json(&case, &scene, &args)),
        ["infinite", "trace", "infinite", "trace"]
    );
    let json = case.path("rough.json");
    let mut rough = args.to_vec();
    rough.extend(["--roughness", "0.3", "--json", json.to_str().unwrap()]);
    let o = small_bench(&scene, &rough, case.dir.path());
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(lookups(&read_json(&json)), ["infinite", "infinite"]);
    let said = stderr(&o);
    assert_eq!(
        said.matches("trace skipped: it reflects one sharp ray off a rough mirror")
            .count(),
        1,
        "{said}"
    );
}

#[test]
fn bench_no_self_adds_a_row_per_probe_setting_where_a_mirror_traces_itself() {
    // The corner's wings see each other: the row without the self trace
    // is further from the reference inside the mirror. Trace (which traces
    // the whole scene) and a scene of convex mirrors get no such row.
    let case = Case::new();
    let args = [
        "--frames",
        "1",
        "--cube-sizes",
        "32",
        "--lookups",
        "distance,trace",
        "--no-self",
    ];
    let j = bench_json(&case, &repo().join("scenes/corner.toml"), &args);
    let rows = j["rows"].as_array().unwrap();
    let key = |r: &serde_json::Value| {
        (
            r["lookup"].as_str().unwrap().to_string(),
            r["no_self"].as_bool().unwrap(),
        )
    };
    let keys: Vec<_> = rows.iter().map(key).collect();
    assert_eq!(
        keys,
        [
            ("distance".into(), false),
            ("trace".into(), false),
            ("distance".into(), true)
        ],
        "{j}"
    );
    let in_mirror = |r: &serde_json::Value| r["error"]["psnr_mirror"].as_f64().unwrap();
    assert!(in_mirror(&rows[0]) > in_mirror(&rows[2]) + 3.0, "{j}");
    let j = bench_json(&case, &repo().join("scenes/default.toml"), &args);
    let rows = j["rows"].as_array().unwrap();
    assert!(rows.iter().all(|r| r["no_self"] == false), "{j}");
    assert_eq!(rows.len(), 2, "{j}");
}

#[test]
fn bench_budgets_sweeps_staleness_under_each_budget() {
    let case = Case::new();
    let scene = repo().join("scenes/gallery_moving.toml");
    let args = [
        "--cube-sizes",
        "32",
        "--strategies",
        "per-face",
        "--lookups",
        "distance",
        "--budgets",
        "0,12",
        "--staleness-frames",
        "3",
    ];
    let j = bench_json(&case, &scene, &args);
    let rows = j["staleness"].as_array().unwrap();
    assert_eq!(rows.len(), 2, "{j}");
    assert_eq!(
        (rows[0]["budget"].clone(), rows[1]["budget"].clone()),
        (serde_json::Value::Null, 12.into())
    );
    let faces = |r: &serde_json::Value, k: &str| r["faces"][k].as_f64().unwrap();
    // The moving gallery renders more than 12 faces a frame without a budget.
    assert!(faces(&rows[0], "min") > 12.0, "{j}");
    assert!(faces(&rows[1], "max") <= 12.0, "{j}");
    for r in rows {
        let psnr = r["psnr_mirror"]["median"].as_f64().unwrap();
        assert!(psnr.is_finite() && psnr > 10.0, "{j}");
    }
    // --linear scores the same frames on linear values, as the bench's
    // rows: the same faces and another PSNR.
    assert!(rows.iter().all(|r| r["linear"] == false), "{j}");
    let mut linear_args = args.to_vec();
    linear_args.push("--linear");
    let l = bench_json(&case, &scene, &linear_args);
    let linear = l["staleness"].as_array().unwrap();
    assert_eq!(linear.len(), rows.len(), "{l}");
    for (a, b) in rows.iter().zip(linear) {
        assert_eq!(b["linear"], true, "{l}");
        assert_eq!(a["faces"], b["faces"], "the same frames");
        let (p8, pl) = (
            a["psnr"]["median"].as_f64().unwrap(),
            b["psnr"]["median"].as_f64().unwrap(),
        );
        assert!(
            pl.is_finite() && (pl - p8).abs() > 0.01,
            "8-bit {p8} dB, linear {pl} dB"
        );
        // Inside the mirrors too.
        let (m8, ml) = (
            a["psnr_mirror"]["median"].as_f64().unwrap(),
            b["psnr_mirror"]["median"].as_f64().unwrap(),
        );
        assert!(
            ml.is_finite() && (ml - m8).abs() > 0.01,
            "in the mirrors: 8-bit {m8} dB, linear {ml} dB"
        );
    }
    // The 8-bit codes are the displayed ones: the same scene two stops
    // brighter and through ACES scores otherwise on the same frames.
    let text = std::fs::read_to_string(&scene)
        .unwrap()
        .replacen("[render]", "[render]\nexposure = 2.0\ntonemap = \"aces\"", 1)
        .replace("assets/", repo().join("scenes/assets/").to_str().unwrap());
    let bright = case.write("bright.toml", &text);
    let d = bench_json(&case, &bright, &args);
    for (a, b) in rows.iter().zip(d["staleness"].as_array().unwrap()) {
        assert_eq!(a["faces"], b["faces"], "the same frames");
        let (p, q) = (
            a["psnr"]["median"].as_f64().unwrap(),
            b["psnr"]["median"].as_f64().unwrap(),
        );
        assert!(q.is_finite() && (q - p).abs() > 0.01, "displayed {q} dB, plain {p} dB");
    }
    // A budget under one cube probe is refused.
    let o = small_bench(&scene, &["--budgets", "3"], case.dir.path());
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--budgets: 3 is below 6"), "{}", stderr(&o));
}

#[test]
fn bench_of_a_converging_scene_times_every_row() {
    // `converge` renders a round per submission; its GPU time is the sum of
    // its passes, never NaN (null in the JSON).
    let case = Case::new();
    let text = std::fs::read_to_string(repo().join("scenes/facing_mirrors.toml")).unwrap();
    let text = if text.contains("[render]") {
        text.replace("[render]", "[render]\nconverge = 0.01")
    } else {
        format!("{text}\n[render]\nconverge = 0.01\n")
    };
    let scene = case.write("converging.toml", &text);
    let args = [
        "--frames",
        "2",
        "--warmup",
        "0",
        "--cube-sizes",
        "16",
        "--strategies",
        "per-face",
        "--lookups",
        "infinite,distance",
        "--bounces",
        "4",
    ];
    let j = bench_json(&case, &scene, &args);
    let rows = j["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2, "{j}");
    for r in rows {
        for k in ["min", "median", "max"] {
            assert!(r["gpu_ms"][k].as_f64().is_some_and(|t| t > 0.0), "{k}: {r}");
        }
        assert!(r["error"]["rmse"].as_f64().is_some(), "{r}");
    }
}

#[test]
fn profile_reports_a_planar_probes_pass() {
    let case = Case::new();
    let scene = repo().join("scenes/floor_mirror.toml");
    let json = case.path("p.json");
    let mut args = vec!["profile", scene.to_str().unwrap(), "--frames", "2"];
    args.extend(["--width", "64", "--height", "48", "--json", json.to_str().unwrap()]);
    let o = cubeflect(&args, case.dir.path());
    assert!(o.status.success(), "{}", stderr(&o));
    let table = String::from_utf8_lossy(&o.stdout).into_owned();
    let row = table
        .lines()
        .find(|l| l.starts_with("probe floor mirror round 1 (planar)"))
        .unwrap_or_else(|| panic!("no planar pass in\n{table}"));
    assert_eq!(row.split_whitespace().nth(6), Some("planar"), "the pass's kind: {row}");
    let j = read_json(&json);
    let passes = j["frames"][0]["passes"].as_array().unwrap();
    let planar: Vec<_> = passes.iter().filter(|p| p["kind"] == "planar").collect();
    assert_eq!(planar.len(), 1, "{passes:?}");
    assert!(planar[0]["gpu_ms"].as_f64().is_some_and(|t| t > 0.0), "{:?}", planar[0]);
    // One face: the planar image, then kept while nothing moves.
    let faces: Vec<_> = j["frames"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["faces"].clone())
        .collect();
    assert_eq!(faces[0]["rendered"], 1, "{faces:?}");
    assert_eq!(faces[1]["rendered"], 0, "{faces:?}");
}

#[test]
fn planar_probes_beyond_the_devices_image_side_exit_2() {
    // 9000 pixels wide is within lavapipe's 16384 (and NVIDIA's 32768),
    // four times that is not: refused before anything is allocated.
    let case = Case::new();
    let scene = repo().join("scenes/floor_mirror.toml");
    let out = case.path("o.png");
    let args = [
        "render",
        scene.to_str().unwrap(),
        "--width",
        "9000",
        "--height",
        "60",
        "--planar-scale",
        "4",
        "--out",
        out.to_str().unwrap(),
    ];
    let o = cubeflect(&args, case.dir.path());
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("floor_mirror.toml: planar probes of 36000x240"), "{e}");
    assert!(e.contains("above this device's largest image side"), "{e}");
    assert!(!out.exists());
}

#[test]
fn bench_sweeps_roughness_with_a_reference_per_roughness_and_no_rough_trace() {
    let case = Case::new();
    let scene = repo().join("scenes/two_mirrors.toml");
    // One frame of a sweep over `lookups` at each of `roughness`, its JSON
    // written to `name` and read back.
    let sweep = |lookups: &str, roughness: &str, name: &str| -> serde_json::Value {
        let json = case.path(name);
        let o = small_bench(
            &scene,
            &[
                "--frames",
                "1",
                "--warmup",
                "0",
                "--cube-sizes",
                "16",
                "--lookups",
                lookups,
                "--roughness",
                roughness,
                "--json",
                json.to_str().unwrap(),
                "--validate",
            ],
            case.dir.path(),
        );
        assert!(o.status.success(), "{}", stderr(&o));
        read_json(&json)
    };
    let j = sweep("infinite,trace", "0,0.5", "r.json");
    let rows = j["rows"].as_array().unwrap();
    let of = |r: &str| -> Vec<serde_json::Value> {
        rows.iter()
            .filter(|x| x["scene"].as_str().unwrap().ends_with(r))
            .cloned()
            .collect()
    };
    // Roughness 0: infinite and trace; 0.5: infinite only (trace is perfect mirrors').
    let lookups = |r: &str| -> Vec<String> {
        of(r)
            .iter()
            .map(|x| x["lookup"].as_str().unwrap().to_string())
            .collect()
    };
    assert_eq!(lookups("roughness 0"), ["infinite", "trace"], "{j}");
    assert_eq!(lookups("roughness 0.5"), ["infinite"], "{j}");
    // A reference per roughness, each with its own mask.
    let refs = j["references"].as_array().unwrap();
    let masks: Vec<&str> = refs.iter().map(|r| r["mask"].as_str().unwrap()).collect();
    assert_eq!(
        masks,
        ["r.mask.two_mirrors.r0.b1.png", "r.mask.two_mirrors.r0.5.b1.png"],
        "{j}"
    );
    for m in masks {
        assert!(case.path(m).exists(), "{m}");
    }
    // Each row has an in-mirror error, against its own roughness's reference:
    // the same sweep in the other order gives every row the same error. A
    // row scored against the first (or last) reference of the sweep would
    // change with the order.
    let err = |j: &serde_json::Value, r: &str| -> f64 {
        let row = j["rows"]
            .as_array()
            .unwrap()
            .iter()
            .find(|x| x["scene"].as_str().unwrap().ends_with(r) && x["lookup"] == "infinite")
            .unwrap_or_else(|| panic!("an infinite row at {r}: {j}"));
        row["error"]["psnr_mirror"].as_f64().unwrap()
    };
    let (e0, e5) = (err(&j, "roughness 0"), err(&j, "roughness 0.5"));
    assert!(e0.is_finite() && e5.is_finite() && (e0 - e5).abs() > 0.1, "{e0} {e5}");
    let k = sweep("infinite", "0.5,0", "reversed.json");
    assert_eq!((err(&k, "roughness 0"), err(&k, "roughness 0.5")), (e0, e5), "{k}");
    for (value, shown) in [("1.5", "1.5"), ("nan", "NaN"), ("-0.1", "-0.1")] {
        let bad = small_bench(&scene, &["--roughness", value], case.dir.path());
        assert_eq!(bad.status.code(), Some(2));
        let want = format!("--roughness: {shown} is not between 0 and 1");
        assert!(stderr(&bad).contains(&want), "{}", stderr(&bad));
    }
}

#[test]
fn the_scaling_scripts_write_the_family_and_measure_it() {
    let case = Case::new();
    // The family's scene: the room with 3 balls and 2 mirrors, loadable,
    // with the triangles they add.
    let scene = case.path("room_k3_m2.toml");
    let py = |args: &[&str]| {
        Command::new("python3")
            .args(args)
            .current_dir(repo())
            .env("CUBEFLECT", env!("CARGO_BIN_EXE_cubeflect"))
            .env("CUBEFLECT_VALIDATE", "1")
            .output()
            .expect("python3")
    };
    let o = py(&[
        "scripts/scale_scene.py",
        "--balls",
        "3",
        "--mirrors",
        "2",
        "--out",
        scene.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let room = cubeflect::scene::Scene::load(&repo().join("scenes/room.toml"), &Default::default()).unwrap();
    let family = cubeflect::scene::Scene::load(&scene, &Default::default()).unwrap();
    let triangles = |s: &cubeflect::scene::Scene| {
        s.objects
            .iter()
            .map(|o| s.meshes[o.mesh].indices.len() / 3)
            .sum::<usize>()
    };
    assert_eq!(family.objects.len(), room.objects.len() + 4);
    assert_eq!(
        triangles(&family),
        triangles(&room) + 4 * 16128,
        "three balls and a mirror"
    );
    assert_eq!(family.reflectors().count(), 2);
    // The measurement, tiny: every lookup still and moving, and trace.
    let out = case.path("scale");
    let o = py(&[
        "scripts/scale_bench.py",
        "--balls",
        "0",
        "--reps",
        "1",
        "--frames",
        "2",
        "--width",
        "32",
        "--height",
        "24",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let j = read_json(&out.join("scale.json"));
    let rows = j["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 7, "three lookups still and moving, and trace: {j}");
    assert!(rows.iter().all(|r| r["gpu_ms"][0].as_f64().unwrap() > 0.0), "{j}");
    assert_eq!(rows[0]["triangles"], triangles(&room) as u64, "{j}");
    let svg = std::fs::read_to_string(out.join("scale.svg")).unwrap();
    assert_eq!(svg.matches("<polyline").count(), 7, "a line per setting");
    assert!(std::fs::read_to_string(out.join("scale.md"))
        .unwrap()
        .contains("| 1 | "));
}
