#version 460
// Rough mirrors: one level of a probe's cube prefiltered for GGX roughness
// (src/render/gpu/prefilter.rs). Level l holds roughness l / (levels - 1) and is
// filtered from level l - 1 (already blurred for the roughness before it)
// with the lobe that is left, alpha^2 = alpha_l^2 - alpha_(l-1)^2; level 0 is
// the probe itself. The split-sum's prefiltered radiance: N = V = R, the
// lobe sampled by its normal distribution, samples weighted by n.l (Karis 2013).
#include "lobe.glsl"

layout(local_size_x = 8, local_size_y = 8) in;

layout(set = 0, binding = BINDING_FILTER_SRC) uniform samplerCubeArray source;
layout(set = 0, binding = BINDING_FILTER_DST, rgba16f) uniform writeonly image2DArray dst;

layout(push_constant) uniform Push {
    ivec4 p;   // x: cube (slot * probes + probe), y: side written, z: samples
    vec4 f;    // x: the lobe's alpha (0: a copy), y: the source level
} pc;

// The direction of texel (s, t) in [-1, 1] of a face, inverting Vulkan's
// cube-face selection table (+X, -X, +Y, -Y, +Z, -Z; t grows downwards).
vec3 face_direction(int face, vec2 st) {
    float s = st.x;
    float t = st.y;
    if (face == 0) return vec3(1.0, -t, -s);
    if (face == 1) return vec3(-1.0, -t, s);
    if (face == 2) return vec3(s, 1.0, t);
    if (face == 3) return vec3(s, -1.0, -t);
    if (face == 4) return vec3(s, -t, 1.0);
    return vec3(-s, -t, -1.0);
}


void main() {
    ivec2 px = ivec2(gl_GlobalInvocationID.xy);
    int face = int(gl_GlobalInvocationID.z);
    int side = pc.p.y;
    if (px.x >= side || px.y >= side) {
        return;
    }
    vec2 st = (vec2(px) + 0.5) / float(side) * 2.0 - 1.0;
    vec3 n = normalize(face_direction(face, st));
    float cube = float(pc.p.x);
    float lod = pc.f.y;
    float alpha = pc.f.x;
    vec3 color;
    if (alpha <= 0.0) {
        color = textureLod(source, vec4(n, cube), lod).rgb;
    } else {
        vec3 t;
        vec3 b;
        lobe_frame(n, t, b);
        vec3 sum = vec3(0.0);
        float weight = 0.0;
        uint count = uint(pc.p.z);
        float a2 = alpha * alpha;
        for (uint i = 0u; i < count; ++i) {
            float cos_h;
            vec3 l = lobe_direction(n, t, b, a2, hammersley(i, count), cos_h);
            float nl = dot(n, l);
            if (nl > 0.0) {
                sum += textureLod(source, vec4(l, cube), lod).rgb * nl;
                weight += nl;
            }
        }
        color = sum / max(weight, 1.0e-8);
    }
    imageStore(dst, ivec3(px, int(pc.p.x) * 6 + face), vec4(color, 1.0));
}
