// Self-reflection (issue 21): a probe never holds its own reflector, so a
// mirror that can see itself (src/scene/self_sight.rs) first follows its
// reflected ray through its own mesh, an object-space BVH built once
// (src/render/self_bvh.rs), reflecting again at each hit with the
// bounce budget spent as lookup "trace" spends it (the probe read after
// that was rendered for the mirror's own depth: with other mirrors in the
// scene it may hold as many reflections of them as the budget had before
// the hits on itself). Only the ray that leaves the mirror goes on to the
// probe (or to the scene, where "hybrid" traces).
#ifndef SELF_TRACE_GLSL
#define SELF_TRACE_GLSL

#include "raster.glsl"
#include "march.glsl"
#include "shading.glsl"
#include "bvh_types.glsl"

layout(std430, set = SET_TECHNIQUE, binding = BINDING_SELF_NODES) readonly buffer SelfNodes {
    Node self_nodes[];
};

layout(std430, set = SET_TECHNIQUE, binding = BINDING_SELF_TRIANGLES) readonly buffer SelfTriangles {
    Triangle self_tris[];
};

#define BVH_WALK walk_self
#define BVH_NODE(i) self_nodes[i]
#define BVH_TRI(i) self_tris[i]
#include "bvh_walk.glsl"
#undef BVH_WALK
#undef BVH_NODE
#undef BVH_TRI

// Whether the probe of draw d puts something on p + t r (r a unit vector)
// before t_self, where the ray meets the mirror itself: an object between
// two parts of the mirror (the ball in front of the corner's wings) hides
// one from the other. "hybrid" asks its march: a crossing nearer than the
// mirror wins, and so, in the main pass, does a place the march cannot
// answer (the trace pass then traces the whole scene, mirror included, and
// meets whichever comes first); a probe face traces nothing, and there the
// mirror's own hit is the better answer. The other lookups ask what the
// distance lookup asks of a point: is it behind the surface the probe
// stored in its direction? They ask it at the middles of 16 equal steps
// short of the mirror (at the mirror the probe holds what lies behind it).
// A point behind something the centre saw, that the ray passes behind
// rather than through, counts too: the probe cannot tell them apart.
bool probe_holds_nearer(Draw d, vec3 p, vec3 r, float t_self) {
    vec3 x = p - d.probe.xyz;
    if (d.params.z == LOOKUP_HYBRID) {
        March m = hybrid_march(d, p, r, true);
        if (m.status == MARCH_SKY) {
            return false;
        }
#if !defined(TRACE)
        if (m.status == MARCH_UNKNOWN) {
            return false;
        }
#endif
        return dot(m.at - x, r) < t_self;
    }
    const int STEPS = 16;
    for (int k = 0; k < STEPS; ++k) {
        vec3 q = x + r * (t_self * (float(k) + 0.5) / float(STEPS));
        if (abs(sample_probe4(d.params.y, d.params.w, q).a) * frame.scene.y <= length(q)) {
            return true;
        }
    }
    return false;
}

// Follows the mirror ray from p in direction r (leaving the surface along
// n) of draw d, whose material is m, through the mirror's own mesh. At each
// hit the weight takes the mirror's reflectance there and the ray reflects,
// spending one of `left` reflections (the draw's self_bvh.y: what trace
// would have left at this depth) as trace_radiance spends them. Returns
// true with p, n (the normal to leave along) and r the ray that left the
// mirror (or met what the probe holds nearer than the mirror); false where
// a hit found no reflection left, r then being the direction whose
// environment the pixel shows.
bool self_reflect(Draw d, Material m, inout vec3 p, inout vec3 n, inout vec3 r, inout vec3 weight,
                  inout int left) {
    if (d.self_bvh.x < 0) {
        return true;
    }
    uint root = uint(d.self_bvh.x);
    mat3 to_object = mat3(d.world_to_object);
    mat3 normal_to_world = mat3(d.normal_to_world);
    for (;;) {
        vec3 o = p + n * ray_offset(p);
        Hit h;
        if (!walk_self(root, (d.world_to_object * vec4(o, 1.0)).xyz, to_object * r, 3.0e38, h) ||
            probe_holds_nearer(d, p, r, h.t)) {
            return true;
        }
        Triangle tr = self_tris[h.tri];
        float w = 1.0 - h.u - h.v;
        vec3 shading = normalize(normal_to_world * (tr.n[0].xyz * w + tr.n[1].xyz * h.u + tr.n[2].xyz * h.v));
        // The object-space parameter t is the world one: the map is affine.
        p = o + r * h.t;
        weight *= mirror_reflectance(m, dot(-r, shading));
        r = reflect(r, shading);
        if (left <= 0) {
            return false;
        }
        left -= 1;
        n = normalize(normal_to_world * cross(tr.p[1].xyz - tr.p[0].xyz, tr.p[2].xyz - tr.p[0].xyz));
    }
}

#endif
