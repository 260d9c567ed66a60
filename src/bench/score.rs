//! How every bench table scores a picture against its reference: shared by
//! the rows (`bench`) and the staleness sweep (`bench --budgets`).

use crate::error::{Error, Result};
use crate::metrics::{compare, compare_linear, Metrics};
use crate::output::LinearImage;
use crate::scene::Display;

/// `picture` against `reference` over the whole image and inside the
/// mirrors (`mask`; None where no mirror pixel is in view), as every bench
/// table scores: on linear values with `linear` (`metrics::compare_linear`),
/// else on the displayed 8-bit codes (exposure and tone map applied), each
/// picture encoded once.
pub(crate) fn score(
    picture: &LinearImage,
    reference: &LinearImage,
    mask: &image::RgbImage,
    linear: bool,
    display: &Display,
) -> Result<(Metrics, Option<Metrics>)> {
    let in_view = mask.pixels().any(|p| p[0] > 127);
    let scored = if linear {
        let whole = compare_linear(picture, reference, None);
        let mirror = in_view.then(|| compare_linear(picture, reference, Some(mask)));
        (whole, mirror)
    } else {
        let (a, b) = (picture.to_ldr(display), reference.to_ldr(display));
        (compare(&a, &b, None), in_view.then(|| compare(&a, &b, Some(mask))))
    };
    let whole = scored.0.map_err(Error::BadInput)?;
    let mirror = scored.1.transpose().map_err(Error::BadInput)?;
    Ok((whole, mirror))
}
