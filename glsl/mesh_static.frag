#version 460
#define STATIC_INDEXING
#include "mesh_fragment.glsl"
