#version 460
// The main pass of lookup "hybrid": what the probe cannot answer is appended
// to the ray list for the trace pass (glsl/trace_rays.comp).
#define TRACE
#define DEFER_TRACE
#include "mesh_fragment.glsl"
