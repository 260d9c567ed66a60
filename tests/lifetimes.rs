//! Resource lifetimes on the GPU with validation on: the deletion queue keeps
//! what a running submission uses, a construction that fails half-way leaks
//! nothing, frames in flight give the same pictures as frames one at a time,
//! and a long sequence does not grow.

mod common;
use ash::vk;
use common::{device, load, messages_after_drop, orbit, repo, skipped, small};
use cubeflect::reference::{render_reference_with, Backend};
use cubeflect::render::{Renderer, FRAMES_IN_FLIGHT};
use cubeflect::scene::Scene;
use cubeflect::vk::{Buffer, Device};
use cubeflect::Error;
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

#[test]
fn the_leak_check_sees_a_handle_never_destroyed() {
    // The check the tests below rely on: destroying a device with a live
    // object of it makes the layer say so.
    let device = device();
    let info = vk::BufferCreateInfo::default()
        .size(256)
        .usage(vk::BufferUsageFlags::STORAGE_BUFFER);
    // SAFETY: a valid buffer on a live device, deliberately never destroyed.
    let _leaked = unsafe { device.raw.create_buffer(&info, None) }.unwrap();
    let messages = messages_after_drop(device);
    assert!(
        messages
            .iter()
            .any(|m| m.contains("VkBuffer") && m.contains("not been destroyed")),
        "no leak reported: {messages:?}"
    );
}

#[test]
fn closing_a_device_fails_with_what_the_layer_said_at_its_destruction() {
    // What every command ends with: a handle left alive is named when the
    // device is destroyed, and that fails the command like any message.
    let device = device();
    let info = vk::SemaphoreCreateInfo::default();
    // SAFETY: a valid semaphore on a live device, deliberately never destroyed.
    let _leaked = unsafe { device.raw.create_semaphore(&info, None) }.unwrap();
    device
        .check_validation()
        .unwrap_or_else(|e| panic!("clean before closing: {e}"));
    match Device::close(device) {
        Err(Error::Validation(m)) => assert!(
            m.iter()
                .any(|m| m.contains("VkSemaphore") && m.contains("not been destroyed")),
            "{m:?}"
        ),
        other => panic!("expected the leak to fail the close, got {other:?}"),
    }
    // And a clean device closes cleanly.
    Device::close(common::device()).unwrap_or_else(|e| panic!("{e}"));
}

#[test]
fn a_buffer_dropped_while_the_gpu_uses_it_outlives_the_submission() {
    let device = device();
    let buffer = Buffer::new(
        &device,
        "busy",
        64 << 20,
        vk::BufferUsageFlags::TRANSFER_DST,
        MemoryLocation::GpuOnly,
    )
    .unwrap();
    let ((), serial) = device
        .submit("fill", |cmd| {
            cmd.fill_buffer(&buffer, 7);
            Ok(())
        })
        .unwrap();
    // Destroying it now would be an error the layer reports ("in use by a
    // command buffer"): the queue must keep it until the fill has completed.
    drop(buffer);
    assert!(device.pending_deletions() >= 1, "the buffer went at once");
    assert_eq!(device.live_allocations(), 1, "its memory is still held");
    device.wait(serial).unwrap();
    assert_eq!(device.pending_deletions(), 0, "completed work frees what it held");
    assert_eq!(device.live_allocations(), 0);
    let messages = messages_after_drop(device);
    assert!(messages.is_empty(), "{messages:?}");
}

/// Makes allocation n (0, 1, 2, ...) fail in `build` until it succeeds; after
/// each failure nothing may be left: no allocation, no retired object once
/// idle, and (at the end) no object the layer finds at device destruction.
/// Returns how many allocations the successful build made.
fn fails_cleanly_at_every_allocation(device: Arc<Device>, build: impl Fn(&Arc<Device>) -> Result<(), Error>) -> u64 {
    let mut n = 0;
    loop {
        device.fail_allocations_after(n);
        let result = build(&device);
        device.fail_allocations_after(u64::MAX);
        device.wait_idle().unwrap();
        assert_eq!(
            device.live_allocations(),
            0,
            "allocation {n} failed: memory left behind"
        );
        assert_eq!(device.pending_deletions(), 0);
        match result {
            Err(Error::Allocation { what, .. }) => assert!(what.contains("injected"), "{what}"),
            Err(e) => panic!("allocation {n}: expected the injected failure, got {e}"),
            Ok(()) => break,
        }
        n += 1;
    }
    let messages = messages_after_drop(device);
    assert!(messages.is_empty(), "objects left behind: {messages:?}");
    n
}

#[test]
fn a_renderer_that_fails_half_way_leaks_nothing() {
    // Two mirrors (probe slots), a texture and an OBJ: every kind of resource.
    for (name, lookup) in [("two_mirrors.toml", None), ("obj.toml", Some("trace"))] {
        let mut scene = load(&repo().join("scenes").join(name), &small());
        if let Some(l) = lookup {
            scene.render.lookup = cubeflect::scene::Lookup::parse(l).unwrap();
        }
        let made = fails_cleanly_at_every_allocation(device(), |d| {
            let mut r = Renderer::new(d, &scene)?;
            r.render(&scene).map(|_| ())
        });
        assert!(
            made > 10,
            "{name}: only {made} allocations: the failure never reached the late steps"
        );
    }
}

#[test]
fn a_reference_that_fails_half_way_leaks_nothing() {
    let mut scene = load(&repo().join("scenes/default.toml"), &small());
    scene.render.width = 32;
    scene.render.height = 24;
    let plain = device();
    let info = plain.info.clone();
    drop(plain);
    // Every backend this device has: the hardware ones also build acceleration
    // structures, and the ray-tracing pipeline a shader binding table.
    let mut backends = vec![Backend::Compute];
    if info.acceleration_structure && info.ray_query {
        backends.push(Backend::RayQuery);
    } else {
        skipped(&format!(
            "{}: no hardware ray queries, the ray-query backend's allocations are not failed",
            info.name
        ));
    }
    if info.acceleration_structure && info.ray_tracing_pipeline {
        backends.push(Backend::RtPipeline);
    } else {
        skipped(&format!(
            "{}: no ray-tracing pipeline, its backend's allocations are not failed",
            info.name
        ));
    }
    for backend in backends {
        let device = Device::new(&backend.device_options(true)).unwrap();
        let made =
            fails_cleanly_at_every_allocation(device, |d| render_reference_with(d, &scene, 1, backend).map(|_| ()));
        // Compute: the scene's textures, uniforms, views, BVH, output, parameters.
        assert!(made >= 9, "{backend:?}: only {made} allocations");
    }
}

fn sequence(scene: &mut Scene, renderer: &mut Renderer, times: &[f64], in_flight: usize) -> Vec<Vec<f32>> {
    let mut out = Vec::new();
    renderer
        .render_sequence(scene, times, in_flight, |i, f| {
            assert_eq!(i, out.len(), "frames arrive in order");
            out.push(f.rgba);
            Ok(())
        })
        .unwrap();
    out
}

#[test]
fn frames_in_flight_give_the_pictures_of_frames_one_at_a_time() {
    let device = device();
    let mut scene = orbit();
    let mut renderer = Renderer::new(&device, &scene).unwrap();
    let times = [0.0, 0.37, 0.74, 1.11, 1.48, 1.85];
    // Two frames on the GPU at once: the second is planned, written and
    // submitted while the first may still run, each in its own slot.
    let mut overlapped = Vec::new();
    for pair in times.chunks(FRAMES_IN_FLIGHT) {
        for &t in pair {
            scene.set_time(t);
            renderer.submit(&scene).unwrap();
        }
        assert_eq!(renderer.in_flight(), FRAMES_IN_FLIGHT);
        assert!(renderer.submit(&scene).is_err(), "a third frame has no slot");
        for _ in pair {
            overlapped.push(renderer.finish().unwrap().rgba);
        }
    }
    let one_by_one = sequence(&mut scene, &mut renderer, &times, 1);
    for (i, (a, b)) in overlapped.iter().zip(&one_by_one).enumerate() {
        assert!(a == b, "frame {i} differs between two in flight and one at a time");
    }
    assert!(overlapped[0] != overlapped[3], "the scene moves: frames must differ");
    // The same through render_sequence, and with lookup "trace" (a BVH per
    // frame slot, rebuilt as the scene moves).
    assert!(sequence(&mut scene, &mut renderer, &times, 2) == one_by_one);
    scene.render.lookup = cubeflect::scene::Lookup::Trace;
    let mut tracer = Renderer::new(&device, &scene).unwrap();
    let traced = sequence(&mut scene, &mut tracer, &times, 2);
    assert!(
        traced == sequence(&mut scene, &mut tracer, &times, 1),
        "trace: frames differ"
    );
    device.check_validation().unwrap();
}

#[test]
fn a_long_sequence_holds_no_more_memory_than_a_short_one() {
    let device = device();
    let mut scene = orbit();
    let mut renderer = Renderer::new(&device, &scene).unwrap();
    let times: Vec<f64> = (0..60).map(|i| i as f64 / 24.0).collect();
    let mut seen = Vec::new();
    renderer
        .render_sequence(&mut scene, &times, 2, |_, _| {
            seen.push((device.live_allocations(), device.pending_deletions()));
            Ok(())
        })
        .unwrap();
    let (allocations, _) = seen[5];
    for (i, &(a, pending)) in seen.iter().enumerate().skip(5) {
        assert_eq!(a, allocations, "frame {i}: allocations grew from {allocations} to {a}");
        assert!(
            pending <= 4,
            "frame {i}: {pending} retired objects wait: the queue does not drain"
        );
    }
    device.check_validation().unwrap();
}

#[test]
fn stamps_past_the_pool_are_not_written() {
    // Lavapipe writes a timestamp past its pool's end outside the pool's
    // memory (a crash, or a corrupted heap): the stamper stops at the pool.
    let device = device();
    let Some(pool) = cubeflect::vk::timing::Timestamps::new(&device, "two stamps", 2).unwrap() else {
        common::skipped("the device has no timestamps");
        return;
    };
    let written = device
        .submit_and_wait("five stamps", |cmd| {
            pool.reset(cmd);
            let stamper = cubeflect::render::gpu::timing::Stamper::new(Some(&pool));
            let last: Vec<u32> = (0..5).map(|_| stamper.stamp(cmd)).collect();
            pool.copy_results(cmd, stamper.stamps_written());
            Ok((last, stamper.stamps_written()))
        })
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(written, (vec![0, 1, 1, 1, 1], 2));
    drop(pool);
    let m = messages_after_drop(device);
    assert!(m.is_empty(), "{m:?}");
}
