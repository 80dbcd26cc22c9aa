#version 450
// The cut gather (--gather cut) scheduled for GPUs: a workgroup is one tile of CUT_TILE
// vertices (gather.glsl's cut section), one vertex per invocation; every invocation
// takes the same representative, which one lane loads and the subgroup shares (a GPU
// broadcasts it as cheaply). A pipeline of its own, as the full gather's schedules have.
#define VERTS_PER_THREAD 1u
#define CUT_TILE_SHADER
#include "gather.glsl"

// CUT_TILE invocations (a literal: a layout takes no expression).
layout(local_size_x = 128) in;
#include "gather_cut_main.glsl"
