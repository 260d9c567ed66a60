//! What the viewer's keys and mouse do: the camera (orbit, pan, dolly, fly)
//! and the actions that change the technique. Plain data in, plain data out:
//! the window's events and a script's lines come through the same `input`.

use glam::DVec3;
use std::collections::HashSet;

/// Degrees the camera orbits per pixel the mouse moves with the left button.
pub const ORBIT_DEGREES_PER_PIXEL: f64 = 0.25;
/// Pan per pixel, as a fraction of the distance to the target.
pub const PAN_PER_PIXEL: f64 = 0.002;
/// Each wheel line (up) brings the eye this much nearer the target.
pub const DOLLY_PER_LINE: f64 = 0.85;
/// WASD/QE speed: scene diagonals per second.
pub const FLY_DIAGONALS_PER_SECOND: f64 = 0.4;
/// The orbit keeps the eye at least this far (degrees) from straight above
/// or below the target, where "up" would stop meaning anything.
const POLE_DEGREES: f64 = 1.0;

/// The keys the viewer knows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Key {
    /// A letter or digit, lower case.
    Char(char),
    Space,
    Escape,
    F1,
    Up,
    Down,
    Left,
    Right,
}

impl Key {
    /// A key by its name in a script: a letter or digit, or space, escape,
    /// f1, up, down, left, right (any case).
    pub fn parse(name: &str) -> Option<Key> {
        let lower = name.to_ascii_lowercase();
        Some(match lower.as_str() {
            "space" => Key::Space,
            "escape" | "esc" => Key::Escape,
            "f1" => Key::F1,
            "up" => Key::Up,
            "down" => Key::Down,
            "left" => Key::Left,
            "right" => Key::Right,
            _ => {
                let mut chars = lower.chars();
                match (chars.next(), chars.next()) {
                    (Some(c), None) if c.is_ascii_alphanumeric() => Key::Char(c),
                    _ => return None,
                }
            }
        })
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Button {
    Left,
    Right,
}

/// One input event, from the window or a script.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Input {
    KeyDown(Key),
    KeyUp(Key),
    ButtonDown(Button),
    ButtonUp(Button),
    /// The pointer moved by this many pixels (right, down).
    Motion {
        dx: f64,
        dy: f64,
    },
    /// Wheel lines, positive away from the user.
    Wheel(f64),
}

/// What a key asks the viewer to do besides moving the camera.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    Pause,
    ResetCamera,
    NextStrategy,
    NextLookup,
    /// Bounces up (+1) or down (-1).
    Bounces(i32),
    /// Cube size doubled (+1) or halved (-1).
    CubeSize(i32),
    ToggleSkipping,
    NextUpdateMode,
    Screenshot,
    ToggleOverlay,
    Quit,
}

/// The keys and what they do, for the README and the overlay's help line.
pub const BINDINGS: &[(&str, &str)] = &[
    ("Space", "pause"),
    ("LMB / RMB / wheel", "orbit / pan / dolly"),
    ("W A S D Q E", "fly"),
    ("R", "reset the camera"),
    ("M", "strategy"),
    ("L", "lookup"),
    ("Up / Down", "bounces"),
    ("Right / Left", "cube size"),
    ("K", "skipping"),
    ("U", "update mode"),
    ("P", "screenshot"),
    ("F1", "overlay"),
    ("Esc", "quit"),
];

fn action_of(key: Key) -> Option<Action> {
    Some(match key {
        Key::Space => Action::Pause,
        Key::Char('r') => Action::ResetCamera,
        Key::Char('m') => Action::NextStrategy,
        Key::Char('l') => Action::NextLookup,
        Key::Up => Action::Bounces(1),
        Key::Down => Action::Bounces(-1),
        Key::Right => Action::CubeSize(1),
        Key::Left => Action::CubeSize(-1),
        Key::Char('k') => Action::ToggleSkipping,
        Key::Char('u') => Action::NextUpdateMode,
        Key::Char('p') => Action::Screenshot,
        Key::F1 => Action::ToggleOverlay,
        Key::Escape => Action::Quit,
        _ => return None,
    })
}

/// Where the camera is and looks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    pub eye: DVec3,
    pub target: DVec3,
    pub up: DVec3,
}

/// The pointer's and keys' state, and the camera once the user has moved it.
#[derive(Debug, Default)]
pub struct Controls {
    held: HashSet<Key>,
    left: bool,
    right: bool,
    /// None: the scene's own camera (animated as the scene says).
    pub camera: Option<Pose>,
}

impl Controls {
    /// Applies one input. `scene` is the scene camera's pose now (where the
    /// user's camera starts). Returns the action a key press asks for.
    pub fn input(&mut self, input: Input, scene: Pose) -> Option<Action> {
        match input {
            Input::KeyDown(k) => {
                // A held key repeats in the window; only its first press acts.
                if !self.held.insert(k) {
                    return None;
                }
                let action = action_of(k);
                if action == Some(Action::ResetCamera) {
                    self.camera = None;
                }
                return action;
            }
            Input::KeyUp(k) => {
                self.held.remove(&k);
            }
            Input::ButtonDown(b) | Input::ButtonUp(b) => {
                let down = matches!(input, Input::ButtonDown(_));
                match b {
                    Button::Left => self.left = down,
                    Button::Right => self.right = down,
                }
            }
            Input::Motion { dx, dy } => {
                if self.left {
                    let pose = self.camera.unwrap_or(scene);
                    self.camera = Some(orbit(pose, dx, dy));
                } else if self.right {
                    let pose = self.camera.unwrap_or(scene);
                    self.camera = Some(pan(pose, dx, dy));
                }
            }
            Input::Wheel(lines) => {
                let pose = self.camera.unwrap_or(scene);
                self.camera = Some(dolly(pose, lines));
            }
        }
        None
    }

    /// Moves the camera for the keys held over `dt` seconds (WASD forward,
    /// left, back, right; E up, Q down), at a speed set by the scene's size.
    pub fn fly(&mut self, dt: f64, scene: Pose, diagonal: f64) {
        let axis = |plus: char, minus: char| {
            f64::from(self.held.contains(&Key::Char(plus)) as u8)
                - f64::from(self.held.contains(&Key::Char(minus)) as u8)
        };
        let (forward, right, up) = (axis('w', 's'), axis('d', 'a'), axis('e', 'q'));
        if forward == 0.0 && right == 0.0 && up == 0.0 {
            return;
        }
        let pose = self.camera.unwrap_or(scene);
        let (f, r, u) = basis(pose);
        let step = (f * forward + r * right + u * up) * (FLY_DIAGONALS_PER_SECOND * diagonal * dt);
        self.camera = Some(Pose {
            eye: pose.eye + step,
            target: pose.target + step,
            up: pose.up,
        });
    }
}

/// Forward, right and up of a pose (unit, right-handed, up as seen).
fn basis(p: Pose) -> (DVec3, DVec3, DVec3) {
    let f = (p.target - p.eye).normalize_or(DVec3::NEG_Z);
    let r = f.cross(p.up).normalize_or(DVec3::X);
    (f, r, r.cross(f))
}

/// Turns the eye about the target: `dx` pixels about the up axis (dragging
/// right swings the eye to the left, so the scene turns with the pointer),
/// `dy` pixels over the top, stopping short of the poles.
pub fn orbit(p: Pose, dx: f64, dy: f64) -> Pose {
    let up = p.up.normalize_or(DVec3::Y);
    let offset = p.eye - p.target;
    let yaw = glam::DQuat::from_axis_angle(up, (-dx * ORBIT_DEGREES_PER_PIXEL).to_radians());
    let offset = yaw * offset;
    // Turning about offset x up by a positive angle moves the eye toward up;
    // the polar angle (from up) becomes polar - tilt, kept off the poles.
    let axis = offset.cross(up).normalize_or(DVec3::X);
    let polar = offset.angle_between(up).to_degrees();
    let tilt = (dy * ORBIT_DEGREES_PER_PIXEL).clamp(polar - 180.0 + POLE_DEGREES, polar - POLE_DEGREES);
    let offset = glam::DQuat::from_axis_angle(axis, tilt.to_radians()) * offset;
    Pose {
        eye: p.target + offset,
        ..p
    }
}

/// Slides eye and target across the view: the scene follows the pointer.
pub fn pan(p: Pose, dx: f64, dy: f64) -> Pose {
    let (_, r, u) = basis(p);
    let d = (p.eye - p.target).length() * PAN_PER_PIXEL;
    let step = (-r * dx + u * dy) * d;
    Pose {
        eye: p.eye + step,
        target: p.target + step,
        up: p.up,
    }
}

/// Moves the eye toward the target (positive lines) or away.
pub fn dolly(p: Pose, lines: f64) -> Pose {
    let offset = (p.eye - p.target) * DOLLY_PER_LINE.powf(lines.clamp(-50.0, 50.0));
    if offset.length() < 1e-9 {
        return p;
    }
    Pose {
        eye: p.target + offset,
        ..p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose() -> Pose {
        Pose {
            eye: DVec3::new(0.0, 1.0, 5.0),
            target: DVec3::new(0.0, 1.0, 0.0),
            up: DVec3::Y,
        }
    }

    fn close(a: DVec3, b: DVec3) -> bool {
        (a - b).length() < 1e-9
    }

    #[test]
    fn dragging_right_by_360_pixels_swings_the_eye_90_degrees_to_the_left() {
        // Looking down -Z from +Z, the eye's left is -X.
        let p = orbit(pose(), 360.0, 0.0);
        assert!(close(p.eye, DVec3::new(-5.0, 1.0, 0.0)), "{:?}", p.eye);
        assert_eq!(p.target, pose().target);
        // And back.
        assert!(close(orbit(p, -360.0, 0.0).eye, pose().eye));
    }

    #[test]
    fn orbiting_over_the_top_stops_short_of_the_pole() {
        // Dragging down raises the eye over the top, stopping 1 degree short.
        let polar = |p: Pose| (p.eye - p.target).angle_between(DVec3::Y).to_degrees();
        let top = orbit(pose(), 0.0, 10_000.0);
        assert!((polar(top) - POLE_DEGREES).abs() < 1e-9, "{}", polar(top));
        assert!(top.eye.z > 0.0, "still on the eye's side");
        let bottom = orbit(pose(), 0.0, -10_000.0);
        assert!(
            (polar(bottom) - (180.0 - POLE_DEGREES)).abs() < 1e-9,
            "{}",
            polar(bottom)
        );
        assert!(
            ((top.eye - top.target).length() - 5.0).abs() < 1e-9,
            "the distance is kept"
        );
        // 40 px down: 10 degrees up, in the plane of the eye and up.
        let up10 = orbit(pose(), 0.0, 40.0);
        let (s, c) = 10f64.to_radians().sin_cos();
        assert!(
            close(up10.eye, DVec3::new(0.0, 1.0 + 5.0 * s, 5.0 * c)),
            "{:?}",
            up10.eye
        );
    }

    #[test]
    fn pan_moves_eye_and_target_together_and_dolly_keeps_the_direction() {
        let p = pan(pose(), 100.0, 0.0);
        assert!(close(p.eye - p.target, pose().eye - pose().target));
        assert!(p.eye.x < 0.0, "dragging right moves the camera left: {:?}", p.eye);
        let d = dolly(pose(), 2.0);
        assert!(close(d.eye, DVec3::new(0.0, 1.0, 5.0 * 0.85 * 0.85)));
        assert!(close(dolly(d, -2.0).eye, pose().eye));
    }

    #[test]
    fn keys_act_once_per_press_and_r_gives_the_scene_camera_back() {
        let mut c = Controls::default();
        assert_eq!(
            c.input(Input::KeyDown(Key::Char('l')), pose()),
            Some(Action::NextLookup)
        );
        assert_eq!(c.input(Input::KeyDown(Key::Char('l')), pose()), None, "a repeat");
        c.input(Input::KeyUp(Key::Char('l')), pose());
        assert_eq!(
            c.input(Input::KeyDown(Key::Char('l')), pose()),
            Some(Action::NextLookup)
        );
        c.input(Input::ButtonDown(Button::Left), pose());
        c.input(Input::Motion { dx: 10.0, dy: 0.0 }, pose());
        assert!(c.camera.is_some());
        c.input(Input::ButtonUp(Button::Left), pose());
        let moved = c.camera;
        c.input(Input::Motion { dx: 10.0, dy: 0.0 }, pose());
        assert_eq!(c.camera, moved, "motion without a button moves nothing");
        assert_eq!(
            c.input(Input::KeyDown(Key::Char('r')), pose()),
            Some(Action::ResetCamera)
        );
        assert_eq!(c.camera, None);
    }

    #[test]
    fn each_fly_key_moves_along_its_own_axis_at_the_stated_speed() {
        // Looking down -Z with +Y up: forward -Z, right +X.
        let d = FLY_DIAGONALS_PER_SECOND * 10.0;
        for (key, dir) in [
            ('w', DVec3::NEG_Z),
            ('s', DVec3::Z),
            ('d', DVec3::X),
            ('a', DVec3::NEG_X),
            ('e', DVec3::Y),
            ('q', DVec3::NEG_Y),
        ] {
            let mut c = Controls::default();
            c.input(Input::KeyDown(Key::Char(key)), pose());
            for _ in 0..10 {
                c.fly(0.1, pose(), 10.0);
            }
            let p = c.camera.expect("flying moves the camera");
            assert!(close(p.eye, pose().eye + dir * d), "{key}: {:?}", p.eye);
            assert!(
                close(p.eye - p.target, pose().eye - pose().target),
                "{key}: the view direction is kept"
            );
            c.input(Input::KeyUp(Key::Char(key)), pose());
            c.fly(1.0, pose(), 10.0);
            assert_eq!(c.camera, Some(p), "{key} released: no motion");
        }
        // W and S together cancel.
        let mut c = Controls::default();
        c.input(Input::KeyDown(Key::Char('w')), pose());
        c.input(Input::KeyDown(Key::Char('s')), pose());
        c.fly(1.0, pose(), 10.0);
        assert_eq!(c.camera, None);
    }

    #[test]
    fn key_names_parse() {
        assert_eq!(Key::parse("L"), Some(Key::Char('l')));
        assert_eq!(Key::parse("space"), Some(Key::Space));
        assert_eq!(Key::parse("F1"), Some(Key::F1));
        assert_eq!(Key::parse("Up"), Some(Key::Up));
        assert_eq!(Key::parse("ll"), None);
        assert_eq!(Key::parse("?"), None);
    }
}
