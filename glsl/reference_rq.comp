#version 460
#define RAY_QUERY
#include "reference_main.glsl"
