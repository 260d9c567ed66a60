#version 460
#include "mesh_vertex.glsl"
