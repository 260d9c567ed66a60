#version 460
// As mesh_hybrid.frag, with mirrors that trace their own mesh first (self_trace.glsl).
#define TRACE
#define DEFER_TRACE
#define SELF_TRACE
#include "mesh_fragment.glsl"
