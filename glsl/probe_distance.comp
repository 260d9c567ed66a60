#version 460
// Lookup "hybrid": one probe face's depth (reversed Z) to the distance from
// the probe centre along each texel's ray, into the base level of both the
// min and the max pyramid (src/render/gpu/distance.rs). Nothing rendered: +inf.
//
// The max pyramid's base level also says, by its sign, whether the cell
// between this texel's centre and the next three (x + 1, y + 1) holds one
// smooth surface: negative where it straddles a silhouette or a crease. The
// march interpolates the inverse depth (1 / the distance along the face's
// axis), which is linear in the face's coordinates on any plane, so across a
// smooth cell the interpolated surface is the real one to within the
// tolerance; at a flagged cell it is a skin spanning a gap, and a ray that
// meets it there must be traced. The pyramid above reads magnitudes.
layout(local_size_x = DISTANCE_LOCAL_SIZE, local_size_y = DISTANCE_LOCAL_SIZE) in;

layout(set = 0, binding = BINDING_DEPTH) uniform sampler2DArray depth;
layout(set = 0, binding = BINDING_LEVEL_DST, r32f) uniform writeonly image2DArray dst;

layout(push_constant) uniform Push {
    ivec4 layers; // x: depth layer, y: min layer, z: layers before the maxima, w: side
    vec4 depth;   // x, y: a, b of the projection (view depth = b / (d + a)); z: smooth tolerance
} pc;

// 1 / view depth for the depth value d (0: the sky), linear in the face's
// coordinates on a plane.
float inverse_of(float d) {
    return d > 0.0 ? (d + pc.depth.x) / pc.depth.y : 0.0;
}

// Whether the texels a and b (neighbours along one axis) lie on one surface:
// the line through a and the texel before it predicts b, or the line
// through b and the one after it predicts a (one of the two sides may hold
// another surface: the silhouette is then in the neighbouring cell, not in
// this one). Inverse depths; has_*: that texel lies on the face.
bool smooth_between(float before, float a, float b, float after, bool has_before, bool has_after) {
    if (a == 0.0 && b == 0.0) {
        return true;
    }
    float tol = pc.depth.z * max(a, b);
    return (has_before && abs(2.0 * a - before - b) <= tol) || (has_after && abs(2.0 * b - after - a) <= tol);
}

// Whether the cell from texel px to px + (1, 1) holds one smooth surface:
// its four edges, from the inverse depths of the 4x4 texels around it
// (px + (i - 1, j - 1) in v[j * 4 + i]: all that the edges' lines reach),
// fetched in four gathers rather than sixteen fetches. Each 2x2 block comes
// from the corner between its texel centres: w (i0, j0), z (i1, j0), x (i0,
// j1), y (i1, j1). The depth image is mip 0's size and a probe at a coarser
// level fills its first `side` texels, so the corner is in the image's own
// texels. Texels past the face's edge (beyond `side`, or clamped at the
// image's) are gathered but not read.
bool smooth_cell_at(ivec2 px, int side) {
    vec2 image = vec2(textureSize(depth, 0).xy);
    float v[16];
    for (int j = 0; j < 2; ++j) {
        for (int i = 0; i < 2; ++i) {
            vec2 corner = vec2(px + 2 * ivec2(i, j)) / image;
            vec4 g = textureGather(depth, vec3(corner, float(pc.layers.x)));
            int o = (2 * j) * 4 + 2 * i;
            v[o] = inverse_of(g.w);
            v[o + 1] = inverse_of(g.z);
            v[o + 4] = inverse_of(g.x);
            v[o + 5] = inverse_of(g.y);
        }
    }
    bool left = px.x >= 1;
    bool right = px.x + 2 < side;
    bool up = px.y >= 1;
    bool down = px.y + 2 < side;
    return smooth_between(v[4], v[5], v[6], v[7], left, right) &&
           smooth_between(v[8], v[9], v[10], v[11], left, right) &&
           smooth_between(v[1], v[5], v[9], v[13], up, down) && smooth_between(v[2], v[6], v[10], v[14], up, down);
}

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
    bool smooth_cell = px.x + 1 < side && px.y + 1 < side && smooth_cell_at(px, side);
    imageStore(dst, ivec3(px, pc.layers.y), vec4(dist));
    imageStore(dst, ivec3(px, pc.layers.y + pc.layers.z), vec4(smooth_cell ? dist : -dist));
}
