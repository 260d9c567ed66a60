#version 460
// As mesh_trace_static.frag, with mirrors that trace their own mesh first (self_trace.glsl).
#define TRACE
#define SELF_TRACE
#define STATIC_INDEXING
#include "mesh_fragment.glsl"
