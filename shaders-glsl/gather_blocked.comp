#version 450
// The gather scheduled for CPU devices (lavapipe): there a workgroup barrier is a costly
// context switch and shared memory is just memory, so tiling loses. Instead each thread
// gathers VERTS_PER_THREAD consecutive vertices, and every VPL it loads serves all of
// them (register blocking): 2.4x faster than the tiled schedule on lavapipe.
#include "gather.glsl"

#define VERTS_PER_THREAD BLOCKED_VERTICES
layout(local_size_x = 64) in;

void main() {
    uint first = gl_GlobalInvocationID.x * VERTS_PER_THREAD;
    uint vertex_count = frame.vertex_count;
    float d_min2 = frame.d_min2;
    vec3 x[VERTS_PER_THREAD];
    vec3 n[VERTS_PER_THREAD];
    vec3 sum[VERTS_PER_THREAD];
    for (uint k = 0u; k < VERTS_PER_THREAD; ++k) {
        // Past the end, repeat the last vertex (its result is not stored).
        uint v = min(first + k, vertex_count - 1u);
        x[k] = world_position(v);
        n[k] = world_normal(v);
        sum[k] = vec3(0.0);
    }
    vec2 vis[VERTS_PER_THREAD];
    [[dont_unroll]] for (uint k = 0u; k < VERTS_PER_THREAD; ++k) vis[k] = indirect_visibility(x[k], n[k]);
    // Global visibility: one pass over the dispatch's VPLs. Clustered: per cluster, each
    // vertex's test, then the cluster's VPLs in the dispatch's range weighted by it.
    uint groups = clustered() ? frame.cluster_count : 1u;
    for (uint c = 0u; c < groups; ++c) {
        uvec2 range = clustered() ? in_vpl_range(clusters[c].x, clusters[c].y) : in_vpl_range(0u, frame.vpl_count);
        if (range.x == range.y) continue;
        vec3 part[VERTS_PER_THREAD];
        for (uint k = 0u; k < VERTS_PER_THREAD; ++k) part[k] = vec3(0.0);
        for (uint j = range.x; j < range.y; ++j) {
            // One lane loads the VPL and the subgroup shares it: lavapipe loads a buffer
            // lane by lane, with a bounds check each, even at an index every lane shares
            // (sharing made this gather 2.3x faster there).
            vec4 p4, n4, c4;
            if (subgroupElect()) {
                p4 = vpls[j].position;
                n4 = vpls[j].normal;
                c4 = vpls[j].intensity;
            }
            vec3 p = subgroupBroadcastFirst(p4).xyz;
            vec3 omega = subgroupBroadcastFirst(n4).xyz;
            vec4 intensity = subgroupBroadcastFirst(c4);
            for (uint k = 0u; k < VERTS_PER_THREAD; ++k) {
                part[k] += vpl_irradiance(x[k], n[k], p, omega, intensity, d_min2);
            }
        }
        // Not unrolled (gather.glsl, VISIBILITY_LOOP).
        float weight[VERTS_PER_THREAD];
        [[dont_unroll]] for (uint k = 0u; k < VERTS_PER_THREAD; ++k) {
            weight[k] = clustered() ? cluster_visibility(c, x[k], n[k], vis[k].x) : 1.0;
        }
        for (uint k = 0u; k < VERTS_PER_THREAD; ++k) sum[k] += weight[k] * part[k];
    }
    for (uint k = 0u; k < VERTS_PER_THREAD; ++k) {
        if (first + k < vertex_count) store_vertex(first + k, vis[k], sum[k]);
    }
}
