#version 450
// The overlay pass: one triangle that covers the whole viewport (the overlay's rect);
// the fragment shader reads the panel texel under each pixel, so no UVs are needed.
void main() {
    vec2 corner = vec2((gl_VertexIndex << 1) & 2, gl_VertexIndex & 2);
    gl_Position = vec4(corner * 2.0 - 1.0, 0.0, 1.0);
}
