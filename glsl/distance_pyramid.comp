#version 460
// Lookup "hybrid": one level of the distance pyramids from the level below,
// each texel the min (max) of its four and their neighbours (a bound of the
// bilinear surface over the texel's cone), for the six faces of one cube
// (gl_GlobalInvocationID.z is the face).
layout(local_size_x = DISTANCE_LOCAL_SIZE, local_size_y = DISTANCE_LOCAL_SIZE) in;

layout(set = 0, binding = BINDING_LEVEL_SRC, r32f) uniform readonly image2DArray src;
layout(set = 0, binding = BINDING_LEVEL_DST, r32f) uniform writeonly image2DArray dst;

layout(push_constant) uniform Push {
    ivec4 layers; // x: the cube's first min layer, y: layers before the maxima, z: side written, w: side read
    vec4 unused;
} pc;

void main() {
    ivec2 px = ivec2(gl_GlobalInvocationID.xy);
    if (px.x >= pc.layers.z || px.y >= pc.layers.z) {
        return;
    }
    int layer = pc.layers.x + int(gl_GlobalInvocationID.z);
    float lo = uintBitsToFloat(0x7f800000u);
    float hi = 0.0;
    // The texel's four, and their neighbours: the mirror shader interpolates
    // between texel centres, so the surface inside a texel's cone reaches
    // half a texel into the next (and below, the bound widens level by level).
    for (int j = -1; j < 3; ++j) {
        for (int i = -1; i < 3; ++i) {
            ivec2 q = clamp(px * 2 + ivec2(i, j), ivec2(0), ivec2(pc.layers.w - 1));
            lo = min(lo, imageLoad(src, ivec3(q, layer)).r);
            // The base level's sign flags its cells (probe_distance.comp).
            hi = max(hi, abs(imageLoad(src, ivec3(q, layer + pc.layers.y)).r));
        }
    }
    imageStore(dst, ivec3(px, layer), vec4(lo));
    imageStore(dst, ivec3(px, layer + pc.layers.y), vec4(hi));
}
