// The LightWave per-vertex gather: for every vertex, the sum over all VPLs of
//   I_v * max(0, n.d^) * e(chi) / max(|d|^2, d_min^2),  d = p_v - x,  cos chi = omega_v . (-d^),
// where the VPL's lobe e is the thesis's "extended viewable range" (1 + cos chi)/2 for the
// volume wave, or a diffuse surface's max(0, cos chi) for the surface wave, then times the
// vertex's indirect visibility, plus the surface wave's near field (the light of surfaces
// nearer than d_min, traced on the CPU; VPLs nearer than d_min then give nothing, see
// src/lightwave/near_field.rs). Two schedules of the same math share this file:
// gather_tiled.comp for GPUs, gather_blocked.comp for CPU devices (lavapipe).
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

// Writes both outputs. With global visibility V_ind multiplies the whole gather (the
// seed's one visibility per vertex); clustered sums already carry theirs.
void store_vertex(uint v, vec2 vis, vec3 sum) {
    irradiance[v] = vec4((clustered() ? sum : sum * vis.x) + near_field(v), 0.0);
    visibility[v] = vec4(vis, 0.0, 0.0);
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
