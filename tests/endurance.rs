//! Resources over a long run: 1000 frames of a moving scene keep the heap,
//! device memory and the live Vulkan handles of every kind flat, and leave
//! nothing behind at exit. Alone in its own test binary: the heap count is
//! the whole process's, so no other test may run beside it. Validation on,
//! with its core checks only: over these 2000 frames layer 1.3.239's queue
//! threads (one per state tracker: hazard tracking and best practices each
//! add one) race and corrupt the heap, seen in 2 of 9 runs with a backtrace
//! in the layer's own thread. Every other GPU test has both on, the 60-frame
//! run of tests/lifetimes.rs among them.

mod common;
use common::*;
use cubeflect::render::Renderer;
use cubeflect::vk::{Device, DeviceOptions, HandleKind};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicI64, Ordering};

/// The system allocator, counting the bytes live in Rust's heap. The
/// validation layer's and the driver's own memory (C's malloc) is not in it:
/// hazard tracking's bookkeeping grows with every command recorded, so the
/// process's resident memory cannot tell a leak of ours from the layer's.
struct Counting;

static LIVE_BYTES: AtomicI64 = AtomicI64::new(0);

// SAFETY: every call is passed on to the system allocator unchanged.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            LIVE_BYTES.fetch_add(layout.size() as i64, Ordering::Relaxed);
        }
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) };
        LIVE_BYTES.fetch_sub(layout.size() as i64, Ordering::Relaxed);
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if !p.is_null() {
            LIVE_BYTES.fetch_add(new_size as i64 - layout.size() as i64, Ordering::Relaxed);
        }
        p
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

fn heap_bytes() -> i64 {
    LIVE_BYTES.load(Ordering::Relaxed)
}

#[test]
fn a_thousand_frames_of_a_moving_scene_keep_memory_flat_and_leak_nothing() {
    let device = Device::new(&DeviceOptions {
        validation: true,
        core_checks_only: true,
        ..Default::default()
    })
    .unwrap_or_else(|e| panic!("{e}"));
    let mut scene = orbit();
    scene.render.width = 48;
    scene.render.height = 36;
    let mut renderer = Renderer::new(&device, &scene).unwrap();
    // The same 1000 frames twice: the first pass makes whatever the renderer
    // builds lazily for this motion (the multiview passes and pipelines of
    // each face mask the mirrors need, the driver's compiled shaders), so
    // growth over the second pass is a leak, not warm-up.
    let times: Vec<f64> = (0..2000).map(|i| (i % 1000) as f64 / 24.0).collect();
    // Live handles less those retired and waiting for the GPU, by kind.
    let settled = |live: Vec<(HandleKind, i64)>, retired: Vec<(HandleKind, i64)>| {
        live.into_iter()
            .zip(retired)
            .map(|((k, n), (_, r))| (k, n - r))
            .collect::<Vec<_>>()
    };
    // Room for both samples made before the first: pushing must not allocate.
    let mut at = Vec::with_capacity(2);
    renderer
        .render_sequence(&mut scene, &times, 2, |i, f| {
            assert!(f.faces_rendered > 0, "frame {i}: the scene moves, its probes re-render");
            // Frames 100 and 1000 of the second pass.
            if i == 1100 || i == 1999 {
                at.push((
                    heap_bytes(),
                    device.memory_bytes(),
                    settled(device.live_handles(), device.retired_handles()),
                    device.pending_deletions(),
                ));
            }
            Ok(())
        })
        .unwrap();
    let ((heap100, mem100, handles100, pending100), (heap1000, mem1000, handles1000, pending1000)) = (&at[0], &at[1]);
    eprintln!(
        "second pass, frame 100: heap {heap100} bytes, device memory {mem100:?}, {pending100} retired; \
         frame 1000: heap {heap1000} bytes, device memory {mem1000:?}, {pending1000} retired; live handles {handles1000:?}"
    );
    // Device memory exactly the same.
    assert_eq!(mem1000, mem100, "device memory grew");
    // Every kind of handle as many at both frames, not counting what waits
    // in the deletion queue (a frame's command buffer, retired with its
    // submission): a framebuffer or view made per frame and never destroyed
    // shows here.
    assert_eq!(handles1000, handles100, "live handles changed");
    assert!(
        handles1000.iter().all(|&(_, n)| n >= 0),
        "a kind destroyed more often than made: {handles1000:?}"
    );
    // The heap, counted exactly: measured 1 538 077 bytes at frame 100 and
    // 1 537 313 at frame 1000 (the deletion queue held 1 and 0 entries).
    // Within 16 KiB: a leak of 19 bytes a frame over the 900 frames fails
    // (a frame's picture, 48x36 RGBA f32, is 27 KiB).
    assert!(
        (heap1000 - heap100).abs() < 16 * 1024,
        "the heap went from {heap100} to {heap1000} bytes"
    );
    // Objects without memory (framebuffers, pipelines) must not pile up in
    // the deletion queue either.
    assert!(
        *pending1000 <= (*pending100).max(4),
        "retired objects pile up: {pending100} then {pending1000}"
    );
    device.check_validation().unwrap();
    drop(renderer);
    let messages = messages_after_drop(device);
    assert!(messages.is_empty(), "at exit: {messages:?}");
}
