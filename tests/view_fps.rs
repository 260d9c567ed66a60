//! The viewer's FPS figure against the test's own wall clock. Alone in its
//! test binary: the other viewer tests, run beside it, would load the machine
//! unevenly over the frames it times.

mod common;
use common::xvfb::{number_after, two_mirrors_session, Xvfb};

#[test]
fn the_fps_in_the_title_follows_the_test_s_wall_clock() {
    // One session takes screenshots at frames 100 and 130 and quits at 132:
    // the files' modification times (the file system's clock, which the
    // program's FPS formula never reads) are 30 frames apart, about the
    // frames the title's FPS averages (its last 30). Both files are written
    // the same way (read back, encoded, renamed), so their cost cancels but
    // for the one in the interval. Measured: 17.6 ms a frame by the title;
    // the bar is 15%, against the title's GPU time of 14.9 ms (18% less):
    // catches an FPS taken from the GPU or CPU time instead of the presents,
    // or from a frame count off by the frames in flight.
    let x = Xvfb::start();
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("f100.png"), dir.path().join("f130.png"));
    let script = format!(
        "100 screenshot {}\n130 screenshot {}\n132 quit\n",
        a.display(),
        b.display()
    );
    let title = two_mirrors_session(&x, dir.path(), &script, &[]);
    let written = |p: &std::path::Path| {
        std::fs::metadata(p)
            .and_then(|m| m.modified())
            .unwrap_or_else(|e| panic!("{}: {e}", p.display()))
    };
    let wall_ms = written(&b).duration_since(written(&a)).unwrap().as_secs_f64() * 1e3 / 30.0;
    let shown_ms = 1e3 / number_after(&title, "view two_mirrors.toml: ");
    eprintln!("a frame by the wall clock {wall_ms:.2} ms, by the title {shown_ms:.2} ms: {title}");
    assert!(
        shown_ms < 1.15 * wall_ms && wall_ms < 1.15 * shown_ms,
        "the title says {shown_ms:.2} ms a frame, the wall clock {wall_ms:.2} ms: {title}"
    );
}
