//! The lookups against the ray-traced reference on scenes/room.toml (objects
//! near a mirror in a closed room): each must beat the infinite lookup where it
//! is meant to. Validation on.

mod common;
use common::*;
use cubeflect::metrics::{compare, Metrics};
use cubeflect::reference::render_reference;
use cubeflect::scene::{RenderOverrides, Scene};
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
    let (a, b) = ((lo - o) / d, (hi - o) / d);
    let near = a.min(b).max_element().max(0.0);
    let far = a.max(b).min_element();
    near <= far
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
    let base = room("infinite");
    let device = device();
    let reference = render_reference(&device, &base, 16).unwrap().image.to_srgb8();
    device.check_validation().unwrap();
    let (inside, walls, n_in, n_walls) = masks(&base);
    assert!(
        n_in > 1500 && n_walls > 300,
        "{n_in} mirror pixels, {n_walls} see walls"
    );
    let measure = |lookup: &str| -> (Metrics, Metrics) {
        let img = render(&room(lookup)).to_srgb8();
        (
            compare(&img, &reference, Some(&inside)).unwrap(),
            compare(&img, &reference, Some(&walls)).unwrap(),
        )
    };
    let (inf_in, inf_walls) = measure("infinite");
    let (box_in, box_walls) = measure("box");
    let (dist_in, _) = measure("distance");
    let (trace_in, _) = measure("trace");
    // Measured on lavapipe (Mesa 25.0.7) at 200x150, no supersampling, RMSE
    // inside the mirror: infinite 0.199, box 0.099, distance 0.067, trace 0.055;
    // on the walls: infinite 0.163, box 0.048.
    eprintln!(
        "inside the mirror: infinite {:.4}, box {:.4}, distance {:.4}, trace {:.4}; walls: infinite {:.4}, box {:.4}",
        inf_in.rmse, box_in.rmse, dist_in.rmse, trace_in.rmse, inf_walls.rmse, box_walls.rmse
    );
    assert!(
        dist_in.rmse <= 0.5 * inf_in.rmse,
        "distance {} vs infinite {}",
        dist_in.rmse,
        inf_in.rmse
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
