//! Naming GPU time: the frame records a timestamp after every pass its pass
//! list times and after each bounce round, and each named pass is the time
//! between two of them.

use crate::render::frame::passes::PassKind;
use crate::vk::timing::Timestamps;
use crate::vk::Cmd;
use std::cell::{Cell, RefCell};

/// A timed pass: between stamp `start` and stamp `end`.
#[derive(Debug, Clone, PartialEq)]
pub struct PassStamps {
    pub name: String,
    pub kind: PassKind,
    pub start: u32,
    pub end: u32,
    /// The triangles it drew (each view of a multiview pass counted).
    pub triangles: u64,
}

/// A pass's GPU time in a finished frame.
#[derive(Debug, Clone, PartialEq)]
pub struct PassTiming {
    pub name: String,
    pub kind: PassKind,
    /// When the pass started, after the frame's first stamp.
    pub start_ms: f64,
    pub gpu_ms: f64,
    /// The triangles it drew (each view of a multiview pass counted; 0 for
    /// a compute pass; a round: its passes').
    pub triangles: u64,
}

/// Writes stamps while a frame is recorded and remembers what they bound.
/// Without timestamps it records nothing and every stamp is 0.
pub struct Stamper<'a> {
    timestamps: Option<&'a Timestamps>,
    next: Cell<u32>,
    passes: RefCell<Vec<PassStamps>>,
    /// Set once a stamp did not fit the pool.
    overflowed: Cell<bool>,
}

impl<'a> Stamper<'a> {
    pub fn new(timestamps: Option<&'a Timestamps>) -> Stamper<'a> {
        Stamper {
            timestamps,
            next: Cell::new(0),
            passes: RefCell::new(Vec::new()),
            overflowed: Cell::new(false),
        }
    }

    /// Writes the next stamp (once every earlier command has finished) and
    /// returns its index.
    pub fn stamp(&self, cmd: &Cmd<'_>) -> u32 {
        let i = self.next.get();
        if let Some(t) = self.timestamps {
            if t.stamp(cmd, i) {
                self.next.set(i + 1);
            } else if !self.overflowed.replace(true) {
                // The frame's stamp count undercounted what it records: the
                // later passes show no time instead of writing past the pool.
                log::error!(
                    "a frame wants more than the {} timestamps it was given; later passes are not timed",
                    t.capacity()
                );
            }
        }
        self.last()
    }

    /// The stamp last written (where the next pass starts).
    pub fn last(&self) -> u32 {
        self.next.get().saturating_sub(1)
    }

    /// Names the time from stamp `start` to a stamp written now.
    pub fn pass(&self, cmd: &Cmd<'_>, name: String, kind: PassKind, start: u32, triangles: u64) {
        let end = self.stamp(cmd);
        if self.timestamps.is_some() {
            self.passes.borrow_mut().push(PassStamps {
                name,
                kind,
                start,
                end,
                triangles,
            });
        }
    }

    pub fn stamps_written(&self) -> u32 {
        self.next.get()
    }

    pub fn into_passes(self) -> Vec<PassStamps> {
        self.passes.into_inner()
    }
}

/// The triangles a frame's `passes` drew: every pass's but the rounds',
/// which count their passes' again.
pub fn triangles_drawn(passes: &[PassTiming]) -> u64 {
    passes
        .iter()
        .filter(|p| p.kind != PassKind::Round)
        .map(|p| p.triangles)
        .sum()
}

/// Milliseconds of each named pass, from the stamps' nanoseconds since stamp 0.
pub fn pass_timings(passes: &[PassStamps], ns: &[f64]) -> Vec<PassTiming> {
    passes
        .iter()
        .map(|p| PassTiming {
            name: p.name.clone(),
            kind: p.kind,
            start_ms: ns[p.start as usize] / 1e6,
            gpu_ms: (ns[p.end as usize] - ns[p.start as usize]) / 1e6,
            triangles: p.triangles,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pass_lasts_from_its_start_stamp_to_its_end_stamp() {
        let passes = vec![
            PassStamps {
                name: "probe a face +X".into(),
                kind: PassKind::Face,
                start: 0,
                end: 1,
                triangles: 12,
            },
            PassStamps {
                name: "round 1".into(),
                kind: PassKind::Round,
                start: 0,
                end: 2,
                triangles: 12,
            },
        ];
        let t = pass_timings(&passes, &[0.0, 2.5e6, 4.0e6]);
        assert_eq!(t[0].gpu_ms, 2.5);
        assert_eq!(t[1].gpu_ms, 4.0);
        assert_eq!(t[1].start_ms, 0.0);
        assert_eq!(t[1].kind.name(), "round");
    }
}
