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
#include "common.glsl"
#include "visibility.glsl"

struct Vpl { vec4 position; vec4 normal; vec4 intensity; };
// albedo = packUnorm4x8(rgba); normal faces the vertex (std430: 32 bytes, as near_field.rs).
struct NearSample { vec3 position; uint albedo; vec4 normal; };
layout(std430, set = 0, binding = BINDING_FRAME_IRRADIANCE) writeonly buffer Irradiance { vec4 irradiance[]; };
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

// The near field of vertex v: (1/N) sum of albedo * E_direct * V_direct over its samples,
// N the rays traced per vertex (frame.near_weight = 1/N, 0 when the near field is off).
// Each sample's own visibility is exact (its ray was traced), so no V_ind applies.
vec3 near_field(uint v) {
    if (frame.near_weight == 0.0) return vec3(0.0);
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

// Writes both outputs, the VPL (or cluster) evaluations the sum took and the group of
// vertices that took the cut together (see cut_block). With global visibility V_ind
// multiplies the whole gather (the seed's one visibility per vertex); clustered sums
// already carry theirs.
void store_vertex_counted(uint v, vec2 vis, vec3 sum, uint evaluations, uint group) {
    irradiance[v] = vec4((clustered() ? sum : sum * vis.x) + near_field(v), 0.0);
    visibility[v] = vec4(vis, float(evaluations), float(group));
}

// The full gather's: every VPL, once.
void store_vertex(uint v, vec2 vis, vec3 sum) {
    store_vertex_counted(v, vis, sum, frame.vpl_count, 0u);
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
        float vis = cluster_visibility(c, x, n, global_v);
        vec3 part = vec3(0.0);
        for (uint j = cl.x; j < cl.x + cl.y; ++j) {
            part += vpl_irradiance(x, n, vpls[j].position.xyz, vpls[j].normal.xyz, vpls[j].intensity, d_min2);
        }
        sum += vis * part;
    }
    return sum;
}

#ifdef CUT_BLOCK
// ---- The cut gather (src/lightwave/light_tree.rs, whose cut_vertex is its CPU oracle) ----

// A light-tree node, in depth-first order: its representative VPL (position.w = the
// first node after its subtree, as bits: the next node for a leaf; normal.w = its
// visibility cluster), its box, in lower.w the summed intensity's luminance and in
// upper.w the cosine of its normal cone's half-angle.
struct LightNode { vec4 position; vec4 normal; vec4 intensity; vec4 lower; vec4 upper; };
layout(std430, set = 0, binding = BINDING_FRAME_LIGHT_TREE) readonly buffer LightTree { LightNode nodes[]; };

float luminance(vec3 c) {
    return dot(c, vec3(0.2126, 0.7152, 0.0722));
}

// The first node after node i's subtree (its skip link).
uint skip_of(uint i) {
    return floatBitsToUint(nodes[i].position.w);
}

// The largest lobe factor a node's VPLs send towards x: the lobe at the smallest angle
// between a normal in the cone and a direction from the box to x, which is at least the
// angle from the cone's axis to the box centre's direction less the cone's half-angle
// and the box's angular radius seen from x.
float emission_bound(LightNode node, vec3 x) {
    float w = node.intensity.w;
    float a = 0.5 - 0.5 * w, b = 0.5 + 0.5 * w;
    vec3 lower = node.lower.xyz, upper = node.upper.xyz;
    vec3 to_x = x - (lower + upper) * 0.5;
    float distance = length(to_x), radius = length(upper - lower) * 0.5;
    vec3 mean = node.normal.xyz;
    float cos_theta = node.upper.w;
    if (dot(mean, mean) == 0.0 || distance <= radius || cos_theta <= -1.0) return max(0.0, a + b);
    vec3 axis = normalize(mean);
    float sin_beta = radius / distance, sin_theta = sqrt(max(0.0, 1.0 - cos_theta * cos_theta));
    float cos_beta = sqrt(max(0.0, 1.0 - sin_beta * sin_beta));
    float cos_phi = cos_beta * cos_theta - sin_beta * sin_theta;
    float sin_phi = sin_beta * cos_theta + cos_beta * sin_theta;
    float cos_a = dot(axis, to_x) / distance;
    if (sin_phi < 0.0 || cos_a >= cos_phi) return max(0.0, a + b);
    float sin_a = sqrt(max(0.0, 1.0 - cos_a * cos_a));
    return max(0.0, a + b * (cos_a * cos_phi + sin_a * sin_phi));
}

// The most a node's VPLs can give the receiver (x; tangents t, b; normal n), in
// luminance: its luminance × the largest receiver cosine over its box (z_max over
// sqrt(r_min² + z_max²), z along n, r across) × its lobe's bound / the clamped squared
// distance to the box; 0 when the box is wholly behind the receiver's plane.
float node_bound(LightNode node, vec3 x, vec3 t, vec3 b, vec3 n, float d_min2) {
    vec3 lower = node.lower.xyz, upper = node.upper.xyz;
    vec3 centre = (lower + upper) * 0.5 - x, half_size = (upper - lower) * 0.5;
    float z_max = dot(n, centre) + dot(abs(n), half_size);
    if (z_max <= 0.0) return 0.0;
    float t_mid = dot(t, centre), t_reach = dot(abs(t), half_size);
    float b_mid = dot(b, centre), b_reach = dot(abs(b), half_size);
    float r_t = clamp(0.0, t_mid - t_reach, t_mid + t_reach);
    float r_b = clamp(0.0, b_mid - b_reach, b_mid + b_reach);
    float cosine = z_max / sqrt(r_t * r_t + r_b * r_b + z_max * z_max);
    float emission = emission_bound(node, x);
    if (emission <= 0.0) return 0.0;
    vec3 nearest = clamp(x, lower, upper) - x;
    return node.lower.w * cosine * emission / max(dot(nearest, nearest), d_min2);
}

// Two unit tangents of n, as glam's any_orthonormal_pair makes them (Duff et al. 2017),
// so the CPU oracle's bounds are the same numbers.
void tangents(vec3 n, out vec3 t, out vec3 b) {
    float s = n.z >= 0.0 ? 1.0 : -1.0;
    float a = -1.0 / (s + n.z);
    float c = n.x * n.y * a;
    t = vec3(1.0 + s * n.x * n.x * a, s * c, -s * n.x);
    b = vec3(c, s + n.y * n.y * a, -n.y);
}

// The visibility of a tree's cluster: 1 for global visibility (it multiplies after the
// gather), else the cluster's test. Taken once per tree, outside the loop over its
// nodes: inlined into that loop, the depth tests' code made lavapipe's loop 10× slower.
float tree_visibility(uint root, vec3 x, vec3 n, float global_v) {
    return clustered() ? cluster_visibility(uint(nodes[root].normal.w), x, n, global_v) : 1.0;
}

// The cut gather of an invocation's CUT_BLOCK vertices (`valid`: those that exist), in
// passes: the first with cut_error × the roots' bounds (an upper bound of each vertex's
// light) as its threshold, each next one with cut_error × what the last one found,
// until a pass finds at least cut_settled of what it assumed.
//
// A pass walks each tree depth first, the whole subgroup together: a node is split when
// any vertex of any invocation still in the pass finds its bound above its threshold,
// else accepted by all (its representative's light added, its subtree skipped); leaves
// are their VPL exactly. No stack: a split goes to the next node, an acceptance to the
// skip. The node index is the same in every invocation, so the loop does not diverge,
// each node is read once for the subgroup, and on a CPU device the loop's cost is
// shared by the CUT_BLOCK vertices as the full gather's VPL loop is. Each vertex's cut
// is at least as fine as its own would be (src/lightwave/light_tree.rs, cut_group).
void cut_block(vec3 x[CUT_BLOCK], vec3 n[CUT_BLOCK], float global_v[CUT_BLOCK], bool valid[CUT_BLOCK], float d_min2,
               out vec3 sum[CUT_BLOCK], out uint evaluations[CUT_BLOCK]) {
    vec3 t[CUT_BLOCK], b[CUT_BLOCK];
    float estimate[CUT_BLOCK];
    bool settled[CUT_BLOCK];
    for (uint k = 0u; k < CUT_BLOCK; ++k) {
        tangents(n[k], t[k], b[k]);
        sum[k] = vec3(0.0);
        evaluations[k] = 0u;
        estimate[k] = 0.0;
        settled[k] = !valid[k];
    }
    for (uint root = 0u; root < frame.tree_nodes; root = skip_of(root)) {
        LightNode node = nodes[root];
        for (uint k = 0u; k < CUT_BLOCK; ++k) {
            estimate[k] += tree_visibility(root, x[k], n[k], global_v[k]) * node_bound(node, x[k], t[k], b[k], n[k], d_min2);
            evaluations[k] += 1u;
        }
    }
    for (uint pass = 0u; pass < CUT_PASSES; ++pass) {
        bool all_settled = true;
        for (uint k = 0u; k < CUT_BLOCK; ++k) all_settled = all_settled && settled[k];
        if (subgroupAll(all_settled)) break;
        vec3 found[CUT_BLOCK];
        for (uint k = 0u; k < CUT_BLOCK; ++k) found[k] = vec3(0.0);
        for (uint root = 0u; root < frame.tree_nodes; root = skip_of(root)) {
            float v[CUT_BLOCK];
            for (uint k = 0u; k < CUT_BLOCK; ++k) v[k] = tree_visibility(root, x[k], n[k], global_v[k]);
            uint end = skip_of(root);
            uint i = root;
            while (i < end) {
                LightNode node = nodes[i];
                uint skip = floatBitsToUint(node.position.w);
                bool leaf = skip == i + 1u;
                float key[CUT_BLOCK];
                bool split = false;
                for (uint k = 0u; k < CUT_BLOCK; ++k) {
                    bool voting = !settled[k];
                    key[k] = (leaf || !voting) ? 0.0 : v[k] * node_bound(node, x[k], t[k], b[k], n[k], d_min2);
                    evaluations[k] += (leaf || !voting) ? 0u : 1u;
                    split = split || (voting && key[k] > frame.cut_error * estimate[k]);
                }
                if (subgroupAny(split)) {
                    i += 1u;
                    continue;
                }
                for (uint k = 0u; k < CUT_BLOCK; ++k) {
                    if (!settled[k] && (leaf || key[k] > 0.0)) {
                        found[k] += v[k] * vpl_irradiance(x[k], n[k], node.position.xyz, node.normal.xyz, node.intensity, d_min2);
                        evaluations[k] += 1u;
                    }
                }
                i = skip;
            }
        }
        for (uint k = 0u; k < CUT_BLOCK; ++k) {
            if (settled[k]) continue;
            sum[k] = found[k];
            float lum = luminance(found[k]);
            if (lum >= frame.cut_settled * estimate[k]) {
                settled[k] = true;
            } else {
                estimate[k] = lum;
            }
        }
    }
}
#endif // CUT_BLOCK
