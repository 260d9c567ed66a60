//! `cubeflect view` in a real window: each test starts its own Xvfb server
//! (scripts/setup.sh installs it) and runs the viewer on lavapipe with
//! validation on, then checks what it presented against `cubeflect render`
//! of the same scene, size, time and settings: two independent paths to the
//! PNG (the present shader's average and sRGB encoding against the CPU's).

mod common;
use common::xvfb::{number_after, two_mirrors_session, Xvfb};
use common::{cubeflect, repo};
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// Largest channel difference the viewer may show against `render` (of 255).
const TOLERANCE: u8 = 2;

/// `cubeflect render` of `scene` into `out`, validation on.
fn render(scene: &Path, out: &Path, args: &[&str]) {
    let mut all = vec!["render", scene.to_str().unwrap(), "--out", out.to_str().unwrap()];
    all.extend_from_slice(args);
    let o = cubeflect(&all, &repo());
    assert!(
        o.status.success(),
        "render {} {args:?} failed:\n{}",
        scene.display(),
        String::from_utf8_lossy(&o.stderr)
    );
}

fn png(path: &Path) -> image::RgbImage {
    image::open(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .to_rgb8()
}

/// The largest channel difference, and how many pixels differ at all.
fn difference(a: &image::RgbImage, b: &image::RgbImage) -> (u8, usize) {
    assert_eq!(a.dimensions(), b.dimensions(), "the images differ in size");
    let mut worst = 0;
    let mut count = 0;
    for (p, q) in a.pixels().zip(b.pixels()) {
        let d = (0..3).map(|c| p[c].abs_diff(q[c])).max().unwrap_or(0);
        worst = worst.max(d);
        count += usize::from(d > 0);
    }
    (worst, count)
}

/// Seconds of frame `i` at `fps`, written as the viewer computes it (f64
/// division) so `render --time` gets the same instant.
fn time_of(i: u64, fps: f64) -> String {
    format!("{}", i as f64 / fps)
}

fn assert_matches(view: &Path, reference: &Path, what: &str) {
    let (worst, count) = difference(&png(view), &png(reference));
    assert!(
        worst <= TOLERANCE,
        "{what}: the viewer's picture differs from render's by up to {worst}/255 in {count} pixels"
    );
}

#[test]
fn every_shipped_scene_in_the_viewer_matches_render_at_the_same_size_and_time() {
    let x = Xvfb::start();
    let dir = tempfile::tempdir().unwrap();
    let mut scenes: Vec<PathBuf> = std::fs::read_dir(repo().join("scenes"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    scenes.sort();
    assert!(scenes.len() >= 10, "the shipped scenes are found");
    // Also default.toml at 3x supersampling (it sets 2x itself), and through
    // the ACES tone map 1.5 stops up (the present pass's curve against the
    // PNG writer's).
    let default = scenes.iter().find(|p| p.ends_with("default.toml")).cloned().unwrap();
    let runs = scenes.iter().map(|p| (p, Vec::new(), "")).chain([
        (&default, vec!["--ssaa", "3"], "_ssaa3"),
        (&default, vec!["--tonemap", "aces", "--exposure", "1.5"], "_aces"),
    ]);
    for (scene, extra, suffix) in runs {
        let stem = format!("{}{suffix}", scene.file_stem().unwrap().to_string_lossy());
        let (shot, reference) = (
            dir.path().join(format!("{stem}.view.png")),
            dir.path().join(format!("{stem}.png")),
        );
        // 30 frames at 24 fps: the last shows t = 29/24 s (animated scenes move).
        x.view(
            &[
                scene.to_str().unwrap(),
                "--size",
                "128x96",
                "--frames",
                "30",
                "--fps",
                "24",
                "--no-overlay",
                "--screenshot",
                shot.to_str().unwrap(),
            ]
            .iter()
            .chain(&extra)
            .copied()
            .collect::<Vec<_>>(),
            dir.path(),
        );
        let time = time_of(29, 24.0);
        let args: Vec<&str> = ["--width", "128", "--height", "96", "--time", &time]
            .iter()
            .chain(&extra)
            .copied()
            .collect();
        render(scene, &reference, &args);
        assert_eq!(
            png(&shot).dimensions(),
            (128, 96),
            "{stem}: the screenshot has the window's size"
        );
        assert_matches(&shot, &reference, &stem);
    }
}

#[test]
fn an_exr_screenshot_holds_the_linear_picture_render_writes_to_exr() {
    // The bunny's HDR sky puts much of the picture above 1, which the
    // window's 8-bit image cannot hold; the viewer also runs 2 stops up
    // through ACES, which the EXR must ignore. Its EXR comes from the main
    // pass's colour, render's from its own read-back (linear, tests/hdr.rs):
    // they agree value for value within what the PNG test allows (2/255 of
    // white, relative above 1).
    let x = Xvfb::start();
    let dir = tempfile::tempdir().unwrap();
    let scene = repo().join("scenes/bunny.toml");
    let (shot, reference) = (dir.path().join("view.exr"), dir.path().join("render.exr"));
    x.view(
        &[
            scene.to_str().unwrap(),
            "--size",
            "128x96",
            "--frames",
            "6",
            "--fps",
            "24",
            "--no-overlay",
            "--exposure",
            "2",
            "--tonemap",
            "aces",
            "--screenshot",
            shot.to_str().unwrap(),
        ],
        dir.path(),
    );
    let time = time_of(5, 24.0);
    render(
        &scene,
        &reference,
        &["--width", "128", "--height", "96", "--time", &time],
    );
    let read = |p: &Path| {
        image::open(p)
            .unwrap_or_else(|e| panic!("{}: {e}", p.display()))
            .to_rgb32f()
    };
    let (a, b) = (read(&shot), read(&reference));
    assert_eq!(a.dimensions(), (128, 96), "the window's size");
    assert_eq!(a.dimensions(), b.dimensions());
    let mut worst = 0.0f32;
    for (p, q) in a.pixels().zip(b.pixels()) {
        for c in 0..3 {
            worst = worst.max((p.0[c] - q.0[c]).abs() / q.0[c].abs().max(1.0));
        }
    }
    assert!(
        worst <= 2.0 / 255.0,
        "the EXRs differ by up to {worst} (relative above 1)"
    );
    let bright = a.pixels().filter(|p| p.0[2] > 1.1).count();
    assert!(
        bright > 128 * 96 / 10,
        "{bright} pixels above 1.1: the linear picture, unclamped"
    );
}

/// `two_mirrors.toml` with its camera at `eye` looking at `target`, as
/// `name` in `dir` (its assets linked beside it).
fn two_mirrors_from(eye: [f64; 3], target: [f64; 3], dir: &Path, name: &str) -> PathBuf {
    let text = std::fs::read_to_string(repo().join("scenes/two_mirrors.toml")).unwrap();
    let mut doc: toml::Table = toml::from_str(&text).unwrap();
    let camera = doc.get_mut("camera").and_then(|c| c.as_table_mut()).unwrap();
    let array = |v: [f64; 3]| toml::Value::Array(v.iter().map(|&x| toml::Value::Float(x)).collect());
    camera.insert("eye".into(), array(eye));
    camera.insert("target".into(), array(target));
    let link = dir.join("assets");
    if !link.exists() {
        std::os::unix::fs::symlink(repo().join("scenes/assets"), &link).unwrap();
    }
    let path = dir.join(name);
    std::fs::write(&path, toml::to_string(&doc).unwrap()).unwrap();
    path
}

/// two_mirrors.toml's camera (no `up`: +Y).
const EYE: [f64; 3] = [0.0, 1.2, 7.0];
const TARGET: [f64; 3] = [0.0, 0.9, 0.0];

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|i| a[i] - b[i])
}

fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|i| a[i] + b[i])
}

fn scale(a: [f64; 3], k: f64) -> [f64; 3] {
    a.map(|x| x * k)
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn unit(a: [f64; 3]) -> [f64; 3] {
    scale(a, 1.0 / (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt())
}

/// The eye of two_mirrors.toml orbited `degrees` about +Y through the target.
fn orbited_eye(degrees: f64) -> [f64; 3] {
    add(TARGET, rotate(sub(EYE, TARGET), [0.0, 1.0, 0.0], degrees))
}

/// Rodrigues' rotation of `v` about unit axis `k` by `degrees`.
fn rotate(v: [f64; 3], k: [f64; 3], degrees: f64) -> [f64; 3] {
    let (s, c) = degrees.to_radians().sin_cos();
    let dot = v[0] * k[0] + v[1] * k[1] + v[2] * k[2];
    let cross = [
        k[1] * v[2] - k[2] * v[1],
        k[2] * v[0] - k[0] * v[2],
        k[0] * v[1] - k[1] * v[0],
    ];
    std::array::from_fn(|i| v[i] * c + cross[i] * s + k[i] * dot * (1.0 - c))
}

#[test]
fn a_scripted_session_gives_at_each_step_the_picture_render_gives_for_those_settings() {
    let x = Xvfb::start();
    let dir = tempfile::tempdir().unwrap();
    let shot = |name: &str| dir.path().join(name);
    let script = dir.path().join("session.txt");
    // Dragging right by 120 px orbits the eye 30 degrees to the left
    // (0.25 degrees a pixel, README); then L, M and Down step the lookup, the
    // strategy and the bounces (1 to 0: environment mapping, no objects in
    // the mirrors), each one picture later.
    let mut f = std::fs::File::create(&script).unwrap();
    writeln!(
        f,
        "2 screenshot {}\n3 drag left 120 0\n5 screenshot {}\n6 key l\n8 screenshot {}\n9 key m\n11 screenshot {}\n12 key down\n14 screenshot {}\n15 quit",
        shot("start.png").display(),
        shot("orbited.png").display(),
        shot("box.png").display(),
        shot("layered.png").display(),
        shot("bounces0.png").display()
    )
    .unwrap();
    drop(f);
    let scene = repo().join("scenes/two_mirrors.toml");
    let o = x.view(
        &[
            scene.to_str().unwrap(),
            "--size",
            "160x120",
            "--lookup",
            "infinite",
            "--strategy",
            "multiview",
            "--bounces",
            "1",
            "--no-overlay",
            "--script",
            script.to_str().unwrap(),
        ],
        dir.path(),
    );
    let title = String::from_utf8_lossy(&o.stdout);
    assert!(
        title.contains("strategy layered") && title.contains("lookup box") && title.contains("bounces 0"),
        "the title shows the settings the keys chose: {title}"
    );
    // The eye as the test works it out: eye - target turned -30 degrees about +Y.
    let eye = orbited_eye(-30.0);
    assert!(eye[0] < 0.0, "dragging right swings the eye to the left (-x)");
    let orbited = two_mirrors_from(eye, TARGET, dir.path(), "orbited.toml");
    let size = ["--width", "160", "--height", "120"];
    let steps: [(&str, &Path, [&str; 6]); 5] = [
        (
            "start.png",
            &scene,
            ["--lookup", "infinite", "--strategy", "multiview", "--bounces", "1"],
        ),
        (
            "orbited.png",
            &orbited,
            ["--lookup", "infinite", "--strategy", "multiview", "--bounces", "1"],
        ),
        (
            "box.png",
            &orbited,
            ["--lookup", "box", "--strategy", "multiview", "--bounces", "1"],
        ),
        (
            "layered.png",
            &orbited,
            ["--lookup", "box", "--strategy", "layered", "--bounces", "1"],
        ),
        (
            "bounces0.png",
            &orbited,
            ["--lookup", "box", "--strategy", "layered", "--bounces", "0"],
        ),
    ];
    let mut previous: Option<image::RgbImage> = None;
    for (name, scene, settings) in steps {
        let reference = shot(&format!("expected_{name}"));
        let args: Vec<&str> = size.iter().chain(settings.iter()).copied().collect();
        render(scene, &reference, &args);
        assert_matches(&shot(name), &reference, name);
        // Each step changes the picture, so matching it is not matching the last.
        let now = png(&shot(name));
        if let Some(p) = previous.replace(now.clone()) {
            if name != "layered.png" {
                assert!(difference(&p, &now).1 > 20, "{name} differs from the step before");
            }
        }
    }
}

/// Runs `xdotool` with `args` on this server, returning its stdout.
fn xdotool(x: &Xvfb, args: &[&str]) -> String {
    let o = x
        .command("timeout")
        .arg("60")
        .arg("xdotool")
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("cannot run xdotool ({e}): scripts/setup.sh installs it"));
    assert!(
        o.status.success(),
        "xdotool {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).trim().to_string()
}

/// Kills the viewer if the test fails before it quits.
struct Running(Option<Child>);

impl Drop for Running {
    fn drop(&mut self) {
        if let Some(c) = &mut self.0 {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// The viewer started in the background (validation on, no vsync, overlay
/// hidden) in `cwd`, and its window's id once the window exists.
fn spawn_view(x: &Xvfb, args: &[&str], cwd: &Path) -> (Running, String) {
    let child = x
        .command(env!("CARGO_BIN_EXE_cubeflect"))
        .arg("view")
        .args(args)
        .args(["--no-overlay", "--validate", "--no-vsync"])
        .current_dir(cwd)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary runs");
    let running = Running(Some(child));
    let found = xdotool(x, &["search", "--sync", "--name", "^cubeflect view"]);
    let window = found.lines().next().expect("a window").to_string();
    (running, window)
}

fn title(x: &Xvfb, window: &str) -> String {
    xdotool(x, &["getwindowname", window])
}

/// Waits up to `seconds` for the window's title to pass `test`.
fn wait_for_title(x: &Xvfb, window: &str, seconds: u64, what: &str, test: impl Fn(&str) -> bool) -> String {
    let start = Instant::now();
    loop {
        let t = title(x, window);
        if test(&t) {
            return t;
        }
        assert!(
            start.elapsed() < Duration::from_secs(seconds),
            "the title never {what}: {t}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// Waits up to a minute for a PNG to appear in `dir` (P's screenshot).
fn first_png(dir: &Path) -> PathBuf {
    let start = Instant::now();
    loop {
        let found = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .find(|p| p.extension().is_some_and(|e| e == "png"));
        if let Some(p) = found {
            return p;
        }
        assert!(start.elapsed() < Duration::from_secs(60), "P wrote no screenshot");
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// Sends Esc and waits for the viewer to exit cleanly (validation clean).
fn quit(x: &Xvfb, mut running: Running) -> Output {
    xdotool(x, &["key", "Escape"]);
    let o = running.0.take().unwrap().wait_with_output().unwrap();
    assert!(
        o.status.success(),
        "Esc quits cleanly: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

#[test]
fn a_real_key_press_and_mouse_drag_through_the_x_server_switch_the_lookup_and_orbit() {
    let x = Xvfb::start();
    let dir = tempfile::tempdir().unwrap();
    let scene = repo().join("scenes/two_mirrors.toml");
    let args = [scene.to_str().unwrap(), "--size", "160x120", "--lookup", "infinite"];
    let (running, window) = spawn_view(&x, &args, dir.path());
    wait_for_title(&x, &window, 120, "showed lookup infinite", |t| {
        t.contains("lookup infinite")
    });
    // A real key event from the X server (XTEST), to the focused window.
    xdotool(&x, &["windowfocus", "--sync", &window]);
    xdotool(&x, &["key", "l"]);
    wait_for_title(&x, &window, 120, "showed lookup box", |t| t.contains("lookup box"));
    // A real left-button drag of 100 px to the right orbits the eye 25
    // degrees to the left; P then writes the picture.
    xdotool(&x, &["mousemove", "--window", &window, "30", "60"]);
    std::thread::sleep(Duration::from_millis(300));
    xdotool(&x, &["mousedown", "1"]);
    xdotool(&x, &["mousemove", "--window", &window, "130", "60"]);
    xdotool(&x, &["mouseup", "1"]);
    xdotool(&x, &["key", "p"]);
    let shot = first_png(dir.path());
    let o = quit(&x, running);
    assert!(String::from_utf8_lossy(&o.stdout).contains("lookup box"));
    let orbited = two_mirrors_from(orbited_eye(-25.0), TARGET, dir.path(), "orbited.toml");
    let reference = dir.path().join("expected.out.png");
    render(
        &orbited,
        &reference,
        &["--width", "160", "--height", "120", "--lookup", "box"],
    );
    assert_matches(&shot, &reference, "after the real drag");
}

#[test]
fn minimising_stops_rendering_and_restoring_remakes_the_swapchain() {
    let x = Xvfb::start();
    let dir = tempfile::tempdir().unwrap();
    // A window manager that minimises the EWMH way (_NET_WM_STATE_HIDDEN).
    let ready = dir.path().join("wm-ready");
    let wm = x
        .command("openbox")
        .arg("--startup")
        .arg(format!("touch {}", ready.display()))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot start openbox ({e}): scripts/setup.sh installs it"));
    let _wm = Running(Some(wm));
    let start = Instant::now();
    while !ready.exists() {
        assert!(start.elapsed() < Duration::from_secs(30), "openbox never started");
        std::thread::sleep(Duration::from_millis(50));
    }
    let scene = repo().join("scenes/two_mirrors.toml");
    let (running, window) = spawn_view(&x, &[scene.to_str().unwrap(), "--size", "160x120"], dir.path());
    // The title is rewritten with every frame presented (its frame time
    // changes each time), tens of times a second here.
    let first = wait_for_title(&x, &window, 60, "changed", |t| t.contains("fps"));
    wait_for_title(&x, &window, 60, "changed", |t| t != first);
    xdotool(&x, &["windowminimize", "--sync", &window]);
    // A title that stays the same for 1.5 s means no frames. Frames already
    // under way may land just after the minimise: it has 30 s to settle.
    let start = Instant::now();
    let hidden = loop {
        let t = title(&x, &window);
        std::thread::sleep(Duration::from_millis(1500));
        if title(&x, &window) == t {
            break t;
        }
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "frames went on while minimised"
        );
    };
    xdotool(&x, &["windowactivate", "--sync", &window]);
    wait_for_title(&x, &window, 60, "changed after restoring", |t| t != hidden);
    xdotool(&x, &["key", "p"]);
    let shot = first_png(dir.path());
    let o = quit(&x, running);
    let log = String::from_utf8_lossy(&o.stderr);
    for line in [
        "window hidden: not rendering",
        "window shown again",
        "swapchain remade at 160x120",
    ] {
        assert!(log.contains(line), "{line:?} in:\n{log}");
    }
    let reference = dir.path().join("expected.out.png");
    render(&scene, &reference, &["--width", "160", "--height", "120"]);
    assert_matches(&shot, &reference, "after restoring");
}

#[test]
fn resizing_the_window_keeps_rendering_at_the_new_size_validation_clean() {
    let x = Xvfb::start();
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("resize.txt");
    let (wide, small) = (dir.path().join("wide.png"), dir.path().join("small.png"));
    std::fs::write(
        &script,
        format!(
            "0 key space\n3 resize 200 150\n12 screenshot {}\n13 resize 96 64\n22 screenshot {}\n23 quit\n",
            wide.display(),
            small.display()
        ),
    )
    .unwrap();
    let scene = repo().join("scenes/default.toml");
    let o = x.view(
        &[
            scene.to_str().unwrap(),
            "--size",
            "160x120",
            "--no-overlay",
            "--script",
            script.to_str().unwrap(),
        ],
        dir.path(),
    );
    let log = String::from_utf8_lossy(&o.stderr);
    assert!(
        log.contains("swapchain remade at 200x150") && log.contains("swapchain remade at 96x64"),
        "{log}"
    );
    // Two frames in flight, the and the renderer's number.
    assert!(log.contains("up to 2 frame(s) in flight"), "{log}");
    for (shot, (w, h)) in [(&wide, (200, 150)), (&small, (96, 64))] {
        assert_eq!(png(shot).dimensions(), (w, h));
        let reference = dir.path().join(format!("expected_{w}.png"));
        render(
            &scene,
            &reference,
            &["--width", &w.to_string(), "--height", &h.to_string()],
        );
        assert_matches(shot, &reference, &format!("{w}x{h}"));
    }
}

#[test]
fn space_pauses_the_animation_and_fps_sets_its_clock() {
    let x = Xvfb::start();
    let dir = tempfile::tempdir().unwrap();
    let scene = repo().join("scenes/orbit.toml");
    let run = |script: &str, out: &str| {
        let path = dir.path().join(format!("{out}.txt"));
        std::fs::write(&path, script).unwrap();
        let shot = dir.path().join(out);
        x.view(
            &[
                scene.to_str().unwrap(),
                "--size",
                "128x96",
                "--time",
                "1",
                "--fps",
                "12",
                "--frames",
                "13",
                "--no-overlay",
                "--screenshot",
                shot.to_str().unwrap(),
                "--script",
                path.to_str().unwrap(),
            ],
            dir.path(),
        );
        shot
    };
    // From --time 1, frame i shows 1 + i/12 s; paused from frame 4, frames
    // 4..=12 all show frame 4's instant.
    let paused = run("4 key space\n", "paused.png");
    let playing = run("", "playing.png");
    let at = |i: u64| {
        let p = dir.path().join(format!("t{i}.png"));
        let t = format!("{}", 1.0 + i as f64 / 12.0);
        render(&scene, &p, &["--width", "128", "--height", "96", "--time", &t]);
        p
    };
    let (t4, t12) = (at(4), at(12));
    assert_matches(&paused, &t4, "paused at frame 4");
    assert_matches(&playing, &t12, "playing to frame 12");
    assert!(
        difference(&png(&t4), &png(&t12)).1 > 50,
        "the scene moves between the two instants"
    );
}

#[test]
fn the_overlay_draws_in_its_corner_only_and_f1_toggles_it() {
    let x = Xvfb::start();
    let dir = tempfile::tempdir().unwrap();
    let (off, on, again) = (
        dir.path().join("off.png"),
        dir.path().join("on.png"),
        dir.path().join("again.png"),
    );
    let script = dir.path().join("f1.txt");
    std::fs::write(
        &script,
        format!(
            "0 key space\n3 screenshot {}\n4 key f1\n6 screenshot {}\n7 key f1\n9 screenshot {}\n10 quit\n",
            off.display(),
            on.display(),
            again.display()
        ),
    )
    .unwrap();
    let scene = repo().join("scenes/default.toml");
    x.view(
        &[
            scene.to_str().unwrap(),
            "--size",
            "320x240",
            "--no-overlay",
            "--script",
            script.to_str().unwrap(),
        ],
        dir.path(),
    );
    let (a, b) = (png(&off), png(&on));
    // Six lines of 8 px and a 3 px margin: the overlay stays above row 54.
    let mut changed = 0;
    for (x, y, p) in b.enumerate_pixels() {
        if p != a.get_pixel(x, y) {
            assert!(y < 6 * 8 + 6, "the overlay changed ({x}, {y}), outside its box");
            changed += 1;
        }
    }
    assert!(changed > 320 * 20, "F1 showed the overlay ({changed} pixels changed)");
    assert_eq!(difference(&a, &png(&again)), (0, 0), "F1 again hides it");
    // The first line starts with the scene's file name, drawn by the shader
    // in font8x8's glyphs: white where the font has ink, darkened elsewhere.
    assert_glyphs(&b, "default.toml", 1);
    // Windows 1000 px wide or more draw it twice as large.
    let wide = dir.path().join("wide.png");
    x.view(
        &[
            scene.to_str().unwrap(),
            "--size",
            "1000x40",
            "--frames",
            "2",
            "--screenshot",
            wide.to_str().unwrap(),
        ],
        dir.path(),
    );
    assert_glyphs(&png(&wide), "default.toml", 2);
}

/// Checks that `text` is drawn at the start of the overlay's first line at
/// `scale` (a 3-pixel margin per unit of scale, 8x8 cells).
fn assert_glyphs(img: &image::RgbImage, text: &str, scale: u32) {
    let margin = 3 * scale;
    for (i, c) in text.chars().enumerate() {
        let glyph = font8x8::legacy::BASIC_LEGACY[c as usize];
        for (row, bits) in glyph.iter().enumerate() {
            for col in 0..8 {
                let ink = bits >> col & 1 != 0;
                for (sx, sy) in [(0, 0), (scale - 1, scale - 1)] {
                    let x = margin + (i as u32 * 8 + col) * scale + sx;
                    let y = margin + row as u32 * scale + sy;
                    let white = img.get_pixel(x, y).0 == [255, 255, 255];
                    assert_eq!(
                        white, ink,
                        "{c:?} at scale {scale}: pixel ({x}, {y}) of row {row}, column {col}"
                    );
                }
            }
        }
    }
}

#[test]
fn the_arrow_keys_change_the_cube_size_and_m_remakes_the_renderer_with_the_next_strategy() {
    let x = Xvfb::start();
    let dir = tempfile::tempdir().unwrap();
    let shot = dir.path().join("cube.png");
    // Right doubles the cube size (64 -> 128); Left twice halves it to 32.
    let title = two_mirrors_session(
        &x,
        dir.path(),
        &format!(
            "1 key right\n2 key left\n3 key left\n6 screenshot {}\n7 quit\n",
            shot.display()
        ),
        &["--cube-size", "64"],
    );
    assert!(title.contains("cube 32"), "{title}");
    let scene = repo().join("scenes/two_mirrors.toml");
    let reference = dir.path().join("expected.png");
    render(
        &scene,
        &reference,
        &["--width", "160", "--height", "120", "--cube-size", "32"],
    );
    assert_matches(&shot, &reference, "cube 32");
    let other = dir.path().join("cube64.png");
    render(
        &scene,
        &other,
        &["--width", "160", "--height", "120", "--cube-size", "64"],
    );
    assert!(
        difference(&png(&shot), &png(&other)).0 > TOLERANCE,
        "the cube size shows in the picture"
    );
    // The title names the renderer's strategy, so it changes only when the
    // renderer was remade with the next one: per-face -> multiview -> layered.
    let title = two_mirrors_session(&x, dir.path(), "1 key m\n4 quit\n", &["--strategy", "per-face"]);
    assert!(title.contains("strategy multiview"), "{title}");
    let title = two_mirrors_session(
        &x,
        dir.path(),
        "1 key m\n2 key m\n3 key m\n6 quit\n",
        &["--strategy", "per-face"],
    );
    assert!(title.contains("strategy per-face"), "three presses go round: {title}");
}

#[test]
fn k_turns_skipping_off_and_u_makes_probes_update_always() {
    let x = Xvfb::start();
    let dir = tempfile::tempdir().unwrap();
    // A still scene: once its two probes are rendered, every later frame
    // skips all 12 faces, unless skipping is off or the probes update always.
    let still = two_mirrors_session(&x, dir.path(), "5 quit\n", &[]);
    assert!(
        still.contains("faces 0 rendered, 12 skipped")
            && still.contains("skipping on")
            && still.contains("update on-change"),
        "{still}"
    );
    let k = two_mirrors_session(&x, dir.path(), "1 key k\n5 quit\n", &[]);
    assert!(
        k.contains("skipping off") && k.contains("faces 12 rendered, 0 skipped"),
        "{k}"
    );
    check_figures(&k);
    let u = two_mirrors_session(&x, dir.path(), "1 key u\n5 quit\n", &[]);
    assert!(
        u.contains("skipping on") && u.contains("update always") && u.contains("faces 12 rendered, 0 skipped"),
        "{u}"
    );
    // Then every 4 frames: the probes render on frames 5 and 9 and skip
    // between. The title when quitting at frame q shows frame q - 2 (two in
    // flight), so quitting at 7, 9 and 11 shows frames 5, 7 and 9. Catches a
    // mode that never renders again, or renders every frame.
    for (quit, faces) in [
        (7, "faces 12 rendered, 0 skipped"),
        (9, "faces 0 rendered, 12 skipped"),
        (11, "faces 12 rendered, 0 skipped"),
    ] {
        let script = format!("1 key u\n2 key u\n{quit} quit\n");
        let every = two_mirrors_session(&x, dir.path(), &script, &[]);
        assert!(
            every.contains("update every 4") && every.contains(faces),
            "quitting at frame {quit}: {faces} expected in {every}"
        );
    }
}

/// The figures of a title whose last frame rendered probes hang together:
/// the probes' and the main pass's GPU times are positive and add up to the
/// frame's (within 20%: the frame also holds its barriers), and the FPS is
/// 1000 over the frame time.
fn check_figures(title: &str) {
    let number_after = |key: &str| number_after(title, key);
    let (gpu, probes, main) = (number_after("gpu "), number_after("probes "), number_after("main "));
    assert!(probes > 0.0 && main > 0.0, "{title}");
    assert!(
        (probes + main - gpu).abs() <= 0.2 * gpu,
        "probes + main = frame: {title}"
    );
    let (fps, frame) = (number_after("view two_mirrors.toml: "), number_after("fps, frame "));
    assert!((fps * frame / 1e3 - 1.0).abs() < 0.02, "fps = 1000 / frame ms: {title}");
}

#[test]
fn pan_dolly_and_r_move_the_camera_as_the_readme_says() {
    let x = Xvfb::start();
    let dir = tempfile::tempdir().unwrap();
    let shot = |n: &str| dir.path().join(n);
    // Right-drag 100 px right and 50 down pans; R gives the scene's camera
    // back; two wheel lines dolly in; WASD flies (unit-tested in controls.rs).
    let title = two_mirrors_session(
        &x,
        dir.path(),
        &format!(
            "1 drag right 100 50\n3 screenshot {}\n4 key r\n6 screenshot {}\n7 wheel 2\n9 screenshot {}\n10 quit\n",
            shot("pan.png").display(),
            shot("reset.png").display(),
            shot("dolly.png").display()
        ),
        &[],
    );
    assert!(title.contains("cubeflect view two_mirrors.toml"), "{title}");
    // Pan: eye and target slide by (-right * dx + up * dy) * 0.002 * distance.
    let f = unit(sub(TARGET, EYE));
    let right = unit(cross(f, [0.0, 1.0, 0.0]));
    let up = cross(right, f);
    let d = 0.002 * (sub(EYE, TARGET).iter().map(|v| v * v).sum::<f64>()).sqrt();
    let step = add(scale(right, -100.0 * d), scale(up, 50.0 * d));
    let panned = two_mirrors_from(add(EYE, step), add(TARGET, step), dir.path(), "panned.toml");
    // Dolly: each line toward the target brings the eye to 0.85 of its distance.
    let dollied = two_mirrors_from(
        add(TARGET, scale(sub(EYE, TARGET), 0.85 * 0.85)),
        TARGET,
        dir.path(),
        "dolly.toml",
    );
    let scene = repo().join("scenes/two_mirrors.toml");
    for (name, expected) in [("pan.png", &panned), ("reset.png", &scene), ("dolly.png", &dollied)] {
        let reference = shot(&format!("expected_{name}"));
        render(expected, &reference, &["--width", "160", "--height", "120"]);
        assert_matches(&shot(name), &reference, name);
    }
    assert!(
        difference(&png(&shot("pan.png")), &png(&shot("reset.png"))).1 > 1000,
        "the pan moved the view"
    );
    assert!(
        difference(&png(&shot("dolly.png")), &png(&shot("reset.png"))).1 > 1000,
        "the dolly moved the view"
    );
}

#[test]
fn p_writes_a_screenshot_named_after_the_scene_and_frame() {
    let x = Xvfb::start();
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("p.txt");
    std::fs::write(&script, "5 key p\n7 quit\n").unwrap();
    let scene = repo().join("scenes/default.toml");
    x.view(
        &[
            scene.to_str().unwrap(),
            "--size",
            "96x64",
            "--script",
            script.to_str().unwrap(),
        ],
        dir.path(),
    );
    let written: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".png"))
        .collect();
    assert_eq!(written, ["default_view_00005.png"]);
    assert_eq!(png(&dir.path().join(&written[0])).dimensions(), (96, 64));
}

#[test]
fn with_no_display_view_says_so_exits_1_and_points_to_render() {
    let o = Command::new(env!("CARGO_BIN_EXE_cubeflect"))
        .args([
            "view",
            repo().join("scenes/default.toml").to_str().unwrap(),
            "--frames",
            "1",
        ])
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("needs a display") && err.contains("cubeflect render"),
        "{err}"
    );
}

#[test]
fn bad_input_to_view_is_reported_as_render_reports_it() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "[camera]\neye = [0.0, 1.0]\n").unwrap();
    let run = |cmd: &str| {
        Command::new(env!("CARGO_BIN_EXE_cubeflect"))
            .arg(cmd)
            .arg(&bad)
            .env_remove("DISPLAY")
            .output()
            .unwrap()
    };
    let (v, r) = (run("view"), run("render"));
    assert_eq!(v.status.code(), Some(2));
    assert_eq!(r.status.code(), Some(2));
    let (ve, re) = (String::from_utf8_lossy(&v.stderr), String::from_utf8_lossy(&r.stderr));
    assert!(ve.contains("bad.toml:2:"), "{ve}");
    assert_eq!(ve, re, "the same message as render");
    // A broken script names its file and line, before any window opens.
    let script = dir.path().join("s.txt");
    std::fs::write(&script, "1 key l\n2 fly\n").unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_cubeflect"))
        .args(["view", repo().join("scenes/default.toml").to_str().unwrap(), "--script"])
        .arg(&script)
        .env_remove("DISPLAY")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("s.txt:2: unknown event \"fly\""), "{err}");
    for args in [["--size", "0x10"], ["--fps", "0"]] {
        let o = Command::new(env!("CARGO_BIN_EXE_cubeflect"))
            .args(["view", repo().join("scenes/default.toml").to_str().unwrap()])
            .args(args)
            .env_remove("DISPLAY")
            .output()
            .unwrap();
        assert_eq!(
            o.status.code(),
            Some(2),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
}
