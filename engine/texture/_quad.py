"""A video texture on a flat quad in the 3D scene, drawn with depth before the sprites."""

from __future__ import annotations

import numpy as np

from ..errors import VspriteError

_VERTEX_SHADER = """
#version 330 core
// One textured quad placed in the world: corners in world units, uv with v = 0
// at the image's top row.
uniform mat4 u_mvp;
in vec3 in_position;
in vec2 in_uv;
out vec2 v_uv;
void main() {
    gl_Position = u_mvp * vec4(in_position, 1.0);
    v_uv = in_uv;
}
"""

_FRAGMENT_SHADER = """
#version 330 core
// Opaque RGB frame, premultiplied by an overall opacity (the renderer's blending).
uniform sampler2D u_image;
uniform float u_opacity;
in vec2 v_uv;
out vec4 f_color;
void main() {
    f_color = vec4(texture(u_image, v_uv).rgb * u_opacity, u_opacity);
}
"""


def _unit(v, name) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64).reshape(3)
    n = float(np.linalg.norm(v))
    if not np.isfinite(n) or n == 0.0:
        raise VspriteError(f"texture quad: {name} must be a non-zero 3-vector, got {v.tolist()}")
    return v / n


class TextureQuad:
    """A rectangle in the world that shows the current picture of a video texture.

    Parameters
    ----------
    ctx : moderngl.Context
        A headless context (:func:`vsprite.render.create_headless_context`) or a
        window's (``Window.ctx``); the same one the sprite renderer uses.
    texture : VideoTexture or (width, height)
        Gives the picture size in pixels (and the first picture).
    center : array_like of 3 floats
        Centre of the quad, world units (x right, y up, z toward the viewer).
    width : float, optional
        Width in world units; default the frame width in pixels (one world unit
        is one source pixel at depth 1, as for sprites).
    height : float, optional
        Default: ``width`` times the frame's aspect ratio (height / width).
    right, up : array_like of 3 floats
        Directions of the picture's x axis and its up axis in the world (made
        orthogonal to ``right``); the default faces the default camera (+z).
    opacity : float
        1 draws opaque (no blending); below 1 blends premultiplied over the scene.

    Notes
    -----
    :meth:`draw` depth-tests against what the framebuffer holds and writes
    depth. Next to sprites, make the quad a scene object of the renderer
    (``renderer.scene.append(quad)`` or ``renderer.render(..., scene=[quad])``):
    it is drawn after the background and before the shadows and sprites, so a
    sprite in front of it hides it, with its semi-transparent rim blended over
    the picture, and a sprite behind it is hidden. (Drawn after ``render``, the
    rims of sprites in front would have been blended over the background: a
    one-pixel halo.) A quad with ``opacity < 1`` must still be drawn after
    ``render``, into the framebuffer it returns, so that it blends over the
    sprites behind it.
    """

    def __init__(self, ctx, texture, center=(0.0, 0.0, 0.0), width: float | None = None,
                 height: float | None = None, right=(1.0, 0.0, 0.0), up=(0.0, 1.0, 0.0),
                 opacity: float = 1.0):
        import moderngl

        self.ctx = ctx
        if hasattr(texture, "frames"):
            first = texture.frames[texture.start]
            self.pixel_size = texture.size
        else:
            first = None
            self.pixel_size = (int(texture[0]), int(texture[1]))
        pw, ph = self.pixel_size
        if pw <= 0 or ph <= 0:
            raise VspriteError(f"texture quad: picture size must be positive, got {pw}x{ph}")
        self.center = np.asarray(center, dtype=np.float64).reshape(3).copy()
        self.width = float(pw if width is None else width)
        self.height = float(self.width * ph / pw if height is None else height)
        if not (self.width > 0 and self.height > 0):
            raise VspriteError(f"texture quad: size must be positive, got "
                               f"{self.width} x {self.height}")
        self.right = _unit(right, "right")
        u = np.asarray(up, dtype=np.float64).reshape(3)
        u = u - (u @ self.right) * self.right
        self.up = _unit(u, "up (not parallel to right)")
        self.opacity = float(opacity)
        self._program = ctx.program(vertex_shader=_VERTEX_SHADER,
                                    fragment_shader=_FRAGMENT_SHADER)
        self._vbo = ctx.buffer(reserve=4 * 5 * 4, dynamic=True)
        self._vao = ctx.vertex_array(self._program, [(self._vbo, "3f 2f", "in_position",
                                                      "in_uv")])
        self._texture = ctx.texture((pw, ph), 3, alignment=1)
        self._texture.repeat_x = self._texture.repeat_y = False
        self._texture.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
        self._shown = None
        if first is not None:
            self.update(first)

    def corners(self) -> np.ndarray:
        """World positions of the corners, ``(4, 3)``: bottom-left, bottom-right,
        top-left, top-right."""
        hx = 0.5 * self.width * self.right
        hy = 0.5 * self.height * self.up
        c = self.center
        return np.array([c - hx - hy, c + hx - hy, c - hx + hy, c + hx + hy])

    def update(self, image: np.ndarray) -> None:
        """Upload a picture ``(H, W, 3)`` uint8 (row 0 at the top)."""
        image = np.ascontiguousarray(image)
        pw, ph = self.pixel_size
        if image.shape != (ph, pw, 3) or image.dtype != np.uint8:
            raise VspriteError(f"texture quad: expected a ({ph}, {pw}, 3) uint8 picture, got "
                               f"{image.shape} {image.dtype}")
        self._texture.write(image.tobytes(), alignment=1)
        self._texture.build_mipmaps()

    def show(self, player) -> None:
        """Upload the player's current picture if it changed since the last call."""
        key = (id(player), player.steps)
        if key != self._shown:
            self.update(player.image())
            self._shown = key

    def draw(self, camera, target=None, size=None) -> None:
        """Draw the quad through ``camera`` into ``target`` (default: the bound framebuffer).

        Parameters
        ----------
        camera : vsprite.render.Camera
        target : moderngl.Framebuffer, optional
            E.g. ``ctx.screen``; the renderer passes its target when the quad is
            one of its scene objects.
        size : (int, int), optional
            Viewport size of ``target`` (default: its size).
        """
        import moderngl

        ctx = self.ctx
        fbo = ctx.fbo if target is None else target
        w, h = fbo.size if size is None else (int(size[0]), int(size[1]))
        uv = np.array([[0, 1], [1, 1], [0, 0], [1, 0]], dtype=np.float64)
        vertices = np.concatenate([self.corners(), uv], axis=1).astype(np.float32)
        self._vbo.write(vertices.tobytes())
        mvp = camera.projection_matrix(w / h) @ camera.view_matrix()
        self._program["u_mvp"].write(np.ascontiguousarray(mvp.T, dtype=np.float32).tobytes())
        self._program["u_image"].value = 0
        self._program["u_opacity"].value = self.opacity
        fbo.use()
        ctx.viewport = (0, 0, w, h)
        if self.opacity < 1.0:
            ctx.enable_only(moderngl.DEPTH_TEST | moderngl.BLEND)
            ctx.blend_func = moderngl.ONE, moderngl.ONE_MINUS_SRC_ALPHA
        else:
            ctx.enable_only(moderngl.DEPTH_TEST)
        ctx.depth_func = "<="
        self._texture.use(0)
        self._vao.render(moderngl.TRIANGLE_STRIP, vertices=4)
        ctx.enable_only(moderngl.NOTHING)

    def release(self) -> None:
        """Free the GPU objects (not the context)."""
        for obj in (self._vao, self._vbo, self._texture, self._program):
            obj.release()
