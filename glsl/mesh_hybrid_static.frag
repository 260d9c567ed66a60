#version 460
#define TRACE
#define DEFER_TRACE
#define STATIC_INDEXING
#include "mesh_fragment.glsl"
