#version 460
#define LAYERED
#include "mesh_vertex.glsl"
