//! Property-based fuzzing of everything that reads user input: the scene
//! parser, OBJ loading and PNG loading. Whatever the bytes, the answer is a
//! scene or an error, never a panic. No GPU. A few hundred cases each here
//! (seconds); run longer with `PROPTEST_CASES=100000 cargo test --test fuzz`.

use cubeflect::scene::{Environment, Mesh, RenderOverrides, Scene};
use proptest::prelude::*;
use std::path::Path;

/// A valid scene using every table, the seed the structured cases mutate.
const SEED: &str = r#"[camera]
eye = [0.0, 1.5, 6.0]
target = [0.0, 0.5, 0.0]
fov_y = 45.0
animate = { orbit = { center = [0.0, 0.0, 0.0], axis = [0.0, 1.0, 0.0], period = 8.0 } }
[render]
width = 64
height = 48
ssaa = 1
cube_size = 32
bounces = 2
lookup = "distance"
planar_scale = 1.0
[environment]
color = [0.35, 0.55, 0.85]
[[light]]
kind = "point"
position = [0.0, 4.0, 0.0]
intensity = 10.0
[[object]]
name = "ball"
mesh = "sphere"
translate = [0.0, 1.0, 0.0]
scale = [1.0, 2.0, 1.0]
material = { kind = "mirror", tint = [0.9, 0.9, 0.9] }
[object.probe]
box_min = [-5.0, 0.0, -5.0]
box_max = [5.0, 3.0, 5.0]
update = { every = 2 }
kind = "auto"
[object.animate]
spin = { axis = [0.0, 1.0, 0.0], period = 4.0 }
bob = { amplitude = 0.2, period = 2.0 }
"#;

/// Parses; a scene that parses must pose finitely at any time (no NaN
/// camera or matrix slipped through validation).
fn parse(text: &str) {
    if let Ok(mut scene) = Scene::parse(Path::new("fuzz.toml"), text, &RenderOverrides::default()) {
        for t in [0.0, 0.37, 1e4] {
            scene.set_time(t);
            assert!(scene.camera.eye.is_finite(), "eye at t = {t}: {text}");
            for o in &scene.objects {
                assert!(o.object_to_world.is_finite(), "{} at t = {t}: {text}", o.name);
            }
        }
    }
}

/// Numbers that break naive code, as TOML writes them.
fn number() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("0".to_string()),
        Just("-0.0".to_string()),
        Just("1e308".to_string()),
        Just("-1e308".to_string()),
        Just("5e-324".to_string()),
        Just("9223372036854775807".to_string()),
        Just("-9223372036854775808".to_string()),
        any::<i64>().prop_map(|i| i.to_string()),
        any::<f64>().prop_map(|f| format!("{f:?}")),
        Just("\"text\"".to_string()),
        Just("[]".to_string()),
        Just("[1.0, 2.0]".to_string()),
        Just("{}".to_string()),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(256),
        ..ProptestConfig::default()
    })]

    #[test]
    fn any_text_parses_or_is_refused(text in "\\PC{0,400}") {
        parse(&text);
    }

    #[test]
    fn any_bytes_at_any_place_of_a_valid_scene(at in 0usize..SEED.len(), len in 0usize..20, junk in "\\PC{0,12}") {
        let at = (0..=at).rev().find(|&i| SEED.is_char_boundary(i)).unwrap_or(0);
        let end = (at + len).min(SEED.len());
        let end = (end..=SEED.len()).find(|&i| SEED.is_char_boundary(i)).unwrap_or(SEED.len());
        parse(&format!("{}{}{}", &SEED[..at], junk, &SEED[end..]));
    }

    #[test]
    fn any_number_in_any_numeric_place(which in 0usize..64, value in number()) {
        // The n-th number of the seed replaced (numbers are runs of digits,
        // signs, dots and exponents).
        let mut spans = Vec::new();
        let bytes = SEED.as_bytes();
        let mut i = 0;
        while i < bytes.len() {
            if bytes[i].is_ascii_digit() || (bytes[i] == b'-' && bytes.get(i + 1).is_some_and(u8::is_ascii_digit)) {
                let start = i;
                while i < bytes.len() && (bytes[i].is_ascii_digit() || b"-+.eE".contains(&bytes[i])) {
                    i += 1;
                }
                spans.push(start..i);
            } else {
                i += 1;
            }
        }
        let span = spans[which % spans.len()].clone();
        parse(&format!("{}{}{}", &SEED[..span.start], value, &SEED[span.end..]));
    }

    #[test]
    fn any_obj_bytes_load_or_are_refused(bytes in proptest::collection::vec(any::<u8>(), 0..600)) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("f.obj");
        std::fs::write(&path, bytes).unwrap();
        let _ = Mesh::load_obj(&path);
    }

    #[test]
    fn obj_lines_with_any_indices_load_or_are_refused(
        vertices in proptest::collection::vec((number(), number(), number()), 0..6),
        faces in proptest::collection::vec(proptest::collection::vec(-10i64..10, 0..6), 0..6),
        normals in any::<bool>(),
    ) {
        let mut text = String::new();
        for (x, y, z) in &vertices {
            text.push_str(&format!("v {x} {y} {z}\n"));
            if normals {
                text.push_str(&format!("vn {z} {y} {x}\n"));
            }
        }
        for f in &faces {
            let idx: Vec<String> = f
                .iter()
                .map(|i| if normals { format!("{i}//{i}") } else { i.to_string() })
                .collect();
            text.push_str(&format!("f {}\n", idx.join(" ")));
        }
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("f.obj");
        std::fs::write(&path, text).unwrap();
        let _ = Mesh::load_obj(&path);
    }

    #[test]
    fn any_gltf_bytes_at_any_place_load_or_are_refused(
        cut in 0.0f64..1.2,
        flips in proptest::collection::vec((0.0f64..1.0, any::<u8>()), 0..6),
        bin_cut in 0.0f64..1.2,
        bin_flips in proptest::collection::vec((0.0f64..1.0, any::<u8>()), 0..6),
    ) {
        // The shipped glTF room, its JSON and its buffer changed and cut
        // (positions are fractions of each file: every change lands in it),
        // imported by a scene file (with a camera of its own: a file whose
        // camera a change broke is refused for that, naming the scene).
        let assets = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/assets");
        let mut json = std::fs::read(assets.join("gltf_room.gltf")).unwrap();
        let mut bin = std::fs::read(assets.join("gltf_room.bin")).unwrap();
        mutate(&mut json, &flips, cut);
        mutate(&mut bin, &bin_flips, bin_cut);
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("gltf_room.gltf"), &json).unwrap();
        std::fs::write(dir.path().join("gltf_room.bin"), &bin).unwrap();
        std::fs::copy(assets.join("checker.png"), dir.path().join("checker.png")).unwrap();
        let text = "[scene]\ngltf = \"gltf_room.gltf\"\n[camera]\neye = [0.0, 1.0, 5.0]\ntarget = [0.0, 0.0, 0.0]\n\
                    [environment]\ncolor = [0.3, 0.4, 0.5]\n";
        match Scene::parse(&dir.path().join("s.toml"), text, &RenderOverrides::default()) {
            // What loads is fit to render: finite positions, indices in range.
            Ok(scene) => {
                for o in &scene.objects {
                    let m = &scene.meshes[o.mesh];
                    prop_assert!(m.vertices.iter().all(|v| v.position.iter().all(|x| x.is_finite())), "{}", m.source);
                    prop_assert!(m.indices.iter().all(|&i| (i as usize) < m.vertices.len()), "{}", m.source);
                    prop_assert!(o.object_to_world.is_finite(), "{}", o.name);
                }
            }
            // What does not says which file.
            Err(e) => {
                let m = e.to_string();
                prop_assert!(m.contains("gltf_room") || m.contains("checker.png"), "{m}");
            }
        }
    }

    #[test]
    fn any_hdr_environment_bytes_load_or_are_refused(
        cut in 0.0f64..1.2,
        flips in proptest::collection::vec((0.0f64..1.0, any::<u8>()), 0..8),
        exr in any::<bool>(),
    ) {
        let dir = tempfile::tempdir().unwrap();
        let name = if exr { "e.exr" } else { "e.hdr" };
        let img = image::Rgb32FImage::from_fn(16, 8, |x, y| image::Rgb([x as f32 * 10.0, y as f32, 0.5]));
        image::DynamicImage::ImageRgb32F(img).save(dir.path().join(name)).unwrap();
        let mut bytes = std::fs::read(dir.path().join(name)).unwrap();
        mutate(&mut bytes, &flips, cut);
        std::fs::write(dir.path().join(name), &bytes).unwrap();
        let text = format!("[camera]\neye = [0.0, 0.0, 5.0]\ntarget = [0.0, 0.0, 0.0]\n[environment]\nequirect = \"{name}\"\n");
        match Scene::parse(&dir.path().join("s.toml"), &text, &RenderOverrides::default()) {
            // An environment that loads holds radiance: finite, not negative.
            Ok(scene) => {
                let Environment::Equirect(env) = &scene.environment else {
                    panic!("an equirect environment");
                };
                prop_assert!(env.width > 0 && env.height > 0);
                for y in 0..env.height {
                    for x in 0..env.width {
                        let t = env.texel(x, y);
                        prop_assert!(t.is_finite() && t.min_element() >= 0.0, "({x}, {y}): {t}");
                    }
                }
            }
            Err(e) => {
                let m = e.to_string();
                prop_assert!(m.contains(name), "{m}");
            }
        }
    }

    #[test]
    fn any_texture_bytes_load_or_are_refused(cut in 0.0f64..1.2, flips in proptest::collection::vec((0.0f64..1.0, any::<u8>()), 0..8)) {
        // The shipped checker PNG, truncated and with bytes changed.
        let mut png = std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/assets/checker.png")).unwrap();
        mutate(&mut png, &flips, 2.0);
        // Chunks whose bytes changed get their CRC fixed, so that the
        // decoder reaches the changed data instead of stopping at the CRC.
        fix_crcs(&mut png);
        let keep = ((cut * png.len() as f64) as usize).min(png.len());
        png.truncate(keep);
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("t.png"), &png).unwrap();
        let text = "[camera]\neye = [0.0, 0.0, 5.0]\ntarget = [0.0, 0.0, 0.0]\n\
                    [environment]\nequirect = \"t.png\"\n\
                    [[object]]\nmesh = \"cube\"\nmaterial = { kind = \"lambert\", texture = \"t.png\" }\n";
        match Scene::parse(&dir.path().join("s.toml"), text, &RenderOverrides::default()) {
            // The environment and the texture decode the same file alike.
            Ok(scene) => {
                let Environment::Equirect(env) = &scene.environment else {
                    panic!("an equirect environment");
                };
                prop_assert_eq!(scene.textures.len(), 1);
                let t = &scene.textures[0];
                prop_assert!(t.width > 0 && (t.width, t.height) == (env.width, env.height));
                prop_assert_eq!(t.rgba8.len(), (t.width * t.height * 4) as usize);
            }
            Err(e) => {
                let m = e.to_string();
                prop_assert!(m.contains("t.png"), "{m}");
            }
        }
    }
}

/// Sets each (place, byte) of `flips` (a place is a fraction of the file's
/// length, so that every change lands in it), then keeps the first `cut`
/// of its length (1 or more: all of it).
fn mutate(bytes: &mut Vec<u8>, flips: &[(f64, u8)], cut: f64) {
    let len = bytes.len();
    if len == 0 {
        return;
    }
    for &(at, b) in flips {
        bytes[((at * len as f64) as usize).min(len - 1)] = b;
    }
    bytes.truncate(((cut * len as f64) as usize).min(len));
}

/// CRC-32 (ISO 3309, PNG's), bit by bit.
fn crc32(bytes: &[u8]) -> u32 {
    let mut c = !0u32;
    for &b in bytes {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 { 0xedb8_8320 ^ (c >> 1) } else { c >> 1 };
        }
    }
    !c
}

/// Rewrites each whole chunk's CRC after the 8-byte signature, following the
/// (possibly changed) lengths while they stay inside the file.
fn fix_crcs(png: &mut [u8]) {
    let mut at = 8;
    while at + 12 <= png.len() {
        let len = u32::from_be_bytes(png[at..at + 4].try_into().unwrap()) as usize;
        let end = at + 8 + len;
        if end + 4 > png.len() {
            break;
        }
        let crc = crc32(&png[at + 4..end]);
        png[end..end + 4].copy_from_slice(&crc.to_be_bytes());
        at = end + 4;
    }
}

#[test]
fn the_crc_is_pngs() {
    // The IEND chunk's CRC, from the PNG specification.
    assert_eq!(crc32(b"IEND"), 0xae42_6082);
    let png = std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/assets/checker.png")).unwrap();
    let mut again = png.clone();
    fix_crcs(&mut again);
    assert_eq!(again, png, "the shipped PNG's CRCs are already right");
}
