// Indirect visibility V_ind per vertex (DESIGN §3), from the indirect shadow maps.
// The CPU reference (src/lightwave/visibility.rs) follows exactly these rules:
//  - a vertex is projected from x + n * normal_offset (the map's own offset, see
//    shadows.rs), so a surface does not shadow itself;
//  - behind the map's eye (w <= 0) or outside the map, a test has no answer: the map
//    knows nothing there. --outside-map decides: counted as lit (the default,
//    frame.outside_lit = 1), or left out of the mean;
//  - a test reads the nearest texel, floor(uv * size), unfiltered, and is lit when the
//    vertex's depth is <= the stored depth.

struct IndirectMap { mat4 view_proj; vec4 params; };  // params.x = normal offset (m), yzw = eye
layout(std430, set = 0, binding = BINDING_FRAME_INDIRECT_MAPS) readonly buffer IndirectMaps { IndirectMap indirect_maps[]; };
layout(set = 0, binding = BINDING_FRAME_INDIRECT_DEPTH) uniform texture2D indirect_depth[MAX_INDIRECT_MAPS];
layout(set = 0, binding = BINDING_FRAME_NEAREST_SAMPLER) uniform sampler nearest_sampler;

// lavapipe (and other drivers) lack shaderSampledImageArrayDynamicIndexing, so the map
// array is only ever indexed with constants: a switch over every slot.
#define FETCH(i) case i: return texelFetch(sampler2D(indirect_depth[i], nearest_sampler), texel, 0).r;
float fetch_depth(uint map, ivec2 texel) {
    switch (map) {
        FETCH(0) FETCH(1) FETCH(2) FETCH(3) FETCH(4) FETCH(5) FETCH(6) FETCH(7)
        FETCH(8) FETCH(9) FETCH(10) FETCH(11) FETCH(12) FETCH(13) FETCH(14) FETCH(15)
        FETCH(16) FETCH(17) FETCH(18) FETCH(19) FETCH(20) FETCH(21) FETCH(22) FETCH(23)
        FETCH(24) FETCH(25) FETCH(26) FETCH(27) FETCH(28) FETCH(29) FETCH(30) FETCH(31)
        FETCH(32) FETCH(33) FETCH(34) FETCH(35) FETCH(36) FETCH(37) FETCH(38) FETCH(39)
        FETCH(40) FETCH(41) FETCH(42) FETCH(43) FETCH(44) FETCH(45) FETCH(46) FETCH(47)
        FETCH(48) FETCH(49) FETCH(50) FETCH(51) FETCH(52) FETCH(53) FETCH(54) FETCH(55)
        FETCH(56) FETCH(57) FETCH(58) FETCH(59) FETCH(60) FETCH(61) FETCH(62) FETCH(63)
    }
    return 1.0;
}

// Projection of a point into map m: xy = texture coordinates, z = depth, w = 1 if in
// front of the map's eye, else 0.
vec4 project_point(uint m, vec3 p) {
    vec4 clip = indirect_maps[m].view_proj * vec4(p, 1.0);
    if (clip.w <= 0.0) return vec4(0.0);
    vec3 ndc = clip.xyz / clip.w;
    return vec4(ndc.xy * 0.5 + 0.5, ndc.z, 1.0);
}

// A vertex's projection, from its normal-offset position.
vec4 project_into(uint m, vec3 x, vec3 n) {
    return project_point(m, x + n * indirect_maps[m].params.x);
}

// One depth test of depth z against map m at uv: (lit, answered), each 0 or 1.
vec2 depth_test(uint m, vec2 uv, float z) {
    if (uv.x < 0.0 || uv.y < 0.0 || uv.x >= 1.0 || uv.y >= 1.0) return vec2(0.0);
    ivec2 texel = ivec2(floor(uv * vec2(frame.indirect_width, frame.indirect_height)));
    return vec2(z <= fetch_depth(m, texel) ? 1.0 : 0.0, 1.0);
}

bool unanswered_is_lit() { return frame.outside_lit == 1u; }

// V_ind from (lit, answered) of `tests` tests: the mean of the answered ones (1 when none
// answered), or, with unanswered counted as lit, (lit + unanswered) / tests.
vec2 mean_of_answered(vec2 lit_answered, float tests) {
    float v;
    if (unanswered_is_lit()) {
        v = tests > 0.0 ? (lit_answered.x + tests - lit_answered.y) / tests : 1.0;
    } else {
        v = lit_answered.y > 0.0 ? lit_answered.x / lit_answered.y : 1.0;
    }
    return vec2(v, tests);
}

// One accurate test: the vertex against map m.
vec2 accurate_test(uint m, vec3 x, vec3 n) {
    vec4 p = project_into(m, x, n);
    return p.w > 0.0 ? depth_test(m, p.xy, p.z) : vec2(0.0);
}

// Accurate: one test per map. The calls are written out with constant map numbers, so
// after inlining every fetch names its texture directly: a loop index would leave the
// 64-way switch in fetch_depth, which a CPU device executes for all slots.
#define ACCURATE(M) if (uint(M) < maps) sum += accurate_test(uint(M), x, n);
vec2 accurate_visibility(vec3 x, vec3 n) {
    uint maps = frame.indirect_map_count;
    vec2 sum = vec2(0.0);
    ACCURATE(0) ACCURATE(1) ACCURATE(2) ACCURATE(3) ACCURATE(4) ACCURATE(5) ACCURATE(6) ACCURATE(7)
    ACCURATE(8) ACCURATE(9) ACCURATE(10) ACCURATE(11) ACCURATE(12) ACCURATE(13) ACCURATE(14) ACCURATE(15)
    ACCURATE(16) ACCURATE(17) ACCURATE(18) ACCURATE(19) ACCURATE(20) ACCURATE(21) ACCURATE(22) ACCURATE(23)
    ACCURATE(24) ACCURATE(25) ACCURATE(26) ACCURATE(27) ACCURATE(28) ACCURATE(29) ACCURATE(30) ACCURATE(31)
    ACCURATE(32) ACCURATE(33) ACCURATE(34) ACCURATE(35) ACCURATE(36) ACCURATE(37) ACCURATE(38) ACCURATE(39)
    ACCURATE(40) ACCURATE(41) ACCURATE(42) ACCURATE(43) ACCURATE(44) ACCURATE(45) ACCURATE(46) ACCURATE(47)
    ACCURATE(48) ACCURATE(49) ACCURATE(50) ACCURATE(51) ACCURATE(52) ACCURATE(53) ACCURATE(54) ACCURATE(55)
    ACCURATE(56) ACCURATE(57) ACCURATE(58) ACCURATE(59) ACCURATE(60) ACCURATE(61) ACCURATE(62) ACCURATE(63)
    return mean_of_answered(sum, float(maps));
}

// Step s of pair (i, j): the vertex seen from the in-between eye e_t = mix(e_i, e_j, t),
// t = s / (S + 1), tested in map i for the first half of the segment and map j for the
// second; the midpoint (odd S) goes to i when i + j is even, so each map gets two.
// The in-between eye sees the offset vertex x_o along d = x_o - e_t. Map m holds the
// nearest depth along the ray from its own eye parallel to d (the five maps share one
// frame, so this is the thesis's in-between coordinate), and the depth compared there
// is the receiver's tangent plane's along that ray: e_m + d * n.(x_o - e_m) / n.d. A lit
// plane then meets its own depth at every step and never shadows itself. The derivation
// is written out with the CPU reference, integrated_step_test in visibility.rs.
vec2 step_test_in(uint m, uint i, uint j, float t, vec3 x, vec3 n) {
    vec3 x_o = x + n * indirect_maps[m].params.x;
    vec3 e_m = indirect_maps[m].params.yzw;
    vec3 d = x_o - mix(indirect_maps[i].params.yzw, indirect_maps[j].params.yzw, t);
    float facing = dot(n, d);
    if (facing * facing <= 1e-12 * dot(d, d)) return vec2(0.0);
    float along = dot(n, x_o - e_m) / facing;
    if (along <= 0.0) return vec2(0.0);
    vec4 p = project_point(m, e_m + d * along);
    return p.w > 0.0 ? depth_test(m, p.xy, p.z) : vec2(0.0);
}

// The map is chosen by calling step_test_in with i or j itself, so that with the pair's
// constant map numbers every fetch names its texture directly (see ACCURATE above).
vec2 integrated_test(uint i, uint j, uint s, uint steps, vec3 x, vec3 n) {
    float t = float(s) / float(steps + 1u);
    bool first = 2u * s < steps + 1u || (2u * s == steps + 1u && (i + j) % 2u == 0u);
    return first ? step_test_in(i, i, j, t, x, n) : step_test_in(j, i, j, t, x, n);
}

// Integrated: for each of the 10 pairs (i, j), S + 2 tests from eyes spaced evenly along
// the segment between the two VPLs: the thesis's way to get more shadows than maps.
// The pairs are written out with constant map numbers for the same reason as above.
#define PAIR(I, J) for (uint s = 0u; s <= steps + 1u; ++s) sum += integrated_test(uint(I), uint(J), s, steps, x, n);
vec2 integrated_visibility(vec3 x, vec3 n) {
    uint steps = frame.steps;
    vec2 sum = vec2(0.0);
    PAIR(0, 1) PAIR(0, 2) PAIR(0, 3) PAIR(0, 4) PAIR(1, 2) PAIR(1, 3) PAIR(1, 4) PAIR(2, 3) PAIR(2, 4) PAIR(3, 4)
    return mean_of_answered(sum, float((steps + 2u) * 10u));
}

// (V_ind, number of tests) for the frame's method.
vec2 indirect_visibility(vec3 x, vec3 n) {
    if (frame.visibility_method == VIS_ACCURATE) return accurate_visibility(x, n);
    if (frame.visibility_method == VIS_INTEGRATED) return integrated_visibility(x, n);
    return vec2(1.0, 0.0);
}

// --- Clustered visibility (ours; --visibility clustered) --------------------------------
// Instead of one V_ind for the whole gather, every VPL takes the answer of the test that
// stands for it: its nearest shadow-mapped VPL (accurate), or its nearest interpolated
// position (integrated). The CPU sorts the VPLs by that test, so a cluster is a range of
// the VPL buffer and the shader needs no per-VPL array: test once, then sum the range.

// Per cluster: x = first VPL, y = VPL count, z = map (accurate) or pair i, w = j | s << 8.
layout(std430, set = 0, binding = BINDING_FRAME_CLUSTERS) readonly buffer Clusters { uvec4 clusters[]; };

bool clustered() { return frame.clustered == 1u && frame.visibility_method != VIS_NONE; }

// The visibility cluster c's VPLs get at this vertex: its test's answer; without one
// (outside the map), lit or the vertex's global V_ind, by --outside-map.
float cluster_visibility(uint c, vec3 x, vec3 n, float global_v) {
    uvec4 cl = clusters[c];
    vec2 answer;
    if (frame.visibility_method == VIS_ACCURATE) {
        answer = accurate_test(cl.z, x, n);
    } else {
        uint i = cl.z, j = cl.w & 255u, s = cl.w >> 8;
        answer = integrated_test(i, j, s, frame.steps, x, n);
    }
    return answer.y > 0.0 ? answer.x : (unanswered_is_lit() ? 1.0 : global_v);
}
