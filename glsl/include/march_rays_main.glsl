// The body of march_rays.comp and march_rays_static.comp.
#include "raster.glsl"
#include "trace.glsl"
#include "march.glsl"
#include "rays.glsl"
#if defined(SELF_TRACE)
#include "self_trace.glsl"
#endif

layout(local_size_x = TRACE_LOCAL_SIZE) in;

layout(set = SET_MARCH_TARGET, binding = BINDING_TRACE_TARGET, rgba32f) uniform image2D target;

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= min(march_count, uint(marches.length()))) {
        return;
    }
    MarchRay ray = marches[i];
    ivec2 px = unpack_pixel(ray.pixel.x);
    // A nearer fragment drawn later covered the one that listed the ray.
    if (imageLoad(target, px).a != owned_flag(LOOKED_UP, i)) {
        return;
    }
    Draw d = draws[floatBitsToInt(ray.origin.w)];
    vec3 weight = uintBitsToFloat(ray.pixel.yzw);
    vec3 p = ray.origin.xyz;
    vec3 n = ray.normal.xyz;
    vec3 r = ray.direction.xyz;
    int left = floatBitsToInt(ray.normal.w);
    vec2 cone = unpack_cone(floatBitsToUint(ray.direction.w));
#if defined(SELF_TRACE)
    // The mirror's hits on itself first (self_trace.glsl), here where every
    // SIMD lane is busy, as the main pass would have in place.
    int before = left;
    vec3 p0 = p;
    if (!self_reflect(d, materials[d.params.x], p, n, r, weight, left)) {
        imageStore(target, px, vec4(weight * env_radiance(r), LOOKED_UP));
        return;
    }
    if (left != before) {
        cone = cone_after_self(cone, p0, p);
    }
#endif
    // What the main pass's mirror does in place (mesh_fragment.glsl's
    // reflection), with the same functions.
    vec3 trace_origin = p + n * ray_offset(p);
    March m = hybrid_march(d, p, r, true);
    vec3 c;
    float flag = LOOKED_UP;
    if (m.status == MARCH_SKY) {
        c = env_radiance(r);
    } else {
        vec4 seen = sample_probe4(d.params.y, d.params.w, m.dir);
        c = seen.rgb;
        flag = hybrid_flag(d, m, seen, p, r, cone);
        if (flag != LOOKED_UP) {
            uint j;
            uvec4 pixel = uvec4(ray.pixel.x, floatBitsToUint(weight));
            if (append_ray(Ray(vec4(trace_origin, intBitsToFloat(left)), vec4(r, flag), pixel), j)) {
                // The trace pass writes the pixel.
                imageStore(target, px, vec4(0.0, 0.0, 0.0, owned_flag(flag, j)));
                return;
            }
            c = trace_radiance(trace_origin, r, left);
        }
    }
    imageStore(target, px, vec4(weight * c, flag));
}
