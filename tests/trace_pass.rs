//! Lookup "hybrid"'s march and trace passes: the main pass lists its mirror
//! rays, the march pass answers what the probes can and lists the rest, the
//! trace pass traces that list. Against the same frame marched and traced in
//! place (`trace_in_place`: the fragment shader does both).

mod common;

use common::*;
use cubeflect::render::{LookupCounts, Renderer};
use cubeflect::scene::{Lookup, RenderOverrides, Scene};
use std::collections::HashMap;

/// `path` at 96x72, 2x supersampled, lookup "hybrid", `bounces`.
fn hybrid(path: &str, bounces: i64) -> Scene {
    let o = RenderOverrides {
        width: Some(96),
        height: Some(72),
        ssaa: Some(2),
        cube_size: Some(128),
        bounces: Some(bounces),
        lookup: Some("hybrid".into()),
        ..Default::default()
    };
    load(&repo().join(path), &o)
}

#[test]
fn the_trace_pass_traces_the_pixels_the_march_pass_flagged_and_gives_the_in_place_picture() {
    // Measured: the same bits as marching and tracing in place on each
    // scene; 2166, 1672, 5318 and 12905 mirror rays listed for the march,
    // 138, 132, 120 and 877 rays for the trace (facing_mirrors at two
    // bounces: its mirrors see each other); 91, 67, 0 and 23 mirror rays at
    // pixels a nearer fragment that is not a mirror covered after.
    for (path, bounces) in [
        ("scenes/default.toml", 1),
        ("scenes/room.toml", 1),
        ("scenes/two_mirrors.toml", 1),
        ("scenes/facing_mirrors.toml", 2),
        // Concave mirrors: the march pass follows the rays through the
        // mirror itself, where in place the fragment shader does.
        ("scenes/corner.toml", 8),
        ("scenes/torus.toml", 8),
        // A flat mirror whose probe is too coarse for its pixels: the
        // rays the march pass traces for it (march.glsl's hybrid_flag).
        ("scenes/obj.toml", 1),
    ] {
        let mut scene = hybrid(path, bounces);
        if path == "scenes/obj.toml" || path == "scenes/corner.toml" {
            // A probe coarse enough that many of its rays trace for it (the
            // corner's after meeting the mirror itself too: cone_after_self
            // in both passes).
            scene.render.cube_size = 32;
        }
        let device = device();
        let mut renderer = Renderer::new(&device, &scene).unwrap_or_else(|e| panic!("{e}"));
        let deferred = renderer.render(&scene).unwrap_or_else(|e| panic!("{e}"));
        let rays = renderer.ray_list().unwrap().expect("hybrid lists its rays");
        device.check_validation().unwrap_or_else(|e| panic!("{e}"));
        let mut in_place_scene = scene.clone();
        in_place_scene.render.trace_in_place = true;
        let in_place = frame_with(&in_place_scene, Lookup::Hybrid);
        assert_eq!(in_place.lookups.rays, None, "{path}: traced in place, no list");

        // The ray list, as long as the frame reports.
        assert_eq!(deferred.lookups.rays, Some(rays.len() as u32), "{path}");
        let mut listed: HashMap<(u32, u32), Vec<f32>> = HashMap::new();
        for r in &rays {
            listed.entry(r.pixel).or_default().push(r.flag);
        }
        // Every pixel the march pass flagged as traced has its ray in the
        // list, with the same flag, and the two frames flag the same pixels
        // (in place, the fragment shader flags them).
        let flags = |f: &cubeflect::render::Frame| f.rgba.chunks_exact(4).map(|p| p[3]).collect::<Vec<_>>();
        let (a, b) = (flags(&deferred), flags(&in_place));
        assert_eq!(a, b, "{path}: the frames flag their pixels alike");
        let width = deferred.width;
        let mut flagged = 0;
        for (i, &flag) in a.iter().enumerate() {
            let pixel = (i as u32 % width, i as u32 / width);
            if LookupCounts::hybrid_why(flag).is_some() {
                flagged += 1;
                let in_list = listed.get(&pixel).is_some_and(|f| f.contains(&flag));
                assert!(in_list, "{path}: pixel {pixel:?} flagged {flag} has no ray listed");
            }
        }
        // Mirror rays listed for the march at pixels a nearer fragment that
        // is not a mirror covered after (the march pass skips them: no ray
        // list entry lies at a pixel it did not flag), and the mirror pixels
        // in the end: each has a ray in the march list.
        let marches = renderer.march_list().unwrap().expect("hybrid lists its mirror rays");
        let mirror_pixel = |&(x, y): &(u32, u32)| LookupCounts::is_mirror(a[(y * width + x) as usize]);
        let covered = marches.iter().filter(|m| !mirror_pixel(&m.pixel)).count();
        let unflagged_rays = listed
            .keys()
            .filter(|&&(x, y)| LookupCounts::hybrid_why(a[(y * width + x) as usize]).is_none())
            .count();
        assert_eq!(
            unflagged_rays, 0,
            "{path}: the march pass listed rays at pixels it did not flag"
        );
        let marched: std::collections::HashSet<_> = marches.iter().map(|m| m.pixel).collect();
        let unmarched = (0..a.len() as u32)
            .map(|i| (i % width, i / width))
            .filter(|p| mirror_pixel(p) && !marched.contains(p))
            .count();
        assert_eq!(unmarched, 0, "{path}: mirror pixels without their march ray");
        eprintln!(
            "{path}: {flagged} pixels flagged, {} rays listed, {} mirror rays listed at {} pixels, {covered} of them covered after",
            rays.len(),
            marches.len(),
            marched.len()
        );
        assert!(flagged > 0, "{path}: something traces");
        // Traced because the probe is too coarse: obj's cube magnifies the
        // checkered floor (measured 1463 of its 1872 flagged, at cube 32),
        // the corner's wings the floor seen twice (690, after meeting the
        // mirror itself: cone_after_self in each pass); none elsewhere at
        // this size. Both passes decide it alike: the
        // main pass rounds its ray cone as the march list carries it
        // (march.glsl's round_cone), so they agree at the threshold too
        // (not caught here: without the rounding, this scene's flags came
        // out the same).
        let coarse = a.iter().filter(|&&f| LookupCounts::hybrid_why(f) == Some(5)).count();
        eprintln!("{path}: {coarse} traced for coarseness");
        if path == "scenes/obj.toml" {
            assert!(coarse > 1000, "{path}: {coarse} traced for coarseness");
        }
        if path == "scenes/corner.toml" {
            assert!(coarse > 400, "{path}: {coarse} traced for coarseness");
        }
        if path == "scenes/room.toml" {
            // Measured 67: the march pass's skip of covered rays runs (and
            // the picture below shows their pixels untouched by them).
            assert!(covered > 0, "{path}: no listed mirror ray was covered");
        }
        // The picture: what tracing in place gives, bit for bit at the
        // supersampled size (the same trace_radiance, the same weight).
        // Where a mirror follows its rays through itself, the march pass
        // (compute) and the fragment shader walk the same tree with the
        // same functions but need not round alike: there the same 8-bit
        // picture. Measured: the corner bit for bit, the torus at most
        // 6e-8 apart in linear, both 0/255.
        let same = deferred
            .rgba
            .iter()
            .zip(&in_place.rgba)
            .all(|(x, y)| x.to_bits() == y.to_bits());
        let d = max_difference(&deferred.image(), &in_place.image());
        let largest = deferred
            .rgba
            .iter()
            .zip(&in_place.rgba)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0f32, f32::max);
        eprintln!("{path}: in place and deferred {largest:e} apart at most (linear)");
        if scene.objects.iter().any(|o| o.self_trace) {
            assert_eq!(d, 0, "{path}: not the in-place 8-bit picture ({largest:e} apart)");
            // Fragment and compute round differently: measured 6e-8 at most.
            assert!(largest < 1e-6, "{path}: in place and deferred {largest:e} apart");
        } else {
            assert!(same, "{path}: not the in-place picture ({d}/255 apart at most)");
        }
    }
}

#[test]
fn each_frame_empties_the_lists_before_its_main_pass_fills_them() {
    // A still scene rendered frame after frame by one renderer (both frame
    // slots, each twice): every frame lists the mirror rays and the rays of
    // its own main pass only. A list that was not emptied would grow frame
    // by frame while the pictures stayed right (old entries fail the march
    // and trace passes' checks).
    let scene = hybrid("scenes/default.toml", 1);
    let device = device();
    let mut renderer = Renderer::new(&device, &scene).unwrap_or_else(|e| panic!("{e}"));
    let counts: Vec<(Option<u32>, usize)> = (0..4)
        .map(|_| {
            let rays = renderer.render(&scene).unwrap_or_else(|e| panic!("{e}")).lookups.rays;
            let marches = renderer
                .march_list()
                .unwrap()
                .expect("hybrid lists its mirror rays")
                .len();
            (rays, marches)
        })
        .collect();
    device.check_validation().unwrap_or_else(|e| panic!("{e}"));
    let first = counts[0];
    assert!(first.0.is_some_and(|r| r > 0), "the default scene lists rays");
    assert!(first.1 > 0, "the default scene lists mirror rays");
    assert!(
        counts.iter().all(|&c| c == first),
        "rays, mirror rays per frame: {counts:?}"
    );
}
