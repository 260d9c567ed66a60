// Which view a vertex belongs to, for each way of rendering a probe:
//   default    the view index comes from the push constant (main pass, per-face);
//   MULTIVIEW  the push constant holds face +X's view, gl_ViewIndex adds the face;
//   LAYERED    each draw is instanced six times: gl_InstanceIndex is the face,
//              written to gl_Layer.
#ifndef VIEW_GLSL
#define VIEW_GLSL

#if defined(MULTIVIEW)
#extension GL_EXT_multiview : require
#endif
#if defined(LAYERED)
#extension GL_ARB_shader_viewport_layer_array : require
#endif

#include "raster.glsl"

uint view_index() {
#if defined(MULTIVIEW)
    return pc.view_index + gl_ViewIndex;
#elif defined(LAYERED)
    return pc.view_index + uint(gl_InstanceIndex);
#else
    return pc.view_index;
#endif
}

void route_layer() {
#if defined(LAYERED)
    gl_Layer = gl_InstanceIndex;
#endif
}

#endif
