// The shading model: environment lookup, SH ambient, lambert lighting. Every
// renderer in cubeflect shades through these functions.
#ifndef SHADING_GLSL
#define SHADING_GLSL

#include "bindings.glsl"
#include "lobe.glsl"

const float PI = 3.14159265358979;

// Radiance of the environment in unit direction d. The lat-long mapping matches
// src/scene/env.rs: u = 0.5 + atan2(x, -z) / 2pi, v = acos(y) / pi.
vec3 env_radiance(vec3 d) {
    if (frame.env_kind.x == ENV_EQUIRECT) {
        float u = 0.5 + atan(d.x, -d.z) / (2.0 * PI);
        float v = acos(clamp(d.y, -1.0, 1.0)) / PI;
        return textureLod(env_equirect, vec2(u, v), 0.0).rgb;
    }
    if (frame.env_kind.x == ENV_FACES) {
        return textureLod(env_cube, d, 0.0).rgb;
    }
    return frame.env_color.rgb;
}

// The environment averaged over a footprint about `angle` radians across
// around unit direction d (a pixel's or a probe texel's): the mip whose
// texels are that wide (src/gpu_scene builds the chain), so a sun smaller
// than the footprint keeps its power instead of being hit or missed whole.
// Half a level up (energy over sharpness: a sun then keeps its power within
// 10% in a probe, tests/hdr.rs); footprints below 1/sqrt(2) of a texel read
// level 0 exactly as env_radiance does.
vec3 env_radiance_over(vec3 d, float angle) {
    if (frame.env_kind.x == ENV_EQUIRECT) {
        float u = 0.5 + atan(d.x, -d.z) / (2.0 * PI);
        float v = acos(clamp(d.y, -1.0, 1.0)) / PI;
        // A texel spans pi / height of latitude and sin(polar angle) times
        // as much of longitude: its width is the square root of the two.
        float sin_polar = sqrt(max(1.0 - d.y * d.y, 1.0e-6));
        float texel = PI / float(textureSize(env_equirect, 0).y) * sqrt(sin_polar);
        return textureLod(env_equirect, vec2(u, v), max(log2(angle / texel) + 0.5, 0.0)).rgb;
    }
    if (frame.env_kind.x == ENV_FACES) {
        // A texel spans 2 / side radians at a face's centre.
        float texel = 2.0 / float(textureSize(env_cube, 0).x);
        return textureLod(env_cube, d, max(log2(angle / texel) + 0.5, 0.0)).rgb;
    }
    return frame.env_color.rgb;
}

// The direction a rough lobe's reflection mostly comes from: the mirror
// direction leaned toward the normal as the lobe widens (Frostbite's
// specular dominant direction for GGX, Lagarde & de Rousiers 2014).
vec3 dominant_direction(vec3 n, vec3 r, float roughness) {
    float a = roughness * roughness;
    float s = 1.0 - a;
    return normalize(mix(n, r, s * (sqrt(s) + a)));
}

// The environment prefiltered for a GGX lobe of `roughness` (alpha =
// roughness^2) about the unit direction r, as the probes' rough levels are
// (split sum: N = V = R, the lobe sampled by its normal distribution,
// samples weighted by n.l; glsl/probe_filter.comp), each sample read over
// its share of the lobe's solid angle, 1 / (count pdf), from the
// environment's mips (filtered importance sampling: Krivanek & Colbert,
// GPU Gems 3, 2008). What a rough mirror shows where no probe holds anything
// yet (bounces 0, a probe's first round): the average of the environment
// over its lobe, as the reference's sampled rays find it, not the
// environment in one direction.
vec3 env_prefiltered(vec3 r, float roughness) {
    if (frame.env_kind.x != ENV_EQUIRECT && frame.env_kind.x != ENV_FACES) {
        return frame.env_color.rgb;
    }
    const uint COUNT = 32u;
    float a2 = roughness * roughness * roughness * roughness;
    vec3 t;
    vec3 b;
    lobe_frame(r, t, b);
    vec3 sum = vec3(0.0);
    float weight = 0.0;
    for (uint i = 0u; i < COUNT; ++i) {
        float cos_h;
        vec3 l = lobe_direction(r, t, b, a2, hammersley(i, COUNT), cos_h);
        float nl = dot(r, l);
        if (nl > 0.0) {
            // pdf of l: D(h) (n.h) / (4 v.h), with v = n: D(h) / 4.
            float q = cos_h * cos_h * (a2 - 1.0) + 1.0;
            float pdf = a2 / (PI * q * q) * 0.25;
            float angle = sqrt(1.0 / (float(COUNT) * pdf));
            sum += env_radiance_over(l, angle) * nl;
            weight += nl;
        }
    }
    return sum / max(weight, 1.0e-8);
}

// Irradiance / pi at normal n from the SH coefficients (Ramamoorthi & Hanrahan 2001);
// exactly the environment's colour when it is constant.
vec3 sh_ambient(vec3 n) {
    const float c1 = 0.429043, c2 = 0.511664, c3 = 0.743125, c4 = 0.886227, c5 = 0.247708;
    vec3 e = frame.sh[8].rgb * (c1 * (n.x * n.x - n.y * n.y)) + frame.sh[6].rgb * (c3 * n.z * n.z)
        + frame.sh[0].rgb * c4 - frame.sh[6].rgb * c5
        + (frame.sh[4].rgb * (n.x * n.y) + frame.sh[7].rgb * (n.x * n.z) + frame.sh[5].rgb * (n.y * n.z)) * (2.0 * c1)
        + (frame.sh[3].rgb * n.x + frame.sh[1].rgb * n.y + frame.sh[2].rgb * n.z) * (2.0 * c2);
    return max(e / PI, vec3(0.0));
}

// Diffuse: albedo * (ambient + sum of lights * max(n.l, 0)); point lights fall
// off with the inverse square of distance. No shadows.
vec3 lambert(vec3 albedo, vec3 n, vec3 p, View view) {
    vec3 sum = sh_ambient(n);
    for (int i = 0; i < view.counts.x; ++i) {
        Light l = view.lights[i];
        if (l.position.w == 0.0) {
            sum += l.color.rgb * max(dot(n, -l.position.xyz), 0.0);
        } else {
            vec3 to_light = l.position.xyz - p;
            float d2 = max(dot(to_light, to_light), 1e-12);
            sum += l.color.rgb * (max(dot(n, to_light * inversesqrt(d2)), 0.0) / d2);
        }
    }
    return albedo * sum;
}

// A mirror's reflectance where the view meets its (micro)surface at an
// angle of cosine `cos_theta`: its tint, or with `fresnel = true` Schlick's
// F0 + (1 - F0)(1 - cos)^5 with F0 = tint.
vec3 mirror_reflectance(Material m, float cos_theta) {
    if (m.params.z == 0) {
        return m.color.rgb;
    }
    float k = pow(1.0 - clamp(cos_theta, 0.0, 1.0), 5.0);
    return m.color.rgb + (vec3(1.0) - m.color.rgb) * k;
}

// How far off a surface at p (relative to the view origin) a reflected ray
// starts: a few float steps of p itself, so that it scales with the hit and
// not with the scene (a millimetre mirror in a kilometre scene), with a floor
// of 1e-8 scene diagonals where p is the origin.
float ray_offset(vec3 p) {
    return max(length(p) * 4.0e-6, frame.scene.x * 1.0e-3);
}

#endif
