#version 460
// As mesh.frag, with mirrors that trace their own mesh first (self_trace.glsl).
#define SELF_TRACE
#include "mesh_fragment.glsl"
