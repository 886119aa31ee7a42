#version 330 core
// Gaussian falloff, cut smoothly to zero at the ellipse's rim; premultiplied black.

uniform float u_opacity;

in vec2 v_q;
in float v_strength;
out vec4 f_color;

void main() {
    float r2 = dot(v_q, v_q);
    float a = u_opacity * v_strength * exp(-2.5 * r2) * (1.0 - smoothstep(0.6, 1.0, r2));
    f_color = vec4(0.0, 0.0, 0.0, a);
}
