#version 330 core
// A soft shadow ellipse on the ground plane y = u_ground_y under each sprite, as wide
// as the opaque part of its tile (from the crop bounds) and centred under it.

uniform mat4 u_view_proj;
uniform float u_ground_y;
uniform float u_world_size;   // billboard width of a whole tile, world units
uniform vec2 u_radius;        // half extents along x and z, as fractions of the opaque width
uniform float u_fade_height;  // shadow fades out at this height above ground (<= 0: never)
uniform sampler2D u_bounds;   // per tile: x0, y0, x1, y1 as fractions of the tile
uniform int u_bounds_width;

in vec2 in_corner;
in vec3 in_position;
in float in_scale;
in float in_mirror;
in int in_tile;

out vec2 v_q;
out float v_strength;

void main() {
    vec4 b = texelFetch(u_bounds, ivec2(in_tile % u_bounds_width, in_tile / u_bounds_width), 0);
    float size = u_world_size * in_scale;
    float width = max(b.z - b.x, 0.0) * size;
    float centre_x = ((b.x + b.z) * 0.5 - 0.5) * size;
    if (in_mirror > 0.5) {
        centre_x = -centre_x;
    }
    vec2 q = in_corner * 2.0 - 1.0;
    vec3 p = vec3(in_position.x + centre_x + q.x * u_radius.x * width, u_ground_y,
                  in_position.z + q.y * u_radius.y * width);
    gl_Position = u_view_proj * vec4(p, 1.0);
    float height = in_position.y - u_ground_y;
    v_strength = u_fade_height > 0.0 ? clamp(1.0 - height / u_fade_height, 0.0, 1.0) : 1.0;
    v_q = q;
}
