//! Single-pass strategies against per-face, and mirror-in-mirror bounces: what
//! each bounce count means, stopping early, and stability at 32 bounces. All on
//! the Vulkan device with validation on.

mod common;
use common::*;
use cubeflect::output::LinearImage;
use cubeflect::scene::{RenderOverrides, Scene};
use glam::DVec3;

fn with(overrides: RenderOverrides) -> RenderOverrides {
    RenderOverrides { ..overrides }
}

#[test]
fn every_strategy_draws_the_same_picture() {
    // Per channel at most 1/255 apart, on every shipped scene. Measured on
    // lavapipe (Mesa 25.0.7): 0, the three are bit-identical.
    let mut worst = 0u8;
    for entry in std::fs::read_dir(repo().join("scenes")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        let render_with = |strategy: &str| {
            let o = RenderOverrides {
                strategy: Some(strategy.into()),
                bounces: Some(2),
                ..small()
            };
            render(&load(&path, &o)).to_srgb8()
        };
        let reference = render_with("per-face");
        for strategy in ["multiview", "layered"] {
            let other = render_with(strategy);
            for (a, b) in reference.pixels().zip(other.pixels()) {
                for c in 0..3 {
                    worst = worst.max(a[c].abs_diff(b[c]));
                }
            }
            assert!(
                worst <= 1,
                "{} with {strategy}: a channel differs by {worst}/255",
                path.display()
            );
        }
    }
}

/// The cubemap algorithm's answer for one camera ray, worked out analytically on
/// spheres: a mirror pixel looks its reflected direction up in its probe, which
/// saw the scene from the mirror's centre without the mirror; a mirror seen with
/// no bounce left shows the environment.
struct Spheres {
    balls: Vec<(DVec3, f64, [f64; 3])>,
    env: [f64; 3],
}

impl Spheres {
    fn nearest(&self, origin: DVec3, dir: DVec3, skip: Option<usize>) -> Option<(usize, f64)> {
        let mut best = None;
        for (i, (c, r, _)) in self.balls.iter().enumerate() {
            if Some(i) == skip {
                continue;
            }
            if let Some(t) = hit_sphere(origin, dir, *c, *r) {
                if best.is_none_or(|(_, bt)| t < bt) {
                    best = Some((i, t));
                }
            }
        }
        best
    }

    /// Radiance along `dir` from `origin`; `left` reflections remain.
    fn shade(&self, origin: DVec3, dir: DVec3, skip: Option<usize>, left: u32) -> [f64; 3] {
        let Some((i, t)) = self.nearest(origin, dir, skip) else {
            return self.env;
        };
        let (c, _, tint) = self.balls[i];
        if left == 0 {
            return std::array::from_fn(|k| tint[k] * self.env[k]);
        }
        let n = (origin + dir * t - c).normalize();
        let inner = self.shade(c, reflect(dir, n), Some(i), left - 1);
        std::array::from_fn(|k| tint[k] * inner[k])
    }
}

const FACING: &str = r#"
    [camera]
    eye = [0.6, 0.9, 5.5]
    target = [0.0, 0.0, 0.0]
    fov_y = 38.0
    [render]
    width = 200
    height = 150
    cube_size = 256
    [environment]
    color = [0.9, 0.9, 0.9]
    [[object]]
    name = "red mirror"
    mesh = "sphere"
    translate = [-1.5, 0.0, 0.0]
    scale = 1.2
    material = { kind = "mirror", tint = [1.0, 0.5, 0.5] }
    [[object]]
    name = "blue mirror"
    mesh = "sphere"
    translate = [1.5, 0.0, 0.0]
    scale = 1.2
    material = { kind = "mirror", tint = [0.5, 0.5, 1.0] }
"#;

fn facing(bounces: i64) -> Scene {
    scene_text(
        "facing.toml",
        FACING,
        &RenderOverrides {
            bounces: Some(bounces),
            ..Default::default()
        },
    )
}

#[test]
fn each_bounce_adds_one_level_of_mirror_in_mirror() {
    let model = Spheres {
        balls: vec![
            (DVec3::new(-1.5, 0.0, 0.0), 1.2, [1.0, 0.5, 0.5]),
            (DVec3::new(1.5, 0.0, 0.0), 1.2, [0.5, 0.5, 1.0]),
        ],
        env: [0.9; 3],
    };
    let mut images: Vec<LinearImage> = Vec::new();
    for bounces in 0..=3u32 {
        let scene = facing(bounces as i64);
        let cam = Pinhole::new(&scene);
        let image = render(&scene);
        let expect = |x: u32, y: u32| model.shade(cam.eye(), cam.ray(x, y), None, bounces);
        let (mut checked, mut wrong) = (0usize, Vec::new());
        for y in 2..image.height - 2 {
            for x in 2..image.width - 2 {
                // Only where the answer is the same two pixels around.
                let e = expect(x, y);
                if [(2, 0), (-2, 0), (0, 2), (0, -2)]
                    .iter()
                    .any(|&(dx, dy)| expect((x as i32 + dx) as u32, (y as i32 + dy) as u32) != e)
                {
                    continue;
                }
                let got = image.pixel(x, y);
                checked += 1;
                if (0..3).any(|k| (got[k] as f64 - e[k]).abs() > 0.02) {
                    wrong.push((x, y, got, e));
                }
            }
        }
        assert!(checked > 20_000, "bounces {bounces}: {checked} pixels checked");
        assert!(
            wrong.len() * 1000 < checked,
            "bounces {bounces}: {} of {checked} pixels off, e.g. {:?}",
            wrong.len(),
            wrong.iter().step_by(20).collect::<Vec<_>>()
        );
        images.push(image);
    }
    // The mirror-in-mirror visibly deepens: each bounce changes a region of the
    // picture, a smaller one each time (the next nested disc).
    let changed = |a: &LinearImage, b: &LinearImage| {
        a.rgb
            .iter()
            .zip(&b.rgb)
            .filter(|(p, q)| (0..3).any(|k| (p[k] - q[k]).abs() > 0.05))
            .count()
    };
    let steps: Vec<usize> = images.windows(2).map(|w| changed(&w[0], &w[1])).collect();
    assert!(
        steps[0] > steps[1] && steps[1] > steps[2] && steps[2] > 0,
        "pixels changed per bounce: {steps:?}"
    );
}

#[test]
fn a_single_reflector_renders_one_round_whatever_the_bounces() {
    let path = repo().join("scenes/default.toml");
    let one = load(&path, &small());
    let many = load(
        &path,
        &RenderOverrides {
            bounces: Some(18),
            ..small()
        },
    );
    let device = device();
    let mut renderer = cubeflect::render::Renderer::new(&device, &many).unwrap();
    let frame = renderer.render(&many).unwrap();
    assert_eq!(frame.rounds.run, 1);
    assert!(
        frame.rounds.reason.contains("a single reflector"),
        "{}",
        frame.rounds.reason
    );
    // Against all 18 rounds actually rendered (--no-skip renders every round
    // bounces asks for).
    let mut all = many.clone();
    all.render.no_skip = true;
    let mut renderer = cubeflect::render::Renderer::new(&device, &all).unwrap();
    let every = renderer.render(&all).unwrap();
    device.check_validation().unwrap();
    assert_eq!(every.rounds.run, 18, "{:?}", every.rounds);
    assert_eq!(
        frame.image().rgb,
        every.image().rgb,
        "18 rendered rounds of one mirror look like 1"
    );
    assert_eq!(frame.image().rgb, render(&one).rgb, "and like bounces = 1");
}

#[test]
fn converge_stops_the_rounds_once_nothing_changes() {
    let scene = scene_text(
        "facing.toml",
        FACING,
        &RenderOverrides {
            bounces: Some(32),
            converge: Some(1e-3),
            cube_size: Some(64),
            ..Default::default()
        },
    );
    let device = device();
    let mut renderer = cubeflect::render::Renderer::new(&device, &scene).unwrap();
    let frame = renderer.render(&scene).unwrap();
    device.check_validation().unwrap();
    let r = &frame.rounds;
    assert_eq!(r.planned, 32);
    assert!(r.run >= 2 && r.run < 32, "{r:?}");
    assert!(r.changes.last().is_some_and(|&c| c <= 1e-3), "{r:?}");
    assert!(
        r.changes.first().is_some_and(|&c| c > 1e-3),
        "the second round did change something: {r:?}"
    );
    assert!(
        r.reason.starts_with(&format!("converged after {} round(s)", r.run)),
        "{}",
        r.reason
    );
    // What it stopped at is, to the eye, what all 32 rounds give.
    let full = render(&scene_text(
        "facing.toml",
        FACING,
        &RenderOverrides {
            bounces: Some(32),
            cube_size: Some(64),
            ..Default::default()
        },
    ));
    let early = frame.image();
    let worst = early
        .rgb
        .iter()
        .zip(&full.rgb)
        .flat_map(|(a, b)| (0..3).map(move |k| (a[k] - b[k]).abs()))
        .fold(0.0f32, f32::max);
    assert!(worst < 0.01, "converged picture differs from 32 rounds by {worst}");
}

#[test]
fn thirty_two_bounces_between_untinted_mirrors_stay_finite() {
    let text = FACING
        .replace("tint = [1.0, 0.5, 0.5]", "tint = [1.0, 1.0, 1.0]")
        .replace("tint = [0.5, 0.5, 1.0]", "tint = [1.0, 1.0, 1.0]");
    let scene = scene_text(
        "facing.toml",
        &text,
        &with(RenderOverrides {
            bounces: Some(32),
            cube_size: Some(64),
            ..Default::default()
        }),
    );
    let (device, renderer, image) = render_with_renderer(&scene);
    assert_eq!(renderer.plan().rounds.len(), 32);
    assert!(
        image
            .rgb
            .iter()
            .flatten()
            .all(|v| v.is_finite() && (0.0..=1.0).contains(v)),
        "non-finite or out-of-range output"
    );
    for p in 0..2 {
        let faces = renderer.read_probe(p).unwrap();
        assert!(
            faces.iter().flatten().all(|v| v.is_finite()),
            "probe {p} holds NaN or Inf"
        );
        // A tint-1 mirror reflecting a 0.9 environment can only ever show 0.9
        // (alpha holds distances, the sky's the largest half float).
        let max = faces
            .iter()
            .flat_map(|f| f.chunks_exact(4).flat_map(|t| t[..3].to_vec()))
            .fold(0.0f32, f32::max);
        assert!(max <= 1.0, "probe {p} grew to {max}");
    }
    device.check_validation().unwrap();
}
