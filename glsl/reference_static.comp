#version 460
#define STATIC_INDEXING
#include "reference_main.glsl"
