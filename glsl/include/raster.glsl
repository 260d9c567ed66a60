// Descriptor set 1 of the rasterizer and its push constants (src/render/
// mirrors them): the draws of every view origin and the probe cube array.
#ifndef RASTER_GLSL
#define RASTER_GLSL

#include "bindings.glsl"

struct Draw {
    mat4 object_to_world;   // to view-origin-relative world space
    mat4 normal_to_world;   // inverse transpose of the upper 3x3
    ivec4 params;           // x: object index (its material), y: probe slot
                            // (planar: its layer), REFLECT_ENVIRONMENT or
                            // REFLECT_TRACE, z: LOOKUP_* (LOOKUP_PLANAR for a
                            // planar probe), w: the probe's mip level
                            // (cube_size = "auto"; planar: its camera's view)
    vec4 probe;             // mirrors: probe centre (view-relative; planar: the
                            // mirrored eye); w: reflections left to trace
    vec4 box_min;           // mirrors: proxy box of the box lookup (hybrid: the
                            // scene's bounds; view-relative);
                            // w: hybrid, the probe's cube in the distance pyramids
    vec4 box_max;
    mat4 world_to_object;   // object_to_world's inverse
    ivec4 self_bvh;         // x: the mirror's own tree's first node in the
                            // self BVH (self_trace.glsl), -1: none; y: the
                            // reflections its hits on itself may spend; z: 1
                            // where it may see itself but traces nothing of
                            // itself (probe_too_coarse)
};

layout(std430, set = SET_TECHNIQUE, binding = BINDING_DRAWS) readonly buffer Draws {
    Draw draws[];
};

// Every probe's cube in the slot this pass reads, one cube-array layer each.
layout(set = SET_TECHNIQUE, binding = BINDING_PROBES) uniform samplerCubeArray probes;

// Lookup "hybrid": per probe face a pyramid of stored distances from the
// probe centre (+inf: the sky), min over each texel's 4x4 neighbourhood of
// the level below in layers
// cube * 6 + face, max in the second half of the layers; level 0 is mip 0
// of cube_size, a probe's own base level is params.w.
layout(set = SET_TECHNIQUE, binding = BINDING_DISTANCES) uniform sampler2DArray distances;

// The planar probes of the slot this pass reads, one layer each: the scene
// from the main camera mirrored in each one's plane (alpha: the distance
// from that mirrored eye in scene diagonals; the sky 65504), rows top to
// bottom like the main view.
layout(set = SET_TECHNIQUE, binding = BINDING_PLANAR) uniform sampler2DArray planar_probes;

// Rough mirrors: the slot's probe cubes prefiltered for roughness (mip l
// holds roughness l / (levels - 1)), and the split-sum's DFG table: per
// roughness row and view-cosine column, (A, B) with the directional albedo
// F0 A + B under Schlick's Fresnel (src/render/brdf.rs).
layout(set = SET_TECHNIQUE, binding = BINDING_FILTERED) uniform samplerCubeArray filtered;

layout(std430, set = SET_TECHNIQUE, binding = BINDING_DFG) readonly buffer Dfg {
    vec2 dfg[];
};

layout(push_constant) uniform Push {
    uint view_index;
    uint draw_index;
} pc;

// Probe i in direction dir, at the mip level it was rendered into.
vec4 sample_probe4(int i, int level, vec3 dir) {
    return textureLod(probes, vec4(dir, float(i)), float(level));
}

// Probe i's radiance blurred for `roughness` around dir (0: the probe itself).
vec3 sample_rough(int i, int level, vec3 dir, float roughness) {
    if (roughness <= 0.0) {
        return sample_probe4(i, level, dir).rgb;
    }
    float top = float(textureQueryLevels(filtered) - 1);
    return textureLod(filtered, vec4(dir, float(i)), roughness * top).rgb;
}

// The table bilinearly, clamped to its texel centres.
vec2 dfg_lookup(float cos_v, float roughness) {
    float x = clamp(cos_v * float(DFG_SIZE) - 0.5, 0.0, float(DFG_SIZE - 1));
    float y = clamp(roughness * float(DFG_SIZE - 1), 0.0, float(DFG_SIZE - 1));
    ivec2 i = min(ivec2(x, y), ivec2(DFG_SIZE - 2));
    vec2 f = vec2(x, y) - vec2(i);
    int w = int(DFG_SIZE);
    vec2 a = mix(dfg[i.y * w + i.x], dfg[i.y * w + i.x + 1], f.x);
    vec2 b = mix(dfg[(i.y + 1) * w + i.x], dfg[(i.y + 1) * w + i.x + 1], f.x);
    return mix(a, b, f.y);
}

// A rough mirror's directional albedo for the view cosine cos_v (the split
// sum's second factor): F0 A + B with Fresnel (F0 = tint), tint (A + B)
// without. The rasterized mirror and a traced ray that meets one share it.
vec3 rough_albedo(Material m, float cos_v, float roughness) {
    vec2 ab = dfg_lookup(cos_v, roughness);
    return m.params.z != 0 ? m.color.rgb * ab.x + vec3(ab.y) : m.color.rgb * (ab.x + ab.y);
}

#endif
