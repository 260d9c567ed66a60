//! glTF 2.0 scenes (issue 22, part 2): `scenes/gltf.toml` imports
//! `scenes/assets/gltf_room.gltf` whole (camera, KHR_lights_punctual sun,
//! materials), and must give the picture, and the reference, of the same
//! scene written in TOML. Validation on.

mod common;

use common::{load, repo};
use cubeflect::output::LinearImage;
use cubeflect::scene::{MaterialKind, RenderOverrides, Scene};

/// `scenes/gltf.toml` as cubeflect's own TOML: the numbers are the glTF
/// file's (scenes/assets/make_gltf.py prints the sun's direction).
const TWIN: &str = r#"
[camera]
eye = [0.0, 2.2, 6.5]
target = [0.0, 0.8, 0.0]

[render]
width = 640
height = 480
ssaa = 2
cube_size = 128

[environment]
color = [0.35, 0.5, 0.75]

[[light]]
kind = "directional"
direction = [-0.35777087639996635, -0.8944271909999159, -0.2683281572999747]
intensity = 1.5

[[object]]
name = "floor"
mesh = "plane"
scale = [4.0, 1.0, 4.0]
material = { kind = "lambert", texture = "assets/checker.png" }

[[object]]
name = "mirror cube"
mesh = "cube"
translate = [0.0, 1.0, 0.0]
scale = 0.8
material = { kind = "mirror", tint = [0.9, 0.9, 0.9], fresnel = true }

[[object]]
name = "red box"
mesh = "cube"
translate = [-2.2, 0.5, -0.5]
scale = 0.5
material = { kind = "lambert", color = [0.8, 0.1, 0.1] }

[[object]]
name = "lamp"
mesh = "cube"
translate = [2.0, 0.4, 0.8]
scale = [0.3, 0.4, 0.3]
material = { kind = "unlit", color = [1.0, 0.7, 0.3] }
"#;

fn small() -> RenderOverrides {
    RenderOverrides {
        width: Some(160),
        height: Some(120),
        ..Default::default()
    }
}

fn scenes() -> (Scene, Scene) {
    let imported = load(&repo().join("scenes/gltf.toml"), &small());
    let twin = common::scene_text("gltf_twin.toml", TWIN, &small());
    (imported, twin)
}

/// The largest channel difference of the two pictures' 8-bit codes.
fn worst(a: &LinearImage, b: &LinearImage) -> u8 {
    common::max_difference(a, b)
}

#[test]
fn the_gltf_scene_brings_its_camera_lights_and_materials() {
    let (s, twin) = scenes();
    assert!((s.camera.eye - twin.camera.eye).length() < 1e-6, "{:?}", s.camera.eye);
    let (f, g) = (
        (s.camera.target - s.camera.eye).normalize(),
        (twin.camera.target - twin.camera.eye).normalize(),
    );
    assert!(f.dot(g) > 1.0 - 1e-12, "the camera looks where the file says");
    assert!((s.camera.fov_y - 45.0).abs() < 1e-5, "yfov is an f32 in the file");
    assert_eq!(s.lights.len(), 1);
    let names: Vec<&str> = s.objects.iter().map(|o| o.name.as_str()).collect();
    assert_eq!(names, ["floor", "mirror cube", "red box", "lamp"]);
    let kinds: Vec<MaterialKind> = s.objects.iter().map(|o| o.material.kind).collect();
    assert_eq!(
        kinds,
        [
            MaterialKind::Lambert,
            MaterialKind::Mirror,
            MaterialKind::Lambert,
            MaterialKind::Unlit
        ],
        "baseColor -> lambert, metallic -> mirror, emissive -> unlit"
    );
    let mirror = s.objects[1].material;
    assert!(mirror.fresnel && mirror.roughness == 0.0);
    assert!((mirror.tint.x - 0.9).abs() < 1e-6, "F0 = base colour");
    assert!(s.objects[0].material.texture.is_some(), "the floor's baseColorTexture");
    assert!(
        (s.objects[3].material.color.y - 0.7).abs() < 1e-6,
        "the lamp shows its emissive colour"
    );
    // The node transforms are in the meshes: the mirror cube's world bounds.
    let b = s.objects[1].bounds;
    assert!((b.min - glam::DVec3::new(-0.8, 0.2, -0.8)).length() < 1e-6, "{b:?}");
    assert!((b.max - glam::DVec3::new(0.8, 1.8, 0.8)).length() < 1e-6, "{b:?}");
}

#[test]
fn the_gltf_scene_renders_and_traces_as_its_toml_twin_within_one_code() {
    let (s, twin) = scenes();
    let (a, b) = (common::render(&s), common::render(&twin));
    let d = worst(&a, &b);
    assert!(d <= 1, "the pictures differ by up to {d}/255");
    let (a, b) = (common::trace(&s, 16), common::trace(&twin, 16));
    let d = worst(&a, &b);
    assert!(d <= 1, "the references differ by up to {d}/255");
}

#[test]
fn what_a_file_material_cannot_show_is_warned_once_per_material_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("m.mtl"),
        "newmtl steel\nillum 3\nmap_Bump bumps.png\nnewmtl paint\nKd 0.5 0.5 0.5\n",
    )
    .unwrap();
    std::fs::write(
        dir.path().join("m.obj"),
        "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 2 0 0\nusemtl steel\nf 1 2 3\nusemtl paint\nf 2 4 3\n",
    )
    .unwrap();
    let scene = dir.path().join("s.toml");
    std::fs::write(
        &scene,
        "[camera]\neye = [0.0, 0.5, 4.0]\ntarget = [0.0, 0.5, 0.0]\n[render]\nwidth = 32\nheight = 24\ncube_size = 16\n\
         [environment]\ncolor = [0.3, 0.5, 0.8]\n[[light]]\nkind = \"directional\"\ndirection = [0.2, -0.5, -1.0]\n\
         [[object]]\nname = \"a\"\nmesh = \"m.obj\"\n[[object]]\nname = \"b\"\nmesh = \"m.obj\"\ntranslate = [-2.0, 0.0, 0.0]\n",
    )
    .unwrap();
    let out = dir.path().join("s.exr");
    let o = common::cubeflect(
        &["render", scene.to_str().unwrap(), "--out", out.to_str().unwrap()],
        dir.path(),
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let warning = "material \"steel\": not mapped, ignored: map_Bump / norm";
    assert_eq!(
        err.matches(warning).count(),
        1,
        "once, though two objects use it: {err}"
    );
    assert!(err.contains("m.obj"), "{err}");
    assert!(
        !err.contains("material \"paint\": not mapped"),
        "paint maps whole: {err}"
    );
    // `reference` writes EXR too: float, read back as such, and the same
    // picture as its PNG (the same samples: the reference is seeded).
    let reference = |out: &std::path::Path| {
        let o = common::cubeflect(
            &[
                "reference",
                scene.to_str().unwrap(),
                "--spp",
                "2",
                "--out",
                out.to_str().unwrap(),
            ],
            dir.path(),
        );
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        LinearImage::read(out, "reference").unwrap()
    };
    let (image, float) = reference(&dir.path().join("t.exr"));
    let (png, png_float) = reference(&dir.path().join("t.png"));
    assert!(
        float && !png_float && (image.width, image.height) == (32, 24),
        "an EXR of the reference"
    );
    let (a, b) = (image.to_srgb8(), png.to_srgb8());
    let worst = a
        .pixels()
        .zip(b.pixels())
        .map(|(p, q)| (0..3).map(|c| p[c].abs_diff(q[c])).max().unwrap())
        .max();
    assert_eq!(worst, Some(0), "the EXR encoded is the PNG");
    let first = image.rgb[0];
    assert!(
        image.rgb.iter().any(|&c| c != first),
        "a picture, not one colour: {first:?}"
    );
}
