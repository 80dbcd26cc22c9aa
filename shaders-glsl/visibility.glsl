// Indirect visibility V_ind per vertex, from the indirect shadow maps.
// The CPU reference (src/lightwave/visibility.rs) follows exactly these rules:
//  - a vertex is projected from x + n * normal_offset (the map's own offset, see
//    shadows.rs), so a surface does not shadow itself;
//  - behind the map's eye (w <= 0) or outside the map, a test has no answer: the map
//    knows nothing there. --outside-map decides: counted as lit (the default,
//    frame.outside_lit = 1), or left out of the mean;
//  - a test reads the nearest texel, floor(uv * size), unfiltered, and is lit when the
//    vertex's depth is <= the stored depth.

// The pipeline's visibility method and whether it is clustered: specialization
// constants (interface.rs, `specialization`), so a pipeline holds only its own method's
// code; lavapipe would otherwise run every method's, masked off.
layout(constant_id = SPEC_VISIBILITY) const uint GATHER_VISIBILITY = 0u;
layout(constant_id = SPEC_CLUSTERED) const bool GATHER_CLUSTERED = false;

// params.x = normal offset (m), yzw = eye; depth_range.xy = near, far.
struct IndirectMap { mat4 view_proj; vec4 params; vec4 depth_range; };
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

// --- Integrated (the CPU reference: src/lightwave/visibility/integrated.rs) -----------
// For each pair (i, j) of the five maps, S + 2 steps from eyes between the pair's VPLs.
// The eyes are VPLs the wave itself would have made on rays between the two (the
// surface wave's where such a ray lands), uploaded pair-major as step_eyes. Each step
// asks whether its eye's ray to the vertex meets the occluder the pair's maps see, and
// weighs what that eye's light is worth to the vertex.

// A VPL, as in the VPL buffer (gather.glsl's Vpl).
struct StepEye { vec4 position; vec4 normal; vec4 intensity; };
layout(std430, set = 0, binding = BINDING_FRAME_STEP_EYES) readonly buffer StepEyes { StepEye step_eyes[]; };

// The distance along map m's axis that a stored depth stands for.
float linear_depth(uint m, float z) {
    vec2 r = indirect_maps[m].depth_range.xy;
    return r.x * r.y / (r.y - z * (r.y - r.x));
}

// The plain test of the offset receiver x_o in map m: (lit, answered, the depth along the
// map's axis of the surface it stores there: the blocker, when shadowed).
vec3 plain_test(uint m, vec3 x_o) {
    vec4 p = project_point(m, x_o);
    if (p.w == 0.0 || p.x < 0.0 || p.y < 0.0 || p.x >= 1.0 || p.y >= 1.0) return vec3(0.0);
    ivec2 texel = ivec2(floor(p.xy * vec2(frame.indirect_width, frame.indirect_height)));
    float stored = fetch_depth(m, texel);
    return vec3(p.z <= stored ? 1.0 : 0.0, 1.0, linear_depth(m, stored));
}

// Where the in-between ray e_t -> x_o reaches the blocker's depth plus one normal offset
// in map b's view (clip w is the view depth): xyz, and w = 0 where it never does.
vec4 probe(uint b, float blocker_depth, vec3 e_t, vec3 x_o) {
    float w_t = (indirect_maps[b].view_proj * vec4(e_t, 1.0)).w;
    float w_x = (indirect_maps[b].view_proj * vec4(x_o, 1.0)).w;
    float span = w_x - w_t;
    if (abs(span) <= 1e-6 * abs(w_x)) return vec4(0.0);
    float f = (blocker_depth + indirect_maps[b].params.x - w_t) / span;
    if (f < 0.0) return vec4(0.0);
    return vec4(mix(e_t, x_o, min(f, 1.0)), 1.0);
}

// Whether point q lies behind what map m sees (answered and shadowed).
bool hidden_in(uint m, vec3 q) {
    vec4 p = project_point(m, q);
    if (p.w == 0.0) return false;
    vec2 t = depth_test(m, p.xy, p.z);
    return t.y > 0.0 && t.x == 0.0;
}

// An in-between step of pair (i, j) from eye e_t, given the plain tests in the map the
// step reads (m, pm) and in the other (o, po). No answer in pm: none. Lit in pm and not
// shadowed in po: lit.
// Else probe e_t's ray just behind the blocker (pm's, else po's): shadowed when that
// point is hidden in both maps, as a point inside an occluder is.
vec2 in_between_test(uint i, uint j, uint m, uint o, vec3 e_t, vec3 x_o, vec3 pm, vec3 po) {
    if (pm.y == 0.0) return vec2(0.0);
    vec4 q;
    if (pm.x == 0.0) {
        q = probe(m, pm.z, e_t, x_o);
    } else if (po.y > 0.0 && po.x == 0.0) {
        q = probe(o, po.z, e_t, x_o);
    } else {
        return vec2(1.0, 1.0);
    }
    if (q.w == 0.0) return vec2(1.0, 1.0);
    return vec2(hidden_in(i, q.xyz) && hidden_in(j, q.xyz) ? 0.0 : 1.0, 1.0);
}

// Whether step s reads map i (else j): the first half of the segment does; the midpoint
// (odd S) goes to i when i + j is even, so each map gets two.
bool reads_first_map(uint i, uint j, uint s, uint steps) {
    return 2u * s < steps + 1u || (2u * s == steps + 1u && (i + j) % 2u == 0u);
}

// The pair's offset receiver: the larger of the two maps' offsets (the same in one frame).
vec3 pair_receiver(uint i, uint j, vec3 x, vec3 n) {
    return x + n * max(indirect_maps[i].params.x, indirect_maps[j].params.x);
}

// Step s of pair (i, j) from eye e_t, given both plain tests: the ends are plain tests.
vec2 step_answer(uint i, uint j, uint s, uint steps, vec3 e_t, vec3 x_o, vec3 plain_i, vec3 plain_j) {
    if (s == 0u) return plain_i.xy;
    if (s == steps + 1u) return plain_j.xy;
    return reads_first_map(i, j, s, steps) ? in_between_test(i, j, i, j, e_t, x_o, plain_i, plain_j)
                                           : in_between_test(i, j, j, i, e_t, x_o, plain_j, plain_i);
}

// The index of pair (i, j), i < j, among the pairs of `count` maps, in enumeration order.
uint pair_index(uint i, uint j, uint count) {
    return i * (count - 1u) - i * (i - 1u) / 2u + (j - i - 1u);
}

// What a step weighs: the luminance of the irradiance its eye's VPL sends the vertex,
// through the gather's falloff. V_ind multiplies the whole gather, so it should be the
// irradiance-weighted visibility (see Integrated::weight in the CPU reference).
float eye_weight(StepEye eye, vec3 x, vec3 n) {
    vec3 e = vpl_irradiance(x, n, eye.position.xyz, eye.normal.xyz, eye.intensity, frame.d_min2);
    return dot(e, vec3(0.2126, 0.7152, 0.0722));
}

// One step alone (the clustered estimator's test for a cluster).
vec2 integrated_test(uint i, uint j, uint s, uint steps, vec3 x, vec3 n) {
    vec3 x_o = pair_receiver(i, j, x, n);
    vec3 e_t = step_eyes[pair_index(i, j, frame.indirect_map_count) * (steps + 2u) + s].position.xyz;
    return step_answer(i, j, s, steps, e_t, x_o, plain_test(i, x_o), plain_test(j, x_o));
}

// A pair's weighted sums (w * lit, w * answered, w) over its S + 2 steps; its two plain
// tests are shared by all of them. A step whose eye sends the vertex no light (the
// vertex behind the eye's lobe, or the eye behind the vertex's plane) adds nothing to
// any of the sums, so its test is not run: the sums are exactly those of testing every
// step. A device that runs a subgroup's lanes together skips a test only where no lane
// needs it; on lavapipe that took 0-9% off the gather (cornell, volume wave, S = 10).
// Deferring the plain tests the same way, until a step needs them, made it 25% slower.
vec3 pair_sums(uint i, uint j, uint steps, vec3 x, vec3 n) {
    vec3 x_o = pair_receiver(i, j, x, n);
    vec3 plain_i = plain_test(i, x_o);
    vec3 plain_j = plain_test(j, x_o);
    uint first_eye = pair_index(i, j, frame.indirect_map_count) * (steps + 2u);
    vec3 sums = vec3(0.0);
    for (uint s = 0u; s <= steps + 1u; ++s) {
        StepEye eye = step_eyes[first_eye + s];
        float w = eye_weight(eye, x, n);
        if (w > 0.0) {
            vec2 test = step_answer(i, j, s, steps, eye.position.xyz, x_o, plain_i, plain_j);
            sums += w * vec3(test, 1.0);
        }
    }
    return sums;
}

// V_ind from weighted sums (w * lit, w * answered, w): the mean of the answered weight (1
// when none answered), or, with unanswered counted as lit, of all of it.
vec2 weighted_mean(vec3 sums, float tests) {
    float v;
    if (unanswered_is_lit()) {
        v = sums.z > 0.0 ? (sums.x + sums.z - sums.y) / sums.z : 1.0;
    } else {
        v = sums.y > 0.0 ? sums.x / sums.y : 1.0;
    }
    return vec2(v, tests);
}

// Integrated: the weighted mean over every step of every pair of the maps aimed. The
// pairs are written out with constant map numbers for the same reason as ACCURATE above.
#define PAIR(I, J) if (uint(J) < maps) { sums += pair_sums(uint(I), uint(J), steps, x, n); pairs += 1u; }
vec2 integrated_visibility(vec3 x, vec3 n) {
    uint steps = frame.steps;
    uint maps = frame.indirect_map_count;
    vec3 sums = vec3(0.0);
    uint pairs = 0u;
    PAIR(0, 1) PAIR(0, 2) PAIR(0, 3) PAIR(0, 4) PAIR(1, 2) PAIR(1, 3) PAIR(1, 4) PAIR(2, 3) PAIR(2, 4) PAIR(3, 4)
    return weighted_mean(sums, float((steps + 2u) * pairs));
}

// (V_ind, number of tests) for the frame's method.
vec2 indirect_visibility(vec3 x, vec3 n) {
    if (GATHER_VISIBILITY == VIS_ACCURATE) return accurate_visibility(x, n);
    if (GATHER_VISIBILITY == VIS_INTEGRATED) return integrated_visibility(x, n);
    return vec2(1.0, 0.0);
}

// --- Clustered visibility (ours; --visibility clustered) --------------------------------
// Instead of one V_ind for the whole gather, every VPL takes the answer of the test that
// stands for it: its nearest shadow-mapped VPL (accurate), or its nearest in-between eye
// (integrated). The CPU sorts the VPLs by that test, so a cluster is a range of
// the VPL buffer and the shader needs no per-VPL array: test once, then sum the range.

// Per cluster: x = first VPL, y = VPL count, z = map (accurate) or pair i, w = j | s << 8.
layout(std430, set = 0, binding = BINDING_FRAME_CLUSTERS) readonly buffer Clusters { uvec4 clusters[]; };

bool clustered() { return GATHER_CLUSTERED && GATHER_VISIBILITY != VIS_NONE; }

// The visibility cluster c's VPLs get at this vertex: its test's answer; without one
// (outside the map), lit or the vertex's global V_ind, by --outside-map.
float cluster_visibility(uint c, vec3 x, vec3 n, float global_v) {
    uvec4 cl = clusters[c];
    vec2 answer;
    if (GATHER_VISIBILITY == VIS_ACCURATE) {
        answer = accurate_test(cl.z, x, n);
    } else {
        uint i = cl.z, j = cl.w & 255u, s = cl.w >> 8;
        answer = integrated_test(i, j, s, frame.steps, x, n);
    }
    return answer.y > 0.0 ? answer.x : (unanswered_is_lit() ? 1.0 : global_v);
}
