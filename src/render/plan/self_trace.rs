//! Which mirrors follow their reflected ray through their own mesh before
//! their probe (issue 21: a probe never holds its own reflector, so a
//! concave mirror would miss itself), and with how many reflections.

use super::types::{ProbePlan, Reflection};
use crate::scene::{Lookup, Object, Scene};

/// Whether `o`'s probe lookup traces its own mesh first: a sharp mirror
/// whose `self_trace` is on (`[object.probe] self`; `--no-self` turns every
/// one off), under a lookup that reads probes and a bounce budget that
/// reflects at all. Lookup "trace" traces the whole scene, the mirror
/// included, already; a rough mirror's lobe is left to its prefiltered
/// probe.
pub fn traces_itself(scene: &Scene, o: &Object) -> bool {
    o.self_trace
        && !scene.render.no_self
        && o.material.roughness == 0.0
        && scene.render.lookup != Lookup::Trace
        && scene.render.bounces > 0
}

/// `Draw::self_trace` for object `i` drawn with `reflection` at reflection
/// depth `depth` (1: the main pass; in a probe face, `rounds::face_depth`):
/// the reflections left after its own, as
/// trace counts them. Only a cube probe's lookup traces itself (a planar
/// probe's mirror is flat; a mirror showing the environment has no bounce
/// to spend).
pub(super) fn self_trace(
    scene: &Scene,
    probes: &[ProbePlan],
    i: usize,
    reflection: Reflection,
    depth: u32,
) -> Option<u32> {
    let cube = matches!(reflection, Reflection::Probe(p) if probes[p].planar.is_none());
    (cube && traces_itself(scene, &scene.objects[i])).then(|| scene.render.bounces.saturating_sub(depth))
}
