// Self-reflection (issue 21): a probe never holds its own reflector, so a
// mirror that can see itself (src/scene/self_sight.rs) first follows its
// reflected ray through its own mesh, an object-space BVH built once
// (src/render/self_bvh.rs), reflecting again at each hit with the
// bounce budget spent as lookup "trace" spends it. Only the ray that leaves
// the mirror goes on to the probe (or to the scene, where "hybrid" traces).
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

// Whether the probe of draw d holds a surface on p + t r (r a unit vector)
// nearer than t_self, where the ray meets the mirror itself: an object
// between two parts of the mirror (the ball in front of the corner's
// wings) hides one from the other. "hybrid" asks its march, whose
// crossing, or the place it could not answer at (its trace then meets
// whichever comes first), is the nearer; the other lookups search the
// distances every probe face stores in alpha (as the distance lookup does),
// at the middles of 16 equal steps short of the mirror (where the probe
// holds what lies behind it from the centre, not the mirror).
bool probe_holds_nearer(Draw d, vec3 p, vec3 r, float t_self) {
    vec3 x = p - d.probe.xyz;
    if (d.params.z == LOOKUP_HYBRID) {
        March m = hybrid_march(d, p, r);
        return m.status != MARCH_SKY && dot(m.dir - x, r) < t_self;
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
// spending one of `left` reflections as trace_radiance spends them. Returns
// true with p, n (the normal to leave along) and r the ray that left the
// mirror (or met what the probe holds nearer than the mirror); false where
// a hit found no reflection left, r then being the direction whose
// environment the pixel shows. `hits` counts the hits.
bool self_reflect(Draw d, Material m, inout vec3 p, inout vec3 n, inout vec3 r, inout vec3 weight,
                  inout int left, out int hits) {
    hits = 0;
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
        hits += 1;
        if (left <= 0) {
            return false;
        }
        left -= 1;
        n = normalize(normal_to_world * cross(tr.p[1].xyz - tr.p[0].xyz, tr.p[2].xyz - tr.p[0].xyz));
    }
}

#endif
