#version 460
#define MULTIVIEW
#include "mesh_vertex.glsl"
