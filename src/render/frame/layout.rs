//! Where each probe lives in the probe images: the one owner of their index
//! arithmetic. Slot-major: the cubes (or planar layers) of one slot are
//! contiguous, so each slot is one array view, and a round samples the slot
//! it does not write.

use crate::gpu_scene::view::MAIN_VIEW;
use std::ops::Range;

/// Layers of one cube: Vulkan's faces +X, -X, +Y, -Y, +Z, -Z.
pub const CUBE_FACES: u32 = 6;

/// `probes` probes, each with one image in each of `slots` slots.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ProbeLayout {
    pub probes: usize,
    pub slots: usize,
}

impl ProbeLayout {
    pub fn new(probes: usize, slots: usize) -> ProbeLayout {
        ProbeLayout { probes, slots }
    }

    /// Images in every slot.
    pub fn count(&self) -> usize {
        self.probes * self.slots
    }

    /// The index of probe `probe`'s image in `slot`, among every slot's
    /// (a cube of the cube array, a layer of the planar array).
    pub fn index(&self, slot: usize, probe: usize) -> usize {
        debug_assert!(
            slot < self.slots && probe < self.probes,
            "({slot}, {probe}) in {self:?}"
        );
        slot * self.probes + probe
    }

    /// (slot, probe) of image `index`: `index`'s inverse.
    pub fn slot_and_probe(&self, index: usize) -> (usize, usize) {
        (index / self.probes, index % self.probes)
    }

    /// The indices of slot `slot`'s images (one array view).
    pub fn slot_indices(&self, slot: usize) -> Range<usize> {
        slot * self.probes..(slot + 1) * self.probes
    }

    /// Layers of every cube in every slot.
    pub fn cube_layers(&self) -> u32 {
        self.count() as u32 * CUBE_FACES
    }

    /// The layers of slot `slot`'s cubes (one cube-array view).
    pub fn slot_cube_layers(&self, slot: usize) -> Range<u32> {
        let images = self.slot_indices(slot);
        first_layer(images.start)..first_layer(images.end)
    }
}

/// The first layer (face +X) of cube `cube`.
pub fn first_layer(cube: usize) -> u32 {
    cube as u32 * CUBE_FACES
}

/// The view index of face +X of probe render `render` (the others follow),
/// after the main view and `planar` planar probes' views.
pub fn first_face_view(planar: usize, render: usize) -> u32 {
    MAIN_VIEW + 1 + planar as u32 + 6 * render as u32
}

/// The view of planar probe `index`'s camera.
pub fn planar_view(index: usize) -> u32 {
    MAIN_VIEW + 1 + index as u32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_slot_and_probe_has_its_own_image_and_slots_are_contiguous() {
        let l = ProbeLayout::new(3, 2);
        let all: Vec<usize> = (0..2).flat_map(|s| (0..3).map(move |p| l.index(s, p))).collect();
        assert_eq!(all, (0..6).collect::<Vec<_>>(), "slot-major, no gaps");
        for i in 0..l.count() {
            let (s, p) = l.slot_and_probe(i);
            assert_eq!(l.index(s, p), i);
        }
        assert_eq!(l.cube_layers(), 36);
        assert_eq!((l.slot_indices(0), l.slot_indices(1)), (0..3, 3..6));
        assert_eq!((l.slot_cube_layers(0), l.slot_cube_layers(1)), (0..18, 18..36));
        // Probe 2 of slot 1 is cube 5: layers 30..36, the end of slot 1's view.
        assert_eq!(first_layer(l.index(1, 2)), 30);
        assert!(l.slot_cube_layers(1).contains(&(first_layer(l.index(1, 2)) + 5)));
    }
}
