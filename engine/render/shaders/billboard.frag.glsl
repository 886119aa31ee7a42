#version 330 core
// Premultiplied RGBA tiles; nearly transparent fragments are discarded so they write
// no depth, and the depth buffer lets a nearer sprite hide a farther one whatever
// the draw order.
//
// All texture pages of a draw are bound at once (one sampler each), so sprites of
// every page are drawn in one depth-sorted pass. The renderer replaces N_PAGES and
// the PAGE_LOOKUP line: GLSL 3.30 indexes sampler arrays with constants only, so
// the lookup is an if-chain over the page. The page is flat, one value per
// sprite, so every pixel quad of a sprite takes the same branch and the implicit
// derivatives (mipmap level) stay defined; textureGrad would say so formally but
// costs about 1.5x the frame time on llvmpipe.

#define N_PAGES 1

uniform sampler2DArray u_pages[N_PAGES];
uniform float u_alpha_cutoff;

in vec3 v_uvw;
flat in int v_page;           // page of this sprite within the draw's bound pages
out vec4 f_color;

vec4 tile_texel(vec3 uvw) {
    // PAGE_LOOKUP
    return vec4(0.0);
}

void main() {
    vec4 c = tile_texel(v_uvw);
    if (c.a < u_alpha_cutoff) {
        discard;
    }
    f_color = c;
}
