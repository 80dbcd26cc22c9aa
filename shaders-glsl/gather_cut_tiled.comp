#version 450
// The cut gather (--gather cut) scheduled for GPUs: one vertex per invocation, the
// subgroup walking the light tree together (gather.glsl's cut_block). A pipeline of its
// own: its code, unrolled, costs lavapipe seconds to compile, which a full gather should
// not pay.
#define CUT_BLOCK 1
#include "gather.glsl"

layout(local_size_x = 128) in;

void main() {
    uint v = gl_GlobalInvocationID.x;
    bool in_range = v < frame.vertex_count;
    vec3 x = in_range ? world_position(v) : vec3(0.0);
    vec3 n = in_range ? world_normal(v) : vec3(0.0, 0.0, 1.0);
    vec2 vis = in_range ? indirect_visibility(x, n) : vec2(1.0, 0.0);
    vec3 sum[1];
    float evaluations[1];
    cut_block(vec3[1](x), vec3[1](n), float[1](vis.x), bool[1](in_range), frame.d_min2, sum, evaluations);
    if (in_range) store_vertex_counted(v, vis, sum[0], evaluations[0], global_subgroup());
}
