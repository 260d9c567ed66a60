//! Bounce rounds cost about the same: with two facing mirrors at 32 bounces,
//! every round re-renders both probes with the same draws, so its GPU time
//! (timestamps around each round) stays near the median. Alone in its own test
//! binary so no other test shares the device while it is timed.

mod common;
use common::*;
use cubeflect::render::Renderer;
use cubeflect::scene::RenderOverrides;

#[test]
fn each_of_thirty_two_rounds_costs_about_the_same() {
    let o = RenderOverrides {
        width: Some(96),
        height: Some(72),
        cube_size: Some(128),
        bounces: Some(32),
        ..Default::default()
    };
    let mut scene = load(&repo().join("scenes/facing_mirrors.toml"), &o);
    // The second frame must render its rounds again, not keep the first's probes.
    scene.render.no_skip = true;
    let device = device();
    let mut renderer = Renderer::new(&device, &scene).unwrap();
    renderer.render(&scene).unwrap(); // warm-up
                                      // Each round's least time over five frames: lavapipe's "GPU" is the CPU,
                                      // and a round that shares it with another process is slowed, not costlier.
    let mut rounds = vec![f64::INFINITY; 32];
    for _ in 0..5 {
        let frame = renderer.render(&scene).unwrap();
        assert_eq!(frame.timing.round_gpu_ms.len(), 32, "{:?}", frame.rounds);
        for (least, t) in rounds.iter_mut().zip(&frame.timing.round_gpu_ms) {
            *least = least.min(*t);
        }
    }
    device.check_validation().unwrap();
    assert!(rounds.iter().all(|t| *t > 0.0 && t.is_finite()), "{rounds:?}");
    rounds.sort_by(f64::total_cmp);
    let median = rounds[16];
    eprintln!(
        "round GPU ms: min {:.3}, p10 {:.3}, median {median:.3}, p90 {:.3}, max {:.3}",
        rounds[0], rounds[3], rounds[28], rounds[31]
    );
    // Every one of the 32 rounds within a factor of two of the median.
    let (min, max) = (rounds[0], rounds[31]);
    assert!(
        min > median / 2.0 && max < median * 2.0,
        "round GPU ms, sorted: {rounds:?}"
    );
}
