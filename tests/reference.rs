//! The ray-traced reference against known answers, and against the rasterizer
//! where the rasterizer is exact. On the Vulkan device with validation on.

mod common;
use common::*;
use cubeflect::reference::render_reference;
use cubeflect::scene::RenderOverrides;
use glam::DVec3;

#[test]
fn a_mirror_sphere_in_a_constant_environment_shows_tint_times_environment() {
    let text = r#"
        [camera]
        eye = [0.0, 0.0, 4.0]
        target = [0.0, 0.0, 0.0]
        [render]
        width = 48
        height = 48
        [environment]
        color = [0.2, 0.4, 0.8]
        [[object]]
        mesh = "sphere"
        material = { kind = "mirror", tint = [0.5, 1.0, 0.25] }
    "#;
    for bounces in [0, 3] {
        let o = RenderOverrides {
            bounces: Some(bounces),
            ..Default::default()
        };
        let scene = scene_text("sphere.toml", text, &o);
        let image = trace(&scene, 4);
        let cam = Pinhole::new(&scene);
        let mut inside = 0;
        for y in 0..48 {
            for x in 0..48 {
                let p = image.pixel(x, y);
                // A pixel is 0.07 units wide here: stay a pixel clear of the silhouette.
                let want = if hit_sphere(cam.eye(), cam.ray(x, y), DVec3::ZERO, 0.9).is_some() {
                    inside += 1;
                    [0.1, 0.4, 0.2]
                } else if hit_sphere(cam.eye(), cam.ray(x, y), DVec3::ZERO, 1.1).is_none() {
                    [0.2, 0.4, 0.8]
                } else {
                    continue; // the silhouette mixes both
                };
                assert!(
                    p.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-5),
                    "bounces {bounces} ({x}, {y}): {p:?}"
                );
            }
        }
        assert!(inside > 300);
    }
}

#[test]
fn the_mirror_mask_marks_the_pixels_whose_first_hit_is_a_mirror() {
    // A mirror sphere, partly hidden by an unlit ball in front of it: the
    // bench's in-mirror error is taken over this mask. Pixels a conservative
    // margin inside (or outside) each silhouette are checked against the
    // test's own ray-sphere geometry.
    let text = r#"
        [camera]
        eye = [0.0, 0.0, 4.0]
        target = [0.0, 0.0, 0.0]
        [render]
        width = 48
        height = 48
        [[object]]
        mesh = "sphere"
        material = { kind = "mirror" }
        [[object]]
        mesh = "sphere"
        translate = [0.6, 0.0, 1.5]
        scale = 0.4
        material = { kind = "unlit" }
    "#;
    let scene = scene_text("mask.toml", text, &RenderOverrides::default());
    let device = device();
    let r = render_reference(&device, &scene, 16).unwrap_or_else(|e| panic!("{e}"));
    device.check_validation().unwrap_or_else(|e| panic!("{e}"));
    let mask = r.mirror_mask();
    let cam = Pinhole::new(&scene);
    let blocker = DVec3::new(0.6, 0.0, 1.5);
    let (mut mirror, mut other) = (0, 0);
    for y in 0..48 {
        for x in 0..48 {
            let d = cam.ray(x, y);
            let hits_mirror = hit_sphere(cam.eye(), d, DVec3::ZERO, 0.9).is_some();
            let misses_mirror = hit_sphere(cam.eye(), d, DVec3::ZERO, 1.1).is_none();
            let hits_blocker = hit_sphere(cam.eye(), d, blocker, 0.36).is_some();
            let misses_blocker = hit_sphere(cam.eye(), d, blocker, 0.44).is_none();
            let white = mask.get_pixel(x, y)[0] == 255;
            if hits_mirror && misses_blocker {
                assert!(white, "({x}, {y}) shows the mirror");
                mirror += 1;
            } else if misses_mirror || hits_blocker {
                assert!(!white, "({x}, {y}) does not show the mirror");
                other += 1;
            }
        }
    }
    assert!(
        mirror > 200 && other > 200,
        "{mirror} mirror and {other} other pixels checked"
    );
}

#[test]
fn a_quad_reflects_in_a_mirror_floor_exactly() {
    // A green quad facing down at y = 2 above a mirror floor at y = 0, seen from
    // above (where it shows its culled back) and in the mirror; the test
    // intersects the planes itself.
    let text = r#"
        [camera]
        eye = [0.0, 3.5, 5.0]
        target = [0.0, 0.0, 0.0]
        fov_y = 60.0
        [render]
        width = 96
        height = 72
        [[object]]
        name = "mirror floor"
        mesh = "plane"
        scale = 4.0
        material = { kind = "mirror" }
        [[object]]
        name = "green quad"
        mesh = "plane"
        translate = [0.5, 2.0, -1.0]
        rotate = [180.0, 0.0, 0.0]
        scale = 1.2
        material = { kind = "unlit", color = [0.0, 1.0, 0.0] }
    "#;
    // Front faces only, as both renderers cull: a ray going up from below.
    let quad = |o: DVec3, d: DVec3| {
        let t = (2.0 - o.y) / d.y;
        if d.y <= 0.0 || t <= 0.0 {
            return false;
        }
        let p = o + d * t;
        (p.x - 0.5).abs() <= 1.2 && (p.z + 1.0).abs() <= 1.2
    };
    let expect = |o: DVec3, d: DVec3, bounces: u32| -> f32 {
        if quad(o, d) {
            return 1.0;
        }
        if d.y < 0.0 {
            let p = o + d * (-o.y / d.y);
            if p.x.abs() <= 4.0 && p.z.abs() <= 4.0 {
                return if bounces > 0 && quad(p, DVec3::new(d.x, -d.y, d.z)) {
                    1.0
                } else {
                    0.0
                };
            }
        }
        0.0
    };
    for bounces in [0u32, 1] {
        let o = RenderOverrides {
            bounces: Some(bounces as i64),
            ..Default::default()
        };
        let scene = scene_text("quad.toml", text, &o);
        let image = trace(&scene, 1);
        let cam = Pinhole::new(&scene);
        let (mut green, mut checked) = (0, 0);
        for y in 1..71 {
            for x in 1..95 {
                let e = expect(cam.eye(), cam.ray(x, y), bounces);
                if [(1, 0), (-1, 0), (0, 1), (0, -1)].iter().any(|&(dx, dy)| {
                    expect(
                        cam.eye(),
                        cam.ray((x as i32 + dx) as u32, (y as i32 + dy) as u32),
                        bounces,
                    ) != e
                }) {
                    continue;
                }
                let p = image.pixel(x, y);
                assert_eq!(p, [0.0, e, 0.0], "bounces {bounces} ({x}, {y})");
                checked += 1;
                green += (e == 1.0) as u32;
            }
        }
        assert!(checked > 5000, "{checked} checked");
        // Only the reflection is green: none without a bounce, plenty with one.
        assert!(
            if bounces == 0 { green == 0 } else { green > 100 },
            "bounces {bounces}: {green} green"
        );
    }
}

#[test]
fn with_no_mirror_in_view_it_matches_the_rasterizer_but_at_edges() {
    let text = r#"
        [camera]
        eye = [0.0, 2.0, 6.0]
        target = [0.0, 0.6, 0.0]
        [render]
        width = 120
        height = 90
        ssaa = 4
        [environment]
        equirect = "assets/sky.png"
        [[light]]
        kind = "directional"
        direction = [-0.4, -1.0, -0.5]
        intensity = 0.8
        [[light]]
        kind = "point"
        position = [1.0, 2.5, 1.5]
        color = [1.0, 0.8, 0.6]
        intensity = 2.0
        [[object]]
        mesh = "plane"
        scale = 5.0
        material = { kind = "lambert", color = [0.6, 0.6, 0.6] }
        [[object]]
        mesh = "cube"
        translate = [-1.2, 0.5, 0.0]
        rotate = [0.0, 30.0, 0.0]
        scale = 0.5
        material = { kind = "lambert", color = [0.8, 0.2, 0.1] }
        [[object]]
        mesh = "sphere"
        translate = [1.2, 0.7, 0.0]
        scale = 0.7
        material = { kind = "lambert", color = [0.2, 0.7, 0.3] }
        [[object]]
        mesh = "assets/knot.obj"
        translate = [0.0, 1.2, -1.5]
        scale = 0.5
        material = { kind = "unlit", color = [0.9, 0.8, 0.2] }
    "#;
    let scene = scene_text("no_mirror.toml", text, &RenderOverrides::default());
    let raster = render(&scene);
    let traced = trace(&scene, 16);
    let (a, b) = (raster.to_srgb8(), traced.to_srgb8());
    let m = cubeflect::metrics::compare(&a, &b, None).unwrap();
    let off = a
        .pixels()
        .zip(b.pixels())
        .filter(|(p, q)| (0..3).any(|c| p[c].abs_diff(q[c]) > 12))
        .count();
    assert!(
        off * 100 < a.len() / 3 * 3,
        "{off} pixels differ by more than 12/255: {m:?}"
    );
    assert!(m.rmse < 0.02 && m.ssim > 0.97, "{m:?}");
}

#[test]
fn hardware_ray_queries_match_the_compute_bvh() {
    hardware_path_matches_the_compute_bvh(cubeflect::reference::Backend::RayQuery, "has no hardware ray queries");
}

#[test]
fn the_ray_tracing_pipeline_matches_the_compute_bvh() {
    hardware_path_matches_the_compute_bvh(cubeflect::reference::Backend::RtPipeline, "has no ray-tracing pipeline");
}

fn hardware_path_matches_the_compute_bvh(backend: cubeflect::reference::Backend, refusal: &str) {
    use cubeflect::reference::{render_reference_with, Backend};
    use cubeflect::vk::Device;
    let plain = device();
    let has = plain.info.acceleration_structure
        && match backend {
            Backend::RayQuery => plain.info.ray_query,
            _ => plain.info.ray_tracing_pipeline,
        };
    drop(plain);
    let options = backend.device_options(true);
    if !has {
        // Without the hardware the path is refused, saying why; the
        // comparison itself is skipped, and the log says so (written to
        // stderr directly: the harness does not capture that).
        let e = Device::new(&options)
            .err()
            .expect("a device without it refuses the path")
            .to_string();
        assert!(e.contains(refusal), "{e}");
        use std::io::Write;
        let _ = writeln!(
            std::io::stderr(),
            "SKIPPED {backend:?} against the compute path: this device {refusal}; only its refusal was checked"
        );
        return;
    }
    let device = Device::new(&options).unwrap_or_else(|e| panic!("{e}"));
    let mut worst = 0usize;
    for entry in std::fs::read_dir(repo().join("scenes")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        let o = RenderOverrides {
            width: Some(96),
            height: Some(72),
            bounces: Some(3),
            ..Default::default()
        };
        let scene = load(&path, &o);
        let a = render_reference_with(&device, &scene, 1, Backend::Compute)
            .unwrap()
            .image
            .to_srgb8();
        let b = render_reference_with(&device, &scene, 1, backend)
            .unwrap()
            .image
            .to_srgb8();
        device.check_validation().unwrap_or_else(|e| panic!("{e}"));
        // The same rays through the same triangles: only ties at shared edges
        // may go the other way.
        let off = a
            .pixels()
            .zip(b.pixels())
            .filter(|(p, q)| (0..3).any(|c| p[c].abs_diff(q[c]) > 2))
            .count();
        worst = worst.max(off);
        assert!(off * 200 <= a.len() / 3, "{}: {off} pixels differ", path.display());
    }
    eprintln!("{backend:?}: at most {worst} pixels differ from the compute path");
}
