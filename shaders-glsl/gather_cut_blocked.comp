#version 450
// The cut gather (--gather cut) scheduled for CPU devices (lavapipe): eight vertices per
// invocation, as the blocked full gather has, walking the light tree at once, the
// subgroup's invocations together (gather.glsl's cut_block): the loop's cost is shared
// by all of them (four at a time was 30% slower). A pipeline of its own: its code,
// unrolled, costs lavapipe seconds to compile, which a full gather should not pay.
#define VERTS_PER_THREAD BLOCKED_VERTICES
#define CUT_BLOCK VERTS_PER_THREAD
#include "gather.glsl"

layout(local_size_x = 64) in;

void main() {
    uint first = gl_GlobalInvocationID.x * VERTS_PER_THREAD;
    uint vertex_count = frame.vertex_count;
    vec3 x[VERTS_PER_THREAD], n[VERTS_PER_THREAD], sum[VERTS_PER_THREAD];
    vec2 vis[VERTS_PER_THREAD];
    float global_v[VERTS_PER_THREAD];
    bool valid[VERTS_PER_THREAD];
    for (uint k = 0u; k < VERTS_PER_THREAD; ++k) {
        // Past the end, repeat the last vertex (its result is not stored).
        uint v = min(first + k, vertex_count - 1u);
        x[k] = world_position(v);
        n[k] = world_normal(v);
        vis[k] = indirect_visibility(x[k], n[k]);
        global_v[k] = vis[k].x;
        valid[k] = first + k < vertex_count;
    }
    float evaluations[VERTS_PER_THREAD];
    cut_block(x, n, global_v, valid, frame.d_min2, sum, evaluations);
    for (uint k = 0u; k < VERTS_PER_THREAD; ++k) {
        if (valid[k]) store_vertex_counted(first + k, vis[k], sum[k], evaluations[k], global_subgroup());
    }
}
