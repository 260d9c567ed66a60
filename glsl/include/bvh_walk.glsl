// A closest-hit walk of one BVH, written once for every tree: the includer
// defines BVH_WALK (the function's name), BVH_NODE(i) and BVH_TRI(i) (how
// node i and triangle i are read), includes this, and undefines them. No
// include guard: each tree includes it once.
//
// BVH_WALK(root, o, d, t_max, hit): the nearest front-facing triangle along
// o + t d, t in (0, t_max), in the tree whose root is node `root`. Back faces
// are culled, as the rasterizer culls them.
bool BVH_WALK(uint root, vec3 o, vec3 d, float t_max, out Hit hit) {
    hit.t = t_max;
    hit.tri = 0u;
    hit.u = 0.0;
    hit.v = 0.0;
    bool found = false;
    // No zero components: 1/0 times a zero distance would be NaN.
    vec3 safe = mix(vec3(1e-30), d, greaterThan(abs(d), vec3(1e-30)));
    vec3 inv_d = 1.0 / safe;
    // Deep enough for every tree built (Bvh::check_depth refuses deeper ones).
    uint stack[BVH_STACK];
    int sp = 0;
    stack[sp++] = root;
    while (sp > 0) {
        Node nd = BVH_NODE(stack[--sp]);
        if (!hit_box(o, inv_d, nd.lo.xyz, nd.hi.xyz, hit.t)) {
            continue;
        }
        uint first = floatBitsToUint(nd.lo.w);
        uint count = floatBitsToUint(nd.hi.w);
        if (count == 0u) {
            if (sp < BVH_STACK - 1) {
                stack[sp++] = first;
                stack[sp++] = first + 1u;
            }
            continue;
        }
        for (uint i = first; i < first + count; ++i) {
            vec3 p0 = BVH_TRI(i).p[0].xyz;
            vec3 e1 = BVH_TRI(i).p[1].xyz - p0;
            vec3 e2 = BVH_TRI(i).p[2].xyz - p0;
            vec3 pv = cross(d, e2);
            float det = dot(e1, pv);
            if (det <= 0.0) {
                continue; // back-facing or edge-on
            }
            float inv = 1.0 / det;
            vec3 tv = o - p0;
            float u = dot(tv, pv) * inv;
            if (u < 0.0 || u > 1.0) {
                continue;
            }
            vec3 qv = cross(tv, e1);
            float v = dot(d, qv) * inv;
            if (v < 0.0 || u + v > 1.0) {
                continue;
            }
            float t = dot(e2, qv) * inv;
            if (t > 0.0 && t < hit.t) {
                hit.t = t;
                hit.tri = i;
                hit.u = u;
                hit.v = v;
                found = true;
            }
        }
    }
    return found;
}
