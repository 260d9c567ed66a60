//! The BRDF maths the rough mirrors need on the CPU, pure (f64): the
//! split-sum DFG table's integral and GGX visible-normal sampling (Heitz 2018).

use glam::DVec3;

/// The split-sum's second factor: for view cosine `cos_v` and roughness,
/// (A, B) with the directional albedo = F0 * A + B under Schlick's Fresnel
/// (and F0 * (A + B) without it), integrated with the reference's GGX and
/// separable Smith masking by 1024 samples of the visible normals
/// (stratified, so the table is deterministic).
pub fn dfg(cos_v: f64, roughness: f64) -> (f64, f64) {
    let alpha = (roughness * roughness).max(1e-4);
    let mu = cos_v.clamp(1e-4, 1.0);
    let wo = DVec3::new((1.0 - mu * mu).sqrt(), 0.0, mu);
    let g1 = |c: f64| {
        let tan2 = (1.0 - c * c).max(0.0) / (c * c).max(1e-12);
        2.0 / (1.0 + (1.0 + alpha * alpha * tan2).sqrt())
    };
    let (mut a, mut b) = (0.0, 0.0);
    let n = 32;
    for i in 0..n {
        for j in 0..n {
            let (u1, u2) = ((i as f64 + 0.5) / n as f64, (j as f64 + 0.5) / n as f64);
            let h = sample_vndf(wo, alpha, u1, u2);
            let wi = h * (2.0 * wo.dot(h)) - wo;
            if wi.z <= 0.0 {
                continue;
            }
            // One sample's weight F G1(wi), split by Schlick's two terms.
            let k = (1.0 - wo.dot(h).clamp(0.0, 1.0)).powi(5);
            let g = g1(wi.z);
            a += (1.0 - k) * g;
            b += k * g;
        }
    }
    let count = (n * n) as f64;
    (a / count, b / count)
}

/// Heitz 2018's visible-normal sample for `wo` in the tangent frame (z up).
fn sample_vndf(wo: DVec3, alpha: f64, u1: f64, u2: f64) -> DVec3 {
    let vh = DVec3::new(alpha * wo.x, alpha * wo.y, wo.z).normalize();
    let lensq = vh.x * vh.x + vh.y * vh.y;
    let t1 = if lensq > 0.0 {
        DVec3::new(-vh.y, vh.x, 0.0) / lensq.sqrt()
    } else {
        DVec3::X
    };
    let t2 = vh.cross(t1);
    let r = u1.sqrt();
    let phi = 2.0 * std::f64::consts::PI * u2;
    let p1 = r * phi.cos();
    let s = 0.5 * (1.0 + vh.z);
    let p2 = (1.0 - s) * (1.0 - p1 * p1).max(0.0).sqrt() + s * r * phi.sin();
    let nh = t1 * p1 + t2 * p2 + vh * (1.0 - p1 * p1 - p2 * p2).max(0.0).sqrt();
    DVec3::new(alpha * nh.x, alpha * nh.y, nh.z.max(0.0)).normalize()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_dfg_of_a_smooth_mirror_is_schlicks_two_terms() {
        // Roughness 0: h = n, so A + B = 1 and B = (1 - cos)^5.
        for mu in [0.2, 0.5, 1.0] {
            let (a, b) = dfg(mu, 0.0);
            let k = (1.0f64 - mu).powi(5);
            assert!((a - (1.0 - k)).abs() < 1e-3 && (b - k).abs() < 1e-3, "mu {mu}: {a} {b}");
        }
        // Rough: masking loses energy.
        let (a, b) = dfg(0.5, 1.0);
        assert!(a + b < 0.6 && a + b > 0.3, "{}", a + b);
    }
}
