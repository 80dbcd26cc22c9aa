#version 450
// The gather scheduled for GPUs: one thread per vertex, so thousands of vertices fill
// the machine. Each workgroup walks the VPL list in tiles: the group loads TILE VPLs
// into shared memory once (one VPL per thread, coalesced), then every thread reads them
// from there, which turns N_vpl global loads per vertex into N_vpl / TILE per thread.
#include "gather.glsl"

#define TILE 128
layout(local_size_x = TILE) in;

shared vec4 tile_position[TILE];
shared vec4 tile_normal[TILE];
shared vec4 tile_intensity[TILE];

void main() {
    uint v = gl_GlobalInvocationID.x;
    uint vertex_count = frame.vertex_count;
    bool in_range = v < vertex_count;
    vec3 x = in_range ? world_position(v) : vec3(0.0);
    vec3 n = in_range ? world_normal(v) : vec3(0.0);
    float d_min2 = frame.d_min2;
    vec2 vis = in_range ? indirect_visibility(x, n) : vec2(1.0, 0.0);
    if (clustered()) {
        // Clusters are ranges of differing lengths: read the VPLs directly, no tiles.
        if (in_range) store_vertex(v, vis, clustered_sum(x, n, vis.x, d_min2));
        return;
    }
    vec3 sum = vec3(0.0);
    uint slot = gl_LocalInvocationID.x;
    uvec2 range = in_vpl_range(0u, frame.vpl_count);
    for (uint base = range.x; base < range.y; base += TILE) {
        uint i = base + slot;
        // Threads past the end load a zero-intensity VPL, so the inner loop needs no test.
        tile_position[slot] = vec4(0.0);
        tile_normal[slot] = vec4(0.0);
        tile_intensity[slot] = vec4(0.0);
        if (i < range.y) {
            tile_position[slot] = vpls[i].position;
            tile_normal[slot] = vpls[i].normal;
            tile_intensity[slot] = vpls[i].intensity;
        }
        barrier();
        for (uint j = 0u; j < TILE; ++j) {
            sum += vpl_irradiance(x, n, tile_position[j].xyz, tile_normal[j].xyz, tile_intensity[j], d_min2);
        }
        barrier();
    }
    if (in_range) store_vertex(v, vis, sum);
}
