#version 330 core
// One textured rectangle: a screen-space layer (u_mvp = identity, rect in NDC) or a
// world-space one (u_mvp = projection * view, rect in world x, y at height-plane z).

uniform mat4 u_mvp;
uniform vec4 u_rect;          // x0, y0, x1, y1 (y up)
uniform float u_z;
uniform vec4 u_uv_rect;       // u0, v0, u1, v1 of the image, v from the top row

in vec2 in_corner;            // (0,0) bottom-left ... (1,1) top-right

out vec2 v_uv;

void main() {
    vec2 xy = mix(u_rect.xy, u_rect.zw, in_corner);
    gl_Position = u_mvp * vec4(xy, u_z, 1.0);
    v_uv = vec2(mix(u_uv_rect.x, u_uv_rect.z, in_corner.x),
                mix(u_uv_rect.w, u_uv_rect.y, in_corner.y));
}
