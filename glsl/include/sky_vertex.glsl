// A triangle that covers the viewport; the fragment shader turns its clip
// position back into a view direction.
#include "view.glsl"

layout(location = 0) out vec2 v_ndc;
layout(location = 1) flat out uint v_view;

void main() {
    vec2 p = vec2(float((gl_VertexIndex << 1) & 2), float(gl_VertexIndex & 2)) * 2.0 - 1.0;
    v_ndc = p;
    v_view = view_index();
    gl_Position = vec4(p, 0.0, 1.0);
    route_layer();
}
