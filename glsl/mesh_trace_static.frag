#version 460
#define TRACE
#define STATIC_INDEXING
#include "mesh_fragment.glsl"
