#version 450
// The cut gather (--gather cut) scheduled for CPU devices (lavapipe): a workgroup is one
// tile of CUT_TILE vertices (gather.glsl's cut section), eight consecutive vertices per
// invocation, as the blocked full gather has, so every representative the tile's cut
// lists is loaded once for eight vertices. A pipeline of its own, as the full gather's
// schedules have.
#define VERTS_PER_THREAD BLOCKED_VERTICES
#define CUT_TILE_SHADER
#include "gather.glsl"

// CUT_TILE / BLOCKED_VERTICES invocations (a literal: a layout takes no expression).
layout(local_size_x = 16) in;
#include "gather_cut_main.glsl"
