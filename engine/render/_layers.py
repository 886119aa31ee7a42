"""Scene layers around the sprites: background and foreground images, ground shadows,
and a screen-space text readout."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import VspriteError


def premultiply(image: np.ndarray) -> np.ndarray:
    """Straight-alpha RGBA uint8 -> premultiplied RGBA uint8 (rounded)."""
    image = np.asarray(image, dtype=np.uint8)
    a = image[..., 3:4].astype(np.uint16)
    rgb = (image[..., :3].astype(np.uint16) * a + 127) // 255
    return np.concatenate([rgb.astype(np.uint8), image[..., 3:4]], axis=-1)


def as_rgba(image, premultiplied: bool | None = None, name: str = "image") -> np.ndarray:
    """An (H, W, 3|4) uint8 image as premultiplied RGBA.

    RGB images are opaque. RGBA images are taken as straight alpha (as in a PNG)
    unless ``premultiplied`` is true.
    """
    image = np.asarray(image)
    if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] not in (3, 4) \
            or image.shape[0] == 0 or image.shape[1] == 0:
        raise VspriteError(f"{name}: expected an (H, W, 3) or (H, W, 4) uint8 image, "
                           f"got {image.shape} {image.dtype}")
    if image.shape[2] == 3:
        alpha = np.full(image.shape[:2] + (1,), 255, dtype=np.uint8)
        return np.ascontiguousarray(np.concatenate([image, alpha], axis=-1))
    return np.ascontiguousarray(image if premultiplied else premultiply(image))


class ImageLayer:
    """An image drawn behind or in front of the sprites.

    Parameters
    ----------
    image : ndarray, (H, W, 3) or (H, W, 4) uint8
        Row 0 at the top. RGBA is straight alpha unless ``premultiplied``.
    rect : (x0, y0, x1, y1), optional
        Place the image in the world: a rectangle in the plane ``z = z`` (x right,
        y up, world units), seen through the camera and depth-tested against the
        sprites (a foreground at ``z`` hides sprites behind it, i.e. at smaller z).
        Default: a screen-space layer covering the viewport.
    z : float
        Depth plane of a world-space layer.
    fit : {"stretch", "cover", "contain"}
        How a screen-space layer fills the viewport: stretched, scaled to cover it
        (cropping the image), or scaled to fit inside it (letterboxed).
    opacity : float
        Overall opacity, 0..1.
    premultiplied : bool
        The RGBA image is already premultiplied (bundle tiles and plates are).
    """

    def __init__(self, image, rect=None, z: float = 0.0, fit: str = "stretch",
                 opacity: float = 1.0, premultiplied: bool = False):
        if fit not in ("stretch", "cover", "contain"):
            raise VspriteError(f"image layer: unknown fit {fit!r}; use stretch, cover or contain")
        self.image = as_rgba(image, premultiplied)
        self.rect = None if rect is None else tuple(float(v) for v in rect)
        self.z = float(z)
        self.fit = fit
        self.opacity = float(opacity)
        self._texture = None

    @property
    def size(self) -> tuple[int, int]:
        """Image ``(width, height)`` in pixels."""
        return int(self.image.shape[1]), int(self.image.shape[0])

    def texture(self, ctx):
        if self._texture is None:
            import moderngl

            w, h = self.size
            tex = ctx.texture((w, h), 4, self.image.tobytes())
            tex.repeat_x = tex.repeat_y = False
            if self.rect is not None:  # world layers can be minified: mipmaps
                tex.build_mipmaps()
                tex.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
            else:
                tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
            self._texture = tex
        return self._texture

    def screen_rect(self, viewport) -> tuple[tuple, tuple]:
        """NDC rectangle and uv rectangle of a screen-space layer for ``viewport`` (w, h)."""
        vw, vh = viewport
        iw, ih = self.size
        ndc, uv = (-1.0, -1.0, 1.0, 1.0), (0.0, 0.0, 1.0, 1.0)
        ratio = (iw / ih) / (vw / vh)
        if self.fit == "cover":
            if ratio > 1:  # image is wider: crop its sides
                c = 0.5 * (1 - 1 / ratio)
                uv = (c, 0.0, 1 - c, 1.0)
            else:
                c = 0.5 * (1 - ratio)
                uv = (0.0, c, 1.0, 1 - c)
        elif self.fit == "contain":
            if ratio > 1:
                ndc = (-1.0, -1 / ratio, 1.0, 1 / ratio)
            else:
                ndc = (-ratio, -1.0, ratio, 1.0)
        return ndc, uv

    def release(self) -> None:
        if self._texture is not None:
            self._texture.release()
            self._texture = None


@dataclass
class Shadows:
    """Soft dark ellipses on the ground plane ``y = ground_y`` under each sprite.

    Parameters
    ----------
    ground_y : float
        Height of the floor (world units, y up), e.g. the tank's bottom.
    radius : float
        Half width of the ellipse as a fraction of the width of the sprite's opaque
        part (its tile bounds, times its scale).
    depth_ratio : float
        Half extent along z relative to the half width (the ellipse is foreshortened
        further by the camera).
    opacity : float
        Darkness at the centre of the shadow of a sprite on the ground.
    fade_height : float
        Height above the ground at which a shadow has faded out (``<= 0``: never).
    """

    ground_y: float = 0.0
    radius: float = 0.55
    depth_ratio: float = 0.5
    opacity: float = 0.5
    fade_height: float = 0.0


class TextOverlay:
    """A few lines of text (fps, sprite count, goal) drawn in screen space.

    The text is rendered with Pillow into a texture, which is rebuilt only when the
    text changes, and drawn as a quad at a pixel position over everything else.
    """

    def __init__(self, font_size: int = 16, color=(255, 255, 255), box=(0, 0, 0, 150),
                 padding: int = 4):
        self.font_size = int(font_size)
        self.color = tuple(color)
        self.box = tuple(box)
        self.padding = int(padding)
        self._font = None
        self._text = None
        self._layer: ImageLayer | None = None

    def _render(self, text: str) -> np.ndarray:
        from PIL import Image, ImageDraw, ImageFont

        if self._font is None:
            try:
                self._font = ImageFont.load_default(size=self.font_size)
            except TypeError:  # Pillow < 10.1: fixed-size bitmap font
                self._font = ImageFont.load_default()
        probe = ImageDraw.Draw(Image.new("RGBA", (1, 1)))
        x0, y0, x1, y1 = probe.multiline_textbbox((0, 0), text, font=self._font)
        p = self.padding
        img = Image.new("RGBA", (x1 + 2 * p, y1 + 2 * p), self.box)
        ImageDraw.Draw(img).multiline_text((p, p), text, font=self._font,
                                           fill=self.color + (255,))
        return np.asarray(img)

    def layer(self, text: str) -> ImageLayer:
        """The image layer holding ``text`` (rebuilt only when the text changed)."""
        if text != self._text or self._layer is None:
            if self._layer is not None:
                self._layer.release()
            self._layer = ImageLayer(self._render(text))
            self._text = text
        return self._layer

    def release(self) -> None:
        if self._layer is not None:
            self._layer.release()
        self._layer = None
        self._text = None
