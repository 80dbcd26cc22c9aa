// The LightWave per-vertex gather: for every vertex, the sum over all VPLs of
//   I_v * max(0, n.d^) * e(chi) / max(|d|^2, d_min^2),  d = p_v - x,  cos chi = omega_v . (-d^),
// where the VPL's lobe e is the thesis's "extended viewable range" (1 + cos chi)/2 for the
// volume wave, or a diffuse surface's max(0, cos chi) for the surface wave, then times the
// vertex's indirect visibility, plus the surface wave's near field (the light of surfaces
// nearer than d_min, traced on the CPU; VPLs nearer than d_min then give nothing, see
// src/lightwave/near_field.rs). Two schedules of the same math share this file:
// gather_tiled.comp for GPUs, gather_blocked.comp for CPU devices (lavapipe).
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_vote : require
#extension GL_KHR_shader_subgroup_ballot : require
#extension GL_EXT_control_flow_attributes : require
#include "common.glsl"
#include "visibility.glsl"

struct Vpl { vec4 position; vec4 normal; vec4 intensity; };
// albedo = packUnorm4x8(rgba); normal faces the vertex (std430: 32 bytes, as near_field.rs).
struct NearSample { vec3 position; uint albedo; vec4 normal; };
// Read as well as written: each range of the full gather after the first adds to it.
layout(std430, set = 0, binding = BINDING_FRAME_IRRADIANCE) buffer Irradiance { vec4 irradiance[]; };
// The VPLs this dispatch takes, [first, first + count) (shading.rs, VplRange): the full
// gather runs in ranges of at most GATHER_CHUNK, since lavapipe silently stops a
// shader's loops after 65,535 iterations; the cut, in ranges of its lists' entries.
layout(push_constant) uniform VplRange { uint first; uint count; } vpl_range;
layout(std430, set = 0, binding = BINDING_FRAME_VPLS) readonly buffer Vpls { Vpl vpls[]; };
// x = V_ind, y = the number of depth tests behind it.
layout(std430, set = 0, binding = BINDING_FRAME_VISIBILITY) writeonly buffer Visibility { vec4 visibility[]; };
// Vertex v's near samples are near_samples[r.x .. r.x + r.y], r = near_ranges[v].
// direct_depth is the spot's shadow map, read texel by texel (the raster filters it
// through a comparison sampler instead).
layout(std430, set = 0, binding = BINDING_FRAME_NEAR_RANGES) readonly buffer NearRanges { uvec2 near_ranges[]; };
layout(std430, set = 0, binding = BINDING_FRAME_NEAR_SAMPLES) readonly buffer NearSamples { NearSample near_samples[]; };
layout(set = 0, binding = BINDING_FRAME_DIRECT_DEPTH) uniform texture2D direct_depth;

// Whether the spot lights a near sample, by one nearest-texel test of the direct shadow
// map from the sample's normal-offset position, the rule of the indirect maps, so the CPU
// oracle (visibility.rs's depth_test) can follow it exactly. Behind the map's eye: unlit,
// as the raster; outside the map: lit, as its clamp-to-border sampler answers.
float near_sample_visibility(vec3 p, vec3 n) {
    vec4 clip = frame.light_view_proj * vec4(p + n * frame.direct_normal_offset, 1.0);
    if (clip.w <= 0.0) return 0.0;
    vec3 ndc = clip.xyz / clip.w;
    vec2 uv = ndc.xy * 0.5 + 0.5;
    if (uv.x < 0.0 || uv.y < 0.0 || uv.x >= 1.0 || uv.y >= 1.0) return 1.0;
    ivec2 size = textureSize(sampler2D(direct_depth, nearest_sampler), 0);
    ivec2 texel = ivec2(floor(uv * vec2(size)));
    return ndc.z <= texelFetch(sampler2D(direct_depth, nearest_sampler), texel, 0).r ? 1.0 : 0.0;
}

// Whether the pipeline gathers the near field (a specialization constant, as the
// visibility method is in visibility.glsl).
layout(constant_id = SPEC_NEAR_FIELD) const bool GATHER_NEAR_FIELD = false;

// The near field of vertex v: (1/N) sum of albedo * E_direct * V_direct over its samples,
// N the rays traced per vertex (frame.near_weight = 1/N).
// Each sample's own visibility is exact (its ray was traced), so no V_ind applies.
vec3 near_field(uint v) {
    if (!GATHER_NEAR_FIELD) return vec3(0.0);
    uvec2 range = near_ranges[v];
    vec3 sum = vec3(0.0);
    for (uint i = range.x; i < range.x + range.y; ++i) {
        vec3 p = near_samples[i].position;
        vec3 n = near_samples[i].normal.xyz;
        vec3 albedo = unpackUnorm4x8(near_samples[i].albedo).rgb;
        sum += albedo * direct_irradiance(p, n) * near_sample_visibility(p, n);
    }
    return sum * frame.near_weight;
}

// VISIBILITY_LOOP: the blocked shaders test their VERTS_PER_THREAD vertices' visibility
// in a loop the compiler must not unroll. Specialised for one method, each test is a
// 64-way texture switch (fetch_depth) that lavapipe inlines whole; unrolled eight times,
// LLVM took minutes to compile the accurate clustered gather, and its code overflowed a
// thread's stack.

// Writes both outputs, the VPL (or cluster) evaluations the sum took and the tile of
// vertices that shared the cut (the cut gather's workgroup; 0 for the full gather). With global visibility V_ind
// multiplies the whole gather (the thesis's one visibility per vertex); clustered sums
// already carry theirs.
void store_vertex_counted(uint v, vec2 vis, vec3 sum, float evaluations, uint group) {
    irradiance[v] = vec4((clustered() ? sum : sum * vis.x) + near_field(v), 0.0);
    visibility[v] = vec4(vis, evaluations, float(group));
}

// The full gather's, for its range of VPLs (`sum`): the first range writes both
// outputs, each later one adds its light.
void store_vertex(uint v, vec2 vis, vec3 sum) {
    if (vpl_range.first == 0u) {
        store_vertex_counted(v, vis, sum, float(frame.vpl_count), 0u);
    } else {
        irradiance[v].xyz += clustered() ? sum : sum * vis.x;
    }
}

// The part of VPLs [start, start + count) in this dispatch's range, as (first, end).
uvec2 in_vpl_range(uint start, uint count) {
    uint lo = max(start, vpl_range.first);
    uint hi = min(start + count, vpl_range.first + vpl_range.count);
    return uvec2(lo, max(lo, hi));
}

// The subgroup this invocation is in, numbered across the dispatch.
uint global_subgroup() {
    return gl_WorkGroupID.x * gl_NumSubgroups + gl_SubgroupID;
}

// The clustered gather of one vertex: per cluster, one test, then its VPLs.
vec3 clustered_sum(vec3 x, vec3 n, float global_v, float d_min2) {
    vec3 sum = vec3(0.0);
    uint count = frame.cluster_count;
    for (uint c = 0u; c < count; ++c) {
        uvec4 cl = clusters[c];
        uvec2 range = in_vpl_range(cl.x, cl.y);
        if (range.x == range.y) continue;
        float vis = cluster_visibility(c, x, n, global_v);
        vec3 part = vec3(0.0);
        for (uint j = range.x; j < range.y; ++j) {
            part += vpl_irradiance(x, n, vpls[j].position.xyz, vpls[j].normal.xyz, vpls[j].intensity, d_min2);
        }
        sum += vis * part;
    }
    return sum;
}

#ifdef CUT_TILE_SHADER
// ---- The cut gather (src/lightwave/light_tree.rs, whose gather_cut_tiles is its CPU oracle) ----
//
// A workgroup is a tile of CUT_TILE consecutive vertices that share one cut through the
// light forest. The host chose each tile's cut when the VPLs changed (light_tree.rs,
// tile_cuts: a coarse estimate of each vertex's light, then one walk of the forest per
// tile, bounded over its sub-blocks); here every vertex sums its tile's list, a loop as
// plain as the full gather's. Walking the tree in the shader instead (per subgroup or
// per tile) cost lavapipe about four VPLs' work per node visited (docs/performance.md).

// A light-tree node (light_tree.rs's LightNode), in depth-first order: its representative
// VPL (position.w = the first node after its subtree, as bits: the next node for a leaf;
// normal.w = its visibility cluster; intensity.w = the lobe's code). Its box and normal
// cone only the host's bounds read, so they stay on the host.
struct LightNode { vec4 position; vec4 normal; vec4 intensity; };
layout(std430, set = 0, binding = BINDING_FRAME_LIGHT_TREE) readonly buffer LightTree { LightNode nodes[]; };
// Per tile a header of frame.cut_list_stride words: [0] where its list starts (among the
// tiles' lists, packed after the headers, or the list of every leaf after them, where
// its cut did not fit), [1] the nodes the coarse estimate took, [2] the bounds the walk
// took. A list is, per tree of the forest, its count of nodes and their indices.
layout(std430, set = 0, binding = BINDING_FRAME_CUT_LISTS) readonly buffer CutLists { uint cut_lists[]; };

// The first node after node i's subtree (its skip link).
uint skip_of(uint i) {
    return floatBitsToUint(nodes[i].position.w);
}

// The visibility of a tree's cluster: 1 for global visibility (it multiplies after the
// gather), else the cluster's test. Taken once per tree, outside the loop over its
// nodes: inlined into that loop, the depth tests' code made lavapipe's loop 10x slower.
float tree_visibility(uint root, vec3 x, vec3 n, float global_v) {
    return clustered() ? cluster_visibility(uint(nodes[root].normal.w), x, n, global_v) : 1.0;
}

// The tile's cut at an invocation's vertices: per tree, each vertex's visibility
// factor, then the tree's listed nodes, every vertex taking each one loaded. Only the
// list's entries in this dispatch's range count (vpl_range, over the list's entries in
// order): a tile whose cut did not fit its words reads the list of every leaf, longer
// than lavapipe's loop limit lets one dispatch take past 60,000 VPLs, so the gather
// then runs in ranges, as the full gather does. Returns the whole list's entries (the
// same for every vertex of the tile).
uint sum_cut(uint base, vec3 x[VERTS_PER_THREAD], vec3 n[VERTS_PER_THREAD], float global_v[VERTS_PER_THREAD],
             float d_min2, out vec3 sum[VERTS_PER_THREAD]) {
    for (uint k = 0u; k < VERTS_PER_THREAD; ++k) sum[k] = vec3(0.0);
    uint at = cut_lists[base], before = 0u;
    for (uint root = 0u; root < frame.tree_nodes; root = skip_of(root)) {
        uint count = cut_lists[at];
        // This dispatch's part of the tree's entries [before, before + count).
        uvec2 range = in_vpl_range(before, count) - uvec2(before);
        if (range.x == range.y) {
            // None of this tree's entries in this dispatch: skip its visibility tests
            // too (the same for the whole tile, so the subgroup stays together).
            at += 1u + count;
            before += count;
            continue;
        }
        float v[VERTS_PER_THREAD];
        vec3 part[VERTS_PER_THREAD];
        // Not unrolled (VISIBILITY_LOOP): a visibility test's code is large.
        [[dont_unroll]] for (uint k = 0u; k < VERTS_PER_THREAD; ++k) v[k] = tree_visibility(root, x[k], n[k], global_v[k]);
        for (uint k = 0u; k < VERTS_PER_THREAD; ++k) part[k] = vec3(0.0);
        for (uint e = at + 1u + range.x; e < at + 1u + range.y; ++e) {
            // The same node in every invocation of the tile: one lane loads it and the
            // subgroup shares it. Lavapipe loads a buffer lane by lane, each load with its
            // own bounds check, even at an index every lane shares; with one lane active
            // the loads are one (the cut 2.2x faster there). A GPU broadcasts as cheaply.
            vec4 p4, n4, c4;
            if (subgroupElect()) {
                uint i = cut_lists[e];
                p4 = nodes[i].position;
                n4 = nodes[i].normal;
                c4 = nodes[i].intensity;
            }
            vec3 p = subgroupBroadcastFirst(p4).xyz;
            vec3 omega = subgroupBroadcastFirst(n4).xyz;
            vec4 intensity = subgroupBroadcastFirst(c4);
            for (uint k = 0u; k < VERTS_PER_THREAD; ++k) part[k] += vpl_irradiance(x[k], n[k], p, omega, intensity, d_min2);
        }
        for (uint k = 0u; k < VERTS_PER_THREAD; ++k) sum[k] += v[k] * part[k];
        at += 1u + count;
        before += count;
    }
    return before;
}
#endif // CUT_TILE_SHADER
