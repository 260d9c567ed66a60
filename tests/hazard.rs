//! Synchronization validation is on in every validated run: a frame with one
//! barrier left out on purpose fails with the layer's hazard, and the same
//! frame with the barrier passes. Without hazard tracking (the layer's default)
//! the first half fails.

mod common;

use cubeflect::render::{DroppedBarrier, Renderer};
use cubeflect::scene::RenderOverrides;
use cubeflect::Error;

fn per_face_hybrid() -> cubeflect::scene::Scene {
    let overrides = RenderOverrides {
        strategy: Some("per-face".into()),
        lookup: Some("hybrid".into()),
        ..common::small()
    };
    common::load(&common::repo().join("scenes/default.toml"), &overrides)
}

/// Renders one frame, dropping the barrier `dropped` names; every validation
/// message the frame and the device's destruction raised.
fn messages(dropped: Option<DroppedBarrier>) -> Vec<String> {
    let scene = per_face_hybrid();
    let device = common::device();
    let mut renderer = Renderer::new(&device, &scene).unwrap_or_else(|e| panic!("{e}"));
    if let Some(which) = dropped {
        renderer.drop_barrier_for_test(which);
    }
    let mut said = match renderer.render(&scene) {
        Ok(_) => Vec::new(),
        Err(Error::Validation(m)) => m,
        Err(e) => panic!("the frame failed for another reason: {e}"),
    };
    drop(renderer);
    said.extend(common::messages_after_drop(device));
    said
}

#[test]
fn a_dropped_barrier_is_reported_as_a_read_after_write_hazard() {
    let said = messages(Some(DroppedBarrier::Distances));
    assert!(
        said.iter()
            .any(|m| m.contains("SYNC-HAZARD-READ-AFTER-WRITE") && m.contains("probe distances")),
        "no hazard on the distances with their barrier left out: {said:#?}"
    );
}

#[test]
fn a_march_pass_without_its_wait_for_the_march_list_is_reported() {
    // The march pass's indirect dispatch reads the group count the main
    // pass's fragment shaders raised as they appended their mirror rays;
    // without its wait on the march list the layer sees that read race the
    // writes. (Its shader's reads of the list stay ordered even so: the one
    // barrier before the pass also meets its waits on the main pass's colour
    // and ray list, from the same fragment stage.)
    let said = messages(Some(DroppedBarrier::MarchList));
    assert!(
        said.iter()
            .any(|m| m.contains("SYNC-HAZARD-READ-AFTER-WRITE") && m.contains("march list")),
        "no hazard on the march list with its barrier left out: {said:#?}"
    );
}

#[test]
fn a_trace_pass_without_its_wait_for_the_ray_list_is_reported() {
    // The trace pass's indirect dispatch reads the group count the march
    // pass raised as it appended the rays; without its wait on the ray list
    // the layer sees that read race the writes. (Its shader's reads stay
    // ordered by its wait on the colour the march pass wrote.)
    let said = messages(Some(DroppedBarrier::RayList));
    assert!(
        said.iter()
            .any(|m| m.contains("SYNC-HAZARD-READ-AFTER-WRITE") && m.contains("ray list")),
        "no hazard on the ray list with its barrier left out: {said:#?}"
    );
}

#[test]
fn with_the_barrier_the_same_frame_is_clean() {
    let said = messages(None);
    assert!(said.is_empty(), "{said:#?}");
}
