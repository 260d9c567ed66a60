//! Moving scenes: the probe follows its mirror, and a mirror shows the other
//! objects where they are in the frame being drawn. One renderer renders every
//! frame (as `--frames` does), so a probe left from an earlier frame shows up.

mod common;
use common::*;
use cubeflect::output::LinearImage;
use cubeflect::render::Renderer;
use cubeflect::scene::RenderOverrides;
use glam::DVec3;

/// A ball the test ray-casts against: centre, radius, unlit colour as on/off channels.
type Ball = (DVec3, f64, [bool; 3]);

/// Checks every mirror pixel of `image` whose answer is clear: the reflected
/// ray, cast from the mirror's centre (where its probe sits), must hit the
/// colour the test expects, or black where it hits nothing.
fn check_mirror(image: &LinearImage, cam: &Pinhole, mirror: (DVec3, f64), balls: &[Ball], label: &str) -> usize {
    let cast = |x: u32, y: u32| -> Option<[bool; 3]> {
        let d = cam.ray(x, y);
        let t = hit_sphere(cam.eye(), d, mirror.0, mirror.1)?;
        let n = (cam.eye() + d * t - mirror.0).normalize();
        if n.dot(-d) < 0.3 {
            return None;
        }
        let r = reflect(d, n);
        let hit = balls
            .iter()
            .filter_map(|b| hit_sphere(mirror.0, r, b.0, b.1).map(|t| (t, b.2)))
            .min_by(|a, b| a.0.total_cmp(&b.0));
        Some(hit.map_or([false; 3], |h| h.1))
    };
    let mut checked = 0;
    for y in 2..image.height - 2 {
        for x in 2..image.width - 2 {
            let Some(want) = cast(x, y) else { continue };
            if [(2, 0), (-2, 0), (0, 2), (0, -2)]
                .iter()
                .any(|&(dx, dy)| cast((x as i32 + dx) as u32, (y as i32 + dy) as u32) != Some(want))
            {
                continue;
            }
            let got = image.pixel(x, y).map(|c| c > 0.5);
            assert_eq!(got, want, "{label}: pixel ({x}, {y}) shows {:?}", image.pixel(x, y));
            checked += 1;
        }
    }
    checked
}

/// Seen from above: a camera high on +Y looking down at the origin.
const TOP: &str = r#"
    [camera]
    eye = [0.0, 12.0, 0.0]
    target = [0.0, 0.0, 0.0]
    up = [0.0, 0.0, -1.0]
    fov_y = 40.0
    [render]
    width = 160
    height = 160
    cube_size = 128
"#;

fn orbit_position(radius: f64, t: f64, period: f64) -> DVec3 {
    let a = std::f64::consts::TAU * t / period;
    // Counter-clockwise about +Y: +X turns toward -Z.
    DVec3::new(radius * a.cos(), 0.0, -radius * a.sin())
}

#[test]
fn a_moving_mirror_sees_the_scene_from_where_it_is_now() {
    let text = format!(
        "{TOP}
        [[object]]
        name = \"mirror\"
        mesh = \"sphere\"
        translate = [2.5, 0.0, 0.0]
        scale = 0.9
        material = {{ kind = \"mirror\" }}
        animate = {{ orbit = {{ period = 8.0 }} }}
        [[object]]
        name = \"red\"
        mesh = \"sphere\"
        scale = 0.8
        material = {{ kind = \"unlit\", color = [1.0, 0.0, 0.0] }}
        [[object]]
        name = \"green\"
        mesh = \"sphere\"
        translate = [0.0, 0.0, 3.0]
        scale = 0.6
        material = {{ kind = \"unlit\", color = [0.0, 1.0, 0.0] }}
        "
    );
    let mut scene = scene_text("moving_mirror.toml", &text, &RenderOverrides::default());
    let device = device();
    let mut renderer = Renderer::new(&device, &scene).unwrap();
    let balls = [
        (DVec3::ZERO, 0.8, [true, false, false]),
        (DVec3::new(0.0, 0.0, 3.0), 0.6, [false, true, false]),
    ];
    for t in [0.0, 2.0, 3.0, 5.0] {
        scene.set_time(t);
        let frame = renderer.render(&scene).unwrap();
        let image = frame.image();
        let at = orbit_position(2.5, t, 8.0);
        let n = check_mirror(&image, &Pinhole::new(&scene), (at, 0.9), &balls, &format!("t = {t}"));
        assert!(n > 200, "t = {t}: only {n} mirror pixels checked");
    }
    device.check_validation().unwrap();
}

#[test]
fn a_mirror_sees_other_objects_where_they_are_now() {
    let text = format!(
        "{TOP}
        [[object]]
        name = \"mirror\"
        mesh = \"sphere\"
        scale = 1.2
        material = {{ kind = \"mirror\" }}
        [[object]]
        name = \"red\"
        mesh = \"sphere\"
        translate = [3.0, 0.0, 0.0]
        scale = 0.9
        material = {{ kind = \"unlit\", color = [1.0, 0.0, 0.0] }}
        animate = {{ orbit = {{ period = 6.0 }} }}
        [[object]]
        name = \"blue\"
        mesh = \"sphere\"
        translate = [-3.0, 0.0, 0.0]
        scale = 0.9
        material = {{ kind = \"unlit\", color = [0.0, 0.0, 1.0] }}
        animate = {{ orbit = {{ period = 6.0 }}, bob = {{ amplitude = 0.5, period = 3.0 }} }}
        "
    );
    let mut scene = scene_text("moving_objects.toml", &text, &RenderOverrides::default());
    let device = device();
    let mut renderer = Renderer::new(&device, &scene).unwrap();
    for t in [0.0, 1.0, 2.5, 4.0] {
        scene.set_time(t);
        let frame = renderer.render(&scene).unwrap();
        let image = frame.image();
        let bob = 0.5 * (std::f64::consts::TAU * t / 3.0).sin();
        let balls = [
            (orbit_position(3.0, t, 6.0), 0.9, [true, false, false]),
            (orbit_position(-3.0, t, 6.0) + DVec3::Y * bob, 0.9, [false, false, true]),
        ];
        let n = check_mirror(
            &image,
            &Pinhole::new(&scene),
            (DVec3::ZERO, 1.2),
            &balls,
            &format!("t = {t}"),
        );
        assert!(n > 300, "t = {t}: only {n} mirror pixels checked");
    }
    device.check_validation().unwrap();
}

#[test]
fn an_orbiting_camera_keeps_its_target() {
    let text = r#"
        [camera]
        eye = [0.0, 0.0, 5.0]
        target = [0.0, 0.0, 0.0]
        animate = { orbit = { period = 4.0 } }
        [render]
        width = 64
        height = 64
        [environment]
        color = [0.0, 0.0, 1.0]
        [[object]]
        mesh = "cube"
        translate = [0.0, 0.0, 2.0]
        scale = 0.5
        material = { kind = "unlit", color = [1.0, 0.0, 0.0] }
    "#;
    let mut scene = scene_text("cam.toml", text, &RenderOverrides::default());
    // At t = 0 the cube sits between the eye and the target, filling the centre;
    // half a turn later the eye is at -Z and the cube is behind the target, still
    // in the centre; at a quarter turn the eye is at +X and the cube is to the side.
    let centre = |scene: &cubeflect::scene::Scene| render(scene).pixel(32, 32);
    assert_eq!(centre(&scene), [1.0, 0.0, 0.0]);
    scene.set_time(2.0);
    assert!(scene.camera.eye.abs_diff_eq(DVec3::new(0.0, 0.0, -5.0), 1e-9));
    assert_eq!(centre(&scene), [1.0, 0.0, 0.0]);
    scene.set_time(1.0);
    assert!(scene.camera.eye.abs_diff_eq(DVec3::new(5.0, 0.0, 0.0), 1e-9));
    assert_eq!(centre(&scene), [0.0, 0.0, 1.0]);
}
