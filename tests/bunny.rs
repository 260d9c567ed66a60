//! The scanned bunny (issue 22): `scenes/bunny.toml`, a model nobody here
//! made, on a mirror floor beside a mirror ball under an HDR sky, renders
//! validation-clean under every strategy and lookup, and the strategies
//! agree on each lookup's picture.

mod common;

use common::{load, repo};
use cubeflect::scene::{Lookup, RenderOverrides, Strategy};

#[test]
fn the_bunny_renders_validation_clean_under_every_strategy_and_lookup() {
    let overrides = RenderOverrides {
        width: Some(96),
        height: Some(72),
        ssaa: Some(1),
        cube_size: Some(32),
        ..Default::default()
    };
    let scene = load(&repo().join("scenes/bunny.toml"), &overrides);
    let bunny = &scene.objects[0];
    assert_eq!(bunny.name, "bunny");
    assert_eq!(
        scene.meshes[bunny.mesh].indices.len() / 3,
        3674,
        "the package's triangles"
    );
    let cubeflect::scene::Environment::Equirect(sky) = &scene.environment else {
        panic!("a lat-long sky");
    };
    assert!(sky.is_hdr(), "read as linear floats");
    let horizon = scene.environment.radiance(glam::DVec3::new(0.0, 0.01, -1.0));
    assert!(horizon.x > 1.5, "the sky above 1 at the horizon: {horizon}");
    let display = scene.render.display;
    for lookup in Lookup::ALL {
        let mut first = None;
        for strategy in Strategy::ALL {
            let mut s = scene.clone();
            s.render.lookup = lookup;
            s.render.strategy = strategy;
            let image = common::render(&s);
            image.check_finite("the bunny").unwrap();
            match &first {
                None => first = Some(image),
                Some(a) => {
                    // As the PNG shows them: ACES, one stop down.
                    let (p, q) = (a.to_ldr(&display), image.to_ldr(&display));
                    let d = p
                        .pixels()
                        .zip(q.pixels())
                        .flat_map(|(x, y)| (0..3).map(move |c| x[c].abs_diff(y[c])))
                        .max()
                        .unwrap_or(0);
                    assert!(d <= 2, "{lookup:?}: {strategy:?} differs from per-face by {d}/255");
                    // And linear, where the tone map squeezes the bright sky.
                    let worst = a
                        .rgb
                        .iter()
                        .zip(&image.rgb)
                        .flat_map(|(p, q)| (0..3).map(move |c| (p[c] - q[c]).abs() / q[c].abs().max(1.0)))
                        .fold(0.0f32, f32::max);
                    assert!(
                        worst <= 2.0 / 255.0,
                        "{lookup:?}: {strategy:?} differs from per-face by {worst} linear"
                    );
                }
            }
        }
    }
}
