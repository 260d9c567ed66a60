//! The environment seen at infinity (a constant, a lat-long image or six cube
//! faces) and its diffuse irradiance as order-2 spherical harmonics.

use super::texture::Texture;
use glam::DVec3;
use std::f64::consts::PI;

#[derive(Debug, Clone)]
pub struct EnvironmentImage {
    pub width: u32,
    pub height: u32,
    pub texels: EnvTexels,
}

/// An environment image's texels, rows top to bottom, as uploaded to the GPU.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum EnvTexels {
    /// An 8-bit file (PNG, ...): sRGB-encoded RGBA8.
    Srgb8(Vec<u8>),
    /// An HDR file (Radiance `.hdr`, OpenEXR `.exr`): linear RGBA as the bits
    /// of IEEE half floats, whole range up to `MAX_HALF`.
    Half(Vec<u16>),
}

/// The largest finite half float: HDR texels above it are clamped to it at
/// load, with a warning naming the file.
pub const MAX_HALF: f32 = 65504.0;

impl EnvironmentImage {
    pub fn from_texture(t: &Texture) -> Self {
        EnvironmentImage {
            width: t.width,
            height: t.height,
            texels: EnvTexels::Srgb8(t.rgba8.clone()),
        }
    }

    /// An HDR image from linear RGB texels (rows top to bottom), stored as
    /// half floats. Every value must be finite and not negative (the loader
    /// checks, naming the file); those above `MAX_HALF` are clamped to it.
    pub fn from_linear(width: u32, height: u32, rgb: &[[f32; 3]]) -> Self {
        let half = |x: f32| half::f16::from_f32(x.min(MAX_HALF)).to_bits();
        let texels = rgb
            .iter()
            .flat_map(|p| [half(p[0]), half(p[1]), half(p[2]), half(1.0)])
            .collect();
        EnvironmentImage {
            width,
            height,
            texels: EnvTexels::Half(texels),
        }
    }

    /// True when the texels are linear floats (an HDR file).
    pub fn is_hdr(&self) -> bool {
        matches!(self.texels, EnvTexels::Half(_))
    }

    /// Linear RGB of the texel at (x, y), nearest.
    pub fn texel(&self, x: u32, y: u32) -> DVec3 {
        let i = ((y.min(self.height - 1) * self.width + x.min(self.width - 1)) * 4) as usize;
        match &self.texels {
            EnvTexels::Srgb8(b) => DVec3::new(srgb_to_linear(b[i]), srgb_to_linear(b[i + 1]), srgb_to_linear(b[i + 2])),
            EnvTexels::Half(h) => {
                let f = |k: usize| half::f16::from_bits(h[i + k]).to_f64();
                DVec3::new(f(0), f(1), f(2))
            }
        }
    }
}

#[derive(Debug, Clone)]
pub enum Environment {
    /// Linear RGB radiance in every direction.
    Color(DVec3),
    /// Lat-long image: u = 0.5 + atan2(x, -z) / 2pi (the image's centre looks
    /// down -Z), v = acos(y) / pi (top row +Y).
    Equirect(EnvironmentImage),
    /// Six square images in Vulkan's cube-face order +X, -X, +Y, -Y, +Z, -Z.
    Faces(Vec<EnvironmentImage>),
}

/// Order-2 SH projection of the environment's radiance, nine RGB coefficients.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShIrradiance(pub [DVec3; 9]);

/// sRGB 8-bit to linear, the exact piecewise curve.
pub fn srgb_to_linear(c: u8) -> f64 {
    let c = c as f64 / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// Linear to sRGB 8-bit, rounded; clamps to [0, 1] first.
/// Images are checked for NaN before they are encoded (`first_not_finite`):
/// a NaN here is a bug, not a black pixel.
pub fn linear_to_srgb8(x: f32) -> u8 {
    assert!(
        !x.is_nan(),
        "linear_to_srgb8 given NaN: images are checked for it first"
    );
    let x = x.clamp(0.0, 1.0);
    let s = if x <= 0.003_130_8 {
        x * 12.92
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    };
    (s * 255.0 + 0.5).floor() as u8
}

/// The nine real SH basis functions at unit direction `d`.
pub fn sh_basis(d: DVec3) -> [f64; 9] {
    [
        0.282_095,
        0.488_603 * d.y,
        0.488_603 * d.z,
        0.488_603 * d.x,
        1.092_548 * d.x * d.y,
        1.092_548 * d.y * d.z,
        0.315_392 * (3.0 * d.z * d.z - 1.0),
        1.092_548 * d.x * d.z,
        0.546_274 * (d.x * d.x - d.y * d.y),
    ]
}

impl ShIrradiance {
    /// Irradiance / pi at normal `n` (Ramamoorthi & Hanrahan 2001): for a constant
    /// environment of radiance L this is exactly L, so lambert ambient = albedo * this.
    pub fn eval(&self, n: DVec3) -> DVec3 {
        const C1: f64 = 0.429_043;
        const C2: f64 = 0.511_664;
        const C3: f64 = 0.743_125;
        const C4: f64 = 0.886_227;
        const C5: f64 = 0.247_708;
        let l = &self.0;
        let (x, y, z) = (n.x, n.y, n.z);
        let e = l[8] * (C1 * (x * x - y * y)) + l[6] * (C3 * z * z) + l[0] * C4 - l[6] * C5
            + (l[4] * (x * y) + l[7] * (x * z) + l[5] * (y * z)) * (2.0 * C1)
            + (l[3] * x + l[1] * y + l[2] * z) * (2.0 * C2);
        e / PI
    }
}

impl Environment {
    /// Radiance in direction `d` (unit), nearest texel; the GPU filters, this is
    /// for the CPU side (SH projection and tests).
    pub fn radiance(&self, d: DVec3) -> DVec3 {
        match self {
            Environment::Color(c) => *c,
            Environment::Equirect(img) => {
                let u = 0.5 + d.x.atan2(-d.z) / (2.0 * PI);
                let v = d.y.clamp(-1.0, 1.0).acos() / PI;
                img.texel(
                    (u * img.width as f64) as u32 % img.width,
                    (v * img.height as f64) as u32,
                )
            }
            Environment::Faces(faces) => {
                let (face, s, t) = cube_face_coords(d);
                let img = &faces[face];
                let x = ((s * 0.5 + 0.5) * img.width as f64) as u32;
                let y = ((t * 0.5 + 0.5) * img.height as f64) as u32;
                img.texel(x, y)
            }
        }
    }

    /// SH projection by numerical integration over the image's own texels,
    /// each weighted by the solid angle it covers: a sun smaller than any
    /// grid but the image's own still counts once, at its full energy.
    pub fn sh_irradiance(&self) -> ShIrradiance {
        let mut l = [DVec3::ZERO; 9];
        let mut add = |d: DVec3, radiance: DVec3, d_omega: f64| {
            for (k, y) in sh_basis(d).iter().enumerate() {
                l[k] += radiance * (*y * d_omega);
            }
        };
        match self {
            Environment::Color(c) => {
                // Exact: only the constant band is non-zero.
                let mut l = [DVec3::ZERO; 9];
                l[0] = *c * (0.282_095 * 4.0 * PI);
                return ShIrradiance(l);
            }
            Environment::Equirect(img) => {
                let (w, h) = (img.width as f64, img.height as f64);
                for y in 0..img.height {
                    let (t0, t1) = (y as f64 / h * PI, (y + 1) as f64 / h * PI);
                    let d_omega = (2.0 * PI / w) * (t0.cos() - t1.cos());
                    let theta = (y as f64 + 0.5) / h * PI;
                    for x in 0..img.width {
                        // u = 0.5 + atan2(x, -z) / 2pi: phi = (u - 0.5) 2pi.
                        let phi = ((x as f64 + 0.5) / w - 0.5) * 2.0 * PI;
                        let d = DVec3::new(theta.sin() * phi.sin(), theta.cos(), -theta.sin() * phi.cos());
                        add(d, img.texel(x, y), d_omega);
                    }
                }
            }
            Environment::Faces(faces) => {
                for (f, img) in faces.iter().enumerate() {
                    let side = img.width as f64;
                    for y in 0..img.height {
                        for x in 0..img.width {
                            let s = |i: u32| i as f64 / side * 2.0 - 1.0;
                            let (s0, s1, t0, t1) = (s(x), s(x + 1), s(y), s(y + 1));
                            let d_omega = cube_area(s1, t1) - cube_area(s0, t1) - cube_area(s1, t0) + cube_area(s0, t0);
                            let d = face_direction(f, (s0 + s1) * 0.5, (t0 + t1) * 0.5).normalize();
                            add(d, img.texel(x, y), d_omega);
                        }
                    }
                }
            }
        }
        ShIrradiance(l)
    }
}

/// The solid angle of the part of a cube face from its centre to (s, t),
/// signed (Driscoll's area element): texel (s0..s1, t0..t1) covers
/// `A(s1,t1) - A(s0,t1) - A(s1,t0) + A(s0,t0)`.
fn cube_area(s: f64, t: f64) -> f64 {
    (s * t).atan2((s * s + t * t + 1.0).sqrt())
}

/// The direction through (s, t) in [-1, 1] of cube face `face` (not unit),
/// the inverse of `cube_face_coords`.
pub fn face_direction(face: usize, s: f64, t: f64) -> DVec3 {
    match face {
        0 => DVec3::new(1.0, -t, -s),
        1 => DVec3::new(-1.0, -t, s),
        2 => DVec3::new(s, 1.0, t),
        3 => DVec3::new(s, -1.0, -t),
        4 => DVec3::new(s, -t, 1.0),
        _ => DVec3::new(-s, -t, -1.0),
    }
}

/// Vulkan's cube face selection (spec table "Cube map face selection"): the
/// face index in +X, -X, +Y, -Y, +Z, -Z order and (s, t) in [-1, 1].
pub fn cube_face_coords(d: DVec3) -> (usize, f64, f64) {
    let a = d.abs();
    let (face, sc, tc, ma) = if a.x >= a.y && a.x >= a.z {
        if d.x >= 0.0 {
            (0, -d.z, -d.y, a.x)
        } else {
            (1, d.z, -d.y, a.x)
        }
    } else if a.y >= a.z {
        if d.y >= 0.0 {
            (2, d.x, d.z, a.y)
        } else {
            (3, d.x, -d.z, a.y)
        }
    } else if d.z >= 0.0 {
        (4, d.x, -d.y, a.z)
    } else {
        (5, -d.x, -d.y, a.z)
    };
    (face, sc / ma, tc / ma)
}
