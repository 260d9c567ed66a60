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

// 1 / view depth at texel p (0: the sky), linear in the face's coordinates on a plane.
float inverse_depth(ivec2 p) {
    float d = texelFetch(depth, ivec3(p, pc.layers.x), 0).r;
    return d > 0.0 ? (d + pc.depth.x) / pc.depth.y : 0.0;
}

bool inside(ivec2 p) {
    return all(greaterThanEqual(p, ivec2(0))) && all(lessThan(p, ivec2(pc.layers.w)));
}

// Whether the texels p and p + e lie on one surface: the line through p and
// the texel before it predicts p + e, or the line through p + e and the one
// after it predicts p (one of the two sides may hold another surface: the
// silhouette is then in the neighbouring cell, not in this one).
bool smooth_between(ivec2 p, ivec2 e) {
    float a = inverse_depth(p);
    float b = inverse_depth(p + e);
    if (a == 0.0 && b == 0.0) {
        return true;
    }
    float tol = pc.depth.z * max(a, b);
    bool before = inside(p - e) && abs(2.0 * a - inverse_depth(p - e) - b) <= tol;
    bool after = inside(p + 2 * e) && abs(2.0 * b - inverse_depth(p + 2 * e) - a) <= tol;
    return before || after;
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
    bool smooth_cell = px.x + 1 < side && px.y + 1 < side;
    if (smooth_cell) {
        ivec2 ex = ivec2(1, 0);
        ivec2 ey = ivec2(0, 1);
        smooth_cell = smooth_between(px, ex) && smooth_between(px + ey, ex) && smooth_between(px, ey) &&
                      smooth_between(px + ex, ey);
    }
    imageStore(dst, ivec3(px, pc.layers.y), vec4(dist));
    imageStore(dst, ivec3(px, pc.layers.y + pc.layers.z), vec4(smooth_cell ? dist : -dist));
}
