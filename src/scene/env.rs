//! The environment seen at infinity (a constant, a lat-long image or six cube
//! faces) and its diffuse irradiance as order-2 spherical harmonics.

use super::texture::Texture;
use glam::DVec3;
use std::f64::consts::PI;

#[derive(Debug, Clone)]
pub struct EnvironmentImage {
    pub width: u32,
    pub height: u32,
    /// sRGB-encoded RGBA8, as uploaded to the GPU.
    pub rgba8: Vec<u8>,
}

impl EnvironmentImage {
    pub fn from_texture(t: &Texture) -> Self {
        EnvironmentImage {
            width: t.width,
            height: t.height,
            rgba8: t.rgba8.clone(),
        }
    }

    /// Linear RGB of the texel at (x, y), nearest.
    fn texel(&self, x: u32, y: u32) -> DVec3 {
        let i = ((y.min(self.height - 1) * self.width + x.min(self.width - 1)) * 4) as usize;
        DVec3::new(
            srgb_to_linear(self.rgba8[i]),
            srgb_to_linear(self.rgba8[i + 1]),
            srgb_to_linear(self.rgba8[i + 2]),
        )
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

    /// SH projection by numerical integration over a lat-long grid.
    pub fn sh_irradiance(&self) -> ShIrradiance {
        if let Environment::Color(c) = self {
            // Exact: only the constant band is non-zero.
            let mut l = [DVec3::ZERO; 9];
            l[0] = *c * (0.282_095 * 4.0 * PI);
            return ShIrradiance(l);
        }
        let (nu, nv) = (256usize, 128usize);
        let mut l = [DVec3::ZERO; 9];
        for j in 0..nv {
            let theta = (j as f64 + 0.5) / nv as f64 * PI;
            let d_omega = (2.0 * PI / nu as f64) * (PI / nv as f64) * theta.sin();
            for i in 0..nu {
                let phi = (i as f64 + 0.5) / nu as f64 * 2.0 * PI;
                let d = DVec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin());
                let radiance = self.radiance(d);
                for (k, y) in sh_basis(d).iter().enumerate() {
                    l[k] += radiance * (*y * d_omega);
                }
            }
        }
        ShIrradiance(l)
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
