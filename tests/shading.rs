//! Lambert shading against analytic answers worked out here, not against
//! the shared shading code: a lit plane of known irradiance under a
//! directional light, a point light's inverse-square falloff and cosine, and
//! a constant environment's ambient. Validation on.

mod common;
use common::*;
use cubeflect::scene::RenderOverrides;
use glam::DVec3;

const ALBEDO: [f64; 3] = [0.5, 0.4, 0.3];

/// A big lambert floor at y = 0 seen from straight above, lit by `lights`,
/// under a constant environment `env`.
fn floor(lights: &str, env: [f64; 3]) -> String {
    format!(
        "[camera]\neye = [0.0, 3.0, 0.0]\ntarget = [0.0, 0.0, 0.0]\nup = [0.0, 0.0, -1.0]\nfov_y = 60.0\n\
         [render]\nwidth = 48\nheight = 36\n[environment]\ncolor = {env:?}\n{lights}\n\
         [[object]]\nmesh = \"plane\"\nscale = 20.0\nmaterial = {{ kind = \"lambert\", color = {ALBEDO:?} }}\n"
    )
}

/// Every pixel against `expected(point on the floor)`, within `tolerance`.
fn check(text: &str, expected: impl Fn(DVec3) -> DVec3, tolerance: f64, what: &str) {
    let scene = scene_text("shading.toml", text, &RenderOverrides::default());
    let image = render(&scene);
    let cam = Pinhole::new(&scene);
    let mut worst = 0.0f64;
    for y in 0..scene.render.height {
        for x in 0..scene.render.width {
            let d = cam.ray(x, y);
            let t = -cam.eye().y / d.y;
            let p = cam.eye() + d * t;
            let want = expected(p);
            let got = image.pixel(x, y);
            for c in 0..3 {
                worst = worst.max((got[c] as f64 - want[c]).abs());
            }
        }
    }
    eprintln!("{what}: largest difference {worst:.2e}");
    assert!(worst < tolerance, "{what}: off by {worst}");
}

#[test]
fn a_directional_light_gives_albedo_times_radiance_times_the_cosine() {
    // 60 degrees from the normal: cos = 1/2; radiance 1.5 (color 1, intensity 1.5).
    let lights = "[[light]]\nkind = \"directional\"\ndirection = [0.8660254037844386, -0.5, 0.0]\nintensity = 1.5\n";
    // Measured: 1.2e-8.
    check(
        &floor(lights, [0.0; 3]),
        |_| DVec3::from_array(ALBEDO) * (1.5 * 0.5),
        1e-5,
        "directional",
    );
}

#[test]
fn a_point_light_falls_off_with_the_inverse_square_and_the_cosine() {
    // Intensity I at height h above (0.5, 0, -0.3): irradiance at p is
    // I cos(theta) / d^2 = I h / d^3.
    let (light, i) = (DVec3::new(0.5, 1.2, -0.3), 3.0);
    let lights = format!(
        "[[light]]\nkind = \"point\"\nposition = {:?}\nintensity = {i:?}\n",
        light.to_array()
    );
    let expected = |p: DVec3| {
        let d = (light - p).length();
        DVec3::from_array(ALBEDO) * (i * light.y / (d * d * d))
    };
    // Measured: 8.4e-7 (the floor's position interpolated in f32).
    check(&floor(&lights, [0.0; 3]), expected, 1e-5, "point");
}

#[test]
fn a_constant_environment_gives_albedo_times_its_radiance_as_ambient() {
    // A constant radiance L all round: irradiance pi L, so the lambert
    // colour is albedo * L (the renderer's ambient is irradiance / pi).
    let env = [0.6, 0.3, 0.9];
    // Measured: 2.5e-7.
    check(
        &floor("", env),
        |_| DVec3::from_array(ALBEDO) * DVec3::from_array(env),
        1e-4,
        "ambient",
    );
    // Ambient and a light add.
    let lights = "[[light]]\nkind = \"directional\"\ndirection = [0.0, -1.0, 0.0]\n";
    check(
        &floor(lights, env),
        |_| DVec3::from_array(ALBEDO) * (DVec3::from_array(env) + DVec3::ONE),
        1e-4,
        "ambient and light",
    );
}
