//! The viewer's FPS figure against the test's own wall clock. Alone in its
//! test binary: the other viewer tests, run beside it, would load the machine
//! unevenly between the sessions it compares.

mod common;
use common::repo;
use common::xvfb::{number_after, Xvfb};
use std::time::Instant;

#[test]
fn the_fps_in_the_title_follows_the_test_s_wall_clock() {
    // Sessions that differ only in their frame count: the difference of their
    // wall times over the difference of their frames is what a frame takes by
    // the test's own clock (start-up and shut-down cancel out; the least of
    // two runs each keeps out a stall of the machine). The title's FPS (its
    // last 30 frames) must agree within 12%. Measured: 17.57 ms by the wall
    // clock, 17.61 by the title, whose GPU time was 14.91 ms: catches an FPS
    // taken from the GPU time (18% off) or the CPU time instead of from the
    // presents.
    let x = Xvfb::start();
    let dir = tempfile::tempdir().unwrap();
    let scene = repo().join("scenes/two_mirrors.toml");
    let timed = |frames: u32| {
        let n = frames.to_string();
        let args = [
            scene.to_str().unwrap(),
            "--size",
            "160x120",
            "--no-overlay",
            "--frames",
            &n,
        ];
        let runs: Vec<(f64, String)> = (0..2)
            .map(|_| {
                let start = Instant::now();
                let o = x.view(&args, dir.path());
                (
                    start.elapsed().as_secs_f64(),
                    String::from_utf8_lossy(&o.stdout).into_owned(),
                )
            })
            .collect();
        runs.into_iter().min_by(|a, b| a.0.total_cmp(&b.0)).unwrap()
    };
    let (short, _) = timed(10);
    let (long, title) = timed(130);
    let wall_ms = (long - short) * 1e3 / 120.0;
    let shown_ms = 1e3 / number_after(&title, "view two_mirrors.toml: ");
    eprintln!("a frame by the wall clock {wall_ms:.2} ms, by the title {shown_ms:.2} ms: {title}");
    assert!(
        shown_ms < 1.12 * wall_ms && wall_ms < 1.12 * shown_ms,
        "the title says {shown_ms:.2} ms a frame, the wall clock {wall_ms:.2} ms: {title}"
    );
}
