// Every scene object in every view: to view-relative world space, then clip.
#include "view.glsl"

layout(location = 0) in vec3 in_position;
layout(location = 1) in vec3 in_normal;
layout(location = 2) in vec2 in_uv;

layout(location = 0) out vec3 v_position;
layout(location = 1) out vec3 v_normal;
layout(location = 2) out vec2 v_uv;
layout(location = 3) flat out uint v_view;

void main() {
    Draw d = draws[pc.draw_index];
    uint view = view_index();
    vec4 world = d.object_to_world * vec4(in_position, 1.0);
    v_position = world.xyz;
    v_normal = mat3(d.normal_to_world) * in_normal;
    v_uv = in_uv;
    v_view = view;
    gl_Position = views[view].world_to_clip * world;
    route_layer();
}
