#version 460
// The main pass of lookup "hybrid": each mirror ray is appended to the march
// list for the march pass (glsl/march_rays.comp), which lists what the probe
// cannot answer for the trace pass (glsl/trace_rays.comp).
#define TRACE
#define DEFER_TRACE
#include "mesh_fragment.glsl"
