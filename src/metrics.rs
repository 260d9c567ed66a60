//! Image error metrics for `cubeflect compare` and the benchmark: RMSE, PSNR,
//! SSIM and FLIP, over a whole image or the pixels a mask selects, and a heat
//! map of the difference. Values are the images' 8-bit sRGB codes scaled to
//! [0, 1] (what a viewer sees); SSIM is computed on Rec. 709 luma of those
//! values with the usual 11x11 Gaussian window (sigma 1.5, K1 0.01, K2 0.03);
//! FLIP is NVIDIA's LDR-FLIP (the gfx-rs `nv-flip` crate) at its default 67
//! pixels per degree, averaged over the selected pixels.
//!
//! `compare_linear` scores linear images (OpenEXR, or the renderer's own
//! output) instead: RMSE, PSNR (peak 1, the display's white) and SSIM on the
//! linear values themselves, whole range. FLIP there is still LDR-FLIP, of
//! each image's clamped 8-bit sRGB encoding: the nv-flip crate offers no
//! HDR-FLIP, and the JSON says so (`flip_space`).

use crate::error::{Error, Result};
use crate::output::LinearImage;
use image::RgbImage;
use std::path::Path;

/// The values metrics are computed on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Space {
    /// 8-bit sRGB codes scaled to [0, 1]: what a viewer sees.
    Srgb8,
    /// Linear RGB, unclamped.
    Linear,
}

impl Space {
    pub fn name(self) -> &'static str {
        match self {
            Space::Srgb8 => "srgb8",
            Space::Linear => "linear",
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Metrics {
    pub rmse: f64,
    /// In dB; infinite for identical images.
    pub psnr: f64,
    pub ssim: f64,
    /// Mean LDR-FLIP error, 0 (identical) to 1.
    pub flip: f64,
    /// Pixels compared.
    pub pixels: usize,
    /// What RMSE, PSNR and SSIM were computed on (FLIP is always on 8-bit sRGB).
    pub space: Space,
}

impl Metrics {
    /// `{"rmse", "psnr" (null when infinite), "ssim", "flip", "pixels"}`.
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "rmse": self.rmse, "psnr": self.psnr, "ssim": self.ssim, "flip": self.flip, "pixels": self.pixels,
            "space": self.space.name(),
            "flip_space": "srgb8 (LDR-FLIP of each image's clamped sRGB encoding; nv-flip offers no HDR-FLIP)",
        })
    }
}

/// An image's values in the space scored, rows top to bottom.
struct Values {
    width: u32,
    height: u32,
    rgb: Vec<[f64; 3]>,
}

impl Values {
    fn srgb8(img: &RgbImage) -> Values {
        Values {
            width: img.width(),
            height: img.height(),
            rgb: img.pixels().map(|p| p.0.map(|c| c as f64 / 255.0)).collect(),
        }
    }

    fn linear(img: &LinearImage) -> Values {
        Values {
            width: img.width,
            height: img.height,
            rgb: img.rgb.iter().map(|p| p.map(f64::from)).collect(),
        }
    }

    fn luma(&self) -> Vec<f64> {
        self.rgb
            .iter()
            .map(|p| 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2])
            .collect()
    }
}

/// Separable Gaussian blur with clamped edges.
fn blur(v: &[f64], w: usize, h: usize, kernel: &[f64]) -> Vec<f64> {
    let r = (kernel.len() / 2) as isize;
    let mut tmp = vec![0.0; v.len()];
    for y in 0..h {
        for x in 0..w {
            let mut s = 0.0;
            for (k, kv) in kernel.iter().enumerate() {
                let xx = (x as isize + k as isize - r).clamp(0, w as isize - 1) as usize;
                s += kv * v[y * w + xx];
            }
            tmp[y * w + x] = s;
        }
    }
    let mut out = vec![0.0; v.len()];
    for y in 0..h {
        for x in 0..w {
            let mut s = 0.0;
            for (k, kv) in kernel.iter().enumerate() {
                let yy = (y as isize + k as isize - r).clamp(0, h as isize - 1) as usize;
                s += kv * tmp[yy * w + x];
            }
            out[y * w + x] = s;
        }
    }
    out
}

/// The SSIM map (one value per pixel).
fn ssim_map(a: &Values, b: &Values) -> Vec<f64> {
    let (w, h) = (a.width as usize, a.height as usize);
    let kernel: Vec<f64> = {
        let k: Vec<f64> = (-5..=5)
            .map(|i: i32| (-(i * i) as f64 / (2.0 * 1.5 * 1.5)).exp())
            .collect();
        let sum: f64 = k.iter().sum();
        k.into_iter().map(|x| x / sum).collect()
    };
    let (x, y) = (a.luma(), b.luma());
    let xx: Vec<f64> = x.iter().map(|v| v * v).collect();
    let yy: Vec<f64> = y.iter().map(|v| v * v).collect();
    let xy: Vec<f64> = x.iter().zip(&y).map(|(p, q)| p * q).collect();
    let [mx, my, sxx, syy, sxy] = [&x, &y, &xx, &yy, &xy].map(|v| blur(v, w, h, &kernel));
    let (c1, c2) = (0.01f64.powi(2), 0.03f64.powi(2));
    (0..w * h)
        .map(|i| {
            let (ma, mb) = (mx[i], my[i]);
            let va = (sxx[i] - ma * ma).max(0.0);
            let vb = (syy[i] - mb * mb).max(0.0);
            let cov = sxy[i] - ma * mb;
            ((2.0 * ma * mb + c1) * (2.0 * cov + c2)) / ((ma * ma + mb * mb + c1) * (va + vb + c2))
        })
        .collect()
}

/// Compares `a` with `b` over the pixels where `mask` (if given) is bright,
/// on their 8-bit sRGB codes.
pub fn compare(a: &RgbImage, b: &RgbImage, mask: Option<&RgbImage>) -> std::result::Result<Metrics, String> {
    scored(&Values::srgb8(a), &Values::srgb8(b), a, b, mask, Space::Srgb8)
}

/// Compares linear `a` with `b` on their linear values (FLIP on their
/// clamped sRGB encodings).
pub fn compare_linear(
    a: &LinearImage,
    b: &LinearImage,
    mask: Option<&RgbImage>,
) -> std::result::Result<Metrics, String> {
    scored(
        &Values::linear(a),
        &Values::linear(b),
        &a.to_srgb8(),
        &b.to_srgb8(),
        mask,
        Space::Linear,
    )
}

fn scored(
    a: &Values,
    b: &Values,
    a8: &RgbImage,
    b8: &RgbImage,
    mask: Option<&RgbImage>,
    space: Space,
) -> std::result::Result<Metrics, String> {
    if (a.width, a.height) != (b.width, b.height) {
        return Err(format!(
            "the images differ in size: {:?} and {:?}",
            (a.width, a.height),
            (b.width, b.height)
        ));
    }
    if let Some(m) = mask {
        if m.dimensions() != (a.width, a.height) {
            return Err(format!(
                "the mask is {:?}, the images {:?}",
                m.dimensions(),
                (a.width, a.height)
            ));
        }
    }
    let selected = |x: u32, y: u32| mask.is_none_or(|m| m.get_pixel(x, y).0.iter().any(|&c| c > 127));
    let ssim = ssim_map(a, b);
    let flip = nv_flip::flip(
        nv_flip::FlipImageRgb8::with_data(b8.width(), b8.height(), b8.as_raw()),
        nv_flip::FlipImageRgb8::with_data(a8.width(), a8.height(), a8.as_raw()),
        nv_flip::DEFAULT_PIXELS_PER_DEGREE,
    )
    .to_vec();
    let (mut sq, mut ss, mut fl, mut n) = (0.0, 0.0, 0.0, 0usize);
    for y in 0..a.height {
        for x in 0..a.width {
            if !selected(x, y) {
                continue;
            }
            let i = (y * a.width + x) as usize;
            for c in 0..3 {
                let d = a.rgb[i][c] - b.rgb[i][c];
                sq += d * d;
            }
            ss += ssim[i];
            fl += flip[i] as f64;
            n += 1;
        }
    }
    if n == 0 {
        return Err("the mask selects no pixel".into());
    }
    let rmse = (sq / (3 * n) as f64).sqrt();
    Ok(Metrics {
        rmse,
        psnr: if rmse == 0.0 {
            f64::INFINITY
        } else {
            -20.0 * rmse.log10()
        },
        ssim: ss / n as f64,
        flip: fl / n as f64,
        pixels: n,
        space,
    })
}

/// A heat map of the per-pixel error (largest channel difference): black for
/// none, through blue, red and yellow, to white at `scale` or more.
pub fn heat_map(a: &RgbImage, b: &RgbImage, scale: f64) -> RgbImage {
    heat_map_of(&Values::srgb8(a), &Values::srgb8(b), scale)
}

/// `heat_map` of linear images, on their linear values.
pub fn heat_map_linear(a: &LinearImage, b: &LinearImage, scale: f64) -> RgbImage {
    heat_map_of(&Values::linear(a), &Values::linear(b), scale)
}

fn heat_map_of(a: &Values, b: &Values, scale: f64) -> RgbImage {
    let stops: [(f64, [f64; 3]); 5] = [
        (0.0, [0.0, 0.0, 0.0]),
        (0.25, [0.0, 0.0, 1.0]),
        (0.5, [1.0, 0.0, 0.0]),
        (0.75, [1.0, 1.0, 0.0]),
        (1.0, [1.0, 1.0, 1.0]),
    ];
    RgbImage::from_fn(a.width, a.height, |x, y| {
        let i = (y * a.width + x) as usize;
        let d = (0..3).map(|c| (a.rgb[i][c] - b.rgb[i][c]).abs()).fold(0.0, f64::max);
        let t = (d / scale).clamp(0.0, 1.0);
        let i = stops.iter().position(|s| s.0 >= t).unwrap_or(4).max(1);
        let (t0, c0) = stops[i - 1];
        let (t1, c1) = stops[i];
        let f = (t - t0) / (t1 - t0);
        image::Rgb(std::array::from_fn(|k| {
            ((c0[k] + (c1[k] - c0[k]) * f) * 255.0).round() as u8
        }))
    })
}

/// Reads a PNG (or anything `image` decodes) as 8-bit RGB, naming the file on failure.
pub fn read_rgb(path: &Path, what: &str) -> Result<RgbImage> {
    image::open(path)
        .map(|i| i.to_rgb8())
        .map_err(|e| Error::BadInput(format!("{}: cannot read {what}: {e}", path.display())))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flat(w: u32, h: u32, v: u8) -> RgbImage {
        RgbImage::from_pixel(w, h, image::Rgb([v, v, v]))
    }

    #[test]
    fn identical_images_are_perfect() {
        let a = RgbImage::from_fn(32, 24, |x, y| {
            image::Rgb([(x * 7) as u8, (y * 9) as u8, ((x + y) * 3) as u8])
        });
        let m = compare(&a, &a, None).unwrap();
        assert_eq!((m.rmse, m.psnr, m.pixels), (0.0, f64::INFINITY, 32 * 24));
        assert!((m.ssim - 1.0).abs() < 1e-12);
        let j = m.to_json();
        assert!(j["psnr"].is_null(), "an infinite PSNR is null: {j}");
        assert_eq!((j["rmse"].as_f64(), j["pixels"].as_u64()), (Some(0.0), Some(768)));
    }

    #[test]
    fn a_constant_offset_has_the_closed_form_values() {
        let (a, b) = (flat(16, 16, 128), flat(16, 16, 153));
        let m = compare(&a, &b, None).unwrap();
        assert!((m.rmse - 25.0 / 255.0).abs() < 1e-12);
        assert!((m.psnr - 20.0 * (255.0f64 / 25.0).log10()).abs() < 1e-9);
        // No variance: SSIM is the luminance term alone.
        let (x, y, c1) = (128.0 / 255.0, 153.0 / 255.0, 1e-4);
        let want = (2.0 * x * y + c1) / (x * x + y * y + c1);
        assert!((m.ssim - want).abs() < 1e-9, "{} vs {want}", m.ssim);
    }

    #[test]
    fn structure_matters_to_ssim_not_to_rmse() {
        // Noise and a uniform shift of the same RMSE: SSIM punishes the noise more.
        let base = flat(64, 64, 128);
        let noisy = RgbImage::from_fn(64, 64, |x, y| {
            let v = if (x * 31 + y * 17) % 2 == 0 { 138 } else { 118 };
            image::Rgb([v, v, v])
        });
        let shifted = flat(64, 64, 138);
        let n = compare(&base, &noisy, None).unwrap();
        let s = compare(&base, &shifted, None).unwrap();
        assert!((n.rmse - s.rmse).abs() < 1e-12);
        assert!(n.ssim < s.ssim - 0.1, "noise {} vs shift {}", n.ssim, s.ssim);
        // FLIP sees both, and more error in a larger difference.
        assert!(n.flip > 0.0 && s.flip > 0.0);
        let far = compare(&base, &flat(64, 64, 200), None).unwrap();
        assert!(far.flip > s.flip, "{} vs {}", far.flip, s.flip);
    }

    #[test]
    fn the_mask_limits_what_counts() {
        let a = flat(8, 8, 0);
        let mut b = flat(8, 8, 0);
        b.put_pixel(7, 7, image::Rgb([255, 255, 255]));
        let mut mask = flat(8, 8, 255);
        mask.put_pixel(7, 7, image::Rgb([0, 0, 0]));
        let m = compare(&a, &b, Some(&mask)).unwrap();
        assert_eq!((m.rmse, m.pixels), (0.0, 63));
        assert!(compare(&a, &b, None).unwrap().rmse > 0.1);
        assert!(compare(&a, &b, Some(&flat(8, 8, 0)))
            .unwrap_err()
            .contains("selects no pixel"));
        assert!(compare(&a, &flat(4, 8, 0), None)
            .unwrap_err()
            .contains("differ in size"));
    }

    #[test]
    fn linear_scores_see_differences_above_one_that_codes_clamp_away() {
        let img = |v: f32| LinearImage {
            width: 16,
            height: 16,
            rgb: vec![[v; 3]; 256],
        };
        let (a, b) = (img(2.0), img(4.0));
        let m = compare_linear(&a, &b, None).unwrap();
        assert_eq!((m.rmse, m.space), (2.0, Space::Linear));
        assert!((m.psnr + 20.0 * 2.0f64.log10()).abs() < 1e-12, "peak 1: {}", m.psnr);
        let codes = compare(&a.to_srgb8(), &b.to_srgb8(), None).unwrap();
        assert_eq!((codes.rmse, codes.space), (0.0, Space::Srgb8), "both clamp to white");
        assert_eq!(m.to_json()["space"], "linear");
    }

    #[test]
    fn heat_map_runs_from_black_to_white() {
        let a = flat(2, 1, 0);
        let mut b = flat(2, 1, 0);
        b.put_pixel(1, 0, image::Rgb([255, 0, 0]));
        let h = heat_map(&a, &b, 1.0);
        assert_eq!(h.get_pixel(0, 0).0, [0, 0, 0]);
        assert_eq!(h.get_pixel(1, 0).0, [255, 255, 255]);
        assert_eq!(
            heat_map(&a, &b, 2.0).get_pixel(1, 0).0,
            [255, 0, 0],
            "half the scale is red"
        );
    }
}
