#version 460
#define MULTIVIEW
#define WRITE_LAYER
#include "mesh_vertex.glsl"
