//! Motion: spin about an object's own origin, bob up and down, orbit about a
//! line. world(t) = Orbit(t) * Bob(t) * T * Spin(t) * Rz * Ry * Rx * S.
//! Angles turn counter-clockwise about their axis by the right-hand rule.

use glam::{DMat4, DVec3};
use std::f64::consts::TAU;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spin {
    /// Unit axis through the object's own origin.
    pub axis: DVec3,
    /// Seconds per turn.
    pub period: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bob {
    pub amplitude: f64,
    pub period: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Orbit {
    pub center: DVec3,
    /// Unit axis of the line through `center`.
    pub axis: DVec3,
    pub period: f64,
    /// Degrees added to the angle at every time.
    pub phase: f64,
}

impl Spin {
    pub fn at(&self, t: f64) -> DMat4 {
        DMat4::from_axis_angle(self.axis, TAU * t / self.period)
    }
}

impl Bob {
    /// Moves up (+Y) by amplitude * sin(2 pi t / period).
    pub fn at(&self, t: f64) -> DMat4 {
        DMat4::from_translation(DVec3::Y * (self.amplitude * (TAU * t / self.period).sin()))
    }
}

impl Orbit {
    /// Turns about the line by 360 t / period + phase degrees.
    pub fn at(&self, t: f64) -> DMat4 {
        let angle = TAU * t / self.period + self.phase.to_radians();
        DMat4::from_translation(self.center)
            * DMat4::from_axis_angle(self.axis, angle)
            * DMat4::from_translation(-self.center)
    }
}

#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Animation {
    pub spin: Option<Spin>,
    pub bob: Option<Bob>,
    pub orbit: Option<Orbit>,
}

impl Animation {
    pub fn is_still(&self) -> bool {
        self.spin.is_none() && self.bob.is_none() && self.orbit.is_none()
    }

    /// Orbit(t) * Bob(t) * T * Spin(t) * rotate_scale.
    pub fn object_to_world(&self, t: f64, translate: DVec3, rotate_scale: DMat4) -> DMat4 {
        let orbit = self.orbit.map_or(DMat4::IDENTITY, |o| o.at(t));
        let bob = self.bob.map_or(DMat4::IDENTITY, |b| b.at(t));
        let spin = self.spin.map_or(DMat4::IDENTITY, |s| s.at(t));
        orbit * bob * DMat4::from_translation(translate) * spin * rotate_scale
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn orbit_turns_counter_clockwise_about_its_line() {
        let o = Orbit {
            center: DVec3::new(1.0, 0.0, 0.0),
            axis: DVec3::Y,
            period: 8.0,
            phase: 0.0,
        };
        // A quarter period: +X of the centre goes to -Z of it (right-hand rule about +Y).
        let p = o.at(2.0).transform_point3(DVec3::new(2.0, 0.5, 0.0));
        assert!(p.abs_diff_eq(DVec3::new(1.0, 0.5, -1.0), 1e-12), "{p}");
        let with_phase = Orbit { phase: 90.0, ..o };
        assert!(with_phase.at(0.0).abs_diff_eq(o.at(2.0), 1e-12));
    }

    #[test]
    fn bob_and_spin_follow_their_formulas() {
        let b = Bob {
            amplitude: 0.2,
            period: 2.0,
        };
        assert!((b.at(0.5).w_axis.y - 0.2).abs() < 1e-12);
        assert!(b.at(1.0).w_axis.y.abs() < 1e-12);
        let s = Spin {
            axis: DVec3::Z,
            period: 4.0,
        };
        assert!(s.at(1.0).transform_point3(DVec3::X).abs_diff_eq(DVec3::Y, 1e-12));
    }

    #[test]
    fn order_is_orbit_bob_translate_spin() {
        let a = Animation {
            spin: Some(Spin {
                axis: DVec3::Y,
                period: 4.0,
            }),
            bob: Some(Bob {
                amplitude: 1.0,
                period: 4.0,
            }),
            orbit: Some(Orbit {
                center: DVec3::ZERO,
                axis: DVec3::Y,
                period: 4.0,
                phase: 0.0,
            }),
        };
        // t = 1: spin a quarter turn about the object's origin, move to (3, 0, 0), up by 1,
        // then a quarter turn about the world's Y: (3, 1, 0) -> (0, 1, -3).
        let m = a.object_to_world(1.0, DVec3::new(3.0, 0.0, 0.0), DMat4::IDENTITY);
        assert!(m
            .transform_point3(DVec3::ZERO)
            .abs_diff_eq(DVec3::new(0.0, 1.0, -3.0), 1e-12));
        // The object's own +X turned twice by a quarter about Y: -X.
        assert!(m.transform_vector3(DVec3::X).abs_diff_eq(DVec3::NEG_X, 1e-12));
    }
}
