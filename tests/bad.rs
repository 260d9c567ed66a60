//! The bad-input corpus: every file in tests/bad/ is a broken scene (or one
//! naming a broken asset in tests/bad/assets/), with the message it must
//! give. Each must exit 2 from `render` and `reference`, name the file (and
//! the line and column where there is one) and the problem, never panic, and
//! leave no output file. Validation on.

mod common;
use common::cubeflect;
use std::path::{Path, PathBuf};

fn bad_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad")
}

/// Scene file, where the message points ("" when it names no place), and
/// what it must say (a file may have several rows).
const CORPUS: &[(&str, &str, &str)] = &[
    ("empty.toml", ":1:1", "missing field `camera`"),
    (
        "garbage.toml",
        "",
        "cannot read scene file: stream did not contain valid UTF-8",
    ),
    ("directory.toml", "", "cannot read scene file: Is a directory"),
    ("malformed.toml", ":4:8", "invalid table header"),
    ("wrong_type.toml", ":5:9", "invalid type: string \"wide\", expected i64"),
    (
        "unknown_key.toml",
        ":5:1",
        "unknown field `widht`, expected one of `width`",
    ),
    ("nan_eye.toml", ":2:7", "camera eye must be finite, got [NaN, 1.0, 5.0]"),
    (
        "inf_fov.toml",
        ":4:9",
        "fov_y must be between 0 and 180 degrees (exclusive), got inf",
    ),
    ("nan_scale.toml", ":6:9", "scale must be finite"),
    (
        "inf_translate.toml",
        ":6:13",
        "translate must be finite, got [0.0, inf, 0.0]",
    ),
    ("nan_rotate.toml", ":6:10", "rotate must be finite, got [0.0, NaN, 0.0]"),
    (
        "nan_tint.toml",
        ":6:38",
        "mirror tint must be finite, got [1.0, NaN, 1.0]",
    ),
    (
        "roughness_above_1.toml",
        ":6:43",
        "roughness must be between 0 and 1, got 1.5",
    ),
    (
        "roughness_negative.toml",
        ":6:43",
        "roughness must be between 0 and 1, got -0.25",
    ),
    (
        "roughness_nan.toml",
        ":6:43",
        "roughness must be between 0 and 1, got NaN",
    ),
    (
        "roughness_on_lambert.toml",
        ":6:44",
        "roughness is for mirror materials",
    ),
    ("fresnel_on_unlit.toml", ":6:40", "fresnel is for mirror materials"),
    (
        "fresnel_not_bool.toml",
        ":6:41",
        "invalid type: string \"yes\", expected a boolean",
    ),
    (
        "inf_intensity.toml",
        ":7:13",
        "light intensity must be finite and not negative, got inf",
    ),
    (
        "nan_environment.toml",
        ":5:9",
        "environment color must be finite, got [NaN, 0.5, 0.5]",
    ),
    (
        "nan_converge.toml",
        ":5:12",
        "converge must be a finite number >= 0, got NaN",
    ),
    (
        "inf_planar_scale.toml",
        ":5:16",
        "planar_scale must be a number above 0 and at most 4, got inf",
    ),
    (
        "nan_period.toml",
        ":8:43",
        "spin period must be a positive finite number, got NaN",
    ),
    (
        "zero_scale.toml",
        ":6:9",
        "scale must be positive on every axis, got [0.0, 0.0, 0.0]",
    ),
    (
        "negative_scale.toml",
        ":6:9",
        "scale must be positive on every axis, got [1.0, -2.0, 1.0]",
    ),
    (
        "fov_0.toml",
        ":4:9",
        "fov_y must be between 0 and 180 degrees (exclusive), got 0",
    ),
    (
        "fov_180.toml",
        ":4:9",
        "fov_y must be between 0 and 180 degrees (exclusive), got 180",
    ),
    (
        "eye_is_target.toml",
        ":3:10",
        "camera target must differ from camera eye",
    ),
    (
        "up_along_view.toml",
        ":1:1",
        "camera up must be non-zero and not parallel to the view direction",
    ),
    ("zero_width.toml", ":5:9", "width must be between 1 and 65536, got 0"),
    (
        "huge_height.toml",
        ":5:10",
        "height must be between 1 and 65536, got 1000000",
    ),
    (
        "zero_cube.toml",
        ":5:13",
        "cube_size must be between 1 and 65536, got 0",
    ),
    (
        "huge_cube.toml",
        ":5:13",
        "cube_size must be between 1 and 65536, got 1000000",
    ),
    (
        "too_many_bounces.toml",
        ":5:11",
        "bounces must be between 0 and 32, got 33",
    ),
    (
        "small_probe_budget.toml",
        ":5:26",
        "probe_budget faces must be between 6 and 1048576, got 2",
    ),
    (
        "probe_budget_key.toml",
        ":5:18",
        "unknown field `frames`, expected `faces`",
    ),
    (
        "zero_period.toml",
        ":8:35",
        "bob period must be a positive finite number, got 0",
    ),
    ("missing_png.toml", ":6:42", "texture not found: "),
    ("missing_png.toml", ":6:42", "assets/missing.png"),
    (
        "corrupt_png.toml",
        ":6:42",
        "assets/corrupt.png: cannot decode texture: Format error decoding Png",
    ),
    (
        "truncated_png.toml",
        ":6:42",
        "assets/truncated.png: cannot decode texture: unexpected end of file",
    ),
    ("unreadable_png.toml", ":6:42", "texture is a directory: "),
    ("unreadable_png.toml", ":6:42", "tests/bad/assets"),
    (
        "gltf_truncated.toml",
        ":5:8",
        "assets/truncated.glb: cannot read glTF: failed to fill whole buffer",
    ),
    (
        "gltf_bad_index.toml",
        ":5:8",
        "assets/bad_index.gltf: node tri (mesh 0, primitive 0): index 99 is out of range (3 vertices)",
    ),
    (
        "gltf_lines.toml",
        ":5:8",
        "assets/lines.gltf: node tri (mesh 0, primitive 0): its mode is Lines, not triangles",
    ),
    (
        "gltf_no_buffer.toml",
        ":5:8",
        "assets/no_buffer.gltf: buffer 0's file \"gone.bin\" not found",
    ),
    (
        "gltf_no_texture.toml",
        ":5:8",
        "assets/no_texture.gltf: image 0's file \"gone.png\" not found",
    ),
    (
        "obj_no_mtl.toml",
        ":5:8",
        "assets/no_mtl.obj: cannot read its material library (mtllib)",
    ),
    ("missing_obj.toml", ":5:8", "mesh file not found: "),
    ("missing_obj.toml", ":5:8", "assets/missing.obj"),
    (
        "corrupt_obj.toml",
        ":5:8",
        "assets/corrupt.obj: cannot read OBJ: face parse error",
    ),
    (
        "truncated_obj.toml",
        ":5:8",
        "assets/truncated.obj: cannot read OBJ: position parse error",
    ),
    (
        "out_of_range_obj.toml",
        ":5:8",
        "assets/out_of_range.obj: cannot read OBJ: face vertex index out of bounds",
    ),
    (
        "negative_index_obj.toml",
        ":5:8",
        "assets/negative.obj: cannot read OBJ: face vertex index out of bounds",
    ),
];

/// `command` on `scene` refused as bad input: exit 2, `expected` (the file
/// and then the place, and the problem) in the message, no panic, no output.
fn refused(command: &str, scene: &Path, place: &str, problem: &str) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.png");
    let o = cubeflect(
        &[command, scene.to_str().unwrap(), "--out", out.to_str().unwrap()],
        dir.path(),
    );
    let err = String::from_utf8_lossy(&o.stderr);
    let name = scene.display().to_string();
    assert_eq!(o.status.code(), Some(2), "{command} {name}: {err}");
    assert!(
        err.contains(&format!("{name}{place}")),
        "{command} {name}: the file (and {place:?}) in {err}"
    );
    assert!(err.contains(problem), "{command} {name}: {problem:?} in {err}");
    assert!(!err.contains("panicked"), "{command} {name}: {err}");
    assert!(!out.exists(), "{command} {name}: an output file was left");
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        0,
        "{command} {name}: files left behind"
    );
}

#[test]
fn every_file_of_the_corpus_is_refused_with_its_message() {
    for (file, place, problem) in CORPUS {
        let scene = bad_dir().join(file);
        for command in ["render", "reference"] {
            refused(command, &scene, place, problem);
        }
    }
}

#[test]
fn the_corpus_table_and_the_folder_agree() {
    let mut files: Vec<String> = std::fs::read_dir(bad_dir())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".toml"))
        .collect();
    files.sort();
    let mut listed: Vec<String> = CORPUS.iter().map(|c| c.0.to_string()).collect();
    listed.sort();
    // A file may have several rows (each a fragment its message must hold).
    listed.dedup();
    assert_eq!(files, listed);
}

#[test]
fn a_million_degenerate_triangles_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let mut obj = String::from("v 0 0 0\nv 1 0 0\nv 2 0 0\n");
    for _ in 0..1_000_000 {
        obj.push_str("f 1 2 3\n");
    }
    std::fs::write(dir.path().join("flat.obj"), obj).unwrap();
    let scene = dir.path().join("flat.toml");
    std::fs::write(
        &scene,
        "[camera]\neye = [0.0, 1.0, 5.0]\ntarget = [0.0, 0.0, 0.0]\n\
         [[object]]\nmesh = \"flat.obj\"\nmaterial = { kind = \"unlit\" }\n",
    )
    .unwrap();
    refused(
        "render",
        &scene,
        ":5:8",
        "flat.obj: all 1000000 triangles of the OBJ file are degenerate (no area)",
    );
}

#[test]
fn an_unwritable_output_path_is_refused_and_leaves_nothing() {
    let dir = tempfile::tempdir().unwrap();
    // A path under a regular file can never be created.
    let blocker = dir.path().join("file");
    std::fs::write(&blocker, "x").unwrap();
    let out = blocker.join("out.png");
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/default.toml");
    let o = cubeflect(
        &[
            "render",
            scene.to_str().unwrap(),
            "--width",
            "32",
            "--height",
            "24",
            "--out",
            out.to_str().unwrap(),
        ],
        dir.path(),
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains(&out.display().to_string()), "names the output: {err}");
    assert!(!err.contains("panicked"), "{err}");
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left, ["file"], "nothing but the blocker");
}

/// Runs `args` (an output path in a fresh folder is appended as `--out`)
/// and checks the failure: `code`, `problem` in the message, no panic, and
/// the folder left empty (catches an output written before a failure that
/// comes late). Returns the message.
fn fails_leaving_nothing(args: &[&str], out_name: &str, code: i32, problem: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join(out_name);
    let mut all: Vec<&str> = args.to_vec();
    all.extend(["--out", out.to_str().unwrap()]);
    let o = cubeflect(&all, dir.path());
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(code), "{args:?}: {err}");
    assert!(err.contains(problem), "{args:?}: {problem:?} in {err}");
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert!(left.is_empty(), "{args:?}: left behind {left:?}");
    err
}

#[test]
fn sizes_only_the_device_can_refuse_fail_after_it_started_and_leave_nothing() {
    // Within the scene format's limits (65536), above every device's
    // (lavapipe's 16384, NVIDIA's 32768): refused once the device's limits
    // are known, with the flag that set them.
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/default.toml");
    let scene = scene.to_str().unwrap();
    let err = fails_leaving_nothing(
        &["render", scene, "--width", "65536", "--height", "8", "--ssaa", "1"],
        "out.png",
        2,
        "width 65536 x ssaa 1 = 65536 is above this device's largest image side",
    );
    assert!(err.contains("--width"), "names the flag: {err}");
    fails_leaving_nothing(
        &[
            "render",
            scene,
            "--width",
            "32",
            "--height",
            "24",
            "--cube-size",
            "65536",
        ],
        "out.png",
        2,
        "cube_size 65536 is above this device's limit",
    );
    // The reference's image is one storage buffer: 32768 x 32768 RGBA f32
    // is 16 GiB, above any device's maxStorageBufferRange (at most 4 GiB).
    fails_leaving_nothing(
        &[
            "reference",
            scene,
            "--width",
            "32768",
            "--height",
            "32768",
            "--spp",
            "1",
        ],
        "out.png",
        2,
        "take 17179869184 bytes of storage buffer",
    );
}

#[test]
fn an_output_that_fails_to_be_written_after_rendering_leaves_nothing() {
    // A file name of 250 bytes passes the checks made before rendering (its
    // folder exists, it is no folder) but not the write: the temporary file
    // beside it would have a name over NAME_MAX (255). The picture is
    // rendered first, so this fails after the device has done its work.
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/default.toml");
    let scene = scene.to_str().unwrap();
    let long = format!("{}.png", "o".repeat(246));
    for command in ["render", "reference"] {
        let err = fails_leaving_nothing(
            &[command, scene, "--width", "32", "--height", "24"],
            &long,
            1,
            "File name too long",
        );
        assert!(err.contains(&long), "{command}: names the output: {err}");
    }
}
