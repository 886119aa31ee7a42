"""Controller modes, flocking roles and settings, and the keyboard mapping."""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from ..errors import VspriteError
from . import _contract as K


class Controller(IntEnum):
    """What sets a sprite's goal direction (one value per sprite).

    ``FREE``: no goal, the sprite plays the free-play table. ``KEYBOARD``: the
    direction of the pressed keys (:meth:`World.set_keys`). ``MOUSE``: towards the
    pointer (:meth:`World.set_pointer`), idling near it. ``FLOCK``: Reynolds
    flocking (:meth:`World.set_flocking`). ``SCRIPTED``: a goal per sprite set from
    Python (:meth:`World.set_goal`).
    """

    FREE = K.MODE_FREE
    KEYBOARD = K.MODE_KEYBOARD
    MOUSE = K.MODE_MOUSE
    FLOCK = K.MODE_FLOCK
    SCRIPTED = K.MODE_SCRIPTED

    @classmethod
    def parse(cls, value) -> "Controller":
        """A :class:`Controller` from itself, its value or its name (any case)."""
        if isinstance(value, str):
            try:
                return cls[value.strip().upper()]
            except KeyError:
                names = ", ".join(m.name.lower() for m in cls)
                raise VspriteError(f"unknown controller {value!r} (choose from {names})") from None
        try:
            return cls(int(value))
        except (ValueError, TypeError):
            raise VspriteError(f"unknown controller {value!r}") from None


class Role(IntEnum):
    """Flocking role: prey flee predators; predators chase the nearest prey.

    With no predator in the world every sprite is an ordinary flock member.
    """

    PREY = K.ROLE_PREY
    PREDATOR = K.ROLE_PREDATOR

    @classmethod
    def parse(cls, value) -> "Role":
        if isinstance(value, str):
            try:
                return cls[value.strip().upper()]
            except KeyError:
                raise VspriteError(f"unknown role {value!r} (choose from prey, predator)") from None
        try:
            return cls(int(value))
        except (ValueError, TypeError):
            raise VspriteError(f"unknown role {value!r}") from None


@dataclass
class FlockSettings:
    """Reynolds flocking parameters, in world units (lengths) and goal weights.

    Each weight multiplies a term whose size is at most about 1, and the summed
    goal is clipped to length 1; a goal shorter than the world's ``goal_epsilon``
    means free play (an isolated sprite wanders on the free-play table).

    Attributes
    ----------
    neighbour_radius : float
        Sprites closer than this count as neighbours (alignment, cohesion).
    separation_radius : float
        Neighbours closer than this push the sprite away, harder the closer.
    separation, alignment, cohesion : float
        Weights of the three Reynolds terms.
    fear_radius : float
        Prey flee predators closer than this.
    hunt_radius : float
        Predators chase the nearest prey closer than this.
    flee, chase : float
        Weights of the flee and chase terms.
    every : int
        Each sprite's flocking goal is recomputed every ``every`` steps (staggered
        across sprites, so each step does ``1/every`` of the work) and held in
        between: a reaction time of up to ``every`` frames, which keeps large
        schools cheap. 1 recomputes every goal at every step.
    species : {"mix", "apart"}
        In a world of several bundles: ``"mix"`` (default) flocks all species
        together; ``"apart"`` makes each sprite align and cohere with its own
        species only (separation still keeps it off every other sprite), so
        each species schools on its own.
    """

    neighbour_radius: float
    separation_radius: float
    separation: float = 3.0
    alignment: float = 1.0
    cohesion: float = 0.5
    fear_radius: float = 0.0
    hunt_radius: float = 0.0
    flee: float = 1.5
    chase: float = 2.0
    every: int = 2
    species: str = "mix"

    @classmethod
    def for_size(cls, body: float) -> "FlockSettings":
        """Defaults for creatures ``body`` world units long (the billboard width)."""
        return cls(neighbour_radius=4.0 * body, separation_radius=2.0 * body,
                   fear_radius=3.0 * body, hunt_radius=10.0 * body)

    def check(self) -> None:
        for name in ("neighbour_radius", "separation_radius", "separation", "alignment",
                     "cohesion", "fear_radius", "hunt_radius", "flee", "chase", "every"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise VspriteError(f"flocking setting {name} = {value!r} must be finite and >= 0")
        if self.neighbour_radius <= 0:
            raise VspriteError("flocking setting neighbour_radius must be > 0")
        if self.species not in ("mix", "apart"):
            raise VspriteError(f"flocking setting species = {self.species!r} must be 'mix' "
                               "or 'apart'")
        if int(self.every) != self.every or not 1 <= self.every <= 63:
            raise VspriteError(f"flocking setting every = {self.every!r} must be an integer "
                               "from 1 to 63")


# glfw key codes, so callers can pass them without this module importing glfw.
_GLFW_KEYS = {262: "right", 263: "left", 264: "down", 265: "up",
              68: "d", 65: "a", 83: "s", 87: "w"}
_KEY_DIRECTION = {"right": (1, 0), "d": (1, 0), "left": (-1, 0), "a": (-1, 0),
                  "up": (0, 1), "w": (0, 1), "down": (0, -1), "s": (0, -1)}


def keys_to_goal(pressed) -> np.ndarray | None:
    """Goal direction of a set of pressed keys.

    Parameters
    ----------
    pressed : iterable of str or int
        Key names (``"right"``, ``"left"``, ``"up"``, ``"down"``, ``"w"``, ``"a"``,
        ``"s"``, ``"d"``, any case) or glfw key codes. Other keys are ignored.

    Returns
    -------
    ndarray of shape (2,) or None
        A unit vector in the motion plane (x right, y up) pointing to one of the 8
        compass directions, or ``None`` (free play) when no direction key is held
        or opposite keys cancel.
    """
    du = dv = 0
    seen = set()
    for key in pressed:
        name = _GLFW_KEYS.get(key) if isinstance(key, (int, np.integer)) else str(key).lower()
        direction = _KEY_DIRECTION.get(name)
        if direction is None or name in seen:
            continue
        seen.add(name)
        # Arrow and WASD keys for the same direction count once.
        twin = {"right": "d", "d": "right", "left": "a", "a": "left",
                "up": "w", "w": "up", "down": "s", "s": "down"}[name]
        if twin in seen:
            continue
        du += direction[0]
        dv += direction[1]
    if du == 0 and dv == 0:
        return None
    goal = np.array([np.sign(du), np.sign(dv)], np.float64)
    return goal / np.linalg.norm(goal)
