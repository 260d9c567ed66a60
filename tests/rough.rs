//! Rough mirrors and Fresnel (issue 12, first part): the scene keys, the
//! reference's GGX sampling against a numerical integral the test does
//! itself, Schlick's Fresnel on perfect mirrors in the rasterizer and the
//! reference against the formula, and roughness 0 leaving every picture as
//! it was. On the Vulkan device with validation on.

mod common;
use common::*;
use cubeflect::output::LinearImage;
use cubeflect::scene::{RenderOverrides, Scene};
use glam::DVec3;
use std::f64::consts::PI;

/// A unit mirror sphere seen from 4 units away in a white environment.
fn sphere_scene(size: u32, material: &str) -> Scene {
    let text = format!(
        r#"
        [camera]
        eye = [0.0, 0.0, 4.0]
        target = [0.0, 0.0, 0.0]
        fov_y = 34.0
        [render]
        width = {size}
        height = {size}
        bounces = 1
        [environment]
        color = [1.0, 1.0, 1.0]
        [[object]]
        mesh = "sphere"
        material = {{ kind = "mirror", {material} }}
    "#
    );
    scene_text("sphere.toml", &text, &RenderOverrides::default())
}

fn schlick(f0: f64, cos: f64) -> f64 {
    f0 + (1.0 - f0) * (1.0 - cos.clamp(0.0, 1.0)).powi(5)
}

/// GGX's distribution of normals at cosine `c` from the normal.
fn ggx_d(c: f64, alpha: f64) -> f64 {
    let a2 = alpha * alpha;
    let k = c * c * (a2 - 1.0) + 1.0;
    a2 / (PI * k * k)
}

/// Separable Smith masking for GGX at cosine `c`.
fn smith_g1(c: f64, alpha: f64) -> f64 {
    let tan2 = (1.0 - c * c).max(0.0) / (c * c);
    2.0 / (1.0 + (1.0 + alpha * alpha * tan2).sqrt())
}

/// The directional albedo of a GGX conductor seen at cosine `mu`: the
/// integral over the hemisphere of F D G1(wo) G1(wi) / (4 mu), by the
/// midpoint rule on a 300 x 600 grid of (theta, phi).
fn albedo(mu: f64, alpha: f64, f0: f64, fresnel: bool) -> f64 {
    let wo = DVec3::new((1.0 - mu * mu).sqrt(), 0.0, mu);
    let (nt, np) = (300, 600);
    let (dt, dp) = (0.5 * PI / nt as f64, 2.0 * PI / np as f64);
    let g_o = smith_g1(mu, alpha);
    let mut sum = 0.0;
    for i in 0..nt {
        let t = (i as f64 + 0.5) * dt;
        let (st, ct) = t.sin_cos();
        for j in 0..np {
            let (sp, cp) = ((j as f64 + 0.5) * dp).sin_cos();
            let wi = DVec3::new(st * cp, st * sp, ct);
            let h = (wo + wi).normalize();
            let f = if fresnel { schlick(f0, wo.dot(h)) } else { f0 };
            sum += f * ggx_d(h.z, alpha) * g_o * smith_g1(ct, alpha) / (4.0 * mu) * st;
        }
    }
    sum * dt * dp
}

/// `albedo` tabulated over mu in [0.25, 1] and interpolated linearly.
struct AlbedoTable {
    values: Vec<f64>,
}

const MU_MIN: f64 = 0.25;
const TABLE: usize = 48;

impl AlbedoTable {
    fn new(alpha: f64, f0: f64, fresnel: bool) -> AlbedoTable {
        let values = (0..=TABLE)
            .map(|i| albedo(MU_MIN + (1.0 - MU_MIN) * i as f64 / TABLE as f64, alpha, f0, fresnel))
            .collect();
        AlbedoTable { values }
    }

    fn at(&self, mu: f64) -> f64 {
        let x = (mu - MU_MIN) / (1.0 - MU_MIN) * TABLE as f64;
        let i = (x.floor() as usize).min(TABLE - 1);
        let f = x - i as f64;
        self.values[i] * (1.0 - f) + self.values[i + 1] * f
    }
}

/// Checks `image` against the test's integral: every pixel `expected`
/// judges (None: not judged) within `per_pixel(expected)` in each channel,
/// and their sum within `mean` of the expected sum (relative). Returns how
/// many pixels were judged.
fn compare_to_integral(
    image: &LinearImage,
    expected: impl Fn(u32, u32) -> Option<[f64; 3]>,
    per_pixel: impl Fn(f64) -> f64,
    mean: f64,
    what: &str,
) -> usize {
    let (mut got, mut want, mut pixels) = ([0.0; 3], [0.0; 3], 0);
    for y in 0..image.height {
        for x in 0..image.width {
            let Some(e) = expected(x, y) else { continue };
            let p = image.pixel(x, y);
            for c in 0..3 {
                assert!(
                    (p[c] as f64 - e[c]).abs() < per_pixel(e[c]),
                    "{what} ({x}, {y}) channel {c}: {} against {}",
                    p[c],
                    e[c]
                );
                got[c] += p[c] as f64;
                want[c] += e[c];
            }
            pixels += 1;
        }
    }
    for c in 0..3 {
        let rel = (got[c] - want[c]).abs() / want[c];
        assert!(
            rel < mean,
            "{what}, channel {c}: mean {} against the integral's {} ({:.2}% off)",
            got[c] / pixels as f64,
            want[c] / pixels as f64,
            rel * 100.0
        );
    }
    pixels
}

#[test]
fn the_albedo_integral_is_right_where_it_is_known() {
    // A sanity check of the test's own integral: with roughness near 0 the
    // lobe is a delta, so the albedo is F at the view angle (G1 -> 1).
    for mu in [0.4, 0.7, 1.0] {
        let e = albedo(mu, 0.02, 0.3, true);
        assert!((e - schlick(0.3, mu)).abs() < 5e-3, "mu {mu}: {e}");
    }
    // Over the hemisphere of microfacet normals, D(h) cos(h) integrates to 1,
    // and so does the visible-normal density G1(wo) max(wo.h, 0) D(h) / mu:
    // the identity that defines Smith's G1, checking this file's D and G1.
    let (nt, np) = (400, 400);
    let (dt, dp) = (0.5 * PI / nt as f64, 2.0 * PI / np as f64);
    for alpha in [0.09, 0.36, 1.0] {
        for mu in [0.3f64, 0.7, 1.0] {
            let wo = DVec3::new((1.0 - mu * mu).sqrt(), 0.0, mu);
            let (mut projected, mut visible) = (0.0, 0.0);
            for i in 0..nt {
                let (st, ct) = ((i as f64 + 0.5) * dt).sin_cos();
                for j in 0..np {
                    let (sp, cp) = ((j as f64 + 0.5) * dp).sin_cos();
                    let h = DVec3::new(st * cp, st * sp, ct);
                    let d = ggx_d(ct, alpha) * st * dt * dp;
                    projected += d * ct;
                    visible += smith_g1(mu, alpha) * wo.dot(h).max(0.0) * d / mu;
                }
            }
            assert!(
                (projected - 1.0).abs() < 2e-3,
                "alpha {alpha}: D cos integrates to {projected}"
            );
            assert!(
                (visible - 1.0).abs() < 2e-3,
                "alpha {alpha}, mu {mu}: visible normals integrate to {visible}"
            );
        }
    }
}

#[test]
fn the_reference_matches_the_albedo_integral_of_a_rough_sphere_in_a_constant_environment() {
    let size = 32;
    let tint = [0.9, 0.6, 0.3];
    for roughness in [0.3, 0.6, 1.0] {
        for fresnel in [false, true] {
            let material = format!("tint = [0.9, 0.6, 0.3], roughness = {roughness}, fresnel = {fresnel}");
            let scene = sphere_scene(size, &material);
            let image = trace(&scene, 1024);
            let alpha = roughness * roughness;
            let tables: Vec<AlbedoTable> = tint.iter().map(|&f0| AlbedoTable::new(alpha, f0, fresnel)).collect();
            let cam = Pinhole::new(&scene);
            // Each pixel's average over a 4 x 4 grid of points in it, where
            // every point sees the sphere at mu >= MU_MIN; one pixel's 1024
            // samples: a few percent of noise at most, and over all of them
            // the noise averages out to 0.5% of the answer.
            let expected = |x: u32, y: u32| {
                let mut e = [0.0; 3];
                for k in 0..16 {
                    let (px, py) = (
                        x as f64 + (k % 4) as f64 / 4.0 + 0.125,
                        y as f64 + (k / 4) as f64 / 4.0 + 0.125,
                    );
                    let d = cam.ray_through(px, py);
                    let t = hit_sphere(cam.eye(), d, DVec3::ZERO, 1.0)?;
                    let mu = -d.dot((cam.eye() + d * t).normalize());
                    if mu < MU_MIN {
                        return None;
                    }
                    for c in 0..3 {
                        e[c] += tables[c].at(mu) / 16.0;
                    }
                }
                Some(e)
            };
            let what = format!("roughness {roughness}, fresnel {fresnel}");
            let pixels = compare_to_integral(&image, expected, |_| 0.06, 5e-3, &what);
            assert!(pixels > 250, "{pixels} pixels inside the sphere");
        }
    }
}

#[test]
fn fresnel_on_a_perfect_mirror_follows_schlick_in_the_rasterizer_and_the_reference() {
    let size = 48;
    let scene = sphere_scene(size, "tint = [0.9, 0.6, 0.3], fresnel = true");
    let raster = render(&scene);
    let reference = trace(&scene, 1);
    let cam = Pinhole::new(&scene);
    let mut checked = 0;
    for y in 0..size {
        for x in 0..size {
            let d = cam.ray(x, y);
            let Some(t) = hit_sphere(cam.eye(), d, DVec3::ZERO, 1.0) else {
                continue;
            };
            let mu = -d.dot((cam.eye() + d * t).normalize());
            if mu < 0.3 {
                continue;
            }
            for (name, image) in [("rasterizer", &raster), ("reference", &reference)] {
                let p = image.pixel(x, y);
                for (c, f0) in [0.9, 0.6, 0.3].into_iter().enumerate() {
                    let want = schlick(f0, mu);
                    assert!(
                        (p[c] as f64 - want).abs() < 3e-3,
                        "{name} ({x}, {y}) channel {c}: {} against Schlick's {want} at mu {mu}",
                        p[c]
                    );
                }
            }
            checked += 1;
        }
    }
    assert!(checked > 500, "{checked}");
    // Grazing pixels reflect more than head-on ones: Fresnel is on.
    let centre = raster.pixel(size / 2, size / 2)[2];
    assert!(centre < 0.32, "{centre}");
}

#[test]
fn roughness_0_without_fresnel_written_out_gives_todays_pictures_bit_for_bit() {
    let text = |extra: &str| {
        format!(
            r#"
            [camera]
            eye = [0.0, 1.2, 7.0]
            target = [0.0, 0.9, 0.0]
            [render]
            width = 64
            height = 48
            bounces = 2
            [environment]
            color = [0.35, 0.55, 0.85]
            [[light]]
            kind = "directional"
            direction = [-0.3, -1.0, -0.4]
            [[object]]
            mesh = "plane"
            scale = [8.0, 1.0, 8.0]
            material = {{ kind = "lambert", color = [0.7, 0.7, 0.7] }}
            [[object]]
            mesh = "sphere"
            translate = [-2.0, 1.0, 0.0]
            material = {{ kind = "mirror"{extra} }}
            [[object]]
            mesh = "sphere"
            translate = [2.0, 1.0, 0.0]
            material = {{ kind = "mirror", tint = [0.9, 0.8, 0.7]{extra} }}
        "#
        )
    };
    let o = RenderOverrides::default();
    let plain = scene_text("plain.toml", &text(""), &o);
    let explicit = scene_text("explicit.toml", &text(", roughness = 0.0, fresnel = false"), &o);
    let bits = |i: &LinearImage| i.rgb.iter().flat_map(|p| p.map(f32::to_bits)).collect::<Vec<_>>();
    // The two pictures are the program's own, so both could be wrong alike:
    // the perfect mirrors are also pinned by a golden image, at the golden
    // tests' tolerance (6/255 in at most 0.5% of the pixels). Routing them
    // through the split sum (the shader's `roughness > 0` as `>= 0`) makes
    // 454 of the 3072 pixels differ by 203/255 or more: it fails here.
    let perfect = render(&plain);
    assert_golden("perfect_mirrors", &perfect, 6, 0.005);
    assert_eq!(bits(&perfect), bits(&render(&explicit)), "the rasterizer");
    assert_eq!(bits(&trace(&plain, 8)), bits(&trace(&explicit, 8)), "the reference");
    // And the keys are read: a rough mirror changes both pictures.
    let rough = scene_text("rough.toml", &text(", roughness = 0.5"), &o);
    assert_ne!(bits(&render(&plain)), bits(&render(&rough)));
    assert_ne!(bits(&trace(&plain, 8)), bits(&trace(&rough, 8)));
}

#[test]
fn what_rough_mirrors_cannot_do_yet_is_refused_with_the_reason() {
    let device = device();
    for (render, why) in [
        ("cube_size = \"auto\"", "cube_size = \"auto\""),
        ("lookup = \"trace\"", "lookup \"trace\""),
        ("cube_size = 8", "cube_size below 16"),
    ] {
        let text = format!(
            "[camera]\neye = [0.0, 0.0, 4.0]\ntarget = [0.0, 0.0, 0.0]\n[render]\n{render}\n[[object]]\nname = \"ball\"\nmesh = \"sphere\"\nmaterial = {{ kind = \"mirror\", roughness = 0.4 }}\n"
        );
        let scene = scene_text("refused.toml", &text, &RenderOverrides::default());
        let e = cubeflect::render::Renderer::new(&device, &scene)
            .err()
            .expect("refused");
        let m = e.to_string();
        assert!(
            e.is_bad_input() && m.contains("\"ball\" has roughness 0.4") && m.contains(why),
            "{render}: {m}"
        );
    }
}

/// The test's albedo at `mu` for each channel of `tint`.
fn albedo_rgb(tables: &[AlbedoTable], mu: f64) -> [f64; 3] {
    [tables[0].at(mu), tables[1].at(mu), tables[2].at(mu)]
}

#[test]
fn the_split_sum_in_a_constant_environment_gives_the_albedo_integral() {
    // A constant environment prefilters to itself, so what is left is the
    // DFG table against the test's own integral (the table's 1024 stratified
    // samples and its bilinear interpolation: within 2% on average). A
    // constant environment cannot tell the lookups apart: that is
    // `far_away_...` below, for every lookup. Catches a DFG table indexed by
    // the wrong angle or roughness, and (the perfect mirror at the end) a
    // hybrid that traces where the probe answers.
    let size = 48;
    for lookup in ["infinite", "box", "distance", "hybrid"] {
        for (roughness, fresnel) in [(0.3, false), (0.6, true), (1.0, false), (1.0, true)] {
            let material = format!("tint = [0.9, 0.6, 0.3], roughness = {roughness}, fresnel = {fresnel}");
            let scene = sphere_scene(size, &material);
            let frame = frame_with(&scene, cubeflect::scene::Lookup::parse(lookup).unwrap());
            let image = frame.image();
            // Nothing but the sky around the sphere: every probe texel is
            // infinitely far, so hybrid answers every pixel from the probe (a
            // hybrid that traced here would hide its lookup behind the trace).
            // The shader never traces a rough mirror, so this holds by
            // construction; the perfect mirror below, which may trace, is
            // what catches a hybrid that traces where the probe answers.
            if lookup == "hybrid" {
                assert!(
                    frame.lookups.mirror_pixels > 0 && frame.lookups.traced_pixels == 0,
                    "{lookup}, roughness {roughness}: {:?}",
                    frame.lookups
                );
            }
            let alpha = roughness * roughness;
            let tables: Vec<AlbedoTable> = [0.9, 0.6, 0.3]
                .iter()
                .map(|&f0| AlbedoTable::new(alpha, f0, fresnel))
                .collect();
            let cam = Pinhole::new(&scene);
            let expected = |x: u32, y: u32| {
                let d = cam.ray(x, y);
                let t = hit_sphere(cam.eye(), d, DVec3::ZERO, 1.0)?;
                let mu = -d.dot((cam.eye() + d * t).normalize());
                (mu >= MU_MIN + 0.05).then(|| albedo_rgb(&tables, mu))
            };
            let what = format!("{lookup}, roughness {roughness}, fresnel {fresnel}");
            let n = compare_to_integral(&image, expected, |e| 0.05 * e + 2e-3, 0.02, &what);
            assert!(n > 600, "{n}");
        }
    }
    // A perfect mirror in the same place may trace under hybrid; with nothing
    // but the sky to meet, every ray's march ends in the sky and none does.
    let perfect = frame_with(
        &sphere_scene(size, "tint = [0.9, 0.6, 0.3]"),
        cubeflect::scene::Lookup::Hybrid,
    );
    assert!(
        perfect.lookups.mirror_pixels > 600 && perfect.lookups.traced_pixels == 0,
        "a perfect mirror under hybrid: {:?}",
        perfect.lookups
    );
}

/// A rough sphere alone under the shipped sky: every probe texel is the
/// environment, infinitely far (the lookup's parallax has nothing to fix;
/// lookup "box" is given a proxy box as far away, 10^4 radii).
fn sky_sphere(roughness: f64) -> Scene {
    let text = format!(
        r#"
        [camera]
        eye = [0.0, 0.3, 4.0]
        target = [0.0, 0.0, 0.0]
        fov_y = 34.0
        [render]
        width = 64
        height = 64
        ssaa = 2
        cube_size = 128
        bounces = 1
        [environment]
        equirect = "assets/sky.png"
        [[object]]
        name = "ball"
        mesh = "sphere"
        material = {{ kind = "mirror", tint = [0.95, 0.95, 0.95], roughness = {roughness} }}
        probe = {{ box_min = [-1e4, -1e4, -1e4], box_max = [1e4, 1e4, 1e4] }}
    "#
    );
    let path = repo().join("scenes/sky_sphere.toml");
    Scene::parse(&path, &text, &RenderOverrides::default()).unwrap_or_else(|e| panic!("{e}"))
}

/// PSNR (dB, peak 1) between two linear images over the pixels where `mask` holds.
fn psnr_where(a: &LinearImage, b: &LinearImage, mask: impl Fn(u32, u32) -> bool) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for y in 0..a.height {
        for x in 0..a.width {
            if !mask(x, y) {
                continue;
            }
            let (p, q) = (a.pixel(x, y), b.pixel(x, y));
            for c in 0..3 {
                let d = (p[c].clamp(0.0, 1.0) - q[c].clamp(0.0, 1.0)) as f64;
                sum += d * d;
            }
            n += 3;
        }
    }
    -10.0 * (sum / n as f64).log10()
}

#[test]
fn far_away_the_prefiltered_lookup_converges_to_the_reference() {
    // The infinite-distance case: only the filtering approximation is left
    // (the split sum's N = V = R lobe, the banded levels, 32 samples a
    // texel), against 1024 spp of the exact GGX integral, with every lookup
    // (under the sky they all see the same probe). Measured on lavapipe:
    // 35.8 dB inside the mirror at roughness 0.3 and 0.6; the bar is 33 dB.
    // And a bracket: the render at roughness r is closer to the reference at
    // r than to the references at r - 0.15 and r + 0.15. Catches a band
    // mapping that lands between sharp and right (which passes the 3 dB
    // margin over the sharp mirror) or blurs too much.
    let cam = Pinhole::new(&sky_sphere(0.3));
    let inside = |x, y| hit_sphere(cam.eye(), cam.ray(x, y), DVec3::ZERO, 0.97).is_some();
    for roughness in [0.3, 0.6] {
        let reference = trace(&sky_sphere(roughness), 1024);
        let lower = trace(&sky_sphere(roughness - 0.15), 1024);
        let upper = trace(&sky_sphere(roughness + 0.15), 1024);
        for lookup in ["infinite", "box", "distance", "hybrid"] {
            let mut scene = sky_sphere(roughness);
            scene.render.lookup = cubeflect::scene::Lookup::parse(lookup).unwrap();
            let raster = render(&scene);
            let db = psnr_where(&raster, &reference, inside);
            let (lo, hi) = (psnr_where(&raster, &lower, inside), psnr_where(&raster, &upper, inside));
            eprintln!(
                "{lookup}, roughness {roughness}: {db:.2} dB inside the mirror; against r - 0.15 {lo:.2}, r + 0.15 {hi:.2}"
            );
            assert!(db > 33.0, "{lookup}, roughness {roughness}: {db:.2} dB");
            assert!(
                db > lo && db > hi,
                "{lookup}, roughness {roughness}: {db:.2} dB, but {lo:.2} against r - 0.15 and {hi:.2} against r + 0.15"
            );
        }
        // And the blur is what makes it: the same sphere as a perfect mirror
        // against this reference is much further off.
        let sharp = render(&sky_sphere(0.0));
        let db = psnr_where(&render(&sky_sphere(roughness)), &reference, inside);
        let sharp_db = psnr_where(&sharp, &reference, inside);
        assert!(
            sharp_db + 3.0 < db,
            "roughness {roughness}: sharp {sharp_db:.2} dB, rough {db:.2} dB"
        );
    }
}

/// The rough sphere under the sky beside a perfect mirror sphere that
/// reflects it (its probe's first round sees the rough one before any probe
/// of the rough one exists), at `bounces`. Lookup "distance": the sharp
/// sphere's probe finds the rough one near it (hybrid traces the rays that
/// meet a mirror).
fn rough_beside_sharp(roughness: f64, bounces: u32) -> Scene {
    let text = format!(
        r#"
        [camera]
        eye = [1.2, 0.3, 5.0]
        target = [1.2, 0.0, 0.0]
        fov_y = 40.0
        [render]
        width = 144
        height = 96
        ssaa = 2
        cube_size = 128
        bounces = {bounces}
        lookup = "distance"
        [environment]
        equirect = "assets/sky.png"
        [[object]]
        name = "rough ball"
        mesh = "sphere"
        material = {{ kind = "mirror", tint = [0.95, 0.95, 0.95], roughness = {roughness} }}
        probe = {{ box_min = [-1e4, -1e4, -1e4], box_max = [1e4, 1e4, 1e4] }}
        [[object]]
        name = "sharp ball"
        mesh = "sphere"
        translate = [2.4, 0.0, 0.0]
        material = {{ kind = "mirror" }}
    "#
    );
    let path = repo().join("scenes/rough_beside_sharp.toml");
    Scene::parse(&path, &text, &RenderOverrides::default()).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn a_rough_mirror_with_no_probe_yet_shows_the_environment_over_its_lobe() {
    // Where no probe holds anything yet, a rough mirror shows the
    // environment: at bounces 0 (environment mapping) in the main view, and
    // in the first round of another mirror's probe. It must be the
    // environment averaged over its lobe (env_prefiltered), as the
    // reference's GGX samples with no bounce left average it, not the
    // environment in the lobe's one direction. Against 1024 spp, inside the
    // rough sphere at bounces 0, and inside the sharp sphere where it
    // reflects the rough one at bounces 1 (the reference's ray has no
    // bounce left there either). Measured on lavapipe: bounces 0, 34.20 and
    // 37.62 dB at roughness 0.3 and 0.6 (25.26 and 20.53 with the
    // environment in the lobe's direction, as a probe's first round showed
    // it before; bounces 0 was refused); in the sharp sphere 29.93 and
    // 29.43 dB (28.86 and 28.98 with its probe at the centre, before
    // distance moved it toward the camera; 26.08 and 21.06 with the
    // environment: there the lookup's parallax is the larger error). Each
    // bound is over the value before. And where hybrid traces those rays
    // (the sharp sphere's rays meet a mirror), the trace pass's ray, with no
    // reflection left, shows the rough sphere the same way (trace.glsl).
    let cam = Pinhole::new(&sky_sphere(0.3));
    let inside = |x, y| hit_sphere(cam.eye(), cam.ray(x, y), DVec3::ZERO, 0.97).is_some();
    let beside = Pinhole::new(&rough_beside_sharp(0.3, 1));
    let sharp_centre = DVec3::new(2.4, 0.0, 0.0);
    // Sharp-sphere pixels whose reflection meets the rough sphere (shrunk
    // radii: a margin from both outlines).
    let reflects_rough = |x, y| {
        let d = beside.ray(x, y);
        hit_sphere(beside.eye(), d, sharp_centre, 0.97).is_some_and(|t| {
            let p = beside.eye() + d * t;
            let r = reflect(d, (p - sharp_centre).normalize());
            hit_sphere(p, r, DVec3::ZERO, 0.95).is_some()
        })
    };
    let count = (0..96)
        .flat_map(|y| (0..144).map(move |x| (x, y)))
        .filter(|&(x, y)| reflects_rough(x, y))
        .count();
    assert!(count > 100, "{count} pixels of the sharp sphere reflect the rough one");
    for (roughness, least_alone, least_seen) in [(0.3, 32.0, 27.5), (0.6, 35.5, 27.5)] {
        let mut alone = sky_sphere(roughness);
        alone.render.bounces = 0;
        let alone_db = psnr_where(&render(&alone), &trace(&alone, 1024), inside);
        let seen = rough_beside_sharp(roughness, 1);
        let reference = trace(&seen, 1024);
        let seen_db = psnr_where(&render(&seen), &reference, reflects_rough);
        // Lookup hybrid traces the sharp sphere's rays that meet the rough
        // one (a mirror met), and the trace pass shades it with no
        // reflection left: the same split sum of the environment.
        let mut traced = seen.clone();
        traced.render.lookup = cubeflect::scene::Lookup::Hybrid;
        let traced_db = psnr_where(&render(&traced), &reference, reflects_rough);
        eprintln!(
            "roughness {roughness}: bounces 0, inside the rough sphere {alone_db:.2} dB; \
             bounces 1, the rough sphere in the sharp one {seen_db:.2} dB, traced there {traced_db:.2} dB"
        );
        assert!(
            alone_db > least_alone,
            "roughness {roughness}, bounces 0: {alone_db:.2} dB"
        );
        assert!(
            seen_db > least_seen,
            "roughness {roughness}, in the sharp sphere: {seen_db:.2} dB"
        );
        // Measured 37.89 and 36.76 dB (25.97 and 16.87 when the traced ray
        // reflected off the rough sphere as if it were sharp).
        assert!(
            traced_db > 34.0,
            "roughness {roughness}, traced in the sharp sphere: {traced_db:.2} dB"
        );
    }
}

#[test]
fn a_probe_that_is_not_rendered_is_not_filtered_again() {
    // A still scene: frame 0 renders and filters the probe; frame 1 skips
    // both, and shows the same picture.
    let scene = sky_sphere(0.5);
    let device = device();
    let mut renderer = cubeflect::render::Renderer::new(&device, &scene).unwrap_or_else(|e| panic!("{e}"));
    let first = renderer.render(&scene).unwrap_or_else(|e| panic!("{e}"));
    let second = renderer.render(&scene).unwrap_or_else(|e| panic!("{e}"));
    let prefilters = |f: &cubeflect::render::Frame| {
        f.timing
            .passes
            .iter()
            .filter(|p| p.kind == cubeflect::render::frame::passes::PassKind::Prefilter)
            .count()
    };
    device.check_validation().unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(second.work.faces_rendered, 0, "frame 1 renders nothing");
    assert_eq!(first.rgba, second.rgba, "and shows the same picture");
    // The passes are listed from timestamps: whether the device has them
    // decides, not whether the list came back empty.
    if device.info.timestamp_valid_bits == 0 {
        skipped("the device has no timestamps: the passes are not listed");
        return;
    }
    assert_eq!(prefilters(&first), 1, "frame 0 filters the probe it renders");
    assert_eq!(prefilters(&second), 0, "frame 1 filters nothing");
}

#[test]
fn several_rough_per_face_probes_are_each_filtered_every_round_and_timed() {
    // rough_metals: five probes, three of them rough; per-face, two bounces:
    // three prefilter passes a round, each with its own timestamp.
    let o = RenderOverrides {
        strategy: Some("per-face".into()),
        bounces: Some(2),
        width: Some(80),
        height: Some(45),
        ..Default::default()
    };
    let scene = load(&repo().join("scenes/rough_metals.toml"), &o);
    let device = device();
    let mut renderer = cubeflect::render::Renderer::new(&device, &scene).unwrap_or_else(|e| panic!("{e}"));
    let frame = renderer.render(&scene).unwrap_or_else(|e| panic!("{e}"));
    device.check_validation().unwrap_or_else(|e| panic!("{e}"));
    // The other strategies draw the same picture.
    let multiview = RenderOverrides {
        strategy: Some("multiview".into()),
        ..o
    };
    let a = frame.image().to_srgb8();
    let b = render(&load(&repo().join("scenes/rough_metals.toml"), &multiview)).to_srgb8();
    let worst = a
        .pixels()
        .zip(b.pixels())
        .flat_map(|(p, q)| (0..3).map(move |c| p[c].abs_diff(q[c])))
        .max();
    assert!(worst.unwrap_or(0) <= 1, "per-face against multiview: {worst:?}");
    // Both strategies could be wrong alike (round 2 filtering into the slot
    // round 1 left, so that the rough mirrors sample a black probe): each
    // rough sphere's mean colour against the reference at two bounces.
    let image = frame.image();
    let reference = trace(&scene, 64);
    let cam = Pinhole::new(&scene);
    // What stands between the camera and the spheres: nothing is judged behind it.
    let occluders = [
        (DVec3::new(2.0, 0.5, 2.2), 0.5),
        (DVec3::new(0.0, 0.35, 2.6), 0.35),
        (DVec3::new(-2.0, 0.5, 2.2), 0.5 * 3f64.sqrt()),
    ];
    for (x0, r) in [(-1.0, "0.2"), (1.0, "0.4"), (3.0, "0.6")] {
        let centre = DVec3::new(x0, 0.8, 0.0);
        let (mut got, mut want, mut n) = (0.0, 0.0, 0);
        for y in 0..image.height {
            for x in 0..image.width {
                let d = cam.ray(x, y);
                let Some(t) = hit_sphere(cam.eye(), d, centre, 0.8 * 0.9) else {
                    continue;
                };
                if occluders
                    .iter()
                    .any(|&(c, rad)| hit_sphere(cam.eye(), d, c, rad).is_some_and(|u| u < t))
                {
                    continue;
                }
                let (p, q) = (image.pixel(x, y), reference.pixel(x, y));
                got += (p[0] + p[1] + p[2]) as f64;
                want += (q[0] + q[1] + q[2]) as f64;
                n += 1;
            }
        }
        let off = (got - want).abs() / want;
        eprintln!(
            "roughness {r}: mean {:.4} against the reference's {:.4} over {n} pixels",
            got / n as f64,
            want / n as f64
        );
        assert!(n > 30, "roughness {r}: {n} pixels");
        assert!(
            off < 0.1,
            "roughness {r}: mean {:.4} against the reference's {:.4}",
            got / n as f64,
            want / n as f64
        );
    }
    if device.info.timestamp_valid_bits == 0 {
        skipped("the device has no timestamps: the passes are not listed");
        return;
    }
    let names: Vec<&str> = frame
        .timing
        .passes
        .iter()
        .filter(|p| p.kind == cubeflect::render::frame::passes::PassKind::Prefilter)
        .map(|p| p.name.as_str())
        .collect();
    for round in [1, 2] {
        for r in ["0.2", "0.4", "0.6"] {
            let want = format!("prefilter gold, roughness {r} round {round}");
            assert!(names.contains(&want.as_str()), "{want} in {names:?}");
        }
    }
    assert_eq!(names.len(), 6, "{names:?}");
}

#[test]
fn every_rough_mirror_is_checked_not_only_the_first() {
    let text = r#"
        [camera]
        eye = [0.0, 2.0, 4.0]
        target = [0.0, 0.0, 0.0]
        [[object]]
        name = "ball"
        mesh = "sphere"
        translate = [0.0, 1.0, 0.0]
        material = { kind = "mirror", roughness = 0.3 }
        [[object]]
        name = "floor"
        mesh = "plane"
        scale = 4.0
        material = { kind = "mirror", roughness = 0.2 }
        probe = { kind = "planar" }
    "#;
    let scene = scene_text("two_rough.toml", text, &RenderOverrides::default());
    let e = cubeflect::render::Renderer::new(&device(), &scene)
        .err()
        .expect("refused");
    let m = e.to_string();
    assert!(
        m.contains("\"floor\" has roughness 0.2") && m.contains("planar probes"),
        "{m}"
    );
    // With kind = "auto" the rough floor takes a cube probe instead.
    let auto = scene_text(
        "auto.toml",
        &text.replace("kind = \"planar\"", "kind = \"auto\""),
        &RenderOverrides::default(),
    );
    let renderer = cubeflect::render::Renderer::new(&device(), &auto).unwrap_or_else(|e| panic!("{e}"));
    let probes = &renderer.plan().probes;
    assert_eq!(probes.len(), 2);
    assert!(
        probes.iter().all(|p| p.planar.is_none()),
        "both rough mirrors have cube probes"
    );
    // A sharp flat floor would have got a planar one.
    let sharp = scene_text(
        "sharp.toml",
        &text
            .replace("kind = \"planar\"", "kind = \"auto\"")
            .replace("roughness = 0.2", "roughness = 0.0"),
        &RenderOverrides::default(),
    );
    let renderer = cubeflect::render::Renderer::new(&device(), &sharp).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(renderer.plan().probes.iter().filter(|p| p.planar.is_some()).count(), 1);
}

/// A rough mirror ball between two checkered walls, one just off its left
/// side and one far to its right: the lobe blurs what it reflects by its
/// width times the distance, so the near wall stays sharp in the mirror
/// while the far one blurs.
fn two_walls(roughness: f64) -> Scene {
    let text = format!(
        r#"
        [camera]
        eye = [0.0, 0.0, 6.0]
        target = [0.0, 0.0, 0.0]
        fov_y = 24.0
        [render]
        width = 96
        height = 96
        ssaa = 4
        cube_size = 256
        bounces = 1
        [environment]
        color = [0.05, 0.05, 0.08]
        [[object]]
        name = "ball"
        mesh = "sphere"
        material = {{ kind = "mirror", tint = [0.95, 0.95, 0.95], roughness = {roughness} }}
        [[object]]
        name = "near wall"
        mesh = "plane"
        translate = [-1.25, 0.0, 0.0]
        rotate = [0.0, 0.0, -90.0]
        scale = 1.6
        material = {{ kind = "unlit", texture = "assets/checker.png", color = [1.0, 1.0, 1.0] }}
        [[object]]
        name = "far wall"
        mesh = "plane"
        translate = [9.0, 0.0, 0.0]
        rotate = [0.0, 0.0, 90.0]
        scale = 9.0
        material = {{ kind = "unlit", texture = "assets/checker.png", color = [1.0, 1.0, 1.0] }}
    "#
    );
    scene_text("two_walls.toml", &text, &RenderOverrides::default())
}

#[test]
fn a_rough_mirror_shows_a_near_wall_sharper_than_one_band_for_every_distance_would() {
    // The band is chosen by the distance to what the lookup found, against
    // the distance from the probe centre (Frostbite's distance-based
    // roughness), and looked up along the lobe's dominant direction.
    // Against 1024 spp, inside the mirror where its lobe's centre meets the
    // near wall, and where it meets the far one. Measured on lavapipe
    // (distance and hybrid alike, the probe moved toward the camera): near
    // 26.2 dB, far 28.5 dB (distance at the centre: 25.6, 28.5); with one band
    // for every distance (the mirror's own roughness) near 20.75 dB, far
    // 29.95 dB. The bars: near at least 24 dB, far at least 27 dB.
    let scene = two_walls(0.3);
    let cam = Pinhole::new(&scene);
    // The wall the mirror direction meets, well inside it.
    let wall = |x: u32, y: u32| -> Option<bool> {
        let d = cam.ray(x, y);
        let t = hit_sphere(cam.eye(), d, DVec3::ZERO, 0.97)?;
        let p = cam.eye() + d * t;
        let r = reflect(d, p.normalize());
        let at = |x_wall: f64, half: f64| {
            let s = (x_wall - p.x) / r.x;
            let q = p + r * s;
            s > 0.0 && q.y.abs() < half && q.z.abs() < half
        };
        if at(-1.25, 1.2) {
            Some(true)
        } else if at(9.0, 7.0) {
            Some(false)
        } else {
            None
        }
    };
    let count = |near: bool| {
        (0..scene.render.height)
            .flat_map(|y| (0..scene.render.width).map(move |x| (x, y)))
            .filter(|&(x, y)| wall(x, y) == Some(near))
            .count()
    };
    assert!(
        count(true) > 150 && count(false) > 150,
        "{} {}",
        count(true),
        count(false)
    );
    let reference = trace(&scene, 1024);
    for lookup in ["distance", "hybrid"] {
        let mut s = scene.clone();
        s.render.lookup = cubeflect::scene::Lookup::parse(lookup).unwrap();
        let raster = render(&s);
        let near = psnr_where(&raster, &reference, |x, y| wall(x, y) == Some(true));
        let far = psnr_where(&raster, &reference, |x, y| wall(x, y) == Some(false));
        eprintln!("{lookup}: near wall {near:.2} dB, far wall {far:.2} dB");
        assert!(
            near > 24.0 && far > 27.0,
            "{lookup}: near wall {near:.2} dB, far wall {far:.2} dB"
        );
    }
}

#[test]
fn the_best_lookup_inside_a_rough_ball_standing_on_the_floor_reaches_30_db() {
    // Issue 21's bar: scenes/default.toml's mirror ball stands on the
    // checkered floor. Made rough (0.3, 0.6), at the rough bench's settings
    // (320x240, ssaa 4, cube 128), against a 256 spp reference, whose own
    // noise inside the mirror is 41.6 dB against 1024 spp at roughness 0.3
    // (README). Measured: at 0.3 distance 31.34 and hybrid 31.39 dB, at 0.6
    // 31.49 and 31.48 (box 29.58 and 31.62); with one band for every
    // distance, as before the distance-based band, 25.3 and 25.9. Both
    // lookups move the ball's probe toward the camera; with it at the
    // centre distance measured 30.08 and 30.34 (box 27.23 and 30.59), hence
    // distance's bar of 31, and hybrid 30.16 and 30.31. Hybrid's bar is
    // 31.3: stopping its rough rays at the scene's bounds measured 31.24 at
    // 0.3 (29.81 at the centre).
    let o = RenderOverrides {
        width: Some(320),
        height: Some(240),
        ssaa: Some(4),
        cube_size: Some(128),
        ..Default::default()
    };
    let device = device();
    for roughness in [0.3, 0.6] {
        let mut scene = load(&repo().join("scenes/default.toml"), &o);
        for m in scene.objects.iter_mut().filter(|m| m.is_reflector()) {
            m.material.roughness = roughness;
        }
        let (image, mask) = reference_in_mirrors(&device, &scene, 256);
        for lookup in ["distance", "hybrid"] {
            scene.render.lookup = cubeflect::scene::Lookup::parse(lookup).unwrap();
            let raster = render(&scene).to_srgb8();
            let db = cubeflect::metrics::compare(&raster, &image, Some(&mask)).unwrap().psnr;
            eprintln!("roughness {roughness}, {lookup}: {db:.2} dB inside the ball");
            let bar = if lookup == "hybrid" { 31.3 } else { 31.0 };
            assert!(db >= bar, "roughness {roughness}, {lookup}: {db:.2} dB");
        }
    }
}
