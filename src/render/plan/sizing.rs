//! `cube_size = "auto"`: each probe's face size from what its reflector needs
//! on screen. The probe array then has mip levels (`cube_size` at level 0,
//! halving down to `AUTO_CUBE_MIN`) and each probe renders into and is sampled
//! at one level, chosen per frame.
//!
//! How many texels a face needs: between neighbouring pixels the view
//! direction turns by 1/k radians (k = pixels per radian at the image centre,
//! H / 2 / tan(fov / 2)), and on a convex mirror with largest radius of
//! curvature rho seen from distance d the normal turns by d / (k rho) more,
//! which the reflection doubles: the reflected direction turns by
//! (1 + 2 d / rho) / k per pixel. A face of side s holds s / 2 texels per
//! radian at its centre (its most stretched place), so matching one texel to
//! one pixel needs s = 2 k / (1 + 2 d / rho). A flat mirror (rho infinite)
//! needs 2 k whatever its distance: it magnifies nothing. A sphere of radius r
//! far away needs about its projected radius in pixels.
//!
//! Every estimate errs towards larger probes: d is the distance to the
//! nearest point of the reflector's bounds, rho is the largest radius of
//! curvature over the mesh's edges (infinite where two vertex normals agree:
//! a flat part) stretched by the object's most anisotropic scale, and a camera
//! inside the bounds gets the largest size. Probes seen only through other
//! mirrors get the size the main camera's distance gives (their image seen
//! through a mirror is farther, so smaller).

use crate::scene::{Mesh, Scene, AUTO_CUBE_MIN};
use glam::{DMat3, DVec3};

/// Mip levels of the probe array: 1, or with `cube_size = "auto"` every
/// halving of `cube_size` down to `AUTO_CUBE_MIN`.
pub fn probe_levels(render: &crate::scene::RenderSettings) -> u32 {
    if !render.cube_auto || render.cube_size <= AUTO_CUBE_MIN {
        return 1;
    }
    1 + (render.cube_size / AUTO_CUBE_MIN).ilog2()
}

/// The largest radius of curvature of a mesh's shading normals, in object
/// space, over its edges: chord length over normal difference (exact for a
/// sphere); infinite when some edge's two normals agree (a flat part).
pub fn largest_curvature_radius(mesh: &Mesh) -> f64 {
    let mut largest: f64 = 0.0;
    for tri in mesh.indices.chunks_exact(3) {
        for (a, b) in [(tri[0], tri[1]), (tri[1], tri[2]), (tri[2], tri[0])] {
            let (va, vb) = (&mesh.vertices[a as usize], &mesh.vertices[b as usize]);
            let p = |v: [f32; 3]| DVec3::from_array(v.map(f64::from));
            let dp = (p(va.position) - p(vb.position)).length();
            let dn = (p(va.normal).normalize_or_zero() - p(vb.normal).normalize_or_zero()).length();
            if dp == 0.0 {
                continue;
            }
            if dn < 1e-9 {
                return f64::INFINITY;
            }
            largest = largest.max(dp / dn);
        }
    }
    if largest == 0.0 {
        f64::INFINITY
    } else {
        largest
    }
}

/// The singular values of a 3x3 matrix, smallest first: square roots of the
/// eigenvalues of its Gram matrix, by the trigonometric closed form.
pub fn singular_values(m: DMat3) -> [f64; 3] {
    let g = m.transpose() * m;
    let (a, b, c) = (g.x_axis, g.y_axis, g.z_axis);
    let p1 = b.x * b.x + c.x * c.x + c.y * c.y;
    let q = (a.x + b.y + c.z) / 3.0;
    let mut eig = if p1 < 1e-300 {
        [a.x, b.y, c.z]
    } else {
        let p2 = (a.x - q).powi(2) + (b.y - q).powi(2) + (c.z - q).powi(2) + 2.0 * p1;
        let p = (p2 / 6.0).sqrt();
        let bm = (g - DMat3::IDENTITY * q) * (1.0 / p);
        let r = (bm.determinant() / 2.0).clamp(-1.0, 1.0);
        let phi = r.acos() / 3.0;
        let e1 = q + 2.0 * p * phi.cos();
        let e3 = q + 2.0 * p * (phi + 2.0 * std::f64::consts::PI / 3.0).cos();
        [e1, 3.0 * q - e1 - e3, e3]
    };
    eig.sort_by(f64::total_cmp);
    eig.map(|e| e.max(0.0).sqrt())
}

/// The face side (texels) object `reflector`'s probe needs for one texel a
/// pixel, as seen from the camera (infinite: the camera is inside its bounds).
pub fn needed_side(scene: &Scene, reflector: usize, curvature_radius: f64) -> f64 {
    let o = &scene.objects[reflector];
    let eye = scene.camera.eye;
    let nearest = eye.clamp(o.bounds.min, o.bounds.max);
    let d = (eye - nearest).length();
    if d == 0.0 {
        return f64::INFINITY;
    }
    let [low, _, high] = singular_values(DMat3::from_mat4(o.object_to_world));
    // An ellipsoid's largest radius of curvature is a^2 / c: a unit sphere
    // stretched to singular values c <= b <= a.
    let rho = if low > 0.0 {
        curvature_radius * high * high / low
    } else {
        f64::INFINITY
    };
    let pixels = (scene.render.height * scene.render.ssaa) as f64;
    let k = pixels / 2.0 / (scene.camera.fov_y.to_radians() / 2.0).tan();
    2.0 * k / (1.0 + 2.0 * d / rho)
}

/// The deepest of `levels` mip levels whose side (`size >> level`) is still
/// at least `side`.
pub fn level_for(side: f64, size: u32, levels: u32) -> u32 {
    (0..levels).rev().find(|&l| (size >> l) as f64 >= side).unwrap_or(0)
}

/// Per reflector (object indices), the mip level its probe uses this frame.
pub fn probe_levels_for(scene: &Scene, reflectors: &[usize]) -> Vec<u32> {
    let levels = probe_levels(&scene.render);
    if levels == 1 {
        return vec![0; reflectors.len()];
    }
    let mut radius_of_mesh: Vec<Option<f64>> = vec![None; scene.meshes.len()];
    reflectors
        .iter()
        .map(|&r| {
            let mesh = scene.objects[r].mesh;
            let rho = *radius_of_mesh[mesh].get_or_insert_with(|| largest_curvature_radius(&scene.meshes[mesh]));
            level_for(needed_side(scene, r, rho), scene.render.cube_size, levels)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{RenderOverrides, Scene};
    use std::path::Path;

    fn scene(text: &str) -> Scene {
        Scene::parse(Path::new("auto.toml"), text, &RenderOverrides::default()).unwrap()
    }

    const HEAD: &str = "[camera]\neye = [0.0, 0.0, 0.0]\ntarget = [0.0, 0.0, -1.0]\nfov_y = 90.0\n\
                        [render]\nheight = 400\ncube_size = \"auto\"\n";

    #[test]
    fn levels_halve_from_the_largest_to_the_smallest_size() {
        let s = scene(HEAD);
        assert!(s.render.cube_auto);
        assert_eq!(s.render.cube_size, 256);
        assert_eq!(probe_levels(&s.render), 5, "256, 128, 64, 32, 16");
        let fixed = scene(&HEAD.replace("\"auto\"", "64"));
        assert!(!fixed.render.cube_auto);
        assert_eq!(probe_levels(&fixed.render), 1);
        assert_eq!(level_for(1e9, 256, 5), 0);
        assert_eq!(level_for(129.0, 256, 5), 0);
        assert_eq!(level_for(128.0, 256, 5), 1);
        assert_eq!(level_for(17.0, 256, 5), 3);
        assert_eq!(level_for(1.0, 256, 5), 4, "never below the smallest");
    }

    #[test]
    fn a_sphere_has_its_radius_of_curvature_and_a_plane_none() {
        let s = scene(&format!(
            "{HEAD}[[object]]\nmesh = \"sphere\"\nmaterial = {{ kind = \"mirror\" }}\n\
             [[object]]\nmesh = \"plane\"\nmaterial = {{ kind = \"mirror\" }}\n\
             [[object]]\nmesh = \"cube\"\nmaterial = {{ kind = \"mirror\" }}\n"
        ));
        let rho: Vec<f64> = s
            .objects
            .iter()
            .map(|o| largest_curvature_radius(&s.meshes[o.mesh]))
            .collect();
        let sphere_radius = s.meshes[s.objects[0].mesh].bounds.max.x;
        assert!((rho[0] - sphere_radius).abs() < 1e-3 * sphere_radius, "{rho:?}");
        assert!(rho[1].is_infinite() && rho[2].is_infinite(), "{rho:?}");
    }

    #[test]
    fn a_stretched_sphere_needs_its_flattest_curvature() {
        // Scaled [4, 1, 1] the unit sphere is an ellipsoid whose largest radius
        // of curvature is 4^2 / 1 = 16 (at the ends of its short axes).
        let text = format!(
            "{HEAD}[[object]]\nmesh = \"sphere\"\ntranslate = [0.0, 0.0, -40.0]\nscale = [4.0, 1.0, 1.0]\n\
             material = {{ kind = \"mirror\" }}\n"
        );
        let s = scene(&text);
        let r = s.meshes[s.objects[0].mesh].bounds.max.x;
        let o = &s.objects[0];
        let d = (s.camera.eye - s.camera.eye.clamp(o.bounds.min, o.bounds.max)).length();
        // fov 90, height 400: k = 200.
        let want = 2.0 * 200.0 / (1.0 + 2.0 * d / (16.0 * r));
        let got = needed_side(&s, 0, r);
        assert!((got - want).abs() < 1e-9 * want, "{got} against {want}");
    }

    #[test]
    fn singular_values_of_known_matrices() {
        let close = |a: [f64; 3], b: [f64; 3]| a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-9);
        let m = DMat3::from_diagonal(DVec3::new(3.0, 0.5, 2.0));
        assert!(close(singular_values(m), [0.5, 2.0, 3.0]));
        // A rotation times a scale keeps the scale's values.
        let r = DMat3::from_euler(glam::EulerRot::XYZ, 0.3, -1.1, 2.0);
        assert!(
            close(singular_values(r * m), [0.5, 2.0, 3.0]),
            "{:?}",
            singular_values(r * m)
        );
        // A shear [[1, 1], [0, 1]]: values (sqrt 5 -+ 1) / 2.
        let shear = DMat3::from_cols(DVec3::X, DVec3::new(1.0, 1.0, 0.0), DVec3::Z);
        let g = (5f64.sqrt() - 1.0) / 2.0;
        assert!(
            close(singular_values(shear), [g, 1.0, g + 1.0]),
            "{:?}",
            singular_values(shear)
        );
    }

    #[test]
    fn a_far_sphere_needs_about_its_projected_radius_and_a_flat_mirror_the_screen() {
        let text = format!(
            "{HEAD}[[object]]\nmesh = \"sphere\"\ntranslate = [0.0, 0.0, -40.0]\nmaterial = {{ kind = \"mirror\" }}\n\
             [[object]]\nmesh = \"plane\"\ntranslate = [0.0, 0.0, -40.0]\nrotate = [90.0, 0.0, 0.0]\nmaterial = {{ kind = \"mirror\" }}\n"
        );
        let s = scene(&text);
        let r = s.meshes[s.objects[0].mesh].bounds.max.x;
        // fov 90: k = 200 pixels per radian; the sphere's projected radius is
        // about k r / 40.
        let side = needed_side(&s, 0, r);
        let projected = 200.0 * r / 40.0;
        assert!(side > projected && side < 1.2 * projected, "{side} against {projected}");
        let flat = needed_side(&s, 1, f64::INFINITY);
        assert!((flat - 400.0).abs() < 1e-9, "2 k, however far: {flat}");
        let levels = probe_levels_for(&s, &[0, 1]);
        assert_eq!(levels, vec![level_for(side, 256, 5), 0]);
        assert!(
            levels[0] >= 3,
            "a sphere 40 away on a 400 pixel screen: 32 or 16, got level {}",
            levels[0]
        );
        // The camera inside the sphere's bounds: the largest.
        let mut inside = s.clone();
        inside.camera.eye = DVec3::new(0.0, 0.0, -40.0);
        assert!(needed_side(&inside, 0, r).is_infinite());
    }
}
