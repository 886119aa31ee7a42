"""Scene files for ``vsprite animate``: parse and validate TOML into a :class:`Scene`.

Every error is one line naming the file, the line and the key, e.g.
``scene.toml:12: constraints[1].type: unknown constraint type 'teleport' (known:
location, path, ...)``. The scene format is documented in ``demos/scenes/README.md``.

The parser checks everything that needs no bundle; what needs one (a start sprite
index in range, body-length units) is checked when a problem is built from the
scene and bundle (:func:`vsprite.precompute.animate.build_problem`), through
:meth:`Scene.error`, which keeps the line numbers.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

from vsprite.errors import VspriteError
from vsprite.limits import SEARCH_LIMITS, Limit

from ._curves import CURVES, on_curve_count
from ._toml_lines import format_path, key_lines, line_of

#: Constraint types and their accepted aliases.
CONSTRAINT_TYPES = ("location", "path", "anti-collision", "frame", "area", "velocity",
                    "backward")
_ALIASES = {"collision": "anti-collision", "anticollision": "anti-collision",
            "pose": "frame", "heading": "velocity", "reverse": "backward"}
SEARCH_METHODS = ("beam", "random")
#: Longest animation, seconds, and fastest frame rate: the planner holds per-step
#: arrays for every sprite, and an hour at 240 fps is already far more than any
#: scripted scene needs.
MAX_DURATION = 3600.0
MAX_FPS = 240.0
#: A start this many tank sizes beyond the tank's edge is a typo (a scene in
#: pixels read with ``units = "body"``, say), not a sprite swimming in from outside.
FAR_OUTSIDE = 1.0
UNITS = ("world", "body")

_COMMON_KEYS = ("type", "name", "sprite", "sprites", "weight", "time")
_TYPE_KEYS = {
    "location": ("target", "offset", "cap"),
    "path": ("points", "curve", "timing", "times", "heading_weight", "progress_weight"),
    "anti-collision": ("min_distance",),
    "frame": ("frames", "indices", "runs"),
    "area": ("polygon", "mask", "extent"),
    "velocity": ("heading", "direction"),
    "backward": ("reverse_cost",),
}
_DEFAULT_WEIGHT = {"location": 1.0, "path": 1.0, "anti-collision": 10.0, "frame": 5.0,
                   "area": 5.0, "velocity": 1.0, "backward": 1.0}


@dataclass
class SpriteSpec:
    """One animated sprite: ``id``, start position in the motion plane, start pose."""

    id: str
    start: tuple[float, float]
    offplane: float | None = None
    start_sprite: int | None = None
    start_frame: int | None = None
    path: tuple = ()


@dataclass
class ConstraintSpec:
    """One constraint as written: type, the sprites it binds, weight, time, options."""

    index: int
    type: str
    sprites: tuple[int, ...]
    weight: float
    time: tuple[float, float]
    options: dict
    name: str = ""
    path: tuple = ()

    @property
    def label(self) -> str:
        return self.name or f"{self.type}#{self.index}"


#: A scene file is a page of text: larger is not a scene, and nested deeper than
#: this it would make the TOML parser recurse until Python's stack runs out.
MAX_SCENE_BYTES = 1 << 20
MAX_SCENE_NESTING = 32


@dataclass
class SearchSettings:
    """``[search]``: how hard to look for a plan."""

    method: str = "beam"
    beam_width: int = 100
    iterations: int = 1000
    turn: int = 100
    patience: int = 400
    time_budget: float = 120.0
    seed: int = 0
    table_size: int = 64
    samples: int = 64


@dataclass
class CameraSpec:
    """``[camera]``: ``"auto"`` framing of the trajectories, a ``"box"`` to frame (a
    rectangle of the motion plane, or the background plate), or a ``"fixed"`` view."""

    mode: str = "auto"
    position: tuple | None = None
    target: tuple | None = None
    box: object = None
    fov: float = 40.0
    direction: tuple | None = None
    margin: float | None = None
    up: tuple = (0.0, 1.0, 0.0)


@dataclass
class OutputSpec:
    """``[output]``: length, frame rate, size, background."""

    duration: float = 0.0
    fps: float | None = None
    size: tuple[int, int] = (960, 540)
    background: object = "auto"
    shadows: bool = False


@dataclass
class Scene:
    """A parsed, validated scene file."""

    file: str
    output: OutputSpec
    camera: CameraSpec
    search: SearchSettings
    sprites: list[SpriteSpec]
    constraints: list[ConstraintSpec]
    units: str = "world"
    base_dir: Path = field(default_factory=Path)
    lines: dict = field(default_factory=dict, repr=False)

    def error(self, path, message: str) -> VspriteError:
        """A :class:`VspriteError` ``file:line: key: message`` for the key ``path``."""
        return _error(self.file, self.lines, tuple(path), message)

    def input_files(self) -> dict:
        """``{label: path}`` of the files the scene reads besides itself (images)."""
        files = {}
        bg = self.output.background
        if isinstance(bg, str) and bg not in ("plate", "auto") and not bg.startswith("#"):
            files["[output].background"] = self.base_dir / bg
        for c in self.constraints:
            if c.options.get("mask"):
                files[f"constraints[{c.index}].mask"] = self.base_dir / c.options["mask"]
        return files

    def check_starts(self, starts, lo, hi) -> None:
        """Refuse a start position far outside the tank ``lo..hi`` (world units, u/v).

        ``starts`` are the sprites' start positions in world units, in scene order.
        """
        lo = [float(v) for v in lo]
        hi = [float(v) for v in hi]
        size = [max(h - l, 1e-9) for l, h in zip(lo, hi)]
        for spec, (u, v) in zip(self.sprites, starts):
            outside = max((lo[0] - u) / size[0], (u - hi[0]) / size[0],
                          (lo[1] - v) / size[1], (v - hi[1]) / size[1])
            if outside > FAR_OUTSIDE:
                units = "; the scene counts in body lengths" if self.units == "body" else ""
                raise self.error(spec.path + ("start",),
                                 f"start {list(spec.start)} is far outside the tank "
                                 f"(u {lo[0]:.4g}..{hi[0]:.4g}, v {lo[1]:.4g}..{hi[1]:.4g} "
                                 f"in world units{units})")

    def check_steps(self, fps: float) -> None:
        """Refuse an animation with more steps than :data:`MAX_DURATION` at :data:`MAX_FPS`."""
        if not (0 < fps <= MAX_FPS):
            raise self.error(("output", "fps"), f"frame rate {fps:g} is out of range "
                                                f"(0, {MAX_FPS:g}]")
        if self.output.duration * fps > MAX_DURATION * MAX_FPS:
            raise self.error(("output",), f"{self.output.duration:g} s at {fps:g} fps is too "
                                          f"long an animation")

    def sprite_index(self, sprite_id: str) -> int:
        for i, s in enumerate(self.sprites):
            if s.id == sprite_id:
                return i
        raise KeyError(sprite_id)


def _polygon_is_degenerate(points) -> bool:
    """Zero area (shoelace) relative to the size of the polygon's bounding box."""
    xs = [float(p[0]) for p in points]
    ys = [float(p[1]) for p in points]
    area = 0.5 * abs(sum(xs[i] * ys[i - 1] - xs[i - 1] * ys[i] for i in range(len(xs))))
    span = max(max(xs) - min(xs), max(ys) - min(ys))
    return span == 0 or area <= 1e-9 * span * span


def _error(file, lines, path, message) -> VspriteError:
    line = line_of(lines, path)
    where = f"{file}:{line}" if line is not None else f"{file}"
    key = format_path(path)
    return VspriteError(f"{where}: {key}: {message}" if key else f"{where}: {message}")


def _check_nesting(text: str, file: str) -> None:
    """Refuse arrays and inline tables nested deeper than :data:`MAX_SCENE_NESTING`,
    before ``tomllib`` (which recurses once per level) sees them. Brackets inside
    strings and comments do not count."""
    depth = line = 0
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if c == "\n":
            line += 1
        elif c == "#":
            j = text.find("\n", i)
            i = n if j < 0 else j
            continue
        elif c in "\"'":
            quote = text[i:i + 3] if text.startswith(c * 3, i) else c
            j = i + len(quote)
            while j < n and not text.startswith(quote, j):
                if c == '"' and text[j] == "\\":
                    j += 1  # an escaped character, a quote included
                elif len(quote) == 1 and text[j] == "\n":
                    break  # an unclosed one-line string: tomllib says so
                line += text[j] == "\n"
                j += 1
            i = j + len(quote)
            continue
        elif c in "[{":
            depth += 1
            if depth > MAX_SCENE_NESTING:
                raise VspriteError(f"{file}:{line + 1}: arrays or inline tables nested more "
                                   f"than {MAX_SCENE_NESTING} deep; a scene needs a few "
                                   f"levels")
        elif c in "]}":
            depth = max(depth - 1, 0)
        i += 1


def _load_toml(text: str, file: str) -> dict:
    if len(text) > MAX_SCENE_BYTES:
        raise VspriteError(f"{file}: {len(text)} characters is more than a scene file's "
                           f"{MAX_SCENE_BYTES}")
    _check_nesting(text, file)
    try:
        import tomllib
    except ImportError:  # Python 3.10
        import tomli as tomllib
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        msg = str(exc)
        m = re.search(r"\(at line (\d+), column (\d+)\)", msg)
        if m:
            detail = msg[:m.start()].strip()
            raise VspriteError(f"{file}:{m.group(1)}: TOML syntax error: {detail} "
                               f"(column {m.group(2)})") from None
        raise VspriteError(f"{file}: TOML syntax error: {msg}") from None


def load_scene(path) -> Scene:
    """Read and validate a scene file.

    Raises
    ------
    VspriteError
        The file is missing or not UTF-8, a TOML syntax error, or any invalid key,
        in one line with the file, line number and key.
    """
    from vsprite.io import read_input

    path = Path(path)
    # A regular file only (a FIFO would block, /dev/zero never end), read no
    # further than its size: one line otherwise.
    data = read_input(path, "a scene file (.toml)", missing="no such scene file",
                      limit=MAX_SCENE_BYTES)
    try:
        # Newlines as text mode reads them (read_text did): \r\n and \r become \n.
        text = data.decode("utf-8").replace("\r\n", "\n").replace("\r", "\n")
    except UnicodeDecodeError as exc:
        raise VspriteError(f"{path}: cannot read the scene file ({exc})") from None
    return parse_scene(text, str(path), base_dir=path.parent)


def parse_scene(text: str, file: str = "scene.toml", base_dir=None) -> Scene:
    """Parse and validate scene TOML ``text`` (``file`` names it in errors)."""
    doc = _load_toml(text, file)
    lines = key_lines(text)
    r = _Reader(file, lines)
    r.only(doc, (), ("units", "output", "camera", "search", "sprites", "constraints"))

    units = r.choice(doc, ("units",), UNITS, "world")
    output = _parse_output(r, r.table(doc, ("output",), required=True))
    camera = _parse_camera(r, r.table(doc, ("camera",)))
    search = _parse_search(r, r.table(doc, ("search",)))
    sprites = _parse_sprites(r, doc)
    constraints = [
        _parse_constraint(r, item, ("constraints", i), i, sprites, output.duration)
        for i, item in enumerate(r.tables(doc, ("constraints",)))
    ]
    return Scene(file=file, output=output, camera=camera, search=search, sprites=sprites,
                 constraints=constraints, units=units,
                 base_dir=Path(base_dir) if base_dir is not None else Path("."), lines=lines)


# ----------------------------------------------------------------------------- reader

class _Reader:
    """Typed access to the parsed document with errors that name key and line."""

    def __init__(self, file, lines):
        self.file = file
        self.lines = lines

    def error(self, path, message) -> VspriteError:
        return _error(self.file, self.lines, tuple(path), message)

    def only(self, table: dict, path: tuple, known) -> None:
        for key in table:
            if key not in known:
                raise self.error(path + (key,), f"unknown key {key!r} (known: "
                                                f"{', '.join(known)})")

    def table(self, doc: dict, path: tuple, required: bool = False) -> dict:
        value = doc.get(path[-1])
        if value is None:
            if required:
                raise self.error(path[:-1], f"missing table [{format_path(path)}]")
            return {}
        if not isinstance(value, dict):
            raise self.error(path, f"must be a table [{format_path(path)}]")
        return value

    def tables(self, doc: dict, path: tuple) -> list:
        value = doc.get(path[-1], [])
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            raise self.error(path, f"must be an array of tables [[{format_path(path)}]]")
        return value

    def number(self, table, path, default=None, lo=None, hi=None, integer=False,
               lo_open=False):
        key = path[-1]
        if key not in table:
            if default is _REQUIRED:
                raise self.error(path[:-1], f"missing key {key!r}")
            return default
        v = table[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise self.error(path, f"must be a number, got {v!r}")
        if integer and not (isinstance(v, int) or float(v).is_integer()):
            raise self.error(path, f"must be a whole number, got {v!r}")
        if isinstance(v, float) and not math.isfinite(v):  # (an int is finite, any size)
            raise self.error(path, f"must be finite, got {v!r}")
        if lo is not None and (v <= lo if lo_open else v < lo):
            raise self.error(path, f"must be {'>' if lo_open else '>='} {lo}, got {v!r}")
        if hi is not None and v > hi:
            raise self.error(path, f"must be <= {hi}, got {v!r}")
        return int(v) if integer else float(v)

    def limited(self, table, path, default, limit: Limit):
        """:meth:`number` inside ``limit`` (see :mod:`vsprite.limits`)."""
        return self.number(table, path, default, lo=limit.low, hi=limit.high,
                           integer=limit.integer, lo_open=limit.low_open)

    def boolean(self, table, path, default):
        v = table.get(path[-1], default)
        if not isinstance(v, bool):
            raise self.error(path, f"must be true or false, got {v!r}")
        return v

    def string(self, table, path, default=None):
        key = path[-1]
        if key not in table:
            if default is _REQUIRED:
                raise self.error(path[:-1], f"missing key {key!r}")
            return default
        v = table[key]
        if not isinstance(v, str):
            raise self.error(path, f"must be a string, got {v!r}")
        return v

    def choice(self, table, path, choices, default):
        v = self.string(table, path, default)
        if v not in choices:
            raise self.error(path, f"unknown value {v!r} (known: {', '.join(choices)})")
        return v

    def vector(self, value, path, lengths=(2,)):
        if not isinstance(value, list) or len(value) not in lengths or not all(
                isinstance(x, (int, float)) and not isinstance(x, bool) for x in value):
            want = " or ".join(str(n) for n in lengths)
            raise self.error(path, f"must be a list of {want} numbers, got {value!r}")
        if not all(math.isfinite(x) for x in value):
            raise self.error(path, f"must hold finite numbers, got {value!r}")
        return tuple(float(x) for x in value)

    def vector_key(self, table, path, lengths=(2,), default=None):
        if path[-1] not in table:
            if default is _REQUIRED:
                raise self.error(path[:-1], f"missing key {path[-1]!r}")
            return default
        return self.vector(table[path[-1]], path, lengths)

    def points(self, table, path, min_count=1):
        if path[-1] not in table:
            raise self.error(path[:-1], f"missing key {path[-1]!r}")
        value = table[path[-1]]
        if not isinstance(value, list):
            raise self.error(path, f"must be a list of [u, v] points, got {value!r}")
        pts = [self.vector(p, path + (i,)) for i, p in enumerate(value)]
        if len(pts) < min_count:
            raise self.error(path, f"needs at least {min_count} points, got {len(pts)}")
        return pts


_REQUIRED = object()


# ----------------------------------------------------------------------------- sections

def _parse_output(r: _Reader, t: dict) -> OutputSpec:
    p = ("output",)
    r.only(t, p, ("duration", "frames", "fps", "size", "background", "shadows"))
    fps = r.number(t, p + ("fps",), None, lo=0, lo_open=True, hi=MAX_FPS)
    if ("duration" in t) == ("frames" in t):
        raise r.error(p, "give exactly one of 'duration' (seconds) or 'frames'")
    if "duration" in t:
        duration = r.number(t, p + ("duration",), _REQUIRED, lo=0, lo_open=True,
                            hi=MAX_DURATION)
    else:
        frames = r.number(t, p + ("frames",), _REQUIRED, lo=2, integer=True,
                          hi=int(MAX_DURATION * MAX_FPS))
        if fps is None:
            raise r.error(p + ("frames",), "'frames' needs 'fps' (or give 'duration' in "
                                           "seconds)")
        duration = frames / fps
        if duration > MAX_DURATION:
            raise r.error(p + ("frames",), f"{frames} frames at {fps:g} fps last longer than "
                                           f"{MAX_DURATION:g} s")
    size = t.get("size", [960, 540])
    sv = r.vector(size, p + ("size",), (2,))
    if not all(float(x).is_integer() and 16 <= x <= 8192 for x in sv):
        raise r.error(p + ("size",), f"must be two whole numbers in 16..8192, got {size!r}")
    background = t.get("background", "auto")
    if isinstance(background, list):
        background = r.vector(background, p + ("background",), (3,))
        if not all(0.0 <= c <= 1.0 for c in background):
            raise r.error(p + ("background",), "colour components must be in 0..1")
    elif not isinstance(background, str):
        raise r.error(p + ("background",), f"must be \"plate\", \"auto\", an image file or "
                                           f"[r, g, b], got {background!r}")
    shadows = r.boolean(t, p + ("shadows",), False)
    return OutputSpec(duration=duration, fps=fps, size=(int(sv[0]), int(sv[1])),
                      background=background, shadows=shadows)


def _parse_camera(r: _Reader, t: dict) -> CameraSpec:
    p = ("camera",)
    r.only(t, p, ("position", "target", "box", "fov", "direction", "margin", "up"))
    cam = CameraSpec()
    cam.fov = r.number(t, p + ("fov",), 40.0, lo=1.0, hi=170.0)
    cam.margin = r.number(t, p + ("margin",), None, lo=1.0)
    cam.direction = r.vector_key(t, p + ("direction",), (3,))
    if cam.direction == (0.0, 0.0, 0.0):
        raise r.error(p + ("direction",), "the direction is the zero vector")
    cam.up = r.vector_key(t, p + ("up",), (3,), (0.0, 1.0, 0.0))
    if "box" in t:
        if "position" in t or "target" in t:
            raise r.error(p + ("box",), "give a 'box' to frame or a 'position' and "
                                        "'target', not both")
        box = t["box"]
        if box == "plate":
            cam.box = "plate"
        else:
            if not isinstance(box, list) or len(box) != 2:
                raise r.error(p + ("box",), f"must be \"plate\" or [[u0, v0], [u1, v1]], "
                                            f"got {box!r}")
            lo = r.vector(box[0], p + ("box", 0))
            hi = r.vector(box[1], p + ("box", 1))
            if not (hi[0] > lo[0] and hi[1] > lo[1]):
                raise r.error(p + ("box",), "the box needs u1 > u0 and v1 > v0")
            cam.box = (lo, hi)
        cam.mode = "box"
    elif "position" in t or "target" in t:
        cam.mode = "fixed"
        cam.position = r.vector_key(t, p + ("position",), (3,), _REQUIRED)
        cam.target = r.vector_key(t, p + ("target",), (3,), (0.0, 0.0, 0.0))
        if cam.position == cam.target:
            raise r.error(p + ("position",), "the camera position equals its target")
        if "direction" in t or "margin" in t:
            key = "direction" if "direction" in t else "margin"
            raise r.error(p + (key,), f"'{key}' applies to framing (auto or box), not to a "
                                      f"fixed position")
    return cam


def _parse_search(r: _Reader, t: dict) -> SearchSettings:
    p = ("search",)
    d = SearchSettings()
    r.only(t, p, tuple(d.__dataclass_fields__))
    numbers = {key: r.limited(t, p + (key,), getattr(d, key), limit)
               for key, limit in SEARCH_LIMITS.items()}
    return SearchSettings(method=r.choice(t, p + ("method",), SEARCH_METHODS, d.method),
                          **numbers)


def _parse_sprites(r: _Reader, doc: dict) -> list[SpriteSpec]:
    items = r.tables(doc, ("sprites",))
    if not items:
        raise r.error((), "the scene has no sprites (add a [[sprites]] table)")
    out, seen = [], {}
    for i, t in enumerate(items):
        p = ("sprites", i)
        r.only(t, p, ("id", "start", "start_sprite", "start_frame"))
        sid = r.string(t, p + ("id",), f"sprite{i}")
        if not sid:
            raise r.error(p + ("id",), "must not be empty")
        if sid in seen:
            raise r.error(p + ("id",), f"duplicate sprite id {sid!r} (also sprites[{seen[sid]}])")
        seen[sid] = i
        start = r.vector_key(t, p + ("start",), (2, 3), _REQUIRED)
        if "start_sprite" in t and "start_frame" in t:
            raise r.error(p + ("start_frame",), "give start_sprite or start_frame, not both")
        out.append(SpriteSpec(
            id=sid, start=start[:2], offplane=start[2] if len(start) == 3 else None,
            start_sprite=r.number(t, p + ("start_sprite",), None, lo=0, integer=True),
            start_frame=r.number(t, p + ("start_frame",), None, lo=0, integer=True),
            path=p))
    return out


def _sprite_refs(r, t, p, sprites) -> tuple[int, ...]:
    ids = {s.id: i for i, s in enumerate(sprites)}
    known = ", ".join(ids)
    if "sprite" in t and "sprites" in t:
        raise r.error(p + ("sprites",), "give 'sprite' or 'sprites', not both")
    if "sprite" in t:
        name = r.string(t, p + ("sprite",))
        if name not in ids:
            raise r.error(p + ("sprite",), f"no sprite {name!r} in the scene (sprites: {known})")
        return (ids[name],)
    if "sprites" in t:
        value = t["sprites"]
        if not isinstance(value, list) or not value:
            raise r.error(p + ("sprites",), "must be a non-empty list of sprite ids")
        out = []
        for k, name in enumerate(value):
            if not isinstance(name, str):
                raise r.error(p + ("sprites", k), f"must be a sprite id, got {name!r}")
            if name not in ids:
                raise r.error(p + ("sprites", k),
                              f"no sprite {name!r} in the scene (sprites: {known})")
            if ids[name] in out:
                raise r.error(p + ("sprites", k), f"sprite {name!r} is listed twice")
            out.append(ids[name])
        return tuple(out)
    return tuple(range(len(sprites)))


def _time_interval(r, t, p, duration) -> tuple[float, float]:
    if "time" not in t:
        return (0.0, duration)
    value = t["time"]
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        value = [value, value]
    a, b = r.vector(value, p + ("time",), (2,))
    eps = 1e-9 * max(1.0, duration)
    if a > b:
        raise r.error(p + ("time",), f"time interval [{a:g}, {b:g}] ends before it starts")
    if a < -eps or b > duration + eps:
        raise r.error(p + ("time",), f"time interval [{a:g}, {b:g}] s is outside the "
                                     f"animation (0 to {duration:g} s)")
    return (max(a, 0.0), min(b, duration))


def _frame_ranges(r, value, path) -> list[tuple[int, int]]:
    if not isinstance(value, list) or not value:
        raise r.error(path, "must be a non-empty list of [first, last] ranges or numbers")
    out = []
    for k, item in enumerate(value):
        if isinstance(item, int) and not isinstance(item, bool):
            item = [item, item]
        if (not isinstance(item, list) or len(item) != 2
                or not all(isinstance(x, int) and not isinstance(x, bool) for x in item)):
            raise r.error(path + (k,), f"must be a whole number or [first, last], got {item!r}")
        a, b = item
        if a < 0 or b < a:
            raise r.error(path + (k,), f"range [{a}, {b}] must have 0 <= first <= last")
        out.append((a, b))
    return out


def _parse_constraint(r: _Reader, t: dict, p: tuple, index: int, sprites, duration):
    raw_type = r.string(t, p + ("type",), _REQUIRED)
    ctype = _ALIASES.get(raw_type, raw_type)
    if ctype not in CONSTRAINT_TYPES:
        raise r.error(p + ("type",), f"unknown constraint type {raw_type!r} (known: "
                                     f"{', '.join(CONSTRAINT_TYPES)})")
    r.only(t, p, _COMMON_KEYS + _TYPE_KEYS[ctype])
    refs = _sprite_refs(r, t, p, sprites)
    weight = r.number(t, p + ("weight",), _DEFAULT_WEIGHT[ctype], lo=0)
    time = _time_interval(r, t, p, duration)
    name = r.string(t, p + ("name",), "")
    o: dict = {}

    if ctype == "location":
        if "target" not in t:
            raise r.error(p, "missing key 'target' (a point [u, v] or a sprite id)")
        target = t["target"]
        if isinstance(target, str):
            try:
                leader = [s.id for s in sprites].index(target)
            except ValueError:
                raise r.error(p + ("target",), f"no sprite {target!r} in the scene "
                                               f"(sprites: {', '.join(s.id for s in sprites)})"
                              ) from None
            if leader in refs:
                if len(refs) == 1:
                    raise r.error(p + ("target",), f"sprite {target!r} cannot follow itself")
                refs = tuple(i for i in refs if i != leader)
            o["target_sprite"] = leader
            o["offset"] = r.vector_key(t, p + ("offset",), (2,), (0.0, 0.0))
        else:
            o["target"] = r.vector(target, p + ("target",))
            if "offset" in t:
                raise r.error(p + ("offset",), "'offset' applies only when the target is a "
                                               "sprite")
        o["cap"] = r.number(t, p + ("cap",), None, lo=0, lo_open=True)
    elif ctype == "path":
        curve = r.choice(t, p + ("curve",), CURVES, "polyline")
        pts = r.points(t, p + ("points",))
        if len(pts) < 2:
            raise r.error(p + ("points",), f"a path needs at least 2 points, got {len(pts)}")
        if curve == "bezier" and (len(pts) - 1) % 3:
            raise r.error(p + ("points",), f"a bezier path needs 3m+1 points (P0 C1 C2 P1 "
                                           f"C3 C4 P2 ...), got {len(pts)}")
        if all(q == pts[0] for q in pts):
            raise r.error(p + ("points",), "all points of the path coincide")
        o["points"] = pts
        o["curve"] = curve
        if "times" in t:
            if "timing" in t and t["timing"] != "keyframes":
                raise r.error(p + ("timing",), "'times' sets keyframe timing; drop "
                                               "'timing' or set it to \"keyframes\"")
            times = t["times"]
            if not isinstance(times, list):
                raise r.error(p + ("times",), "must be a list of arrival times (seconds)")
            times = r.vector(times, p + ("times",), (len(times),)) if times else ()
            keys = on_curve_count(len(pts), curve)
            if len(times) != keys:
                raise r.error(p + ("times",), f"needs one time per keyframe point ({keys}), "
                                              f"got {len(times)}")
            for k in range(len(times)):
                if not (time[0] - 1e-9 <= times[k] <= time[1] + 1e-9):
                    raise r.error(p + ("times", k), f"time {times[k]:g} s is outside the "
                                                    f"constraint's interval [{time[0]:g}, "
                                                    f"{time[1]:g}] s")
                if k and times[k] < times[k - 1]:
                    raise r.error(p + ("times", k), "times must not decrease")
            o["timing"] = "keyframes"
            o["times"] = tuple(times)
        else:
            o["timing"] = r.choice(t, p + ("timing",), ("none", "even"), "none")
            if o["timing"] == "even" and time[1] <= time[0]:
                raise r.error(p + ("time",), "an even-pace path needs a time interval of "
                                             "non-zero length")
        o["heading_weight"] = r.number(t, p + ("heading_weight",), 1.0, lo=0)
        o["progress_weight"] = r.number(t, p + ("progress_weight",), 0.5, lo=0)
    elif ctype == "anti-collision":
        if len(refs) < 2:
            raise r.error(p + ("sprites",) if "sprites" in t else p,
                          "anti-collision needs at least 2 sprites")
        o["min_distance"] = r.number(t, p + ("min_distance",), None, lo=0, lo_open=True)
    elif ctype == "frame":
        if not any(k in t for k in ("frames", "indices", "runs")):
            raise r.error(p, "give the allowed poses as 'frames' (source frame ranges), "
                             "'indices' (bundle sprite ranges) or 'runs'")
        for key in ("frames", "indices", "runs"):
            if key in t:
                o[key] = _frame_ranges(r, t[key], p + (key,))
    elif ctype == "area":
        if ("polygon" in t) == ("mask" in t):
            raise r.error(p, "give exactly one of 'polygon' or 'mask'")
        if "polygon" in t:
            poly = r.points(t, p + ("polygon",))
            if len(poly) < 3:
                raise r.error(p + ("polygon",), f"a polygon needs at least 3 points, got "
                                                f"{len(poly)}")
            if _polygon_is_degenerate(poly):
                raise r.error(p + ("polygon",), "the polygon has no area (its points lie on "
                                                "one line); no sprite could stay inside it")
            o["polygon"] = poly
            if "extent" in t:
                raise r.error(p + ("extent",), "'extent' applies only to a mask image")
        else:
            o["mask"] = r.string(t, p + ("mask",))
            ext = r.vector_key(t, p + ("extent",), (4,))
            if ext is not None and not (ext[2] > ext[0] and ext[3] > ext[1]):
                raise r.error(p + ("extent",), "must be [u0, v0, u1, v1] with u1 > u0 and "
                                               "v1 > v0")
            o["extent"] = ext
    elif ctype == "velocity":
        if ("heading" in t) == ("direction" in t):
            raise r.error(p, "give exactly one of 'heading' (degrees) or 'direction' [u, v]")
        if "heading" in t:
            o["angle"] = math.radians(r.number(t, p + ("heading",), _REQUIRED))
        else:
            du, dv = r.vector_key(t, p + ("direction",), (2,), _REQUIRED)
            if du == 0 and dv == 0:
                raise r.error(p + ("direction",), "the direction is the zero vector")
            o["angle"] = math.atan2(dv, du)
    elif ctype == "backward":
        o["reverse_cost"] = r.number(t, p + ("reverse_cost",), 2.0, lo=0)
    return ConstraintSpec(index=index, type=ctype, sprites=refs, weight=weight, time=time,
                          options=o, name=name, path=p)
