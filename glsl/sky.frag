#version 460
// The environment behind everything, in the main view and in every probe face.
#include "shading.glsl"

layout(location = 0) in vec2 v_ndc;
layout(location = 1) flat in uint v_view;
layout(location = 0) out vec4 out_color;

void main() {
    // Depth 1 is the near plane in reversed Z: the best-conditioned point on the ray.
    vec4 p = views[v_view].clip_to_world * vec4(v_ndc, 1.0, 1.0);
    // Alpha: the distance lookup's "infinitely far" (the largest half float,
    // 65504 scene diagonals).
    vec3 d = normalize(p.xyz / p.w);
    // The pixel's footprint on the sphere of directions: the square root of
    // the solid angle its derivatives span.
    float angle = sqrt(length(cross(dFdx(d), dFdy(d))));
    out_color = vec4(env_radiance_over(d, angle), 65504.0);
}
