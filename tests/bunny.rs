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
    assert!(scene.environment.radiance(glam::DVec3::Y).x > 0.3, "the HDR sky");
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
                    let d = common::max_difference(a, &image);
                    assert!(d <= 2, "{lookup:?}: {strategy:?} differs from per-face by {d}/255");
                }
            }
        }
    }
}
