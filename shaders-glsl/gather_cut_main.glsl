// The cut gather's entry point, for either schedule (VERTS_PER_THREAD consecutive
// vertices per invocation, CUT_TILE per workgroup): each vertex sums its tile's cut
// (gather.glsl's cut section).
void main() {
    uint tile = gl_WorkGroupID.x;
    uint first = tile * CUT_TILE + gl_LocalInvocationID.x * VERTS_PER_THREAD;
    uint vertex_count = frame.vertex_count;
    float d_min2 = frame.d_min2;
    vec3 x[VERTS_PER_THREAD], n[VERTS_PER_THREAD];
    vec2 vis[VERTS_PER_THREAD];
    float global_v[VERTS_PER_THREAD];
    for (uint k = 0u; k < VERTS_PER_THREAD; ++k) {
        // Past the end, repeat the last vertex (its result is not stored).
        uint v = min(first + k, vertex_count - 1u);
        x[k] = world_position(v);
        n[k] = world_normal(v);
    }
    // Not unrolled (gather.glsl, VISIBILITY_LOOP).
    [[dont_unroll]] for (uint k = 0u; k < VERTS_PER_THREAD; ++k) {
        vis[k] = indirect_visibility(x[k], n[k]);
        global_v[k] = vis[k].x;
    }
    uint base = tile * frame.cut_list_stride;
    vec3 sum[VERTS_PER_THREAD];
    float summed = float(sum_cut(base, x, n, global_v, d_min2, sum));
    // Each vertex's evaluations: the coarse estimate's, the nodes summed (every leaf
    // where the cut did not fit), and its share of the bounds the tile's walk took.
    uint members = min(vertex_count - tile * CUT_TILE, CUT_TILE);
    float evaluations = float(cut_lists[base + 1u]) + summed + float(cut_lists[base + 2u]) / float(members);
    for (uint k = 0u; k < VERTS_PER_THREAD; ++k) {
        if (first + k >= vertex_count) continue;
        // The first range writes both outputs, each later one adds its light.
        if (vpl_range.first == 0u) {
            store_vertex_counted(first + k, vis[k], sum[k], evaluations, tile);
        } else {
            irradiance[first + k].xyz += clustered() ? sum[k] : sum[k] * vis[k].x;
        }
    }
}
