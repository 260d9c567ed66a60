//! Golden images of every shipped scene, rendered small on the Vulkan device
//! with validation on.

mod common;
use common::*;

/// Per-channel tolerance and share of pixels allowed beyond it: room for
/// rasterisation differences between driver versions, not for a wrong picture.
const THRESHOLD: u8 = 6;
const ALLOWED: f64 = 0.005;

fn golden(name: &str) {
    let scene = load(&repo().join("scenes").join(format!("{name}.toml")), &small());
    assert_golden(name, &render(&scene), THRESHOLD, ALLOWED);
}

#[test]
fn default_scene() {
    golden("default");
}

#[test]
fn obj_scene() {
    golden("obj");
}

#[test]
fn two_mirrors_scene() {
    golden("two_mirrors");
}

#[test]
fn env_color_scene() {
    golden("env_color");
}

#[test]
fn env_equirect_scene() {
    golden("env_equirect");
}

#[test]
fn env_faces_scene() {
    golden("env_faces");
}

#[test]
fn axes_scene() {
    golden("axes");
}

#[test]
fn orbit_scene() {
    golden("orbit");
}

#[test]
fn facing_mirrors_scene() {
    golden("facing_mirrors");
}

#[test]
fn floor_mirror_scene() {
    golden("floor_mirror");
}

#[test]
fn room_scene() {
    golden("room");
}

#[test]
fn gallery_scene() {
    golden("gallery");
}

#[test]
fn gallery_moving_scene() {
    golden("gallery_moving");
}

#[test]
fn rough_metals_scene() {
    golden("rough_metals");
}

#[test]
fn torus_scene() {
    golden("torus");
}

#[test]
fn corner_scene() {
    golden("corner");
}

#[test]
fn gltf_scene() {
    golden("gltf");
}

#[test]
fn bunny_scene() {
    golden("bunny");
}

#[test]
fn every_shipped_scene_has_a_golden_test() {
    let mut names: Vec<String> = std::fs::read_dir(repo().join("scenes"))
        .unwrap()
        .filter_map(|e| {
            let p = e.unwrap().path();
            (p.extension()? == "toml").then(|| p.file_stem().unwrap().to_string_lossy().into_owned())
        })
        .collect();
    names.sort();
    let source = include_str!("golden.rs");
    for n in names {
        assert!(
            source.contains(&format!("golden(\"{n}\")")),
            "scenes/{n}.toml has no golden test"
        );
    }
}
