#version 330 core
// Premultiplied RGBA tiles; nearly transparent fragments are discarded so they write
// no depth, and the depth buffer lets a nearer sprite hide a farther one whatever
// the draw order.

uniform sampler2DArray u_tiles;
uniform float u_alpha_cutoff;

in vec3 v_uvw;
out vec4 f_color;

void main() {
    vec4 c = texture(u_tiles, v_uvw);
    if (c.a < u_alpha_cutoff) {
        discard;
    }
    f_color = c;
}
