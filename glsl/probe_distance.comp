#version 460
// Lookup "hybrid": one probe face's depth (reversed Z) to the distance from
// the probe centre along each texel's ray, into the base level of both the
// min and the max pyramid (src/render/gpu/distance.rs). Nothing rendered: +inf.
layout(local_size_x = DISTANCE_LOCAL_SIZE, local_size_y = DISTANCE_LOCAL_SIZE) in;

layout(set = 0, binding = BINDING_DEPTH) uniform sampler2DArray depth;
layout(set = 0, binding = BINDING_LEVEL_DST, r32f) uniform writeonly image2DArray dst;

layout(push_constant) uniform Push {
    ivec4 layers; // x: depth layer, y: min layer, z: layers before the maxima, w: side
    vec4 depth;   // x, y: a, b of the projection (view depth = b / (d + a))
} pc;

void main() {
    ivec2 px = ivec2(gl_GlobalInvocationID.xy);
    int side = pc.layers.w;
    if (px.x >= side || px.y >= side) {
        return;
    }
    float d = texelFetch(depth, ivec3(px, pc.layers.x), 0).r;
    float dist = uintBitsToFloat(0x7f800000u);
    if (d > 0.0) {
        // The texel centre's ray in the face's view: (x, y, -1), unflipped.
        vec2 ndc = (vec2(px) + 0.5) / float(side) * 2.0 - 1.0;
        dist = pc.depth.y / (d + pc.depth.x) * sqrt(1.0 + dot(ndc, ndc));
    }
    imageStore(dst, ivec3(px, pc.layers.y), vec4(dist));
    imageStore(dst, ivec3(px, pc.layers.y + pc.layers.z), vec4(dist));
}
