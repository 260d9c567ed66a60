//! `view --script FILE`: input events replayed at given frame numbers, so a
//! session can be tested deterministically. One event per line:
//!
//! ```text
//! # frame  event
//! 10  key l              # press and release (also: press KEY, release KEY)
//! 20  drag left 120 0    # button held while the pointer moves (left or right)
//! 25  wheel 2            # lines, positive toward the scene
//! 30  resize 320 240     # ask the window for a new inner size
//! 40  screenshot a.png   # write the image presented at this frame
//! 50  quit
//! ```
//! Events of a frame apply, in file order, before that frame is rendered.

use super::controls::{Button, Input, Key};
use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

/// What a script line does.
#[derive(Debug, Clone, PartialEq)]
pub enum Step {
    Input(Vec<Input>),
    Resize(u32, u32),
    Screenshot(PathBuf),
    Quit,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Event {
    pub frame: u64,
    pub step: Step,
}

/// A parsed script: events in frame order (file order within a frame).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Script {
    pub events: Vec<Event>,
}

/// Largest window side a script may ask for.
const MAX_SIDE: u32 = 16384;

impl Script {
    pub fn load(path: &Path) -> Result<Script> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::BadInput(format!("{}: {e}", path.display())))?;
        Self::parse(path, &text)
    }

    /// Parses `text`; errors name `path`, the line and what was expected.
    pub fn parse(path: &Path, text: &str) -> Result<Script> {
        let mut events = Vec::new();
        for (n, raw) in text.lines().enumerate() {
            let line = raw.split('#').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            let at = |message: String| Error::BadInput(format!("{}:{}: {message}", path.display(), n + 1));
            let words: Vec<&str> = line.split_whitespace().collect();
            let frame: u64 = words[0]
                .parse()
                .map_err(|_| at(format!("expected a frame number first, got {:?}", words[0])))?;
            let args = &words[1..];
            let number = |i: usize, what: &str| -> Result<f64> {
                let w = args.get(i).ok_or_else(|| at(format!("{} needs {what}", args[0])))?;
                w.parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite() && v.abs() <= 1e6)
                    .ok_or_else(|| at(format!("{what}: expected a number within ±1e6, got {w:?}")))
            };
            let key = |i: usize| -> Result<Key> {
                let w = args.get(i).ok_or_else(|| at(format!("{} needs a key name", args[0])))?;
                Key::parse(w).ok_or_else(|| {
                    at(format!(
                        "unknown key {w:?}: expected a letter, a digit, space, escape, f1, up, down, left or right"
                    ))
                })
            };
            let Some(&name) = args.first() else {
                return Err(at("expected an event after the frame number".into()));
            };
            let (step, count) = match name {
                "key" => (Step::Input(vec![Input::KeyDown(key(1)?), Input::KeyUp(key(1)?)]), 2),
                "press" => (Step::Input(vec![Input::KeyDown(key(1)?)]), 2),
                "release" => (Step::Input(vec![Input::KeyUp(key(1)?)]), 2),
                "drag" => {
                    let button = match args.get(1).copied() {
                        Some("left") => Button::Left,
                        Some("right") => Button::Right,
                        other => return Err(at(format!("drag needs left or right, got {other:?}"))),
                    };
                    let (dx, dy) = (number(2, "dx")?, number(3, "dy")?);
                    (
                        Step::Input(vec![
                            Input::ButtonDown(button),
                            Input::Motion { dx, dy },
                            Input::ButtonUp(button),
                        ]),
                        4,
                    )
                }
                "wheel" => (Step::Input(vec![Input::Wheel(number(1, "lines")?)]), 2),
                "resize" => {
                    let (w, h) = (number(1, "a width")?, number(2, "a height")?);
                    let side = |v: f64| (v.fract() == 0.0 && (1.0..=MAX_SIDE as f64).contains(&v)).then_some(v as u32);
                    match (side(w), side(h)) {
                        (Some(w), Some(h)) => (Step::Resize(w, h), 3),
                        _ => {
                            return Err(at(format!(
                                "resize needs whole sides from 1 to {MAX_SIDE}, got {w} x {h}"
                            )))
                        }
                    }
                }
                "screenshot" => {
                    let file = args.get(1).ok_or_else(|| at("screenshot needs a file".into()))?;
                    let file = PathBuf::from(file);
                    crate::check_output_path("screenshot", &file).map_err(|e| at(e.to_string()))?;
                    (Step::Screenshot(file), 2)
                }
                "quit" => (Step::Quit, 1),
                other => {
                    return Err(at(format!(
                        "unknown event {other:?}: expected key, press, release, drag, wheel, resize, screenshot or quit"
                    )))
                }
            };
            if args.len() > count {
                return Err(at(format!("unexpected {:?} after the {name} event", args[count])));
            }
            events.push(Event { frame, step });
        }
        // Stable: a frame's events keep their file order.
        events.sort_by_key(|e| e.frame);
        Ok(Script { events })
    }

    /// The events of `frame`, in order.
    pub fn at(&self, frame: u64) -> impl Iterator<Item = &Event> {
        self.events.iter().filter(move |e| e.frame == frame)
    }

    /// The last frame any event names.
    pub fn last_frame(&self) -> Option<u64> {
        self.events.last().map(|e| e.frame)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Script> {
        Script::parse(Path::new("s.txt"), text)
    }

    #[test]
    fn events_parse_in_frame_order() {
        let s = parse("# a comment\n20 key L\n\n5 drag left 120 -4  # orbit\n5 wheel 2\n30 resize 320 240\n40 quit\n")
            .unwrap();
        let frames: Vec<u64> = s.events.iter().map(|e| e.frame).collect();
        assert_eq!(frames, [5, 5, 20, 30, 40]);
        assert_eq!(
            s.events[0].step,
            Step::Input(vec![
                Input::ButtonDown(Button::Left),
                Input::Motion { dx: 120.0, dy: -4.0 },
                Input::ButtonUp(Button::Left)
            ])
        );
        assert_eq!(s.events[1].step, Step::Input(vec![Input::Wheel(2.0)]));
        assert_eq!(
            s.events[2].step,
            Step::Input(vec![Input::KeyDown(Key::Char('l')), Input::KeyUp(Key::Char('l'))])
        );
        assert_eq!(s.events[3].step, Step::Resize(320, 240));
        assert_eq!(s.at(5).count(), 2);
        assert_eq!(s.last_frame(), Some(40));
    }

    #[test]
    fn errors_name_the_file_and_line() {
        for (text, wanted) in [
            ("x key l", "s.txt:1: expected a frame number"),
            ("1 quit\n2 key", "s.txt:2: key needs a key name"),
            ("1 key ll", "s.txt:1: unknown key \"ll\""),
            ("1 jump", "s.txt:1: unknown event \"jump\""),
            ("1 drag middle 1 2", "s.txt:1: drag needs left or right"),
            ("1 drag left 1 NaN", "s.txt:1: dy: expected a number"),
            ("1 resize 0 10", "s.txt:1: resize needs whole sides"),
            ("1 resize 10.5 10", "s.txt:1: resize needs whole sides"),
            ("1 quit now", "s.txt:1: unexpected \"now\" after the quit event"),
            (
                "1 screenshot /no/such/dir/a.png",
                "s.txt:1: screenshot /no/such/dir/a.png: folder",
            ),
            ("-1 quit", "s.txt:1: expected a frame number"),
        ] {
            let e = parse(text).unwrap_err().to_string();
            assert!(e.starts_with(wanted), "{text:?}: {e}");
            assert!(matches!(parse(text), Err(Error::BadInput(_))), "bad input (exit 2)");
        }
    }
}
