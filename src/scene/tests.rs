//! Every rule of the scene format and the message each broken rule gives.

use super::*;
use std::f64::consts::PI;
use std::io::Write;
use std::path::Path;

const CAMERA: &str = "[camera]\neye = [0.0, 1.0, 5.0]\ntarget = [0.0, 0.0, 0.0]\n";

/// Why the scene file at `path` is refused (it must be).
fn refused(path: &Path) -> String {
    match Scene::load(path, &RenderOverrides::default()) {
        Ok(_) => panic!("{} loaded", path.display()),
        Err(e) => e.to_string(),
    }
}

fn parse(text: &str) -> Result<Scene, SceneError> {
    parse_with(text, &RenderOverrides::default())
}

/// `text` as scenes/t.toml, with these command-line overrides.
fn parse_with(text: &str, overrides: &RenderOverrides) -> Result<Scene, SceneError> {
    Scene::parse(Path::new("scenes/t.toml"), text, overrides)
}

fn err(text: &str) -> String {
    parse(text).expect_err("scene should be refused").to_string()
}

fn with_object(object: &str) -> String {
    format!("{CAMERA}[[object]]\n{object}\n")
}

#[test]
fn minimal_scene_takes_every_default() {
    let s = parse(CAMERA).unwrap();
    assert_eq!(s.camera.up, DVec3::Y);
    assert_eq!(s.camera.fov_y, 45.0);
    let r = &s.render;
    assert_eq!(
        (r.width, r.height, r.ssaa, r.cube_size, r.bounces),
        (640, 480, 1, 256, 1)
    );
    assert_eq!(r.strategy, Strategy::Multiview);
    assert_eq!(r.converge, None);
    assert!(!s.is_animated());
    assert_eq!(r.lookup, Lookup::Infinite);
    assert!(matches!(s.environment, Environment::Color(c) if c == DVec3::ZERO));
    assert!(s.objects.is_empty() && s.lights.is_empty());
}

#[test]
fn unknown_key_names_file_line_column_and_the_expected_keys() {
    let text =
        format!("{CAMERA}[[object]]\nmesh = \"cube\"\n[object.material]\nkind = \"unlit\"\ncolour = [1.0, 0.0, 0.0]\n");
    let e = err(&text);
    assert!(
        e.starts_with("scenes/t.toml:8:1: unknown field `colour`, expected one of"),
        "{e}"
    );
    assert!(e.contains("`color`") && e.contains("`tint`"), "{e}");
}

#[test]
fn unknown_top_level_table_and_syntax_errors_have_positions() {
    assert!(
        err(&format!("{CAMERA}[lights]\n")).starts_with("scenes/t.toml:4:"),
        "{}",
        err(&format!("{CAMERA}[lights]\n"))
    );
    let e = err("[camera]\neye = [0.0, 1.0,, 2.0]\n");
    assert!(e.starts_with("scenes/t.toml:2:"), "{e}");
}

#[test]
fn camera_is_required_and_checked() {
    assert!(err("").contains("missing field `camera`"), "{}", err(""));
    let e = err("[camera]\neye = [0.0, 0.0, 1.0]\ntarget = [0.0, 0.0, 1.0]\n");
    assert!(e.starts_with("scenes/t.toml:3:10: camera target must differ"), "{e}");
    let e = err("[camera]\neye = [0.0, 0.0, 1.0]\ntarget = [0.0, 0.0, 0.0]\nup = [0.0, 0.0, 2.0]\n");
    assert!(e.contains("not parallel to the view direction"), "{e}");
    let e = err(&format!("{CAMERA}fov_y = 180.0\n"));
    assert!(
        e.starts_with("scenes/t.toml:4:9: fov_y must be between 0 and 180"),
        "{e}"
    );
}

#[test]
fn non_finite_numbers_are_refused() {
    let e = err("[camera]\neye = [nan, 0.0, 1.0]\ntarget = [0.0, 0.0, 0.0]\n");
    assert!(e.starts_with("scenes/t.toml:2:7: camera eye must be finite"), "{e}");
    let e = err(&with_object(
        "mesh = \"cube\"\ntranslate = [0.0, inf, 0.0]\nmaterial = { kind = \"unlit\" }",
    ));
    assert!(e.contains("translate must be finite"), "{e}");
    let e = err(&with_object(
        "mesh = \"cube\"\nscale = nan\nmaterial = { kind = \"unlit\" }",
    ));
    assert!(e.contains("scale must be finite"), "{e}");
    let e = err(&format!(
        "{CAMERA}[[light]]\nkind = \"directional\"\ndirection = [0.0, -1.0, 0.0]\nintensity = -inf\n"
    ));
    assert!(e.contains("light intensity must be finite and not negative"), "{e}");
}

#[test]
fn zero_and_negative_scales_are_refused() {
    let e = err(&with_object(
        "mesh = \"cube\"\nscale = 0.0\nmaterial = { kind = \"unlit\" }",
    ));
    assert!(
        e.starts_with("scenes/t.toml:6:9: scale must be positive on every axis"),
        "{e}"
    );
    let e = err(&with_object(
        "mesh = \"cube\"\nscale = [1.0, 0.0, 1.0]\nmaterial = { kind = \"unlit\" }",
    ));
    assert!(e.contains("a zero scale flattens"), "{e}");
    let e = err(&with_object(
        "mesh = \"cube\"\nscale = [1.0, -1.0, 1.0]\nmaterial = { kind = \"unlit\" }",
    ));
    assert!(e.contains("scale must be positive"), "{e}");
}

#[test]
fn cube_size_auto_from_the_file_or_the_flag_and_a_number_wins_over_it() {
    let auto = parse(&format!("{CAMERA}[render]\ncube_size = \"auto\"\n")).unwrap();
    assert!(auto.render.cube_auto);
    assert_eq!(auto.render.cube_size, AUTO_CUBE_MAX);
    let o = RenderOverrides {
        cube_size: Some(32),
        ..Default::default()
    };
    let fixed = parse_with(&format!("{CAMERA}[render]\ncube_size = \"auto\"\n"), &o).unwrap();
    assert!(!fixed.render.cube_auto);
    assert_eq!(fixed.render.cube_size, 32);
    let o = RenderOverrides {
        cube_auto: true,
        ..Default::default()
    };
    let flag = parse_with(&format!("{CAMERA}[render]\ncube_size = 64\n"), &o).unwrap();
    assert!(flag.render.cube_auto);
    assert_eq!(flag.render.cube_size, AUTO_CUBE_MAX);
    assert!(!parse(CAMERA).unwrap().render.cube_auto, "fixed by default");
}

#[test]
fn render_settings_are_range_checked_where_they_stand() {
    let e = err(&format!("{CAMERA}[render]\nwidth = 0\n"));
    assert!(
        e.starts_with("scenes/t.toml:5:9: width must be between 1 and 65536, got 0"),
        "{e}"
    );
    let e = err(&format!("{CAMERA}[render]\ncube_size = 100000\n"));
    assert!(e.contains("cube_size must be between 1 and 65536, got 100000"), "{e}");
    let e = err(&format!("{CAMERA}[render]\ncube_size = \"big\"\n"));
    assert!(
        e.starts_with("scenes/t.toml:5:13: cube_size must be an integer or \"auto\", got \"big\""),
        "{e}"
    );
    let e = err(&format!("{CAMERA}[render]\ncube_size = 1.5\n"));
    assert!(e.contains("cube_size must be an integer or \"auto\", got 1.5"), "{e}");
    let e = err(&format!("{CAMERA}[render]\nssaa = 9\n"));
    assert!(e.contains("ssaa must be between 1 and 8"), "{e}");
    let e = err(&format!("{CAMERA}[render]\nwidth = 40000\nssaa = 2\n"));
    assert!(
        e.contains("width 40000 x ssaa 2 = 80000 pixels is above the largest supported side 65536"),
        "{e}"
    );
    let e = err(&format!("{CAMERA}[render]\nbounces = 33\n"));
    assert!(
        e.starts_with("scenes/t.toml:5:11: bounces must be between 0 and 32, got 33"),
        "{e}"
    );
    let e = err(&format!("{CAMERA}[render]\nstrategy = \"fast\"\n"));
    assert!(
        e.contains("unknown strategy \"fast\", expected one of \"per-face\", \"multiview\", \"layered\""),
        "{e}"
    );
    let e = err(&format!("{CAMERA}[render]\nconverge = -1.0\n"));
    assert!(
        e.starts_with("scenes/t.toml:5:12: converge must be a finite number >= 0"),
        "{e}"
    );
    for (name, want) in [
        ("per-face", Strategy::PerFace),
        ("multiview", Strategy::Multiview),
        ("layered", Strategy::Layered),
    ] {
        let s = parse(&format!(
            "{CAMERA}[render]\nstrategy = \"{name}\"\nbounces = 32\nconverge = 0.001\n"
        ))
        .unwrap();
        assert_eq!(
            (s.render.strategy, s.render.bounces, s.render.converge),
            (want, 32, Some(0.001))
        );
    }
    let e = err(&format!("{CAMERA}[render]\nlookup = \"fisheye\"\n"));
    assert!(
        e.contains("unknown lookup \"fisheye\", expected one of \"infinite\", \"box\", \"distance\", \"trace\""),
        "{e}"
    );
    let e = err(&format!("{CAMERA}[render]\nwidth = \"big\"\n"));
    assert!(e.starts_with("scenes/t.toml:5:9:") && e.contains("invalid type"), "{e}");
}

#[test]
fn command_line_overrides_win_and_are_named_in_errors() {
    let o = RenderOverrides {
        width: Some(32),
        cube_size: Some(16),
        bounces: Some(0),
        ..Default::default()
    };
    let s = parse_with(&format!("{CAMERA}[render]\nwidth = 800\n"), &o).unwrap();
    assert_eq!((s.render.width, s.render.cube_size, s.render.bounces), (32, 16, 0));
    assert_eq!(s.render.origin.width, "--width");
    let bad = RenderOverrides {
        height: Some(-3),
        ..Default::default()
    };
    let e = parse_with(CAMERA, &bad).unwrap_err().to_string();
    assert_eq!(e, "scenes/t.toml: --height: height must be between 1 and 65536, got -3");
    let bad = RenderOverrides {
        strategy: Some("fast".into()),
        ..Default::default()
    };
    let e = parse_with(CAMERA, &bad).unwrap_err().to_string();
    assert!(e.contains("--strategy: unknown strategy \"fast\""), "{e}");
}

#[test]
fn environment_takes_at_most_one_kind() {
    let e = err(&format!(
        "{CAMERA}[environment]\ncolor = [1.0, 1.0, 1.0]\nequirect = \"a.png\"\n"
    ));
    assert!(
        e.contains("[environment] takes at most one of color, equirect, faces"),
        "{e}"
    );
    let e = err(&format!("{CAMERA}[environment]\nfaces = [\"a.png\"]\n"));
    assert!(
        e.contains("faces needs 6 images in the order +X, -X, +Y, -Y, +Z, -Z, got 1"),
        "{e}"
    );
    let e = err(&format!("{CAMERA}[environment]\ncolor = [-1.0, 1.0, 1.0]\n"));
    assert!(e.contains("environment color must not be negative"), "{e}");
    let s = parse(&format!("{CAMERA}[environment]\ncolor = [0.25, 0.5, 1.0]\n")).unwrap();
    assert!(matches!(s.environment, Environment::Color(c) if c == DVec3::new(0.25, 0.5, 1.0)));
}

#[test]
fn lights_need_what_their_kind_needs() {
    let l = |body: &str| format!("{CAMERA}[[light]]\n{body}\n");
    assert!(
        err(&l("kind = \"spot\"")).contains("unknown light kind \"spot\", expected one of \"directional\", \"point\"")
    );
    assert!(err(&l("kind = \"point\"")).contains("a point light needs position"));
    assert!(err(&l("kind = \"directional\"")).contains("a directional light needs direction"));
    assert!(err(&l("kind = \"directional\"\ndirection = [0.0, 0.0, 0.0]")).contains("light direction must not be zero"));
    assert!(err(&l(
        "kind = \"point\"\nposition = [0.0, 1.0, 0.0]\ndirection = [0.0, 1.0, 0.0]"
    ))
    .contains("a point light takes position, not direction"));
    let s = parse(&l(
        "kind = \"directional\"\ndirection = [0.0, -2.0, 0.0]\ncolor = [1.0, 0.5, 0.25]\nintensity = 2.0",
    ))
    .unwrap();
    assert_eq!(
        s.lights[0],
        Light::Directional {
            direction: DVec3::NEG_Y,
            radiance: DVec3::new(2.0, 1.0, 0.5)
        }
    );
}

#[test]
fn materials_take_only_their_own_keys() {
    let e = err(&with_object("mesh = \"cube\"\nmaterial = { kind = \"glass\" }"));
    assert!(
        e.contains("unknown material kind \"glass\", expected one of \"unlit\", \"lambert\", \"mirror\""),
        "{e}"
    );
    assert!(err(&with_object(
        "mesh = \"cube\"\nmaterial = { kind = \"mirror\", color = [1.0, 1.0, 1.0] }"
    ))
    .contains("a mirror material takes tint, not color"));
    assert!(err(&with_object(
        "mesh = \"cube\"\nmaterial = { kind = \"lambert\", tint = [1.0, 1.0, 1.0] }"
    ))
    .contains("tint is for mirror materials"));
    assert!(err(&with_object(
        "mesh = \"cube\"\nmaterial = { kind = \"unlit\", color = [1.0, -0.5, 1.0] }"
    ))
    .contains("material color must not be negative"));
    assert!(err(&with_object("mesh = \"cube\"")).contains("missing field `material`"));
}

#[test]
fn meshes_are_builtin_or_obj_paths_that_exist() {
    let e = err(&with_object("mesh = \"teapot\"\nmaterial = { kind = \"unlit\" }"));
    assert!(e.starts_with("scenes/t.toml:5:8: unknown mesh \"teapot\""), "{e}");
    let e = err(&with_object(
        "mesh = \"models/none.obj\"\nmaterial = { kind = \"unlit\" }",
    ));
    assert!(e.contains("mesh file not found: scenes/models/none.obj"), "{e}");
}

#[test]
fn missing_and_corrupt_assets_name_the_path() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("s.toml");
    std::fs::write(dir.path().join("bad.png"), b"not a png at all").unwrap();
    std::fs::write(dir.path().join("bad.obj"), b"v 0 0 0\nv 1 0 0\nf 1 2 9\n").unwrap();
    let load = |object: &str| {
        std::fs::write(&scene, with_object(object)).unwrap();
        refused(&scene)
    };
    let e = load("mesh = \"cube\"\nmaterial = { kind = \"unlit\", texture = \"gone.png\" }");
    assert!(e.contains("texture not found: ") && e.contains("gone.png"), "{e}");
    let e = load("mesh = \"cube\"\nmaterial = { kind = \"unlit\", texture = \"bad.png\" }");
    assert!(
        e.contains("bad.png: cannot decode texture") || e.contains("bad.png: cannot read texture"),
        "{e}"
    );
    let e = load("mesh = \"bad.obj\"\nmaterial = { kind = \"unlit\" }");
    assert!(e.contains("bad.obj"), "{e}");
    let missing = Scene::load(&dir.path().join("nope.toml"), &RenderOverrides::default()).unwrap_err();
    assert!(
        missing.to_string().contains("nope.toml: cannot read scene file"),
        "{missing}"
    );
}

#[test]
fn obj_with_several_models_and_no_normals_loads() {
    let dir = tempfile::tempdir().unwrap();
    let mut f = std::fs::File::create(dir.path().join("two.obj")).unwrap();
    writeln!(
        f,
        "o a\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\no b\nv 0 0 2\nv 1 0 2\nv 1 1 2\nv 0 1 2\nf 4 5 6 7"
    )
    .unwrap();
    let scene = dir.path().join("s.toml");
    std::fs::write(
        &scene,
        with_object("mesh = \"two.obj\"\nmaterial = { kind = \"unlit\" }"),
    )
    .unwrap();
    let s = Scene::load(&scene, &RenderOverrides::default()).unwrap();
    let m = &s.meshes[0];
    assert_eq!(m.indices.len(), 9, "a triangle and a triangulated quad");
    assert!(
        m.vertices.iter().all(|v| v.normal == [0.0, 0.0, 1.0]),
        "computed normals face +Z"
    );
    assert!(m.vertices.iter().all(|v| v.uv == [0.0, 0.0]));
    assert_eq!(m.bounds.max, DVec3::new(1.0, 1.0, 2.0));
}

#[test]
fn object_names_are_unique() {
    let text = format!(
        "{CAMERA}[[object]]\nname = \"a\"\nmesh = \"cube\"\nmaterial = {{ kind = \"unlit\" }}\n[[object]]\nname = \"a\"\nmesh = \"cube\"\nmaterial = {{ kind = \"unlit\" }}\n"
    );
    let e = err(&text);
    assert!(
        e.starts_with("scenes/t.toml:9:8: object name \"a\" is already used at line 5"),
        "{e}"
    );
}

#[test]
fn transform_is_t_rz_ry_rx_s() {
    let m = object_to_world(
        DVec3::new(1.0, 2.0, 3.0),
        DVec3::new(10.0, 20.0, 30.0),
        DVec3::new(2.0, 3.0, 4.0),
    );
    let expected = DMat4::from_translation(DVec3::new(1.0, 2.0, 3.0))
        * DMat4::from_rotation_z(30f64.to_radians())
        * DMat4::from_rotation_y(20f64.to_radians())
        * DMat4::from_rotation_x(10f64.to_radians())
        * DMat4::from_scale(DVec3::new(2.0, 3.0, 4.0));
    assert!(m.abs_diff_eq(expected, 1e-12), "{m} vs {expected}");
    // Counter-clockwise by the right-hand rule: +90 about Y takes +X to -Z.
    let r = object_to_world(DVec3::ZERO, DVec3::new(0.0, 90.0, 0.0), DVec3::ONE);
    assert!(r.transform_point3(DVec3::X).abs_diff_eq(DVec3::NEG_Z, 1e-12));
}

#[test]
fn world_bounds_follow_the_transform() {
    let s = parse(&with_object(
        "mesh = \"cube\"\ntranslate = [10.0, 0.0, 0.0]\nscale = [2.0, 1.0, 1.0]\nmaterial = { kind = \"mirror\" }",
    ))
    .unwrap();
    let b = s.objects[0].bounds;
    assert_eq!(
        (b.min, b.max),
        (DVec3::new(8.0, -1.0, -1.0), DVec3::new(12.0, 1.0, 1.0))
    );
    assert_eq!(s.reflectors().collect::<Vec<_>>(), vec![0]);
}

#[test]
fn builtin_meshes_are_closed_and_wound_outward() {
    for m in [Mesh::sphere(32, 16), Mesh::cube()] {
        // Each triangle's geometric normal agrees with its vertex normals.
        for t in m.indices.chunks_exact(3) {
            let p = |i: u32| glam::Vec3::from_array(m.vertices[i as usize].position);
            let n = (p(t[1]) - p(t[0])).cross(p(t[2]) - p(t[0]));
            let vn = glam::Vec3::from_array(m.vertices[t[0] as usize].normal);
            assert!(n.dot(vn) > 0.0, "{}: triangle {t:?} wound inward", m.source);
        }
    }
    let p = Mesh::plane();
    let v = |i: usize| glam::Vec3::from_array(p.vertices[p.indices[i] as usize].position);
    assert!((v(1) - v(0)).cross(v(2) - v(0)).y > 0.0, "plane faces +Y");
}

#[test]
fn sphere_is_fine_enough_for_1024_pixels() {
    // A unit sphere filling 1024 pixels has a radius of 512 pixels; the largest gap
    // between the true silhouette and a 128-segment polygon is r (1 - cos(pi / 128)).
    let segments = 128.0f64;
    assert!(512.0 * (1.0 - (PI / segments).cos()) < 0.25);
    let m = Mesh::sphere(128, 64);
    assert_eq!(m.vertices.len(), 129 * 65);
}

#[test]
fn sh_of_a_constant_environment_gives_it_back() {
    let env = Environment::Color(DVec3::new(0.2, 0.4, 0.8));
    let sh = env.sh_irradiance();
    for n in [DVec3::X, DVec3::NEG_Y, DVec3::new(1.0, 1.0, 1.0).normalize()] {
        assert!(
            sh.eval(n).abs_diff_eq(DVec3::new(0.2, 0.4, 0.8), 1e-4),
            "{}",
            sh.eval(n)
        );
    }
}

#[test]
fn srgb_round_trips() {
    for v in 0..=255u8 {
        assert_eq!(env::linear_to_srgb8(env::srgb_to_linear(v) as f32), v);
    }
    assert_eq!(env::linear_to_srgb8(f32::INFINITY), 255);
}

#[test]
fn animations_parse_and_pose_the_scene_in_time() {
    let text = format!(
        "{CAMERA}[camera.animate]\norbit = {{ axis = [0.0, 1.0, 0.0], period = 4.0 }}\n\
         [[object]]\nmesh = \"cube\"\ntranslate = [2.0, 0.0, 0.0]\nmaterial = {{ kind = \"mirror\" }}\n\
         [object.animate]\nspin = {{ axis = [0.0, 0.0, 2.0], period = 4.0 }}\nbob = {{ amplitude = 0.5, period = 4.0 }}\n\
         orbit = {{ center = [1.0, 0.0, 0.0], period = 8.0, phase = 90.0 }}\n"
    );
    let mut s = parse(&text).unwrap();
    assert!(s.is_animated());
    let a = s.objects[0].animation;
    assert_eq!(a.spin.unwrap().axis, DVec3::Z, "axes are normalised");
    assert_eq!(a.orbit.unwrap().axis, DVec3::Y, "orbit axis defaults to +Y");
    s.set_time(1.0);
    assert_eq!(s.time, 1.0);
    // Bob: up 0.5 at a quarter period. Orbit: 90 + 45 degrees about (1, 0, 0)
    // takes (2, 0.5, 0) to (1 - cos 45, 0.5, -sin 45).
    let c = s.objects[0].bounds.center();
    let h = std::f64::consts::FRAC_1_SQRT_2;
    assert!(c.abs_diff_eq(DVec3::new(1.0 - h, 0.5, -h), 1e-9), "{c}");
    // The eye turned a quarter about +Y: (0, 1, 5) -> (5, 1, 0); the target stays.
    assert!(
        s.camera.eye.abs_diff_eq(DVec3::new(5.0, 1.0, 0.0), 1e-9),
        "{}",
        s.camera.eye
    );
    assert_eq!(s.camera.target, DVec3::ZERO);
    s.set_time(0.0);
    assert!(s.camera.eye.abs_diff_eq(DVec3::new(0.0, 1.0, 5.0), 1e-12));
}

#[test]
fn animation_errors_are_precise() {
    let anim = |a: &str| {
        err(&with_object(&format!(
            "mesh = \"cube\"\nmaterial = {{ kind = \"unlit\" }}\n[object.animate]\n{a}"
        )))
    };
    assert!(anim("spin = { axis = [0.0, 0.0, 0.0], period = 1.0 }").contains("spin axis must not be zero"));
    assert!(anim("spin = { axis = [0.0, 1.0, 0.0], period = 0.0 }")
        .contains("spin period must be a positive finite number, got 0"));
    assert!(anim("bob = { amplitude = nan, period = 1.0 }").contains("bob amplitude must be finite"));
    assert!(anim("orbit = { period = -2.0 }").contains("orbit period must be a positive finite number"));
    assert!(anim("orbit = { period = 2.0, phase = inf }").contains("orbit phase must be finite"));
    assert!(
        anim("wobble = { period = 2.0 }").contains("unknown field `wobble`, expected one of `spin`, `bob`, `orbit`")
    );
    let e = anim("spin = { axis = [0.0, 1.0, 0.0] }");
    assert!(e.starts_with("scenes/t.toml:8:8: missing field `period`"), "{e}");
    let cam = err("[camera]\neye = [0.0, 5.0, 0.0]\ntarget = [0.0, 0.0, 0.0]\nup = [0.0, 0.0, 1.0]\nanimate = { orbit = { axis = [1.0, 0.0, 0.0], period = 4.0 } }\n");
    assert!(
        cam.contains("the camera's orbit takes the eye onto the target or along the up vector"),
        "{cam}"
    );
}

#[test]
fn probe_boxes_are_for_mirrors_and_need_both_corners() {
    let obj = |m: &str, p: &str| {
        err(&with_object(&format!(
            "mesh = \"cube\"\nmaterial = {{ kind = \"{m}\" }}\n[object.probe]\n{p}"
        )))
    };
    assert!(
        obj("unlit", "box_min = [0.0, 0.0, 0.0]\nbox_max = [1.0, 1.0, 1.0]").contains("[object.probe] is for mirrors")
    );
    assert!(obj("mirror", "box_min = [0.0, 0.0, 0.0]").contains("needs both box_min and box_max"));
    assert!(obj("mirror", "box_min = [0.0, 0.0, 0.0]\nbox_max = [1.0, 0.0, 1.0]")
        .contains("box_max must be greater than box_min"));
    let s = parse(&with_object("mesh = \"cube\"\nmaterial = { kind = \"mirror\" }\n[object.probe]\nbox_min = [-5.0, 0.0, -5.0]\nbox_max = [5.0, 3.0, 5.0]")).unwrap();
    assert_eq!(s.objects[0].probe_box.unwrap().max, DVec3::new(5.0, 3.0, 5.0));
}

#[test]
fn probe_kinds_parse_and_planar_needs_a_flat_mesh() {
    let obj = |mesh: &str, kind: &str| {
        parse(&with_object(&format!(
            "mesh = \"{mesh}\"\nmaterial = {{ kind = \"mirror\" }}\n[object.probe]\nkind = \"{kind}\""
        )))
    };
    assert_eq!(obj("plane", "planar").unwrap().objects[0].probe_kind, ProbeKind::Planar);
    assert_eq!(obj("plane", "cube").unwrap().objects[0].probe_kind, ProbeKind::Cube);
    assert_eq!(obj("sphere", "auto").unwrap().objects[0].probe_kind, ProbeKind::Auto);
    let default = parse(&with_object("mesh = \"plane\"\nmaterial = { kind = \"mirror\" }")).unwrap();
    assert_eq!(default.objects[0].probe_kind, ProbeKind::Auto);
    let e = obj("sphere", "planar").unwrap_err().to_string();
    assert!(
        e.starts_with("scenes/t.toml:8:8: kind \"planar\" needs a flat mesh, but a vertex of sphere lies"),
        "{e}"
    );
    let e = obj("plane", "flat").unwrap_err().to_string();
    assert!(
        e.contains("unknown probe kind \"flat\", expected \"auto\", \"cube\" or \"planar\""),
        "{e}"
    );
}

#[test]
fn a_flat_mesh_is_flat_within_its_tolerance_and_a_bent_one_is_not() {
    let plane = Mesh::plane();
    let (n, c) = plane.flat_plane().unwrap();
    assert_eq!(n, DVec3::Y, "counter-clockwise from above: facing +Y");
    assert_eq!(c, DVec3::ZERO);
    let mut bent = Mesh::plane();
    // One corner lifted by 1e-4 of the 2.83 diagonal: off the plane of the
    // others by more than PLANE_TOLERANCE.
    bent.vertices[2].position[1] = 2.83e-4;
    let off = bent.flat_plane().unwrap_err();
    assert!(off > PLANE_TOLERANCE && off < 1e-4, "{off}");
    let mut barely = Mesh::plane();
    barely.vertices[2].position[1] = 1e-6;
    assert!(barely.flat_plane().is_ok());
    assert!(Mesh::sphere(16, 8).flat_plane().unwrap_err() > 0.1);
}

#[test]
fn planar_scale_sizes_the_planar_images_and_refuses_what_is_absurd() {
    let s = parse(&format!(
        "{CAMERA}[render]\nwidth = 100\nheight = 60\nssaa = 2\nplanar_scale = 0.5\n"
    ))
    .unwrap();
    assert_eq!(s.render.planar_extent(), (100, 60));
    assert_eq!(parse(CAMERA).unwrap().render.planar_scale, 1.0);
    for bad in ["0.0", "-1.0", "4.5", "nan", "inf"] {
        let e = err(&format!("{CAMERA}[render]\nplanar_scale = {bad}\n"));
        assert!(
            e.starts_with("scenes/t.toml:5:16: planar_scale must be a number above 0 and at most 4"),
            "{bad}: {e}"
        );
    }
    let o = RenderOverrides {
        planar_scale: Some(0.0),
        ..Default::default()
    };
    let e = parse_with(CAMERA, &o).unwrap_err().to_string();
    assert!(e.contains("--planar-scale: planar_scale must be"), "{e}");
}

#[test]
fn texel_pixels_defaults_to_one_and_a_half_takes_zero_for_never_and_refuses_what_is_absurd() {
    assert_eq!(parse(CAMERA).unwrap().render.texel_pixels, 1.5);
    for (given, got) in [("0.0", 0.0), ("0.5", 0.5), ("1024.0", 1024.0)] {
        let s = parse(&format!("{CAMERA}[render]\ntexel_pixels = {given}\n")).unwrap();
        assert_eq!(s.render.texel_pixels, got);
    }
    for bad in ["-0.5", "1025.0", "nan", "inf", "-inf"] {
        let e = err(&format!("{CAMERA}[render]\ntexel_pixels = {bad}\n"));
        assert!(
            e.starts_with("scenes/t.toml:5:16: texel_pixels must be a number from 0 (never trace for it) to 1024"),
            "{bad}: {e}"
        );
    }
    let o = RenderOverrides {
        texel_pixels: Some(-1.0),
        ..Default::default()
    };
    let e = parse_with(CAMERA, &o).unwrap_err().to_string();
    assert!(e.contains("--texel-pixels: texel_pixels must be"), "{e}");
    let o = RenderOverrides {
        texel_pixels: Some(8.0),
        ..Default::default()
    };
    let s = parse_with(&format!("{CAMERA}[render]\ntexel_pixels = 1.0\n"), &o).unwrap();
    assert_eq!(s.render.texel_pixels, 8.0, "the flag wins over the file");
}

/// A smooth radiance, of SH order 2 at most (so order-2 irradiance is exact).
fn smooth_radiance(d: DVec3) -> f64 {
    0.5 + 0.2 * d.y + 0.1 * d.x * d.z + 0.05 * (3.0 * d.y * d.y - 1.0) + 0.08 * d.x
}

/// Irradiance / pi at `n` under `smooth_radiance`, integrated here on a fine
/// grid over the sphere: independent of the SH code.
fn integrated_irradiance(n: DVec3) -> f64 {
    let (nu, nv) = (720, 360);
    let mut e = 0.0;
    for j in 0..nv {
        let theta = (j as f64 + 0.5) / nv as f64 * PI;
        let d_omega = (2.0 * PI / nu as f64) * (PI / nv as f64) * theta.sin();
        for i in 0..nu {
            let phi = (i as f64 + 0.5) / nu as f64 * 2.0 * PI;
            let d = DVec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin());
            e += smooth_radiance(d) * n.dot(d).max(0.0) * d_omega;
        }
    }
    e / PI
}

fn srgb8(x: f64) -> u8 {
    env::linear_to_srgb8(x as f32)
}

#[test]
fn sh_of_equirect_and_face_environments_matches_a_numerical_integral() {
    // The lat-long image: v = acos(y) / pi, u = 0.5 + atan2(x, -z) / 2 pi.
    let (w, h) = (256u32, 128u32);
    let mut rgba8 = Vec::new();
    for y in 0..h {
        for x in 0..w {
            let theta = (y as f64 + 0.5) / h as f64 * PI;
            let phi = ((x as f64 + 0.5) / w as f64 - 0.5) * 2.0 * PI;
            let d = DVec3::new(theta.sin() * phi.sin(), theta.cos(), -theta.sin() * phi.cos());
            let v = srgb8(smooth_radiance(d));
            rgba8.extend([v, v, v, 255]);
        }
    }
    let equirect = Environment::Equirect(EnvironmentImage {
        width: w,
        height: h,
        texels: EnvTexels::Srgb8(rgba8),
    });
    // Six faces: face f's texel (s, t) looks along M + s A + t B (FACTS.md).
    let axes = [
        (DVec3::X, DVec3::NEG_Z, DVec3::NEG_Y),
        (DVec3::NEG_X, DVec3::Z, DVec3::NEG_Y),
        (DVec3::Y, DVec3::X, DVec3::Z),
        (DVec3::NEG_Y, DVec3::X, DVec3::NEG_Z),
        (DVec3::Z, DVec3::X, DVec3::NEG_Y),
        (DVec3::NEG_Z, DVec3::NEG_X, DVec3::NEG_Y),
    ];
    let side = 96u32;
    let faces = axes
        .iter()
        .map(|&(m, a, b)| {
            let mut rgba8 = Vec::new();
            for y in 0..side {
                for x in 0..side {
                    let s = (x as f64 + 0.5) / side as f64 * 2.0 - 1.0;
                    let t = (y as f64 + 0.5) / side as f64 * 2.0 - 1.0;
                    let v = srgb8(smooth_radiance((m + a * s + b * t).normalize()));
                    rgba8.extend([v, v, v, 255]);
                }
            }
            EnvironmentImage {
                width: side,
                height: side,
                texels: EnvTexels::Srgb8(rgba8),
            }
        })
        .collect();
    let faces = Environment::Faces(faces);
    for (what, env) in [("equirect", equirect), ("faces", faces)] {
        let sh = env.sh_irradiance();
        for n in [
            DVec3::X,
            DVec3::NEG_X,
            DVec3::Y,
            DVec3::NEG_Y,
            DVec3::Z,
            DVec3::new(1.0, 1.0, -1.0).normalize(),
            DVec3::new(-0.3, 0.2, 0.9).normalize(),
        ] {
            let (got, want) = (sh.eval(n).x, integrated_irradiance(n));
            // Measured within 6e-5 (8-bit sRGB texels, nearest lookups); a
            // wrong sign of a band-1 or band-2 term is off by 0.017 or more
            // at the diagonal normals, the others at the axes.
            assert!(
                (got - want).abs() < 1e-3,
                "{what} at {n}: SH {got:.5}, integral {want:.5}"
            );
        }
    }
}

#[test]
fn vectors_and_periods_too_small_or_large_to_use_are_refused() {
    let anim = |a: &str| {
        err(&format!(
            "{CAMERA}[[object]]\nmesh = \"cube\"\nmaterial = {{ kind = \"unlit\" }}\n[object.animate]\n{a}\n"
        ))
    };
    assert!(anim("spin = { axis = [1e-320, 0.0, 0.0], period = 1.0 }").contains("spin axis must not be zero"));
    assert!(anim("spin = { axis = [1e200, 1e200, 0.0], period = 1.0 }").contains("spin axis must not be zero"));
    assert!(
        anim("spin = { axis = [0.0, 1.0, 0.0], period = 5e-324 }").contains("spin period must be at least 0.000001 s")
    );
    let e = err("[camera]\neye = [0.0, 1.0, 5.0]\ntarget = [0.0, 0.0, 0.0]\nup = [0.0, 1e-320, 0.0]\n");
    assert!(e.contains("camera up must be non-zero and not parallel"), "{e}");
    // Small but usable: kept.
    let s = parse(&format!(
        "{CAMERA}[[object]]\nmesh = \"cube\"\nmaterial = {{ kind = \"unlit\" }}\n[object.animate]\n\
         spin = {{ axis = [1e-100, 0.0, 0.0], period = 1e-6 }}\n"
    ))
    .unwrap();
    assert!(s.objects[0].object_to_world.is_finite());
}

#[test]
fn what_a_scene_says_of_its_built_in_mirrors_is_what_the_test_finds() {
    // The scene takes the built-in shapes' answers from `built_in`
    // rather than testing them at every load: they must agree with the
    // test on the meshes the scene builds.
    let text = "[camera]\neye = [0.0, 0.0, 5.0]\ntarget = [0.0, 0.0, 0.0]\n\
                [[object]]\nmesh = \"sphere\"\nmaterial = { kind = \"mirror\" }\n\
                [[object]]\nmesh = \"cube\"\nmaterial = { kind = \"mirror\" }\n\
                [[object]]\nmesh = \"plane\"\nmaterial = { kind = \"mirror\" }\n";
    let scene = parse(text).unwrap();
    for o in &scene.objects {
        let found = scene.meshes[o.mesh].self_sight();
        assert_eq!(o.self_sight.as_ref(), Some(&found), "{}", scene.meshes[o.mesh].source);
    }
}

#[test]
fn a_mirror_traces_itself_by_its_self_key_or_by_the_test() {
    let obj = |mesh: &str, probe: &str| {
        parse(&with_object(&format!(
            "mesh = \"{mesh}\"\nmaterial = {{ kind = \"mirror\" }}\n[object.probe]\n{probe}"
        )))
    };
    let traces = |mesh: &str, probe: &str| obj(mesh, probe).unwrap().objects[0].self_trace;
    // "auto" (or nothing): what the test found.
    assert!(traces("assets/torus.obj", ""));
    assert!(traces("assets/torus.obj", "self = \"auto\""));
    assert!(!traces("sphere", ""));
    assert!(!traces("sphere", "self = \"auto\""));
    // Forced either way.
    assert!(traces("sphere", "self = \"on\""));
    assert!(!traces("assets/torus.obj", "self = \"off\""));
    // Only mirrors have probes; a word it does not know is named.
    let no_probe = parse(&with_object("mesh = \"cube\"\nmaterial = { kind = \"unlit\" }")).unwrap();
    assert!(!no_probe.objects[0].self_trace);
    let e = obj("sphere", "self = \"yes\"").unwrap_err().to_string();
    assert!(
        e.starts_with("scenes/t.toml:8:8: unknown self \"yes\", expected \"auto\", \"on\" or \"off\""),
        "{e}"
    );
}

#[test]
fn a_mirrors_probe_center_key_reads_auto_or_bounds_and_names_any_other_word() {
    let obj = |probe: &str| {
        parse(&with_object(&format!(
            "mesh = \"sphere\"\nmaterial = {{ kind = \"mirror\" }}\n[object.probe]\n{probe}"
        )))
    };
    let center = |probe: &str| obj(probe).unwrap().objects[0].probe_center;
    assert_eq!(center(""), ProbeCenter::Auto);
    assert_eq!(center("center = \"auto\""), ProbeCenter::Auto);
    assert_eq!(center("center = \"bounds\""), ProbeCenter::Bounds);
    let e = obj("center = \"middle\"").unwrap_err().to_string();
    assert!(
        e.starts_with("scenes/t.toml:8:10: unknown center \"middle\", expected \"auto\" or \"bounds\""),
        "{e}"
    );
}

/// Writes a float image (`.hdr` or `.exr`, by extension) of linear texels.
fn write_float_image(path: &Path, w: u32, h: u32, texel: impl Fn(u32, u32) -> [f32; 3]) {
    let img = image::Rgb32FImage::from_fn(w, h, |x, y| image::Rgb(texel(x, y)));
    image::DynamicImage::ImageRgb32F(img).save(path).unwrap();
}

#[test]
fn a_small_very_bright_sun_in_an_hdr_map_lights_as_its_whole_energy_says() {
    // A sky of radiance 0.5 and a sun of 2x2 texels at 20000 in a 1024x512
    // lat-long map: far above 1, and smaller than any grid but the image's
    // own. Placed on texels 4i, 4i+1 so that a 256x128 sampling grid of the
    // map (the projection before this test) misses it entirely.
    let (w, h, sun) = (1024u32, 512u32, 20000.0f32);
    let (sx, sy) = (4 * 100, 4 * 40);
    let dir = tempfile::tempdir().unwrap();
    for ext in ["hdr", "exr"] {
        let map = dir.path().join(format!("sun.{ext}"));
        write_float_image(&map, w, h, |x, y| {
            if (sx..sx + 2).contains(&x) && (sy..sy + 2).contains(&y) {
                [sun; 3]
            } else {
                [0.5; 3]
            }
        });
        let scene = dir.path().join("s.toml");
        std::fs::write(&scene, format!("{CAMERA}[environment]\nequirect = \"sun.{ext}\"\n")).unwrap();
        let s = Scene::load(&scene, &RenderOverrides::default()).unwrap();
        let Environment::Equirect(img) = &s.environment else {
            panic!("an equirect environment");
        };
        assert!(img.is_hdr(), "{ext}: read as linear floats");
        // Read back unclamped: within RGBE's 8-bit mantissa (1/256) and a
        // half float's 11 bits.
        let texel = img.texel(sx, sy);
        assert!(
            (texel.x - sun as f64).abs() <= sun as f64 / 200.0,
            "{ext}: the sun texel reads {texel}"
        );
        // The sun by its exact solid angle, independent of the projection:
        // two columns of 2 pi / w each, between the rows' polar angles.
        let (t0, t1) = (sy as f64 / h as f64 * PI, (sy + 2) as f64 / h as f64 * PI);
        let omega = 2.0 * (2.0 * PI / w as f64) * (t0.cos() - t1.cos());
        let theta = (sy + 1) as f64 / h as f64 * PI;
        let phi = ((sx + 1) as f64 / w as f64 - 0.5) * 2.0 * PI;
        let to_sun = DVec3::new(theta.sin() * phi.sin(), theta.cos(), -theta.sin() * phi.cos());
        let power = texel.x * omega; // irradiance of the sun face on
        for n in [
            to_sun,
            -to_sun,
            (to_sun + DVec3::Y * 0.5).normalize(),
            to_sun.any_orthonormal_vector(),
            DVec3::Y,
            DVec3::NEG_Y,
            DVec3::X,
        ] {
            // E / pi = sky (0.5 over the sky's share, the rest is the sun's
            // two texels) + the sun's power * max(n . s, 0) / pi.
            let want = 0.5 * (1.0 - omega / (4.0 * PI)) + power * n.dot(to_sun).max(0.0) / PI;
            let got = s.ambient.eval(n).x;
            // Order-2 SH smooths a point light: it is off by at most 0.094 of
            // the light's peak irradiance (at the terminator: 1/4 - 5/32), by
            // 0.0625 face on. Missing the sun is off by all of it.
            let band_limit = 0.094 * power / PI + 1e-3;
            assert!(
                (got - want).abs() <= band_limit,
                "{ext} at n = {n}: SH {got:.4}, integral {want:.4} (sun face on: {:.4})",
                power / PI
            );
        }
        let face_on = s.ambient.eval(to_sun).x;
        assert!(
            face_on > 0.5 + 0.9 * power / PI,
            "{ext}: the sun counts face on: {face_on}"
        );
    }
}

#[test]
fn hdr_faces_read_as_linear_and_kinds_or_bad_values_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let names = ["px", "nx", "py", "ny", "pz", "nz"];
    for (i, n) in names.iter().enumerate() {
        // Face i at radiance 10 * (i + 1), far above 1.
        write_float_image(&dir.path().join(format!("{n}.exr")), 8, 8, |_, _| {
            [10.0 * (i + 1) as f32; 3]
        });
    }
    image::RgbImage::from_pixel(8, 8, image::Rgb([255, 255, 255]))
        .save(dir.path().join("white.png"))
        .unwrap();
    let faces = |list: &[String]| {
        let list: Vec<String> = list.iter().map(|f| format!("\"{f}\"")).collect();
        let scene = dir.path().join("s.toml");
        std::fs::write(
            &scene,
            format!("{CAMERA}[environment]\nfaces = [{}]\n", list.join(", ")),
        )
        .unwrap();
        Scene::load(&scene, &RenderOverrides::default())
    };
    let mut list: Vec<String> = names.iter().map(|n| format!("{n}.exr")).collect();
    let s = faces(&list).unwrap();
    for (i, d) in [DVec3::X, DVec3::NEG_X, DVec3::Y, DVec3::NEG_Y, DVec3::Z, DVec3::NEG_Z]
        .into_iter()
        .enumerate()
    {
        assert_eq!(s.environment.radiance(d).x, 10.0 * (i + 1) as f64, "face {i}");
    }
    // The SH mean over the sphere: the faces' average radiance, 35, face
    // solid angles summing to 4 pi exactly.
    let mean = s.ambient.0[0].x / (0.282_095 * 4.0 * PI);
    assert!((mean - 35.0).abs() < 1e-4, "mean radiance {mean}");
    list[3] = "white.png".into();
    let e = faces(&list).unwrap_err().to_string();
    assert!(
        e.contains("white.png: cube face images must all be the same size and kind"),
        "{e}"
    );
    assert!(e.contains("8x8 HDR, this one 8x8 8-bit"), "{e}");
    // NaN and negative radiance name the file and the texel.
    write_float_image(&dir.path().join("nan.exr"), 8, 8, |x, y| {
        if (x, y) == (3, 5) {
            [0.0, f32::NAN, 0.0]
        } else {
            [1.0; 3]
        }
    });
    // (Radiance's RGBE cannot hold a negative value; OpenEXR can.)
    write_float_image(&dir.path().join("neg.exr"), 4, 2, |x, _| [1.0 - x as f32; 3]);
    for (file, want) in [
        ("nan.exr", "texel (3, 5) is [0.0, NaN, 0.0]"),
        ("neg.exr", "texel (2, 0)"),
    ] {
        let scene = dir.path().join("s.toml");
        std::fs::write(&scene, format!("{CAMERA}[environment]\nequirect = \"{file}\"\n")).unwrap();
        let e = refused(&scene);
        assert!(
            e.contains(file) && e.contains(want) && e.contains("must be finite and not negative"),
            "{e}"
        );
    }
    // A truncated HDR file is a decode error naming it.
    let bytes = std::fs::read(dir.path().join("px.exr")).unwrap();
    std::fs::write(dir.path().join("cut.exr"), &bytes[..bytes.len() / 2]).unwrap();
    let scene = dir.path().join("s.toml");
    std::fs::write(&scene, format!("{CAMERA}[environment]\nequirect = \"cut.exr\"\n")).unwrap();
    let e = refused(&scene);
    assert!(e.contains("cut.exr: cannot decode environment equirect image"), "{e}");
}

#[test]
fn exposure_and_tonemap_are_read_overridden_and_refused_when_absurd() {
    let d = parse(CAMERA).unwrap().render.display;
    assert_eq!(d, Display::default());
    assert_eq!(
        (d.exposure, d.tonemap),
        (0.0, ToneMap::Clamp),
        "the picture before tone mapping"
    );
    let s = parse(&format!("{CAMERA}[render]\nexposure = -1.5\ntonemap = \"aces\"\n")).unwrap();
    assert_eq!(
        s.render.display,
        Display {
            exposure: -1.5,
            tonemap: ToneMap::Aces
        }
    );
    let flags = RenderOverrides {
        exposure: Some(2.0),
        tonemap: Some("clamp".into()),
        ..Default::default()
    };
    let s = parse_with(
        &format!("{CAMERA}[render]\nexposure = -1.5\ntonemap = \"aces\"\n"),
        &flags,
    )
    .unwrap();
    assert_eq!(
        (s.render.display.exposure, s.render.display.tonemap),
        (2.0, ToneMap::Clamp)
    );
    let e = err(&format!("{CAMERA}[render]\ntonemap = \"reinhard\"\n"));
    assert!(
        e.starts_with("scenes/t.toml:5:11: unknown tonemap \"reinhard\", expected one of \"clamp\", \"aces\""),
        "{e}"
    );
    for bad in ["40.0", "nan", "-inf"] {
        let e = err(&format!("{CAMERA}[render]\nexposure = {bad}\n"));
        assert!(
            e.contains("exposure must be a number of stops from -32 to 32"),
            "{bad}: {e}"
        );
    }
    let flags = RenderOverrides {
        exposure: Some(f64::NAN),
        ..Default::default()
    };
    let e = parse_with(CAMERA, &flags).unwrap_err().to_string();
    assert!(e.contains("--exposure: exposure must be"), "{e}");
}

#[test]
fn an_obj_without_a_scene_material_takes_its_mtl_one_part_per_material() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/assets/checker.png"),
        dir.path().join("checker.png"),
    )
    .unwrap();
    std::fs::write(
        dir.path().join("parts.mtl"),
        "newmtl steel\nillum 3\nKs 0.9 0.8 0.7\n\
         newmtl glass\nillum 5\n\
         newmtl paint\nKd 0.2 0.4 0.6\nmap_Kd checker.png\nKs 0.5 0.5 0.5\n\
         newmtl glow\nKe 1.0 0.5 0.0\n",
    )
    .unwrap();
    let mut obj = String::from("mtllib parts.mtl\n");
    for (i, m) in ["steel", "glass", "paint", "glow"].iter().enumerate() {
        let x = i as f64 * 3.0;
        obj += &format!(
            "v {x} 0 0\nv {} 0 0\nv {x} 1 0\nusemtl {m}\nf {} {} {}\n",
            x + 1.0,
            3 * i + 1,
            3 * i + 2,
            3 * i + 3
        );
    }
    std::fs::write(dir.path().join("parts.obj"), obj).unwrap();
    let scene = dir.path().join("s.toml");
    let load = |object: &str| {
        std::fs::write(
            &scene,
            format!("{CAMERA}[[object]]\nname = \"thing\"\nmesh = \"parts.obj\"\n{object}"),
        )
        .unwrap();
        Scene::load(&scene, &RenderOverrides::default())
    };
    let s = load("").unwrap();
    let names: Vec<&str> = s.objects.iter().map(|o| o.name.as_str()).collect();
    assert_eq!(names, ["thing/steel", "thing/glass", "thing/paint", "thing/glow"]);
    let m: Vec<Material> = s.objects.iter().map(|o| o.material).collect();
    // illum 3: a mirror tinted Ks; illum 5: with Fresnel; Kd and map_Kd:
    // lambert; Ke: unlit.
    assert_eq!((m[0].kind, m[0].fresnel), (MaterialKind::Mirror, false));
    assert!((m[0].tint - DVec3::new(0.9, 0.8, 0.7)).length() < 1e-6);
    assert_eq!(
        (m[1].kind, m[1].fresnel, m[1].tint),
        (MaterialKind::Mirror, true, DVec3::ONE)
    );
    assert_eq!(m[2].kind, MaterialKind::Lambert);
    assert!((m[2].color - DVec3::new(0.2, 0.4, 0.6)).length() < 1e-6);
    assert!(m[2].texture.is_some() && s.textures.len() == 1, "map_Kd beside the OBJ");
    assert_eq!(m[3].kind, MaterialKind::Unlit);
    assert!((m[3].color - DVec3::new(1.0, 0.5, 0.0)).length() < 1e-6);
    // Each part is its own mesh: the steel one is the first triangle only.
    assert_eq!(s.meshes[s.objects[0].mesh].indices.len(), 3);
    assert!(s.objects[1].bounds.min.x >= 3.0 - 1e-9);
    // The scene's material overrides the file's: one object, one mesh, as
    // an OBJ always loaded.
    let s = load("material = { kind = \"unlit\" }\n").unwrap();
    assert_eq!(s.objects.len(), 1);
    assert_eq!(s.objects[0].name, "thing");
    assert_eq!(s.meshes[s.objects[0].mesh].indices.len(), 12);
    // [object.probe] goes to the mirror parts; no part a mirror: refused.
    let s = load("[object.probe]\nupdate = \"once\"\n").unwrap();
    assert_eq!(
        s.objects
            .iter()
            .filter(|o| o.probe_update != ProbeUpdate::default())
            .count(),
        2
    );
    let e = load("material = { kind = \"lambert\" }\n[object.probe]\nupdate = \"once\"\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("[object.probe] is for mirrors"), "{e}");
    // A name used twice is refused for the name given, parts or not.
    std::fs::write(
        &scene,
        format!("{CAMERA}[[object]]\nname = \"a\"\nmesh = \"parts.obj\"\n[[object]]\nname = \"a\"\nmesh = \"cube\"\nmaterial = {{ kind = \"unlit\" }}\n"),
    )
    .unwrap();
    let e = refused(&scene);
    assert!(e.contains("object name \"a\" is already used"), "{e}");
}

#[test]
fn a_gltf_mesh_brings_every_primitive_under_the_objects_transform() {
    let room = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/assets/gltf_room.gltf");
    let text = format!(
        "{CAMERA}[[object]]\nname = \"room\"\nmesh = \"{}\"\ntranslate = [10.0, 0.0, 0.0]\n",
        room.display()
    );
    let s = parse(&text).unwrap();
    let names: Vec<&str> = s.objects.iter().map(|o| o.name.as_str()).collect();
    assert_eq!(names, ["room/floor", "room/mirror cube", "room/red box", "room/lamp"]);
    // The node's transform in the mesh, the object's on top.
    let b = s.objects[1].bounds;
    assert!((b.min - DVec3::new(9.2, 0.2, -0.8)).length() < 1e-6, "{b:?}");
    assert!(s.lights.is_empty(), "a mesh brings no lights; [scene] gltf does");
    let text = format!("{text}material = {{ kind = \"lambert\" }}\n");
    let s = parse(&text).unwrap();
    assert!(
        s.objects.iter().all(|o| o.material.kind == MaterialKind::Lambert),
        "the scene's material wins"
    );
}

#[test]
fn a_sun_near_a_cube_faces_corner_lights_by_its_true_solid_angle() {
    // Six faces of 32, a 2x2-texel sun at 20000 near the +X face's corner,
    // where a texel covers a third of a centre texel's solid angle (equal
    // weights over-count it 3x there). The solid angle here is integrated
    // on the face plane, dA / (1 + s^2 + t^2)^(3/2), not by the loader's formula.
    let dir = tempfile::tempdir().unwrap();
    let (side, sx, sy, sun) = (32u32, 29u32, 1u32, 20000.0f32);
    let names = ["px", "nx", "py", "ny", "pz", "nz"];
    for (i, n) in names.iter().enumerate() {
        write_float_image(&dir.path().join(format!("{n}.exr")), side, side, |x, y| {
            let on = i == 0 && (sx..sx + 2).contains(&x) && (sy..sy + 2).contains(&y);
            [if on { sun } else { 0.5 }; 3]
        });
    }
    let list: Vec<String> = names.iter().map(|n| format!("\"{n}.exr\"")).collect();
    let scene = dir.path().join("s.toml");
    std::fs::write(
        &scene,
        format!("{CAMERA}[environment]\nfaces = [{}]\n", list.join(", ")),
    )
    .unwrap();
    let s = Scene::load(&scene, &RenderOverrides::default()).unwrap();
    let c = |i: u32| i as f64 / side as f64 * 2.0 - 1.0;
    let (n, mut omega, mut centroid) = (200, 0.0, DVec3::ZERO);
    for j in 0..n {
        for i in 0..n {
            let st = |a: u32, k: usize| c(a) + (c(a + 2) - c(a)) * (k as f64 + 0.5) / n as f64;
            let (u, v) = (st(sx, i), st(sy, j));
            let d_omega = (c(sx + 2) - c(sx)) * (c(sy + 2) - c(sy)) / (n * n) as f64 / (1.0 + u * u + v * v).powf(1.5);
            omega += d_omega;
            // +X face: texel (s, t) looks along (1, -t, -s) (Vulkan's table).
            centroid += DVec3::new(1.0, -v, -u).normalize() * d_omega;
        }
    }
    let to_sun = centroid.normalize();
    let power = half::f16::from_f32(sun).to_f64() * omega;
    for normal in [to_sun, -to_sun, to_sun.any_orthonormal_vector(), DVec3::X, DVec3::Y] {
        let want = 0.5 * (1.0 - omega / (4.0 * PI)) + power * normal.dot(to_sun).max(0.0) / PI;
        let got = s.ambient.eval(normal).x;
        assert!(
            (got - want).abs() <= 0.094 * power / PI + 1e-3,
            "at {normal}: SH {got:.4}, integral {want:.4}"
        );
    }
}

#[test]
fn gltf_node_transforms_nest_and_a_mirrored_node_keeps_its_triangles_facing_out() {
    // parent: translate (1, 2, 3), a quarter turn about +Y; child: scale
    // (2, 1, -1), a mirror. One triangle, no normals, its buffer a data URI.
    use std::io::Write as _;
    let mut bin = Vec::new();
    for v in [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0] {
        bin.write_all(&v.to_le_bytes()).unwrap();
    }
    let b64 = {
        const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
        bin.chunks(3)
            .flat_map(|c| {
                let n = (c[0] as u32) << 16 | (*c.get(1).unwrap_or(&0) as u32) << 8 | *c.get(2).unwrap_or(&0) as u32;
                (0..4).map(move |k| {
                    if k <= c.len() {
                        A[(n >> (18 - 6 * k) & 63) as usize] as char
                    } else {
                        '='
                    }
                })
            })
            .collect::<String>()
    };
    let h = std::f64::consts::FRAC_1_SQRT_2;
    let gltf = format!(
        r#"{{"asset": {{"version": "2.0"}}, "scene": 0, "scenes": [{{"nodes": [0]}}],
        "nodes": [{{"name": "parent", "translation": [1, 2, 3], "rotation": [0, {h}, 0, {h}], "children": [1]}},
                  {{"name": "child", "scale": [2, 1, -1], "mesh": 0}}],
        "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0}}, "material": 0}}]}}],
        "materials": [{{"name": "paint", "pbrMetallicRoughness": {{"metallicFactor": 0.0}}}}],
        "accessors": [{{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}}],
        "bufferViews": [{{"buffer": 0, "byteLength": 36}}],
        "buffers": [{{"byteLength": 36, "uri": "data:application/octet-stream;base64,{b64}"}}]}}"#
    );
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("t.gltf"), gltf).unwrap();
    let scene = dir.path().join("s.toml");
    std::fs::write(&scene, format!("{CAMERA}[scene]\ngltf = \"t.gltf\"\n")).unwrap();
    let s = Scene::load(&scene, &RenderOverrides::default()).unwrap();
    assert_eq!(s.objects.len(), 1);
    let mesh = &s.meshes[s.objects[0].mesh];
    let p = |i: u32| DVec3::from_array(mesh.vertices[mesh.indices[i as usize] as usize].position.map(f64::from));
    // T R S by hand: (1,0,0) -> (2,0,0) -> (0,0,-2) -> (1,2,1); (0,1,0) -> (1,3,3).
    let mut corners: Vec<[i64; 3]> = (0..3).map(|i| (p(i) * 1e5).round().as_i64vec3().to_array()).collect();
    corners.sort();
    assert_eq!(
        corners,
        [
            [100000, 200000, 100000],
            [100000, 200000, 300000],
            [100000, 300000, 300000]
        ]
    );
    // The local +Z face, mirrored by the scale and turned: it faces -X. The
    // winding was flipped with it, so the triangle's own normal agrees.
    let geometric = (p(1) - p(0)).cross(p(2) - p(0)).normalize();
    assert!((geometric - DVec3::NEG_X).length() < 1e-6, "winding gives {geometric}");
    for v in &mesh.vertices {
        let n = DVec3::from_array(v.normal.map(f64::from));
        assert!((n - DVec3::NEG_X).length() < 1e-6, "computed normal {n}");
    }
}

/// A glTF file of one triangle (positions, normals (1, 1, 0) / sqrt 2, UVs)
/// under `node` (JSON keys besides "mesh"), with `rest` (more top-level
/// JSON, each entry ending in a comma) and `material` (its JSON).
fn one_triangle_gltf(node: &str, material: &str, rest: &str) -> String {
    let mut bin = Vec::new();
    let h = std::f32::consts::FRAC_1_SQRT_2;
    for v in [
        0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, h, h, 0.0, h, h, 0.0, h, h, 0.0,
    ] {
        bin.extend(v.to_le_bytes());
    }
    for v in [0.0f32, 0.0, 1.0, 0.0, 0.0, 1.0] {
        bin.extend(v.to_le_bytes());
    }
    format!(
        r#"{{"asset": {{"version": "2.0"}}, "scene": 0, "scenes": [{{"nodes": [0]}}], {rest}
        "nodes": [{{"mesh": 0 {node}}}],
        "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2}}, "material": 0}}]}}],
        "materials": [{material}],
        "accessors": [{{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}},
                      {{"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC3"}},
                      {{"bufferView": 2, "componentType": 5126, "count": 3, "type": "VEC2"}}],
        "bufferViews": [{{"buffer": 0, "byteLength": 36}}, {{"buffer": 0, "byteOffset": 36, "byteLength": 36}},
                        {{"buffer": 0, "byteOffset": 72, "byteLength": 24}}],
        "buffers": [{{"byteLength": 96, "uri": "data:application/octet-stream;base64,{}"}}]}}"#,
        base64(&bin)
    )
}

#[test]
fn gltf_normals_take_the_inverse_transpose_and_what_no_toml_could_hold_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("s.toml");
    let load = |gltf: String| {
        std::fs::write(dir.path().join("t.gltf"), gltf).unwrap();
        std::fs::write(&scene, format!("{CAMERA}[scene]\ngltf = \"t.gltf\"\n")).unwrap();
        Scene::load(&scene, &RenderOverrides::default())
    };
    let paint = r#"{"pbrMetallicRoughness": {"metallicFactor": 0}}"#;
    // Scaled 2 along x, a normal (1, 1, 0) / sqrt 2 goes through the
    // inverse transpose, diag(1/2, 1, 1): (1/2, 1, 0) normalised, where the
    // scale itself would give (2, 1, 0).
    let s = load(one_triangle_gltf(r#", "scale": [2, 1, 1]"#, paint, "")).unwrap_or_else(|e| panic!("{e}"));
    let want = DVec3::new(0.5, 1.0, 0.0).normalize();
    for v in &s.meshes[s.objects[0].mesh].vertices {
        let n = DVec3::from_array(v.normal.map(f64::from));
        assert!((n - want).length() < 1e-5, "normal {n}, want {want}");
    }
    // A transform that overflows f32, and a light of negative colour.
    let e = load(one_triangle_gltf(r#", "translation": [1e39, 0, 0]"#, paint, ""))
        .unwrap_err()
        .to_string();
    assert!(e.contains("t.gltf") && e.contains("its transform is not finite"), "{e}");
    let lights = r#""extensionsUsed": ["KHR_lights_punctual"],
        "extensions": {"KHR_lights_punctual": {"lights": [{"type": "point", "color": [-1, 0, 0]}]}},"#;
    let e = load(one_triangle_gltf(
        r#", "extensions": {"KHR_lights_punctual": {"light": 0}}"#,
        paint,
        lights,
    ))
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("t.gltf") && e.contains("must be finite and not negative"),
        "{e}"
    );
    // A grey-and-alpha base colour image is read as grey, opaque.
    let png = {
        let img = image::GrayAlphaImage::from_pixel(2, 2, image::LumaA([100, 30]));
        let mut bytes = std::io::Cursor::new(Vec::new());
        img.write_to(&mut bytes, image::ImageFormat::Png).unwrap();
        format!("data:image/png;base64,{}", base64(bytes.get_ref()))
    };
    let textured = r#"{"pbrMetallicRoughness": {"metallicFactor": 0, "baseColorTexture": {"index": 0}}}"#;
    let images = format!(r#""textures": [{{"source": 0}}], "images": [{{"uri": "{png}"}}],"#);
    let s = load(one_triangle_gltf("", textured, &images)).unwrap_or_else(|e| panic!("{e}"));
    let t = &s.textures[s.objects[0].material.texture.expect("textured")];
    assert_eq!(
        &t.rgba8[..4],
        &[100, 100, 100, 255],
        "grey, not grey and alpha as red and green"
    );
}

#[test]
fn imported_values_no_toml_could_hold_are_refused_and_names_stay_unique() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("m.mtl"), "newmtl bad\nKd -1 0.5 0.5\n").unwrap();
    std::fs::write(
        dir.path().join("m.obj"),
        "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl bad\nf 1 2 3\n",
    )
    .unwrap();
    let scene = dir.path().join("s.toml");
    std::fs::write(&scene, format!("{CAMERA}[[object]]\nmesh = \"m.obj\"\n")).unwrap();
    let e = refused(&scene);
    assert!(
        e.contains("m.obj: material \"bad\": its colour [-1.0, 0.5, 0.5] must be finite and not negative"),
        "{e}"
    );
    // A TOML object named like a part of the imported scene.
    let room = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/assets/gltf_room.gltf");
    std::fs::write(
        &scene,
        format!(
            "[scene]\ngltf = \"{}\"\n[[object]]\nname = \"floor\"\nmesh = \"cube\"\nmaterial = {{ kind = \"unlit\" }}\n",
            room.display()
        ),
    )
    .unwrap();
    let e = refused(&scene);
    assert!(e.contains("object name \"floor\" is used twice"), "{e}");
}

/// Standard base64 with padding (RFC 4648), for glTF data URIs.
fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    bytes
        .chunks(3)
        .flat_map(|c| {
            let n = (c[0] as u32) << 16 | (*c.get(1).unwrap_or(&0) as u32) << 8 | *c.get(2).unwrap_or(&0) as u32;
            (0..4).map(move |k| {
                if k <= c.len() {
                    A[(n >> (18 - 6 * k) & 63) as usize] as char
                } else {
                    '='
                }
            })
        })
        .collect()
}

/// A glTF file of one triangle drawn by one primitive per entry of
/// `materials`, each material's base colour texture naming image
/// `materials[i]`, and one 2x2 PNG image (a data URI) per colour of `images`.
fn textured_triangle_gltf(images: &[[u8; 3]], materials: &[usize]) -> String {
    let mut bin = Vec::new();
    for v in [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0] {
        bin.extend(v.to_le_bytes());
    }
    for v in [0.0f32, 0.0, 1.0, 0.0, 0.0, 1.0] {
        bin.extend(v.to_le_bytes());
    }
    let png = |rgb: &[u8; 3]| {
        let img = image::RgbImage::from_pixel(2, 2, image::Rgb(*rgb));
        let mut bytes = std::io::Cursor::new(Vec::new());
        img.write_to(&mut bytes, image::ImageFormat::Png).unwrap();
        format!(r#"{{"uri": "data:image/png;base64,{}"}}"#, base64(bytes.get_ref()))
    };
    let join = |items: Vec<String>| items.join(", ");
    let primitives = join(
        (0..materials.len())
            .map(|m| format!(r#"{{"attributes": {{"POSITION": 0, "TEXCOORD_0": 1}}, "material": {m}}}"#))
            .collect(),
    );
    let material_list = join(
        materials
            .iter()
            .enumerate()
            .map(|(i, t)| {
                format!(
                    r#"{{"name": "m{i}", "pbrMetallicRoughness": {{"metallicFactor": 0, "baseColorTexture": {{"index": {t}}}}}}}"#
                )
            })
            .collect(),
    );
    let textures = join((0..images.len()).map(|i| format!(r#"{{"source": {i}}}"#)).collect());
    format!(
        r#"{{"asset": {{"version": "2.0"}}, "scene": 0, "scenes": [{{"nodes": [0]}}],
        "nodes": [{{"name": "tri", "mesh": 0}}],
        "meshes": [{{"primitives": [{primitives}]}}],
        "materials": [{material_list}],
        "textures": [{textures}],
        "images": [{}],
        "accessors": [{{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}},
                      {{"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC2"}}],
        "bufferViews": [{{"buffer": 0, "byteLength": 36}}, {{"buffer": 0, "byteOffset": 36, "byteLength": 24}}],
        "buffers": [{{"byteLength": 60, "uri": "data:application/octet-stream;base64,{}"}}]}}"#,
        join(images.iter().map(png).collect()),
        base64(&bin)
    )
}

#[test]
fn a_gltf_image_shared_by_two_materials_is_one_texture() {
    // Three primitives of one triangle: two materials whose base colour
    // textures name image 0, a third naming image 1.
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("t.gltf"),
        textured_triangle_gltf(&[[255, 0, 0], [0, 0, 255]], &[0, 0, 1]),
    )
    .unwrap();
    let scene = dir.path().join("s.toml");
    std::fs::write(
        &scene,
        "[camera]\neye = [0.0, 0.0, 3.0]\ntarget = [0.0, 0.0, 0.0]\n[scene]\ngltf = \"t.gltf\"\n",
    )
    .unwrap();
    let s = Scene::load(&scene, &RenderOverrides::default()).unwrap_or_else(|e| panic!("{e}"));
    let textures: Vec<Option<usize>> = s.objects.iter().map(|o| o.material.texture).collect();
    assert_eq!(s.objects.len(), 3);
    assert!(textures.iter().all(Option::is_some), "{textures:?}");
    assert_eq!(textures[0], textures[1], "one image, one texture");
    assert_ne!(textures[0], textures[2]);
    assert_eq!(s.textures.len(), 2, "two images, two textures");
}

#[test]
fn image_0_of_two_gltf_files_is_two_textures() {
    // Two files, each with one image, both its index 0: red in a.gltf, blue
    // in b.gltf. Keyed by the index alone they would share one texture.
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("a.gltf"), textured_triangle_gltf(&[[255, 0, 0]], &[0])).unwrap();
    std::fs::write(dir.path().join("b.gltf"), textured_triangle_gltf(&[[0, 0, 255]], &[0])).unwrap();
    let scene = dir.path().join("s.toml");
    let object = |name: &str| format!("[[object]]\nname = \"{name}\"\nmesh = \"{name}.gltf\"\n");
    std::fs::write(
        &scene,
        format!(
            "[camera]\neye = [0.0, 0.0, 3.0]\ntarget = [0.0, 0.0, 0.0]\n{}{}",
            object("a"),
            object("b")
        ),
    )
    .unwrap();
    let s = Scene::load(&scene, &RenderOverrides::default()).unwrap_or_else(|e| panic!("{e}"));
    let colour = |o: &Object| {
        let t = &s.textures[o.material.texture.expect("the file's texture")];
        t.rgba8[..3].to_vec()
    };
    assert_eq!(s.objects.len(), 2);
    assert_eq!(s.textures.len(), 2, "one texture per file's image");
    assert_eq!(colour(&s.objects[0]), [255, 0, 0]);
    assert_eq!(colour(&s.objects[1]), [0, 0, 255]);
}

#[test]
fn gltf_cameras_lights_defaults_and_part_names_follow_the_stated_rules() {
    // One triangle, used by a two-primitive mesh (the second primitive has
    // no material: the spec's default, metallic 1 and roughness 1) and by
    // two nodes of the same name; an orthographic camera before a
    // perspective one; a spot and a point light.
    let mut bin = Vec::new();
    for v in [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0] {
        bin.extend(v.to_le_bytes());
    }
    let gltf = format!(
        r#"{{"asset": {{"version": "2.0"}}, "scene": 0, "scenes": [{{"nodes": [0, 1, 2, 3, 4, 5]}}],
        "extensionsUsed": ["KHR_lights_punctual"],
        "extensions": {{"KHR_lights_punctual": {{"lights": [
            {{"type": "spot", "color": [1, 0.5, 0.25], "intensity": 2, "spot": {{}}}},
            {{"type": "point", "intensity": 3}}]}}}},
        "nodes": [{{"name": "twin", "mesh": 0}}, {{"name": "twin", "mesh": 0, "translation": [0, 0, -4]}},
                  {{"camera": 0, "translation": [9, 9, 9]}}, {{"camera": 1, "translation": [0, 1, 5]}},
                  {{"translation": [0, 3, 0], "extensions": {{"KHR_lights_punctual": {{"light": 0}}}}}},
                  {{"translation": [1, 3, 0], "extensions": {{"KHR_lights_punctual": {{"light": 1}}}}}}],
        "cameras": [{{"type": "orthographic", "orthographic": {{"xmag": 1, "ymag": 1, "znear": 0.1, "zfar": 10}}}},
                    {{"type": "perspective", "perspective": {{"yfov": 0.5, "znear": 0.1}}}}],
        "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0}}, "material": 0}}, {{"attributes": {{"POSITION": 0}}}}]}}],
        "materials": [{{"name": "paint", "pbrMetallicRoughness": {{"baseColorFactor": [0.5, 0.25, 1, 1], "metallicFactor": 0.2}}}}],
        "accessors": [{{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}}],
        "bufferViews": [{{"buffer": 0, "byteLength": 36}}],
        "buffers": [{{"byteLength": 36, "uri": "data:application/octet-stream;base64,{}"}}]}}"#,
        base64(&bin)
    );
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("t.gltf"), gltf).unwrap();
    let scene = dir.path().join("s.toml");
    let load = |camera: &str| {
        std::fs::write(&scene, format!("{camera}[scene]\ngltf = \"t.gltf\"\n")).unwrap();
        Scene::load(&scene, &RenderOverrides::default())
    };
    let s = load("").unwrap();
    let names: Vec<&str> = s.objects.iter().map(|o| o.name.as_str()).collect();
    assert_eq!(
        names,
        ["twin.0", "twin.1", "twin.0~2", "twin.1~2"],
        "node.primitive, a repeat numbered"
    );
    let (painted, default) = (s.objects[0].material, s.objects[1].material);
    assert_eq!(painted.kind, MaterialKind::Lambert, "metallic 0.2 is below 0.5");
    assert!((painted.color - DVec3::new(0.5, 0.25, 1.0)).length() < 1e-6);
    assert_eq!(
        (default.kind, default.roughness, default.fresnel),
        (MaterialKind::Mirror, 1.0, true)
    );
    assert_eq!(default.tint, DVec3::ONE, "the default base colour is white");
    assert!(
        (s.objects[2].bounds.min.z + 4.0).abs() < 1e-6,
        "the second node's translation"
    );
    // The orthographic camera is left out: the perspective one is used.
    assert_eq!(s.camera.eye, DVec3::new(0.0, 1.0, 5.0));
    assert!((s.camera.fov_y - 0.5f64.to_degrees()).abs() < 1e-4);
    // The spot light is a point light of colour x intensity.
    assert_eq!(s.lights.len(), 2);
    match s.lights[0] {
        Light::Point { position, intensity } => {
            assert_eq!(position, DVec3::new(0.0, 3.0, 0.0));
            assert!((intensity - DVec3::new(2.0, 1.0, 0.5)).length() < 1e-6, "{intensity}");
        }
        other => panic!("{other:?}"),
    }
    assert!(matches!(s.lights[1], Light::Point { intensity, .. } if intensity == DVec3::splat(3.0)));
    // A [camera] overrides the file's: its eye, target and (unset) field of
    // view, where the file's camera stands at (0, 1, 5) with yfov 0.5 rad.
    let s = load("[camera]\neye = [3.0, 2.0, 7.0]\ntarget = [0.0, 0.5, 0.0]\n").unwrap();
    assert_eq!(s.camera.eye, DVec3::new(3.0, 2.0, 7.0));
    assert_eq!(s.camera.target, DVec3::new(0.0, 0.5, 0.0));
    let default_fov = parse(CAMERA).unwrap().camera.fov_y;
    assert_eq!(
        s.camera.fov_y, default_fov,
        "the scene's default, not the file's 28.6 degrees"
    );
    assert!((default_fov - 0.5f64.to_degrees()).abs() > 1.0);
    // With no perspective camera and no [camera]: refused, saying so.
    let text = std::fs::read_to_string(dir.path().join("t.gltf")).unwrap();
    std::fs::write(dir.path().join("t.gltf"), text.replace(r#""camera": 1, "#, "")).unwrap();
    let e = load("").unwrap_err().to_string();
    assert!(
        e.contains("has no perspective camera: give the scene a [camera]"),
        "{e}"
    );
}
