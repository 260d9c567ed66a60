//! Resources over a long run: 1000 frames of a moving scene keep resident
//! and device memory flat, and leave nothing behind at exit. Alone in its own
//! test binary: resident memory is the whole process's, so no other test may
//! run beside it. Validation on.

mod common;
use common::*;
use cubeflect::render::Renderer;

/// Resident memory of this process, from /proc/self/statm (pages x 4 KiB).
fn rss_bytes() -> u64 {
    let statm = std::fs::read_to_string("/proc/self/statm").unwrap();
    statm.split_whitespace().nth(1).unwrap().parse::<u64>().unwrap() * 4096
}

#[test]
fn a_thousand_frames_of_a_moving_scene_keep_memory_flat_and_leak_nothing() {
    let device = device();
    let mut scene = orbit();
    scene.render.width = 48;
    scene.render.height = 36;
    let mut renderer = Renderer::new(&device, &scene).unwrap();
    // The same 1000 frames twice: the first pass makes whatever the renderer
    // builds lazily for this motion (the multiview passes and pipelines of
    // each face mask the mirrors need, the driver's compiled shaders), so
    // growth over the second pass is a leak, not warm-up.
    let times: Vec<f64> = (0..2000).map(|i| (i % 1000) as f64 / 24.0).collect();
    let mut at = Vec::new();
    renderer
        .render_sequence(&mut scene, &times, 2, |i, f| {
            assert!(f.faces_rendered > 0, "frame {i}: the scene moves, its probes re-render");
            // Frames 100 and 1000 of the second pass.
            if i == 1100 || i == 1999 {
                at.push((
                    rss_bytes(),
                    device.memory_bytes(),
                    device.live_allocations(),
                    device.pending_deletions(),
                ));
            }
            Ok(())
        })
        .unwrap();
    let ((rss10, mem10, n10, pending10), (rss1000, mem1000, n1000, pending1000)) = (at[0], at[1]);
    eprintln!(
        "second pass, frame 100: RSS {:.1} MiB, device memory {mem10:?} in {n10} allocations, {pending10} retired; \
         frame 1000: RSS {:.1} MiB, device memory {mem1000:?} in {n1000}, {pending1000} retired",
        rss10 as f64 / 1048576.0,
        rss1000 as f64 / 1048576.0
    );
    // Measured: RSS 145.5 MiB at frame 100 of the second pass and 143.1 at
    // its frame 1000, device memory 2.49 MB in 23 allocations (64 MiB of
    // blocks) at both, 1 and 0 retired objects waiting. (Measured over one
    // pass from its frame 100, CI once saw 139.0 to 143.4 MiB: warm-up.)
    // Device memory exactly the same; resident memory within 4 MiB (the
    // allocator and the driver's caches may settle; a leak of a frame's
    // data, 48x36 RGBA f32 and its views and draws, is 100 KiB a frame).
    assert_eq!((mem1000, n1000), (mem10, n10), "device memory grew");
    // Objects without memory (framebuffers, pipelines) must not pile up in
    // the deletion queue either.
    assert!(
        pending1000 <= pending10.max(4),
        "retired objects pile up: {pending10} then {pending1000}"
    );
    assert!(
        rss1000 < rss10 + 4 * 1048576,
        "resident memory grew from {rss10} to {rss1000} bytes"
    );
    device.check_validation().unwrap();
    drop(renderer);
    let messages = messages_after_drop(device);
    assert!(messages.is_empty(), "at exit: {messages:?}");
}
