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

/// Whether an eye orbiting on `orbit` from `eye` keeps a camera pose at every
/// angle: it never reaches `target`, and never looks along `up` (the
/// forward direction stays more than `sin_min` (sine of the angle) away from
/// it). Exact for all angles, not sampled: with f(a) = target - eye(a) and
/// u = up / |up|, g(a) = (1 - sin_min^2) |f|^2 - (f . u)^2 is a trigonometric
/// polynomial of degree 2 (the eye moves on a circle), positive exactly when
/// the pose is good. Its derivative is bounded by L = |c1| + |s1| + 2 (|c2| +
/// |s2|), so an interval whose midpoint value exceeds L times half its width
/// is positive throughout; intervals that are not are split.
pub fn orbit_keeps_pose(orbit: &Orbit, eye: DVec3, target: DVec3, up: DVec3, sin_min: f64) -> bool {
    let a = orbit.axis.normalize();
    let u = up.normalize();
    let e = eye - orbit.center;
    let h = e.dot(a);
    let r = e - a * h;
    let sv = a.cross(r);
    // f(angle) = k - cos(angle) r - sin(angle) s, the eye at c + h a + cos r + sin s.
    let k = target - orbit.center - a * h;
    let w = 1.0 - sin_min * sin_min;
    let (ku, ru, su) = (k.dot(u), r.dot(u), sv.dot(u));
    let c0 = w * (k.length_squared() + r.length_squared()) - ku * ku - 0.5 * (ru * ru + su * su);
    let c1 = -2.0 * w * k.dot(r) + 2.0 * ku * ru;
    let s1 = -2.0 * w * k.dot(sv) + 2.0 * ku * su;
    let c2 = -0.5 * (ru * ru - su * su);
    let s2 = -ru * su;
    let g = |x: f64| c0 + c1 * x.cos() + s1 * x.sin() + c2 * (2.0 * x).cos() + s2 * (2.0 * x).sin();
    let lipschitz = c1.abs() + s1.abs() + 2.0 * (c2.abs() + s2.abs());
    // A scale for "zero": g is quadratic in lengths.
    let scale = (k.length_squared() + r.length_squared()).max(f64::MIN_POSITIVE);
    let mut stack: Vec<(f64, f64, u32)> = (0..64)
        .map(|i| (TAU * i as f64 / 64.0, TAU * (i + 1) as f64 / 64.0, 0))
        .collect();
    while let Some((lo, hi, depth)) = stack.pop() {
        let mid = 0.5 * (lo + hi);
        let v = g(mid);
        if v <= 1e-12 * scale || !v.is_finite() {
            return false;
        }
        if v - lipschitz * 0.5 * (hi - lo) > 0.0 {
            continue;
        }
        if depth >= 48 {
            return false;
        }
        stack.push((lo, mid, depth + 1));
        stack.push((mid, hi, depth + 1));
    }
    true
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

    /// The smallest sine of the angle between forward and up over `n` angles.
    fn sampled_min_sine(o: &Orbit, eye: DVec3, target: DVec3, up: DVec3, n: usize) -> f64 {
        (0..n)
            .map(|i| {
                let p = o.at(o.period * i as f64 / n as f64).transform_point3(eye);
                let f = target - p;
                if f.length() == 0.0 {
                    0.0
                } else {
                    f.normalize().cross(up.normalize()).length()
                }
            })
            .fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn an_orbit_through_the_up_line_between_samples_is_caught() {
        // The eye circles the target in the XY plane and passes straight
        // above it half a 64th of a turn in: 64 samples all miss it by 2.8
        // degrees.
        let half_step = TAU * 0.5 / 64.0;
        let eye = DVec3::new(-(half_step.sin()) * 5.0, half_step.cos() * 5.0, 0.0);
        let o = Orbit {
            center: DVec3::ZERO,
            axis: DVec3::NEG_Z,
            period: 4.0,
            phase: 0.0,
        };
        assert!(sampled_min_sine(&o, eye, DVec3::ZERO, DVec3::Y, 64) > 0.04);
        assert!(!orbit_keeps_pose(&o, eye, DVec3::ZERO, DVec3::Y, 1e-6));
        // The same circle a little off the target's vertical line: kept, and
        // refused once the margin asks for more than the closest approach.
        let target = DVec3::new(0.0, 0.0, 0.05);
        let closest = sampled_min_sine(&o, eye, target, DVec3::Y, 1 << 16);
        assert!(orbit_keeps_pose(&o, eye, target, DVec3::Y, 1e-6));
        assert!(!orbit_keeps_pose(&o, eye, target, DVec3::Y, closest * 1.01));
        assert!(orbit_keeps_pose(&o, eye, target, DVec3::Y, closest * 0.99));
        // Through the target itself.
        assert!(!orbit_keeps_pose(
            &o,
            DVec3::new(0.0, 5.0, 0.0),
            DVec3::new(5.0, 0.0, 0.0),
            DVec3::Z,
            1e-6
        ));
    }

    #[test]
    fn the_exact_check_agrees_with_dense_sampling_on_random_orbits() {
        // A small linear congruential generator: the cases are fixed.
        let mut seed = 12345u64;
        let mut next = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        let (mut checked, mut refused) = (0, 0);
        for _ in 0..300 {
            let mut v = || DVec3::new(next(), next(), next());
            let (centre, axis, eye, target, up) = (v() * 2.0, v(), v() * 3.0, v() * 0.5, v());
            if axis.length() < 0.1 || up.length() < 0.1 {
                continue;
            }
            let o = Orbit {
                center: centre,
                axis: axis.normalize(),
                period: 1.0,
                phase: 0.0,
            };
            let sin_min = 0.3;
            let sampled = sampled_min_sine(&o, eye, target, up, 20_000);
            // Away from the boundary, sampling decides; near it, it cannot.
            if (sampled - sin_min).abs() < 1e-3 {
                continue;
            }
            let kept = orbit_keeps_pose(&o, eye, target, up, sin_min);
            assert_eq!(
                kept,
                sampled > sin_min,
                "{o:?} eye {eye} target {target} up {up}: sampled {sampled}"
            );
            checked += 1;
            refused += !kept as usize;
        }
        assert!(
            checked > 200 && refused > 30 && checked - refused > 30,
            "{checked} cases, {refused} refused"
        );
    }
}
