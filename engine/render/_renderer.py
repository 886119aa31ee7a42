"""The billboard renderer: sprites as instanced camera-facing quads in a 3D scene."""

from __future__ import annotations

from importlib.resources import files

import moderngl
import numpy as np

from ..errors import VspriteError
from ._atlas import TileAtlas
from ._camera import Camera
from ._layers import ImageLayer, Shadows, TextOverlay

#: Per-instance data, uploaded once per frame: 24 bytes per sprite.
INSTANCE_DTYPE = np.dtype([("position", "<f4", (3,)), ("scale", "<f4"), ("mirror", "<f4"),
                           ("tile", "<i4")])
_INSTANCE_FORMAT = "3f 1f 1f 1i /i"
_INSTANCE_ATTRS = ("in_position", "in_scale", "in_mirror", "in_tile")
_ATTR_FORMATS = (("f", "3f"), ("f", "1f"), ("f", "1f"), ("i", "1i"))


def load_shader(name: str) -> str:
    """Source of ``engine/render/shaders/NAME.glsl``."""
    return (files("vsprite.render") / "shaders" / f"{name}.glsl").read_text(encoding="utf-8")


def create_headless_context(backend: str = "egl"):
    """A standalone OpenGL 3.3+ context with no window (EGL by default).

    Raises
    ------
    VspriteError
        If no such context can be created (no EGL driver), in one line.
    """
    try:
        return moderngl.create_standalone_context(require=330, backend=backend)
    except Exception as exc:  # moderngl raises plain Exception subclasses here
        raise VspriteError(f"cannot create a headless OpenGL context ({backend}): "
                           f"{str(exc).splitlines()[0] if str(exc) else type(exc).__name__}") \
            from None


def read_framebuffer(fbo, size=None) -> np.ndarray:
    """Pixels of ``fbo`` as an ``(H, W, 3)`` uint8 array, top row first."""
    w, h = fbo.size if size is None else size
    data = fbo.read(viewport=(0, 0, w, h), components=3, alignment=1)
    return np.frombuffer(data, dtype=np.uint8).reshape(h, w, 3)[::-1].copy()


def _set(prog, name, value):
    """Set a uniform if the compiler kept it (unused uniforms are optimised away)."""
    try:
        member = prog[name]
    except KeyError:
        return
    if isinstance(value, np.ndarray):
        member.write(value.astype("f4").tobytes())
    else:
        member.value = value


def _gl_matrix(m: np.ndarray) -> np.ndarray:
    """Row-major numpy matrix -> column-major float32 for GLSL ``mat4``."""
    return np.ascontiguousarray(m.T, dtype=np.float32)


#: Most texture pages bound for one sprite draw (GL guarantees 16 fragment texture
#: units; one is left for the crop bounds). Bundles of more pages (over about 30,000
#: tiles at 2048 layers a page) draw in depth-ordered runs of page groups.
MAX_PAGES_PER_DRAW = 15


def billboard_fragment_shader(n_pages: int) -> str:
    """The billboard fragment shader for ``n_pages`` bound pages (see its comments)."""
    if n_pages == 1:  # no branch at all for the common one-page bundle
        lookup = "return texture(u_pages[0], uvw);"
    else:
        lookup = "\n    ".join(f"if (v_page == {p}) return texture(u_pages[{p}], uvw);"
                               for p in range(n_pages))
    src = load_shader("billboard.frag")
    return (src.replace("#define N_PAGES 1", f"#define N_PAGES {n_pages}")
               .replace("// PAGE_LOOKUP", lookup))


class _Instances:
    """One instance buffer for all sprites, with the sprite and shadow vertex arrays."""

    def __init__(self, ctx, programs, quad, capacity: int):
        self.ctx = ctx
        self.capacity = max(64, int(capacity))
        self.buffer = ctx.buffer(reserve=self.capacity * INSTANCE_DTYPE.itemsize, dynamic=True)
        sprite_prog, shadow_prog = programs
        self.vao = ctx.vertex_array(sprite_prog, [
            (quad, "2f", "in_corner"),
            (self.buffer, _INSTANCE_FORMAT, *_INSTANCE_ATTRS),
        ])
        self.shadow_vao = ctx.vertex_array(shadow_prog, [
            (quad, "2f", "in_corner"),
            (self.buffer, _INSTANCE_FORMAT, *_INSTANCE_ATTRS),
        ])
        # For runs that start inside the buffer: instance attributes rebound at an
        # offset (GL 3.3 has no base instance).
        self.run_vao = ctx.vertex_array(sprite_prog, [(quad, "2f", "in_corner")])
        self._locations = [sprite_prog[name].location for name in _INSTANCE_ATTRS]
        self.count = 0

    def upload(self, instances: np.ndarray) -> None:
        self.count = len(instances)
        if self.count:
            self.buffer.orphan()  # let the driver hand us fresh storage (no stall)
            self.buffer.write(instances)

    def draw_run(self, start: int, count: int) -> None:
        """Draw instances ``start .. start + count`` of the buffer."""
        import moderngl
        if start == 0:
            self.vao.render(moderngl.TRIANGLE_STRIP, vertices=4, instances=count)
            return
        stride = INSTANCE_DTYPE.itemsize
        for name, location, (cls, fmt) in zip(_INSTANCE_ATTRS, self._locations, _ATTR_FORMATS):
            field = name[3:]  # in_position -> position
            self.run_vao.bind(location, cls, self.buffer, fmt,
                              offset=start * stride + INSTANCE_DTYPE.fields[field][1],
                              stride=stride, divisor=1)
        self.run_vao.render(moderngl.TRIANGLE_STRIP, vertices=4, instances=count)

    def release(self):
        self.vao.release()
        self.shadow_vao.release()
        self.run_vao.release()
        self.buffer.release()


class Renderer:
    """Draws sprites of one or more bundles as billboards, with background, shadows
    and foreground, all sprites sorted back to front together.

    Parameters
    ----------
    ctx : moderngl.Context
        A headless context (:func:`create_headless_context`) or a window's.
    bundle : vsprite.bundle.Bundle, or a list of them
        Supplies ``tiles`` (premultiplied RGBA), ``tile_bounds``, ``tile_scale`` and
        optionally the ``background`` plate. The billboard of a sprite is
        ``tile_size / tile_scale`` world units wide (times its per-instance scale).
        Several bundles (a tank with fish and a crab) are drawn in one
        depth-sorted pass; :meth:`render`'s ``bundle_index`` says whose tile
        each sprite shows, and the first bundle supplies the plate and the
        default ``anchor``.
    size : (int, int) or None
        Size of the renderer's own offscreen framebuffer, ``(width, height)``. ``None``
        (e.g. when drawing only into a window) allocates it on the first offscreen
        :meth:`render`, at the camera's size.
    background : None, colour, image, "plate" or ImageLayer
        ``None``: the clear colour; an ``(r, g, b)`` tuple of 0..1 floats: that clear
        colour; an ``(H, W, 3|4)`` uint8 image: a screen-filling layer (``fit="cover"``);
        ``"plate"``: the bundle's background plate the same way; an
        :class:`ImageLayer` for full control (e.g. placed in the world).
    foreground : None, image, ImageLayer or list of ImageLayer
        Drawn over the sprites: an RGBA image (straight alpha) over the whole
        viewport, or :class:`ImageLayer` s placed in the world at a depth, which
        hide only the sprites behind them (e.g. :func:`occluders_from_mask`: a
        lamp post of the plate that walkers pass behind).
    shadows : None, bool, float or Shadows
        Soft shadows on a ground plane: ``True`` for the floor ``y = 0``, a float for
        the floor height, or a :class:`Shadows` for full control.
    clear_color : (r, g, b)
        Colour behind everything, 0..1 floats.
    alpha_cutoff : float
        Fragments with (premultiplied) alpha below this are discarded and write no depth.
    crop : bool
        Crop each quad to its tile's opaque bounds (saves fill rate). The bounds
        also size the shadows.
    max_layers : int, optional
        Layers per texture page (default ``GL_MAX_ARRAY_TEXTURE_LAYERS``).
    mipmaps : bool
        Mipmapped, trilinear sampling of tiles (default).
    anchor : {"centre", "feet"}, optional
        What a sprite's position is: the centre of its tile (side views), or
        its contact point, the lowest opaque row of the tile, so that creatures
        on a floor stand on it. Default: ``"feet"`` for ground-plane bundles
        (meta ``plane = "ground"``), else ``"centre"``.

    Attributes
    ----------
    scene : list
        Opaque scene objects drawn every frame after the background and before
        the shadows and sprites (see :meth:`render`), e.g. an
        :class:`vsprite.texture.TextureQuad`; empty at first. Each has a method
        ``draw(camera, target, size)`` that depth-tests and writes depth.
    """

    def __init__(self, ctx, bundle, size=(1280, 720), background=None, foreground=None,
                 shadows=None, clear_color=(0.0, 0.0, 0.0), alpha_cutoff: float = 0.1,
                 crop: bool = True, max_layers: int | None = None, mipmaps: bool = True,
                 anchor: str | None = None):
        self.ctx = ctx
        self.bundles = list(bundle) if isinstance(bundle, (list, tuple)) else [bundle]
        if not self.bundles:
            raise VspriteError("the renderer needs at least one bundle")
        bundle = self.bundle = self.bundles[0]
        for b in self.bundles:
            if not float(b.tile_scale) > 0:
                raise VspriteError(f"bundle tile_scale must be positive, got {b.tile_scale}")
        self.tile_size = int(bundle.tiles.shape[1])
        self.tile_scale = float(bundle.tile_scale)
        self.world_size = self.tile_size / self.tile_scale
        # Per bundle: billboard width relative to the first's (folded into the
        # per-instance scale, so one draw serves every bundle).
        self._size_ratio = np.array([b.tiles.shape[1] / float(b.tile_scale) / self.world_size
                                     for b in self.bundles], np.float32)
        self.clear_color = tuple(float(c) for c in clear_color)
        self.alpha_cutoff = float(alpha_cutoff)
        self.crop = bool(crop)
        meta = getattr(bundle, "meta", None) or {}
        if anchor is None:
            anchor = "feet" if meta.get("plane") == "ground" else "centre"
        if anchor not in ("centre", "feet"):
            raise VspriteError(f"unknown anchor {anchor!r} (choose from centre, feet)")
        self.anchor = anchor
        self.atlas = TileAtlas(ctx, [b.tiles for b in self.bundles],
                               [getattr(b, "tile_bounds", None) for b in self.bundles],
                               max_layers=max_layers, mipmaps=mipmaps)
        self._base = np.asarray(self.atlas.base, np.int64)
        self._n_tiles = np.asarray(self.atlas.group_sizes, np.int64)
        self.background = self._background_layer(background)
        self.foreground = self._foreground_layer(foreground)
        self.shadows = self._shadow_style(shadows)
        self.overlay = TextOverlay()
        self.scene = []

        self._pages_per_draw = min(self.atlas.n_pages, MAX_PAGES_PER_DRAW)
        self._sprite_prog = ctx.program(
            vertex_shader=load_shader("billboard.vert"),
            fragment_shader=billboard_fragment_shader(self._pages_per_draw))
        self._shadow_prog = ctx.program(vertex_shader=load_shader("shadow.vert"),
                                        fragment_shader=load_shader("shadow.frag"))
        self._image_prog = ctx.program(vertex_shader=load_shader("image.vert"),
                                       fragment_shader=load_shader("image.frag"))
        corners = np.array([0, 0, 1, 0, 0, 1, 1, 1], dtype=np.float32)
        self._quad = ctx.buffer(corners.tobytes())
        self._image_vao = ctx.vertex_array(self._image_prog, [(self._quad, "2f", "in_corner")])
        self._batch = _Instances(ctx, (self._sprite_prog, self._shadow_prog), self._quad, 64)
        self._instances = np.zeros(0, dtype=INSTANCE_DTYPE)
        self._runs = []  # (start, count, page group) of the packed instances
        self.fbo = None
        self.size = None
        if size is not None:
            self.resize(size)

    # -- configuration ------------------------------------------------------------
    def _background_layer(self, background):
        if background is None:
            return None
        if isinstance(background, ImageLayer):
            return background
        if isinstance(background, str):
            if background != "plate":
                raise VspriteError(f"unknown background {background!r}; use 'plate', an image "
                                   f"or a colour")
            plate = getattr(self.bundle, "background", None)
            if plate is None:
                raise VspriteError("background='plate': this bundle has no background plate")
            return ImageLayer(plate, fit="cover")
        if isinstance(background, (tuple, list)) and len(background) in (3, 4) \
                and not isinstance(background[0], (list, tuple, np.ndarray)):
            self.clear_color = tuple(float(c) for c in background[:3])
            return None
        return ImageLayer(background, fit="cover")

    @staticmethod
    def _foreground_layer(foreground) -> list:
        if foreground is None:
            return []
        if isinstance(foreground, ImageLayer):
            return [foreground]
        if isinstance(foreground, (list, tuple)) and all(isinstance(f, ImageLayer)
                                                         for f in foreground):
            return list(foreground)
        return [ImageLayer(foreground, fit="stretch")]

    @staticmethod
    def _shadow_style(shadows):
        if shadows is None or shadows is False:
            return None
        if shadows is True:
            return Shadows()
        if isinstance(shadows, Shadows):
            return shadows
        return Shadows(ground_y=float(shadows))

    def resize(self, size) -> None:
        """Resize the offscreen framebuffer to ``(width, height)``."""
        w, h = int(size[0]), int(size[1])
        if w <= 0 or h <= 0:
            raise VspriteError(f"render size must be positive, got {w}x{h}")
        if self.size == (w, h):
            return
        if self.fbo is not None:
            for att in (*self.fbo.color_attachments, self.fbo.depth_attachment):
                att.release()
            self.fbo.release()
        self.fbo = self.ctx.framebuffer(color_attachments=[self.ctx.renderbuffer((w, h), 4)],
                                        depth_attachment=self.ctx.depth_renderbuffer((w, h)))
        self.size = (w, h)

    def camera(self, **kwargs) -> Camera:
        """A :class:`Camera` with this renderer's size (other arguments as Camera's)."""
        if self.size is not None:
            kwargs.setdefault("size", self.size)
        return Camera(**kwargs)

    # -- per-frame work -----------------------------------------------------------
    def _pack(self, camera, positions, sprite_ids, scale, mirror, bundle_index=None):
        """Sort back to front over all pages and fill the instance buffer.

        The order is global: a sprite is drawn after every farther one whatever
        page its tile is on, so translucent rims blend over what is behind them.
        ``self._runs`` splits the order into draws of one page group each (one
        run unless the bundle has more than :data:`MAX_PAGES_PER_DRAW` pages).
        """
        positions = np.asarray(positions, dtype=np.float32)
        ids = np.asarray(sprite_ids)
        n = len(ids)
        if positions.shape != (n, 3):
            raise ValueError(f"positions must be (n, 3) for {n} sprite ids, got {positions.shape}")
        self._runs = []
        if n == 0:
            self._batch.count = 0
            return
        if bundle_index is None:
            kind = None
            limit = int(self._n_tiles[0])
        else:
            kind = np.broadcast_to(np.asarray(bundle_index), (n,))
            if kind.dtype.kind not in "iu" or kind.min() < 0 or kind.max() >= len(self.bundles):
                raise ValueError(f"bundle_index must be integers in 0..{len(self.bundles) - 1}")
            limit = self._n_tiles[kind]
        if ids.dtype.kind not in "iu" or ids.min() < 0 or (ids >= limit).any():
            raise ValueError(f"sprite ids must be in 0..(their bundle's sprites - 1), got "
                             f"{int(ids.min())}..{int(ids.max())}")
        if kind is not None:  # global ids into the shared atlas, sizes relative to bundle 0
            ids = self._base[kind] + ids
            ratio = self._size_ratio[kind]
            scale = ratio if scale is None else np.asarray(scale, np.float32) * ratio

        # Back to front: the largest view depth first (stable, so ties keep the
        # caller's order and the picture does not flicker).
        depth = positions @ camera.forward.astype(np.float32)
        order = np.argsort(-depth, kind="stable")

        if len(self._instances) < n:
            self._instances = np.zeros(max(n, 2 * len(self._instances)), dtype=INSTANCE_DTYPE)
        inst = self._instances[:n]
        inst["position"] = positions[order]
        inst["tile"] = ids[order]
        inst["scale"] = 1.0 if scale is None else np.asarray(scale, dtype=np.float32)[order]
        inst["mirror"] = 0.0 if mirror is None else np.asarray(mirror, dtype=np.float32)[order]

        if n > self._batch.capacity:
            self._batch.release()
            self._batch = _Instances(self.ctx, (self._sprite_prog, self._shadow_prog),
                                     self._quad, 2 * n)
        self._batch.upload(inst)

        per_group = self.atlas.layers_per_page * self._pages_per_draw
        group = inst["tile"] // per_group
        if group[0] == group[-1] and (group == group[0]).all():
            self._runs = [(0, n, int(group[0]))]
        else:
            cuts = np.flatnonzero(np.diff(group)) + 1
            starts = np.concatenate([[0], cuts])
            ends = np.concatenate([cuts, [n]])
            self._runs = [(int(a), int(b - a), int(group[a])) for a, b in zip(starts, ends)]

    def _draw_image(self, layer: ImageLayer, camera: Camera, viewport, aspect):
        prog = self._image_prog
        if layer.rect is None:
            ndc, uv = layer.screen_rect(viewport)
            _set(prog, "u_mvp", np.eye(4, dtype=np.float32))
            _set(prog, "u_rect", ndc)
            _set(prog, "u_z", 0.0)
        else:
            mvp = camera.projection_matrix(aspect) @ camera.view_matrix()
            _set(prog, "u_mvp", _gl_matrix(mvp))
            _set(prog, "u_rect", layer.rect)
            _set(prog, "u_z", layer.z)
            uv = (0.0, 0.0, 1.0, 1.0)
        _set(prog, "u_uv_rect", uv)
        _set(prog, "u_opacity", layer.opacity)
        _set(prog, "u_image", 0)
        layer.texture(self.ctx).use(0)
        self._image_vao.render(moderngl.TRIANGLE_STRIP, vertices=4)

    def _draw_text(self, text: str, viewport, xy=(8, 8)):
        layer = self.overlay.layer(text)
        vw, vh = viewport
        tw, th = layer.size
        x0 = 2.0 * xy[0] / vw - 1.0
        y1 = 1.0 - 2.0 * xy[1] / vh
        rect = (x0, y1 - 2.0 * th / vh, x0 + 2.0 * tw / vw, y1)
        prog = self._image_prog
        _set(prog, "u_mvp", np.eye(4, dtype=np.float32))
        _set(prog, "u_rect", rect)
        _set(prog, "u_z", 0.0)
        _set(prog, "u_uv_rect", (0.0, 0.0, 1.0, 1.0))
        _set(prog, "u_opacity", 1.0)
        _set(prog, "u_image", 0)
        layer.texture(self.ctx).use(0)
        self._image_vao.render(moderngl.TRIANGLE_STRIP, vertices=4)

    def render(self, camera: Camera, positions, sprite_ids, scale=None, mirror=None,
               target=None, size=None, text: str | None = None, scene=(), bundle_index=None,
               clear=True):
        """Draw one frame: clear, background, scene objects, shadows, sprites, foreground.

        Parameters
        ----------
        camera : Camera
            The view. Its projection uses the aspect ratio of the drawn viewport.
        positions : array_like, (n, 3)
            Sprite centres (the centre of each tile), or contact points with
            ``anchor="feet"``, world units.
        sprite_ids : array_like of int, (n,)
            Tile index of each sprite (``0 .. bundle.n_sprites - 1`` of its bundle).
        scale : array_like, (n,), optional
            Per-sprite size factor (default 1).
        mirror : array_like, (n,), optional
            Non-zero: draw that sprite mirrored left-right.
        target : moderngl.Framebuffer, optional
            Where to draw; default the renderer's offscreen framebuffer (read it with
            :meth:`read_pixels`). Pass ``ctx.screen`` to draw into a window.
        size : (int, int), optional
            Viewport size of ``target`` (default: its size).
        text : str, optional
            A readout drawn at the top-left corner.
        scene : sequence, optional
            Opaque scene objects for this frame, drawn after :attr:`scene`'s. Each
            has a method ``draw(camera, target, size)`` that draws depth-tested
            with depth writes (e.g. :meth:`vsprite.texture.TextureQuad.draw`). They
            are drawn after the background, so that sprites standing in front of
            them blend their soft rims over them (not over the background) and
            sprites behind them are hidden; shadows are depth-tested against them.
            Semi-transparent objects belong after ``render`` instead, drawn into
            the returned framebuffer.
        bundle_index : int or array_like of int, (n,), optional
            With several bundles: which bundle each sprite's tile comes from
            (default: the first).
        clear : True, False or "depth"
            ``True`` clears colour and depth first. ``False`` draws over what the
            target holds, colour and depth: into a frame your game has drawn,
            whose depth buffer then hides sprites behind its objects. ``"depth"``
            keeps the colour and clears the depth (a game that drew a 2D
            backdrop). A background layer, if set, is drawn either way.

        Returns
        -------
        moderngl.Framebuffer
            The framebuffer drawn into.
        """
        ctx = self.ctx
        if target is None and self.fbo is None:
            self.resize(camera.size)
        fbo = self.fbo if target is None else target
        w, h = (fbo.size if size is None else (int(size[0]), int(size[1])))
        aspect = w / h
        if clear not in (True, False, "depth"):
            raise VspriteError(f"clear must be True, False or 'depth', got {clear!r}")
        self._pack(camera, positions, sprite_ids, scale, mirror, bundle_index)

        fbo.use()
        ctx.viewport = (0, 0, w, h)
        if clear is True:
            fbo.clear(*self.clear_color, 1.0, depth=1.0, viewport=(0, 0, w, h))
        elif clear == "depth":
            mask = fbo.color_mask
            fbo.color_mask = (False, False, False, False)  # glClear honours the mask
            fbo.clear(depth=1.0, viewport=(0, 0, w, h))
            fbo.color_mask = mask
            fbo.use()  # applies the restored mask
        ctx.enable_only(moderngl.BLEND)
        ctx.blend_func = moderngl.ONE, moderngl.ONE_MINUS_SRC_ALPHA

        if self.background is not None:
            self._draw_image(self.background, camera, (w, h), aspect)

        objects = [*self.scene, *scene]
        for obj in objects:
            obj.draw(camera, fbo, (w, h))
        if objects:  # the objects set their own state: restore the renderer's
            fbo.use()
            ctx.viewport = (0, 0, w, h)
            ctx.blend_func = moderngl.ONE, moderngl.ONE_MINUS_SRC_ALPHA

        view = _gl_matrix(camera.view_matrix())
        proj = _gl_matrix(camera.projection_matrix(aspect))
        if self.shadows is not None:
            # Blended over the ground, hidden behind scene objects (depth-tested),
            # writing no depth (the sprites must not be cut by them).
            ctx.enable_only(moderngl.BLEND | moderngl.DEPTH_TEST)
            ctx.depth_func = "<="
            fbo.depth_mask = False
            s = self.shadows
            prog = self._shadow_prog
            vp = _gl_matrix(camera.projection_matrix(aspect) @ camera.view_matrix())
            _set(prog, "u_view_proj", vp)
            _set(prog, "u_ground_y", float(s.ground_y))
            _set(prog, "u_world_size", float(self.world_size))
            _set(prog, "u_radius", (s.radius, s.radius * s.depth_ratio))
            _set(prog, "u_bounds", 1)
            _set(prog, "u_bounds_width", self.atlas.bounds_width)
            self.atlas.bounds_texture.use(1)
            _set(prog, "u_fade_height", float(s.fade_height))
            _set(prog, "u_opacity", float(s.opacity))
            if self._batch.count:  # shadows read no tile texture: one draw for all
                self._batch.shadow_vao.render(moderngl.TRIANGLE_STRIP, vertices=4,
                                              instances=self._batch.count)
            fbo.depth_mask = True

        # Sprites: depth-tested with depth writes; `<=` so that, at equal depth, the
        # later (sorted nearer) sprite wins.
        ctx.enable_only(moderngl.BLEND | moderngl.DEPTH_TEST)
        ctx.depth_func = "<="
        prog = self._sprite_prog
        _set(prog, "u_view", view)
        _set(prog, "u_proj", proj)
        _set(prog, "u_world_size", float(self.world_size))
        _set(prog, "u_alpha_cutoff", self.alpha_cutoff)
        _set(prog, "u_bounds", 0)
        _set(prog, "u_bounds_width", self.atlas.bounds_width)
        _set(prog, "u_crop", self.crop)
        _set(prog, "u_feet", self.anchor == "feet")
        _set(prog, "u_texel", 1.0 / self.tile_size)
        _set(prog, "u_layers_per_page", self.atlas.layers_per_page)
        pages = tuple(range(1, self._pages_per_draw + 1))
        _set(prog, "u_pages", pages if len(pages) > 1 else pages[0])
        self.atlas.bounds_texture.use(0)
        bound_group = None
        for start, count, group in self._runs:
            if group != bound_group:
                first = group * self._pages_per_draw
                for unit, page in enumerate(self.atlas.pages[first:first + self._pages_per_draw]):
                    page.use(unit + 1)
                _set(prog, "u_first_page", first)
                bound_group = group
            self._batch.draw_run(start, count)

        # World-placed layers stay depth-tested against the sprites (they hide
        # only what is behind them); screen-space ones cover everything.
        for layer in self.foreground:
            ctx.enable_only(moderngl.BLEND if layer.rect is None
                            else moderngl.BLEND | moderngl.DEPTH_TEST)
            self._draw_image(layer, camera, (w, h), aspect)
        if text:
            ctx.enable_only(moderngl.BLEND)
            self._draw_text(text, (w, h))
        ctx.enable_only(moderngl.NOTHING)
        return fbo

    def read_pixels(self, target=None) -> np.ndarray:
        """The last frame as an ``(H, W, 3)`` uint8 RGB array, top row first.

        Reads the offscreen framebuffer, or ``target`` (a framebuffer drawn into).
        """
        if target is None and self.fbo is None:
            raise VspriteError("nothing rendered offscreen yet")
        return read_framebuffer(self.fbo if target is None else target)

    def release(self) -> None:
        """Free all GPU objects of this renderer (not the context)."""
        self._batch.release()
        self._runs = []
        self.atlas.release()
        for layer in (self.background, *self.foreground):
            if layer is not None:
                layer.release()
        self.overlay.release()
        self._image_vao.release()
        self._quad.release()
        for prog in (self._sprite_prog, self._shadow_prog, self._image_prog):
            prog.release()
        if self.fbo is not None:
            for att in (*self.fbo.color_attachments, self.fbo.depth_attachment):
                att.release()
            self.fbo.release()
            self.fbo = None
