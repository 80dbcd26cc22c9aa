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
#include "common.glsl"
#include "visibility.glsl"

struct Vpl { vec4 position; vec4 normal; vec4 intensity; };
// albedo = packUnorm4x8(rgba); normal faces the vertex (std430: 32 bytes, as near_field.rs).
struct NearSample { vec3 position; uint albedo; vec4 normal; };
// Read as well as written: each range of the full gather after the first adds to it.
layout(std430, set = 0, binding = BINDING_FRAME_IRRADIANCE) buffer Irradiance { vec4 irradiance[]; };
// The VPLs this dispatch takes, [first, first + count) (shading.rs, VplRange): the full
// gather runs in ranges of at most GATHER_CHUNK, since lavapipe silently stops a
// shader's loops after 65,535 iterations; the cut takes every VPL in one dispatch.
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

// The receivers an invocation gathers for, bounded together (light_tree.rs,
// ReceiverBlock): the box of their positions (centre, half-size, bounding radius), the
// direction of their normals' sum with two tangents, and the chord: the farthest any
// of their normals is from that direction (0 for one normal).
struct ReceiverBlock { vec3 centre; vec3 half_size; float radius; vec3 t; vec3 b; vec3 n; float chord; };

// A chord below this is the rounding of equal normals (light_tree.rs, SAME_NORMAL).
const float SAME_NORMAL = 1e-5;

// Two unit tangents of n, as glam's any_orthonormal_pair makes them (Duff et al. 2017),
// so the CPU oracle's bounds are the same numbers.
void tangents(vec3 n, out vec3 t, out vec3 b) {
    float s = n.z >= 0.0 ? 1.0 : -1.0;
    float a = -1.0 / (s + n.z);
    float c = n.x * n.y * a;
    t = vec3(1.0 + s * n.x * n.x * a, s * c, -s * n.x);
    b = vec3(c, s + n.y * n.y * a, -n.y);
}

ReceiverBlock receiver_block(vec3 x[CUT_BLOCK], vec3 n[CUT_BLOCK], bool valid[CUT_BLOCK]) {
    vec3 lower = x[0], upper = x[0], normal_sum = vec3(0.0);
    for (uint k = 0u; k < CUT_BLOCK; ++k) {
        if (!valid[k]) continue;
        lower = min(lower, x[k]);
        upper = max(upper, x[k]);
        normal_sum += n[k];
    }
    ReceiverBlock r;
    r.centre = (lower + upper) * 0.5;
    r.half_size = (upper - lower) * 0.5;
    r.radius = length(r.half_size);
    float len = length(normal_sum);
    if (len > 1e-6) {
        r.n = normal_sum / len;
        r.chord = 0.0;
        for (uint k = 0u; k < CUT_BLOCK; ++k) {
            if (valid[k]) r.chord = max(r.chord, length(n[k] - r.n));
        }
        if (r.chord < SAME_NORMAL) r.chord = 0.0;
    } else {
        // Normals that cancel out: any direction, every cosine up to 1.
        r.n = vec3(0.0, 0.0, 1.0);
        r.chord = 2.0;
    }
    tangents(r.n, r.t, r.b);
    return r;
}

// The largest lobe factor a node's VPLs send towards any point within `reach` of x: the
// lobe at the smallest angle between a normal in the cone and a direction from the box
// to such a point, which is at least the angle from the cone's axis to the box centre's
// direction to x, less the cone's half-angle and the angular radius of a sphere about
// the box's centre holding the box and the points.
float emission_bound(LightNode node, vec3 x, float reach) {
    float w = node.intensity.w;
    float a = 0.5 - 0.5 * w, b = 0.5 + 0.5 * w;
    vec3 lower = node.lower.xyz, upper = node.upper.xyz;
    vec3 to_x = x - (lower + upper) * 0.5;
    float distance = length(to_x), radius = length(upper - lower) * 0.5 + reach;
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

// The most a node's VPLs can give any receiver of the block, in luminance, but for the
// inverse square (light_tree.rs, direction_bound): its luminance × the largest cosine
// along the block's axis plus the chord × the lobe's bound. Every offset from a
// receiver to a VPL lies in the node's box less the block's (their Minkowski
// difference), so one receiver's bounds hold with that box: the cosine is at most
// z_max over sqrt(r_min² + z_max²), z along the axis, r across; 0 wholly behind.
float direction_bound(LightNode node, ReceiverBlock r) {
    vec3 lower = node.lower.xyz, upper = node.upper.xyz;
    vec3 centre = (lower + upper) * 0.5 - r.centre, half_size = (upper - lower) * 0.5 + r.half_size;
    float z_max = dot(r.n, centre) + dot(abs(r.n), half_size);
    float t_mid = dot(r.t, centre), t_reach = dot(abs(r.t), half_size);
    float b_mid = dot(r.b, centre), b_reach = dot(abs(r.b), half_size);
    float r_t = clamp(0.0, t_mid - t_reach, t_mid + t_reach);
    float r_b = clamp(0.0, b_mid - b_reach, b_mid + b_reach);
    float facing = z_max > 0.0 ? z_max / sqrt(r_t * r_t + r_b * r_b + z_max * z_max) : 0.0;
    float cosine = min(1.0, facing + r.chord);
    if (cosine <= 0.0) return 0.0;
    return node.lower.w * cosine * emission_bound(node, r.centre, r.radius);
}

// A receiver's own bound from its block's direction bound: over its own clamped squared
// distance to the node's box, cheap and, beside the receiver, the tightest factor.
float node_bound(LightNode node, float direction, vec3 x, float d_min2) {
    if (direction <= 0.0) return 0.0;
    vec3 nearest = clamp(x, node.lower.xyz, node.upper.xyz) - x;
    return direction / max(dot(nearest, nearest), d_min2);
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
// The block bounds a node's direction once for all its vertices (direction_bound);
// each vertex still in the pass divides that by its own distance (node_bound) and holds
// it to its own threshold. A pass walks each tree depth first, the whole subgroup
// together: a node is split when any vertex of any invocation finds its bound above its
// threshold, else accepted by all (its representative's light added, its subtree
// skipped); leaves are their VPL exactly. No stack: a split goes to the next node, an
// acceptance to the skip. The node index is the same in every invocation, so the loop
// does not diverge, each node is read once for the subgroup, and on a CPU device one
// direction bound serves the CUT_BLOCK vertices as one VPL load serves them in the full
// gather (src/lightwave/light_tree.rs, cut_group). `evaluations`: each vertex's
// representatives plus its share of the block's direction bounds (the distances, a
// clamp and a dot product each, are not counted).
void cut_block(vec3 x[CUT_BLOCK], vec3 n[CUT_BLOCK], float global_v[CUT_BLOCK], bool valid[CUT_BLOCK], float d_min2,
               out vec3 sum[CUT_BLOCK], out float evaluations[CUT_BLOCK]) {
    ReceiverBlock block = receiver_block(x, n, valid);
    float estimate[CUT_BLOCK];
    bool settled[CUT_BLOCK];
    uint representatives[CUT_BLOCK];
    uint bounds = 0u, members = 0u;
    for (uint k = 0u; k < CUT_BLOCK; ++k) {
        sum[k] = vec3(0.0);
        representatives[k] = 0u;
        estimate[k] = 0.0;
        settled[k] = !valid[k];
        members += valid[k] ? 1u : 0u;
    }
    for (uint root = 0u; root < frame.tree_nodes; root = skip_of(root)) {
        LightNode node = nodes[root];
        float direction = direction_bound(node, block);
        bounds += 1u;
        for (uint k = 0u; k < CUT_BLOCK; ++k) {
            estimate[k] += tree_visibility(root, x[k], n[k], global_v[k]) * node_bound(node, direction, x[k], d_min2);
        }
    }
    for (uint pass = 0u; pass < CUT_PASSES; ++pass) {
        bool in_pass = false;
        float threshold[CUT_BLOCK];
        for (uint k = 0u; k < CUT_BLOCK; ++k) {
            in_pass = in_pass || !settled[k];
            threshold[k] = frame.cut_error * estimate[k];
        }
        if (!subgroupAny(in_pass)) break;
        vec3 found[CUT_BLOCK];
        for (uint k = 0u; k < CUT_BLOCK; ++k) found[k] = vec3(0.0);
        for (uint root = 0u; root < frame.tree_nodes; root = skip_of(root)) {
            float v[CUT_BLOCK];
            for (uint k = 0u; k < CUT_BLOCK; ++k) v[k] = tree_visibility(root, x[k], n[k], global_v[k]);
            uint end = skip_of(root);
            uint i = root;
            while (i < end) {
                // The same node in every invocation: said so, the load is one for all.
                i = subgroupBroadcastFirst(i);
                LightNode node = nodes[i];
                uint skip = floatBitsToUint(node.position.w);
                bool leaf = skip == i + 1u;
                bool bounding = in_pass && !leaf;
                float direction = bounding ? direction_bound(node, block) : 0.0;
                bounds += bounding ? 1u : 0u;
                float key[CUT_BLOCK];
                bool split = false;
                for (uint k = 0u; k < CUT_BLOCK; ++k) {
                    bool voting = bounding && !settled[k];
                    key[k] = voting ? v[k] * node_bound(node, direction, x[k], d_min2) : 0.0;
                    split = split || (voting && key[k] > threshold[k]);
                }
                if (subgroupAny(split)) {
                    i += 1u;
                    continue;
                }
                for (uint k = 0u; k < CUT_BLOCK; ++k) {
                    if (settled[k] || !(leaf || key[k] > 0.0)) continue;
                    found[k] += v[k] * vpl_irradiance(x[k], n[k], node.position.xyz, node.normal.xyz, node.intensity, d_min2);
                    representatives[k] += 1u;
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
    float share = float(bounds) / float(max(members, 1u));
    for (uint k = 0u; k < CUT_BLOCK; ++k) evaluations[k] = float(representatives[k]) + share;
}
#endif // CUT_BLOCK
