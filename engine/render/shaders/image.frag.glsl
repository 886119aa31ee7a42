#version 330 core
// Premultiplied RGBA image, scaled by an overall opacity.

uniform sampler2D u_image;
uniform float u_opacity;

in vec2 v_uv;
out vec4 f_color;

void main() {
    f_color = texture(u_image, v_uv) * u_opacity;
}
