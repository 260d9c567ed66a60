//! Self-reflection (issue 21): a concave mirror's reflected ray first meets
//! the mirror's own mesh (traced against an object-space BVH of it), and
//! goes to the probe only where it leaves the mirror. Where the pictures
//! should show it is worked out here on the CPU from the mesh and the
//! camera, independently of the renderer. All on the Vulkan device with
//! validation on.

mod common;
use common::*;
use cubeflect::metrics::compare;
use cubeflect::output::LinearImage;
use cubeflect::render::self_bvh;
use cubeflect::scene::{Environment, Lookup, RenderOverrides, Scene};
use glam::DVec3;

/// scenes/corner.toml (two mirror wings at a right angle, one mesh, in the
/// checkered room) without the ball and the box, so that nothing stands
/// between the wings or between them and the camera.
fn bare_corner(overrides: &RenderOverrides) -> Scene {
    let text = std::fs::read_to_string(repo().join("scenes/corner.toml")).unwrap();
    let cut = text
        .find("[[object]]\nname = \"yellow ball\"")
        .expect("the corner scene's ball");
    scene_text("corner.toml", &text[..cut], overrides)
}

fn small_with(bounces: i64, lookup: &str, no_self: bool) -> RenderOverrides {
    RenderOverrides {
        bounces: Some(bounces),
        lookup: Some(lookup.into()),
        no_self,
        ..small()
    }
}

/// A mesh's front faces in world space, for the tests' own rays.
struct WorldMesh {
    triangles: Vec<[DVec3; 3]>,
}

impl WorldMesh {
    fn of(scene: &Scene, name: &str) -> WorldMesh {
        let o = scene.objects.iter().find(|o| o.name == name).expect("the object");
        let mesh = &scene.meshes[o.mesh];
        let p = |i: u32| {
            o.object_to_world
                .transform_point3(DVec3::from_array(mesh.vertices[i as usize].position.map(f64::from)))
        };
        WorldMesh {
            triangles: mesh
                .indices
                .chunks_exact(3)
                .map(|t| [p(t[0]), p(t[1]), p(t[2])])
                .collect(),
        }
    }

    /// The nearest front face along o + t d (t > 0): t and its unit normal.
    fn hit(&self, o: DVec3, d: DVec3) -> Option<(f64, DVec3)> {
        let mut best: Option<(f64, DVec3)> = None;
        for [a, b, c] in &self.triangles {
            let (e1, e2) = (*b - *a, *c - *a);
            let n = e1.cross(e2);
            if d.dot(n) >= 0.0 {
                continue; // back-facing or edge-on
            }
            let pv = d.cross(e2);
            let det = e1.dot(pv);
            let tv = o - *a;
            let u = tv.dot(pv) / det;
            let qv = tv.cross(e1);
            let v = d.dot(qv) / det;
            let t = e2.dot(qv) / det;
            if u >= 0.0 && v >= 0.0 && u + v <= 1.0 && t > 1e-9 && best.is_none_or(|(bt, _)| t < bt) {
                best = Some((t, n.normalize()));
            }
        }
        best
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Path {
    /// The camera ray meets the mirror, and its reflection leaves it.
    Once,
    /// The reflection meets the mirror again.
    Twice,
}

/// Per pixel of the scene's camera, what its rays do at the mirror `name`:
/// None where five points across the pixel disagree (edges) or miss it.
fn paths(scene: &Scene, name: &str) -> Vec<Option<Path>> {
    let mesh = WorldMesh::of(scene, name);
    let camera = Pinhole::new(scene);
    let (w, h) = (scene.render.width, scene.render.height);
    let mut out = Vec::with_capacity((w * h) as usize);
    for y in 0..h {
        for x in 0..w {
            let mut seen = None;
            let mut agree = true;
            for (dx, dy) in [(0.5, 0.5), (0.15, 0.15), (0.85, 0.15), (0.15, 0.85), (0.85, 0.85)] {
                let d = camera.ray_through(x as f64 + dx, y as f64 + dy);
                let path = mesh.hit(camera.eye(), d).map(|(t, n)| {
                    let p = camera.eye() + d * t;
                    match mesh.hit(p + n * 1e-6, reflect(d, n)) {
                        Some(_) => Path::Twice,
                        None => Path::Once,
                    }
                });
                agree &= path.is_some() && (seen.is_none() || seen == path);
                seen = path;
            }
            out.push(seen.filter(|_| agree));
        }
    }
    out
}

fn largest_channel_difference(a: [f32; 3], b: [f32; 3]) -> f32 {
    (0..3).map(|c| (a[c] - b[c]).abs()).fold(0.0, f32::max)
}

fn pixels_on(paths: &[Option<Path>], which: Path) -> Vec<usize> {
    paths
        .iter()
        .enumerate()
        .filter(|(_, p)| **p == Some(which))
        .map(|(i, _)| i)
        .collect()
}

#[test]
fn the_corners_wings_show_each_other_exactly_where_the_rays_say() {
    // The probe alone cannot show a wing in the other (it is drawn
    // without the mirror): the pixels whose reflection meets the other wing
    // change when the mirror traces itself, and those whose reflection
    // leaves it stay the same, bit for bit. With "hybrid" what they show is
    // what lookup "trace" shows (which traces the scene's own tree). Hybrid
    // traces where its probe is too coarse (march.glsl's probe_too_coarse)
    // only where the mirror traces itself: without, a traced ray would show
    // the wing the rest of that picture leaves out. So the two are compared
    // with that test off (`texel_pixels = 0`), and checked to use it as said.
    let trace = render(&bare_corner(&small_with(8, "trace", false)));
    for lookup in ["infinite", "distance", "hybrid"] {
        let coarse_off = |no_self: bool| RenderOverrides {
            texel_pixels: Some(0.0),
            ..small_with(8, lookup, no_self)
        };
        let with = bare_corner(&coarse_off(false));
        let without = bare_corner(&coarse_off(true));
        if lookup == "hybrid" {
            let coarse = |no_self: bool| {
                let s = bare_corner(&small_with(8, lookup, no_self));
                frame_with(&s, s.render.lookup).lookups.traced_why[5]
            };
            let (self_on, self_off) = (coarse(false), coarse(true));
            // Measured: 280 and 0 (288 without self when the shader ignores
            // Draw.self_bvh.z, the flag that says so, before cone_after_self).
            eprintln!("traced for coarseness: {self_on} tracing itself, {self_off} not");
            // 280 with the cone carried past the mirror's hits on itself
            // (cone_after_self); 340 with it carried but not grown over the
            // path, 88 with it dropped there.
            assert!((240..320).contains(&self_on), "{self_on} traced for coarseness");
            assert_eq!(
                self_off, 0,
                "without its self trace the corner never traces for coarseness"
            );
        }
        let paths = paths(&with, "corner");
        let (once, twice) = (pixels_on(&paths, Path::Once), pixels_on(&paths, Path::Twice));
        assert!(
            once.len() > 300 && twice.len() > 300,
            "{} once, {} twice",
            once.len(),
            twice.len()
        );
        let (a, b) = (render(&with), render(&without));
        for &i in &once {
            assert_eq!(a.rgb[i], b.rgb[i], "{lookup}: pixel {i} reflects once and changed");
        }
        let changed = twice
            .iter()
            .filter(|&&i| largest_channel_difference(a.rgb[i], b.rgb[i]) > 0.02)
            .count();
        assert!(
            changed as f64 >= 0.95 * twice.len() as f64,
            "{lookup}: {changed} of {} pixels that see the other wing show it",
            twice.len()
        );
        if lookup == "hybrid" {
            // At a probe fine enough for the floor's checkers seen twice.
            let fine = RenderOverrides {
                cube_size: Some(256),
                ..small_with(8, lookup, false)
            };
            // Measured: the median pixel 1.3e-4 off, 90% within 1.5e-3; the
            // rest are the checkers' edges, which the probe's texels blur.
            let a = render(&bare_corner(&fine));
            let as_traced = twice
                .iter()
                .filter(|&&i| largest_channel_difference(a.rgb[i], trace.rgb[i]) < 0.01)
                .count();
            assert!(
                as_traced as f64 >= 0.9 * twice.len() as f64,
                "{as_traced} of {} pixels that see the other wing show what trace shows",
                twice.len()
            );
        }
    }
}

#[test]
fn a_ray_that_met_its_own_mirror_keeps_its_cone_and_the_corner_comes_within_a_db_of_trace() {
    // scenes/corner.toml as shipped, at 8 bounces, 160x120, ssaa 8, against
    // 256 spp (README, "Concave mirrors"): where a wing shows the other, its
    // rays go on to the checkered floor at a grazing angle, where the
    // probe's texels are wider than the pixels. Hybrid traces there
    // (march.glsl's probe_too_coarse) with the ray's cone carried past its
    // hits on the mirror itself (cone_after_self: exact for flat wings).
    // Measured: hybrid 46.35 dB in the mirror (19.3% traced), trace 46.35;
    // with the cone forgotten after a hit on itself (no test for those
    // rays) 43.41 dB and 13.9% traced.
    let o = RenderOverrides {
        width: Some(160),
        height: Some(120),
        ssaa: Some(8),
        cube_size: Some(256),
        bounces: Some(8),
        ..Default::default()
    };
    let scene = load(&repo().join("scenes/corner.toml"), &o);
    let (image, mask) = reference_in_mirrors(&device(), &scene, 256);
    let psnr = |lookup: Lookup| {
        let frame = frame_with(&scene, lookup);
        let p = compare(&frame.image().to_srgb8(), &image, Some(&mask)).unwrap().psnr;
        (p, frame.lookups.traced_fraction().unwrap_or(0.0))
    };
    let (hybrid, traced) = psnr(Lookup::Hybrid);
    let (trace, _) = psnr(Lookup::Trace);
    eprintln!("corner, ssaa 8: hybrid {hybrid:.2} dB ({traced:.4} traced), trace {trace:.2} dB");
    assert!(hybrid >= trace - 1.0, "hybrid {hybrid} dB against trace {trace}");
    // The share traced: 19.3% (13.9% with the cone forgotten; the same with
    // it carried but not grown, which the wings test catches).
    assert!((0.16..0.22).contains(&traced), "{traced} traced");
}

#[test]
fn a_hit_on_the_mirror_itself_spends_a_reflection_as_trace_does() {
    // With one bounce a ray that meets the other wing has no reflection
    // left: it shows the environment there, tinted by both wings, as
    // lookup "trace" counts it. With two it goes on to the room.
    let one = bare_corner(&small_with(1, "infinite", false));
    let Environment::Color(env) = one.environment else {
        panic!("the corner's environment is a colour")
    };
    let tint = one.objects.iter().find(|o| o.name == "corner").unwrap().material.tint;
    let expected = (tint * tint * env).as_vec3().to_array();
    let paths = paths(&one, "corner");
    let twice = pixels_on(&paths, Path::Twice);
    assert!(twice.len() > 300, "{}", twice.len());
    let images: Vec<(&str, LinearImage)> = vec![
        ("infinite, 1 bounce", render(&one)),
        (
            "hybrid, 1 bounce",
            render(&bare_corner(&small_with(1, "hybrid", false))),
        ),
        ("trace, 1 bounce", render(&bare_corner(&small_with(1, "trace", false)))),
    ];
    for (what, image) in &images {
        for &i in &twice {
            let d = largest_channel_difference(image.rgb[i], expected);
            assert!(d < 1e-4, "{what}: pixel {i} is {:?}, not {expected:?}", image.rgb[i]);
        }
    }
    let two = render(&bare_corner(&small_with(2, "infinite", false)));
    let room = twice
        .iter()
        .filter(|&&i| largest_channel_difference(two.rgb[i], expected) > 0.02)
        .count();
    assert!(
        room as f64 >= 0.95 * twice.len() as f64,
        "with two bounces {room} of {} pixels go on past the environment",
        twice.len()
    );
}

#[test]
fn what_stands_between_the_wings_hides_one_from_the_other() {
    // scenes/corner.toml as shipped: the ball and the box stand in front of
    // the wings. Where a reflection would meet the other wing but meets the
    // ball or the box first, the probe's answer stands: the pixel is what
    // it is without the self trace, bit for bit; where nothing stands in
    // the way, the other wing shows, as trace shows it: measured, of 4516
    // such pixels within 0.05 of trace, 3745 (distance) and 4191 (hybrid)
    // with the self trace, 223 and 224 without.
    for (lookup, near_trace_share) in [("distance", 0.78), ("hybrid", 0.88)] {
        let scene = |no_self| {
            let o = RenderOverrides {
                width: Some(320),
                height: Some(240),
                ..small_with(8, lookup, no_self)
            };
            load(&repo().join("scenes/corner.toml"), &o)
        };
        let (with, without) = (scene(false), scene(true));
        let corner = WorldMesh::of(&with, "corner");
        let box_mesh = WorldMesh::of(&with, "red box");
        let ball = with.objects.iter().find(|o| o.name == "yellow ball").unwrap();
        let (centre, radius) = (ball.bounds.center(), (ball.bounds.max.x - ball.bounds.min.x) * 0.5);
        let camera = Pinhole::new(&with);
        let (mut hidden, mut open) = (Vec::new(), Vec::new());
        for y in 0..with.render.height {
            for x in 0..with.render.width {
                let d = camera.ray(x, y);
                let Some((t, n)) = corner.hit(camera.eye(), d) else {
                    continue;
                };
                // Only the mirror's own pixels, clear of the ball's rim (a
                // ray in reach of it either way is left out).
                let p = camera.eye() + d * t;
                let r = reflect(d, n);
                let (o, grow) = (p + n * 1e-6, 1.05);
                let to_ball = hit_sphere(camera.eye(), d, centre, radius * grow);
                if to_ball.is_some_and(|tb| tb < t) || box_mesh.hit(camera.eye(), d).is_some_and(|(tb, _)| tb < t) {
                    continue;
                }
                let Some((t_self, _)) = corner.hit(o, r) else {
                    continue;
                };
                // Well inside the ball (or the box) and well short of the
                // wing: hidden; clear of a grown ball and of the box: open.
                // Rays near the ball's rim are neither.
                let i = (y * with.render.width + x) as usize;
                let in_box = box_mesh.hit(o, r).is_some_and(|(tb, _)| tb < t_self);
                if in_box && box_mesh.hit(o, r).is_some_and(|(tb, _)| tb < t_self * 0.9)
                    || hit_sphere(o, r, centre, radius * 0.9).is_some_and(|tb| tb < t_self * 0.9)
                {
                    hidden.push(i);
                } else if !in_box && hit_sphere(o, r, centre, radius * 1.1).is_none_or(|tb| tb > t_self) {
                    open.push(i);
                }
            }
        }
        assert!(hidden.len() > 60, "{lookup}: {} pixels", hidden.len());
        let (a, b) = (render(&with), render(&without));
        let same = hidden.iter().filter(|&&i| a.rgb[i] == b.rgb[i]).count();
        assert!(
            same as f64 >= 0.95 * hidden.len() as f64,
            "{lookup}: {same} of the {} pixels whose other wing is hidden keep the probe's answer",
            hidden.len()
        );
        let shown = open
            .iter()
            .filter(|&&i| largest_channel_difference(a.rgb[i], b.rgb[i]) > 0.02)
            .count();
        assert!(
            open.len() > 300 && shown as f64 >= 0.9 * open.len() as f64,
            "{lookup}: {shown} of the {} pixels whose other wing is in sight show it",
            open.len()
        );
        // And what they show is what a ray sees: against lookup "trace"
        // (which traces the whole scene, the corner included), the open
        // pixels with the self trace against those without it.
        let mut traced_scene = scene(false);
        traced_scene.render.lookup = cubeflect::scene::Lookup::Trace;
        let t = render(&traced_scene);
        let near_trace = |img: &LinearImage| {
            open.iter()
                .filter(|&&i| largest_channel_difference(img.rgb[i], t.rgb[i]) <= 0.05)
                .count()
        };
        let (with_near, without_near) = (near_trace(&a), near_trace(&b));
        eprintln!(
            "{lookup}: of {} open pixels within 0.05 of trace: {with_near} with the self trace, {without_near} without",
            open.len()
        );
        assert!(
            with_near as f64 >= near_trace_share * open.len() as f64,
            "{lookup}: {with_near} of the {} pixels whose other wing is in sight show what trace shows",
            open.len()
        );
    }
}

/// A mirror ball that shows the inside of the wings (and the red box they
/// reflect in each other), seen from beside the corner.
const BALL_AND_CORNER: &str = r#"
[camera]
eye = [1.6, 0.6, 0.8]
target = [0.0, 0.0, 3.0]
fov_y = 45.0

[render]
bounces = 4

[environment]
color = [0.3, 0.35, 0.45]

[[light]]
kind = "point"
position = [0.0, 3.0, 2.0]
intensity = 6.0

[[object]]
name = "floor"
mesh = "plane"
translate = [0.0, -0.9, 0.0]
scale = 6.0
material = { kind = "lambert", texture = "assets/checker.png", color = [0.8, 0.8, 0.8] }

[[object]]
name = "corner"
mesh = "assets/corner.obj"
scale = 1.2
material = { kind = "mirror", tint = [0.95, 0.95, 0.95] }

[[object]]
name = "ball"
mesh = "sphere"
translate = [0.0, 0.0, 3.0]
scale = 0.8
material = { kind = "mirror", tint = [0.9, 0.9, 0.9] }

[[object]]
name = "red box"
mesh = "cube"
translate = [-0.3, -0.6, 1.2]
scale = 0.3
material = { kind = "lambert", color = [0.85, 0.15, 0.1] }
"#;

#[test]
fn a_concave_mirror_seen_in_another_mirror_sees_itself_there() {
    // The ball's probe faces draw the corner, which traces itself there
    // too, so the ball's own pixels change with the corner's
    // self-reflection (the ball is convex and traces nothing of itself).
    // Four bounces: camera, ball, one wing, the other, then the room.
    let scene = |no_self| {
        scene_text(
            "ball_and_corner.toml",
            BALL_AND_CORNER,
            &small_with(4, "distance", no_self),
        )
    };
    let (with, without) = (scene(false), scene(true));
    let ball = with.objects.iter().find(|o| o.name == "ball").unwrap();
    assert!(!ball.self_trace, "a sphere cannot see itself");
    let (centre, radius) = (ball.bounds.center(), (ball.bounds.max.x - ball.bounds.min.x) * 0.5);
    let camera = Pinhole::new(&with);
    let (a, b) = (render(&with), render(&without));
    let (mut ball_pixels, mut changed) = (0, 0);
    for y in 0..with.render.height {
        for x in 0..with.render.width {
            if hit_sphere(camera.eye(), camera.ray(x, y), centre, radius * 0.98).is_none() {
                continue;
            }
            let i = (y * with.render.width + x) as usize;
            ball_pixels += 1;
            changed += usize::from(largest_channel_difference(a.rgb[i], b.rgb[i]) > 0.02);
        }
    }
    assert!(ball_pixels > 3000, "{ball_pixels}");
    assert!(
        changed > 80,
        "{changed} of the ball's {ball_pixels} pixels show the corner's self-reflection"
    );
}

#[test]
fn a_concave_mirror_in_a_probe_spends_what_its_depth_leaves() {
    // Two bounces: camera, ball, one wing, and at the other wing no
    // reflection is left, as trace counts it (the corner is two deep, in
    // the ball's probe): those pixels show the environment tinted by the
    // ball and twice by the corner, whatever lies beyond the second wing
    // (the pixels checked are those where the floor or the box lies
    // beyond it). Worked out by rays the test casts; the ball looks its
    // probe up by distance, exact away from edges.
    let o = RenderOverrides {
        width: Some(320),
        height: Some(240),
        ..small_with(2, "distance", false)
    };
    let scene = scene_text("ball_and_corner.toml", BALL_AND_CORNER, &o);
    let Environment::Color(env) = scene.environment else {
        panic!("a colour environment")
    };
    let tint = |name: &str| scene.objects.iter().find(|o| o.name == name).unwrap().material.tint;
    let expected = (tint("ball") * tint("corner") * tint("corner") * env)
        .as_vec3()
        .to_array();
    let ball = scene.objects.iter().find(|o| o.name == "ball").unwrap();
    let (centre, radius) = (ball.bounds.center(), (ball.bounds.max.x - ball.bounds.min.x) * 0.5);
    let corner = WorldMesh::of(&scene, "corner");
    let others = [WorldMesh::of(&scene, "floor"), WorldMesh::of(&scene, "red box")];
    let blocked = |o: DVec3, d: DVec3, t: f64| others.iter().any(|m| m.hit(o, d).is_some_and(|(u, _)| u < t));
    // Camera, ball, wing, wing, with nothing else on the way.
    let camera = Pinhole::new(&scene);
    let path = |px: f64, py: f64| -> bool {
        let d = camera.ray_through(px, py);
        let Some(t) = hit_sphere(camera.eye(), d, centre, radius * 0.98) else {
            return false;
        };
        let p = camera.eye() + d * t;
        let n = (p - centre).normalize();
        let r = reflect(d, n);
        let Some((t1, n1)) = corner.hit(p + n * 1e-6, r) else {
            return false;
        };
        let p1 = p + r * t1;
        let r1 = reflect(r, n1);
        let Some((t2, n2)) = corner.hit(p1 + n1 * 1e-6, r1) else {
            return false;
        };
        // Beyond the second wing the floor or the box: with a reflection
        // more to spend the pixel would show it, not the environment.
        let p2 = p1 + r1 * t2;
        let beyond = blocked(p2 + n2 * 1e-6, reflect(r1, n2), f64::INFINITY);
        beyond && !blocked(p, r, t1) && !blocked(p1, r1, t2) && !blocked(camera.eye(), d, t)
    };
    let image = render(&scene);
    let (w, h) = (scene.render.width, scene.render.height);
    let mut checked = Vec::new();
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let all =
                (-1..=1).all(|dy| (-1..=1).all(|dx| path((x as i64 + dx) as f64 + 0.5, (y as i64 + dy) as f64 + 0.5)));
            if all {
                checked.push((y * w + x) as usize);
            }
        }
    }
    assert!(checked.len() > 30, "{} pixels", checked.len());
    let right = checked
        .iter()
        .filter(|&&i| largest_channel_difference(image.rgb[i], expected) < 2e-3)
        .count();
    assert!(
        right as f64 >= 0.9 * checked.len() as f64,
        "{right} of {} pixels show {expected:?}: {:?}",
        checked.len(),
        checked.iter().take(8).map(|&i| image.rgb[i]).collect::<Vec<_>>()
    );
}

#[test]
fn a_convex_mirror_told_to_trace_itself_draws_the_same_picture() {
    // The sphere never meets itself: forcing the self trace (`self = "on"`)
    // on the default scene's mirror ball changes no pixel, and left to
    // "auto" the scene builds no self BVH at all.
    let o = RenderOverrides {
        lookup: Some("hybrid".into()),
        ..small()
    };
    let auto = load(&repo().join("scenes/default.toml"), &o);
    assert!(self_bvh::build(&auto).is_none(), "a convex mirror builds no tree");
    let mut on = auto.clone();
    for o in on.objects.iter_mut().filter(|o| o.self_sight.is_some()) {
        o.self_trace = true;
    }
    assert!(self_bvh::build(&on).is_some());
    let (a, b) = (render(&auto), render(&on));
    assert!(
        a.rgb == b.rgb,
        "the pictures differ (by {}/255 at most)",
        max_difference(&a, &b)
    );
}
