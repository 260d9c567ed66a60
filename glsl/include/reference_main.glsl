// The body of reference.comp and reference_static.comp (which selects textures
// with a switch, for devices without dynamic indexing).
// The ray-traced reference: exact mirror reflections through the BVH, the same
// shading as the rasterizer (shading.glsl), jittered samples box-filtered per pixel.
#define NO_IMPLICIT_LOD
#define GGX_SAMPLING
#include "trace.glsl"

#if !defined(RT_PIPELINE)
layout(local_size_x = REFERENCE_LOCAL_SIZE, local_size_y = REFERENCE_LOCAL_SIZE) in;
#endif

layout(std140, set = SET_TECHNIQUE, binding = BINDING_REFERENCE) uniform Reference {
    ivec4 size;       // width, height, samples per pixel, bounces
    vec4 params;      // y: sample index base
} ref;

layout(std430, set = SET_TECHNIQUE, binding = BINDING_OUTPUT) buffer Output {
    vec4 pixels[];
};

void main() {
#if defined(RT_PIPELINE)
    uvec2 px = gl_LaunchIDEXT.xy;
#else
    uvec2 px = gl_GlobalInvocationID.xy;
#endif
    if (px.x >= uint(ref.size.x) || px.y >= uint(ref.size.y)) {
        return;
    }
    uint index = px.y * uint(ref.size.x) + px.x;
    uint seed = pcg(index * 9781u + uint(ref.params.y) * 6271u + 1u);
    vec3 sum = vec3(0.0);
    float mirror = 0.0;
    int spp = ref.size.z;
    for (int s = 0; s < spp; ++s) {
        // One sample centred when spp is 1, else jittered over the pixel.
        vec2 jitter = spp == 1 ? vec2(0.5) : vec2(rand(seed), rand(seed));
        // Rough mirrors draw their lobe samples from a stream of their own,
        // so the jitter (and every perfect-mirror picture) stays as it was.
        g_seed = pcg(seed ^ 0x9e3779b9u);
        // Row 0 is the top of the image: NDC y = +1 (the main pass's flipped viewport).
        vec2 ndc = vec2((float(px.x) + jitter.x) / float(ref.size.x) * 2.0 - 1.0,
                        1.0 - (float(px.y) + jitter.y) / float(ref.size.y) * 2.0);
        vec4 q = views[0].clip_to_world * vec4(ndc, 1.0, 1.0);
        sum += trace_radiance(vec3(0.0), normalize(q.xyz / q.w), ref.size.w);
        mirror += g_first_hit_mirror ? 1.0 : 0.0;
    }
    // Radiance summed over the samples; alpha: how many first hit a mirror.
    pixels[index] += vec4(sum, mirror);
}
