#version 330 core
// Camera-facing billboards, one instance per sprite. The quad is built in view
// space (screen-aligned) around the sprite's centre, so its world size is constant
// and its apparent size comes from the projection alone.

uniform mat4 u_view;
uniform mat4 u_proj;
uniform float u_world_size;   // billboard width of a whole tile, world units (T / tile_scale)
uniform int u_layers_per_page; // layers of one texture page
uniform int u_first_page;     // page bound as u_pages[0] of the fragment shader
uniform sampler2D u_bounds;   // per tile: crop bounds x0, y0, x1, y1 as fractions of the tile
uniform int u_bounds_width;   // texels per row of u_bounds
uniform bool u_crop;          // false: draw the whole tile
uniform bool u_feet;          // true: the position is the contact point (lowest opaque row)
uniform float u_texel;        // one tile texel, as a fraction of the tile

in vec2 in_corner;            // (0,0) (1,0) (0,1) (1,1): tile fraction, v measured from the top
in vec3 in_position;          // sprite centre (or contact point, u_feet), world units
in float in_scale;            // per-instance size factor
in float in_mirror;           // > 0.5: mirror horizontally
in int in_tile;               // global tile id

out vec3 v_uvw;               // u, v, layer
flat out int v_page;          // index into the bound pages

void main() {
    vec4 bounds = texelFetch(u_bounds, ivec2(in_tile % u_bounds_width,
                                             in_tile / u_bounds_width), 0);
    vec4 b = u_crop ? bounds : vec4(0.0, 0.0, 1.0, 1.0);
    vec2 t = mix(b.xy, b.zw, in_corner);
    float size = u_world_size * in_scale;
    // The row drawn at the position: the tile's centre (where the extractor put
    // the centroid), or on a floor the lower edge of the lowest opaque row, so
    // feet stand on the floor (the bounds carry one texel of filter slack).
    float anchor = u_feet ? max(bounds.w - u_texel, 0.0) : 0.5;
    vec2 offset = vec2((t.x - 0.5) * size, (anchor - t.y) * size);
    if (in_mirror > 0.5) {
        offset.x = -offset.x;
    }
    vec4 centre = u_view * vec4(in_position, 1.0);
    gl_Position = u_proj * vec4(centre.xy + offset, centre.z, 1.0);
    v_uvw = vec3(t, float(in_tile % u_layers_per_page));
    v_page = in_tile / u_layers_per_page - u_first_page;
}
