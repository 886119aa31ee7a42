"""How well a bundle steers, measured through the public :class:`World` API.

``vsprite inspect BUNDLE --quality`` prints this report; tests pin its figures.
Every measurement plays sprites in a :class:`World` exactly as a game would (the
default settings unless told otherwise) and compares with the footage itself,
read from the bundle's runs:

- **repetition**: the share of sprites, each held on one of 16 goal directions,
  whose last ``window`` steps replay an exact cycle (some period ``p`` with
  ``sprite[t] == sprite[t + p]`` all through the window, ``p <= window / 2``);
  and, stricter, the share of steps that are part of a short clip played
  ``REPLAY_COPIES`` times in a row (:func:`replays`), which a loop that plays
  a while and then breaks shows and the first figure does not, with the clips'
  median period (11 steps on the default fish, about one tail beat; 8 on
  vtest.avi, about one stride): the walk plays one cycle of the creature's own
  periodic motion again;
- **heading error**: per goal direction, the median angle between the goal and
  the step's displacement; and whether the footage itself *holds* that heading
  (:func:`footage_coverage`): a creature filmed only while passing through a
  heading, mid-turn, cannot be played holding it without replaying those few
  frames, so the report marks such goals and the targets apply where it holds;
- **turn latency**: steps from a goal change of 90 or 180 degrees until the
  displacement heads within 20 degrees of the new goal (median), against the
  footage's quick turns (see :func:`footage_turn_steps`);
- **jitter and pops**: the mean change of heading per step and the share of
  steps whose heading changes by more than 30 degrees, while steering, against
  consecutive frames of the footage; and the share of transitions that jump
  (are not the footage's own next frame);
- **identity**: on bundles that record individuals, the share of the played
  transitions (of the repetition run) that show another individual than the
  step before, in the world's identity mode and in each mode; and how many
  individuals can stand alone as characters (``vsprite.sim._identity``);
- **pointer reach**: mouse sprites sent to random points of the playable area
  (the tank less half a body at each wall), points near every wall included:
  the share that ends up (the median over its last 60 steps) within one body
  length.

The repetition, heading and jitter runs use a tank so large that no wall is
felt, so that they measure the tables and the choice rule alone.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from ._identity import IDENTITY_MODES, identity_graph, identity_switches

#: Goal directions the report steers at: the 8 compass ones and the 8 half-way.
GOALS_DEG = QUALITY_GOALS_DEG = tuple(22.5 * k for k in range(16))
POP_DEG = 30.0          # a heading change above this in one step is a pop
TURN_TOLERANCE_DEG = 20.0
#: A replay: the same clip of at most ``REPLAY_MAX_STEPS`` tiles played
#: ``REPLAY_COPIES`` times in a row (the footage itself never replays a frame).
REPLAY_COPIES = 3
REPLAY_MAX_STEPS = 40
#: The footage holds a goal heading when it shows the creature heading within
#: ``HOLD_DEG`` of it, in stretches of a run (consecutive moving frames) of at
#: least ``HOLD_SECONDS`` and ``HOLD_FRAMES`` frames, for at least two such
#: stretches' length in all: one short stretch cannot be played for long without
#: replaying it. Measured over 160 goals of 10 bundles (fish tanks of 8 and 16
#: headings, vtest.avi, a synthetic crowd), each of the 112 goals it holds was
#: steered to within 5 degrees; of those that miss, the closest to a hold had one
#: stretch of 9 frames (vtest.avi at 247.5 degrees: 13.5 degrees off). The fish
#: of 8 compass headings passes its half-way goals in at most 6 frames.
HOLD_DEG = 5.0
HOLD_SECONDS = 0.25
HOLD_FRAMES = 5


@dataclass
class QualityReport:
    """Figures of :func:`measure` (angles in degrees, latencies in steps)."""

    sprites: int
    fps: float
    window: int
    cycle_share: float                      # share of sprites replaying an exact cycle
    cycle_periods: list[int]                # the periods found (one per cycling sprite)
    replay_share: float                     # share of steps inside a replayed clip
    replay_period: float | None             # median period of the replayed clips, steps
    goals_deg: list[float]
    heading_error_deg: list[float]          # median per goal
    heading_error_compass_deg: float        # median over the compass goals
    heading_error_halfway_deg: float        # median over the half-way goals
    heading_swing_deg: float                # median per-goal 90%-10% spread of the error
    footage_hold_s: list[float]             # per goal: seconds of footage holding it
    goal_held: list[bool]                   # per goal: the footage holds it (HOLD_*)
    heading_error_held_max_deg: float | None  # the worst goal the footage holds
    turn_steps: dict[str, float]            # "90", "180": median played latency
    footage_turn_steps: dict[str, float | None]
    jitter_deg: float                       # mean |heading change| per step, played
    footage_jitter_deg: float
    pops: float                             # share of steps turning > POP_DEG
    footage_pops: float
    jump_share: float                       # transitions that are not the footage's next frame
    mean_transition_cost: float             # of the chosen transitions, in units of sigma
    pointer_reach: float                    # share of pointer targets reached
    pointer_points: int
    pointer_misses: list[list[float]] = field(default_factory=list)
    temperature: float = 0.0
    novelty: float | None = None
    identity: str = "free"                  # the identity mode measured
    individuals: int = 0                    # distinct individuals the bundle records
    stand_alone: int = 0                    # of them, those that can stand alone
    identity_switches: float | None = None  # share of transitions switching individual
    identity_switches_by_mode: dict[str, float] = field(default_factory=dict)

    def as_dict(self) -> dict:
        return asdict(self)


def _angle_deg(vec: np.ndarray) -> np.ndarray:
    return np.degrees(np.arctan2(vec[..., 1], vec[..., 0]))


def _wrap_deg(angle):
    return (np.asarray(angle) + 180.0) % 360.0 - 180.0


def replays(sequence: np.ndarray, max_steps: int = REPLAY_MAX_STEPS,
            copies: int = REPLAY_COPIES) -> tuple[float, list[int]]:
    """The share of ``sequence`` that lies inside a clip of ``p <= max_steps``
    entries played ``copies`` times in a row (``sequence[t:t + copies * p]``
    with period ``p``), and the period of each such stretch (the shortest)."""
    seq = np.asarray(sequence)
    n = len(seq)
    inside = np.zeros(n, bool)
    periods = []
    for p in range(1, min(max_steps, n // copies) + 1):
        # same[t]: seq[t] == seq[t + p]; a run of (copies - 1) * p of them in a
        # row is `copies` copies of the clip that starts there.
        same = np.r_[0, (seq[p:] == seq[:-p]).astype(np.int8), 0]
        edges = np.flatnonzero(np.diff(same)).reshape(-1, 2)
        for a, b in edges[edges[:, 1] - edges[:, 0] >= (copies - 1) * p]:
            if not inside[a:b + p].all():
                periods.append(p)
            inside[a:b + p] = True
    return (float(inside.mean()) if n else 0.0), periods


def exact_period(sequence: np.ndarray, max_period: int | None = None) -> int:
    """The smallest ``p`` with ``sequence[t] == sequence[t + p]`` for every ``t``
    (``p <= max_period``, default half the length), or 0 when none."""
    seq = np.asarray(sequence)
    n = len(seq)
    max_period = n // 2 if max_period is None else max_period
    for p in range(1, max_period + 1):
        if np.array_equal(seq[p:], seq[:-p]):
            return p
    return 0


def _wide_world(bundle, seed, settings):
    """A world whose tank no sprite reaches in a report run (walls off)."""
    from ._world import World

    world = World(bundle, seed=seed, **settings)
    reach = 1e6
    world.set_bounds(((-reach,) * 3, (reach,) * 3), wall_margin=0.0)
    return world


def _moving(step: np.ndarray, speed_floor: float) -> np.ndarray:
    return np.hypot(step[..., 0], step[..., 1]) > speed_floor


def footage_motion(bundle) -> dict:
    """Jitter (mean |heading change| per frame, degrees) and pop share of the
    footage: consecutive frames of the same run, both moving."""
    vel = np.asarray(bundle.velocity, np.float64)
    run = np.asarray(bundle.run)
    floor = _speed_floor(bundle)
    pair = (run[1:] == run[:-1]) & _moving(vel[1:], floor) & _moving(vel[:-1], floor)
    change = np.abs(_wrap_deg(_angle_deg(vel[1:]) - _angle_deg(vel[:-1])))[pair]
    if change.size == 0:
        return {"jitter_deg": float("nan"), "pops": float("nan")}
    return {"jitter_deg": float(change.mean()), "pops": float((change > POP_DEG).mean())}


def footage_coverage(bundle, goals_deg=GOALS_DEG) -> tuple[list[float], list[bool]]:
    """Per goal direction, the footage's seconds of holding it (consecutive moving
    frames of one run heading within ``HOLD_DEG``, counted in stretches of at
    least ``HOLD_SECONDS`` and ``HOLD_FRAMES``), and whether that is a hold: two
    such stretches' length or more."""
    vel = np.asarray(bundle.velocity, np.float64)
    run = np.asarray(bundle.run)
    moving = _moving(vel, _speed_floor(bundle))
    heading = _angle_deg(vel)
    fps = float(bundle.fps)
    same_run = np.r_[False, run[1:] == run[:-1]]
    shortest = max(HOLD_FRAMES, int(math.ceil(HOLD_SECONDS * fps - 1e-9)))
    held_s, held = [], []
    for goal in goals_deg:
        near = moving & (np.abs(_wrap_deg(heading - goal)) <= HOLD_DEG)
        starts = near & ~(same_run & np.r_[False, near[:-1]])
        lengths = np.bincount(np.cumsum(starts)[near]) if near.any() else np.zeros(1, np.int64)
        in_holds = int(lengths[lengths >= shortest].sum())
        held_s.append(in_holds / fps)
        held.append(in_holds >= 2 * shortest)
    return held_s, held


def _speed_floor(bundle) -> float:
    speed = np.linalg.norm(np.asarray(bundle.velocity, np.float64), axis=1)
    return max(float(bundle.meta.get("still_speed", 0.0)), 0.1 * float(np.percentile(speed, 90)))


def footage_turn_steps(bundle, turn_deg: float, quantile: float = 0.25) -> float | None:
    """How fast the footage's creature turns by ``turn_deg``: for every frame, the
    fewest frames after it at which the run's heading (unwrapped, moving frames
    only) has changed by ``turn_deg - TURN_TOLERANCE_DEG`` or more; the
    ``quantile`` of these over all frames whose run contains such a turn (the
    creature's quick turns, not its idle drifts). None: no run turns that far."""
    vel = np.asarray(bundle.velocity, np.float64)
    run = np.asarray(bundle.run)
    need = math.radians(turn_deg - TURN_TOLERANCE_DEG)
    floor = _speed_floor(bundle)
    latencies = []
    order = np.argsort(run, kind="stable")
    cuts = np.flatnonzero(np.diff(run[order])) + 1
    for rows in np.split(order, cuts):
        v = vel[rows]
        v = v[_moving(v, floor)]
        if len(v) < 3:
            continue
        h = np.unwrap(np.arctan2(v[:, 1], v[:, 0]))
        latencies.extend(_first_turns(h, need).tolist())
    if not latencies:
        return None
    return float(np.quantile(latencies, quantile))


def _first_turns(h: np.ndarray, need: float) -> np.ndarray:
    """For every start ``t``, the fewest steps ``k`` with ``|h[t + k] - h[t]| >=
    need``, for the starts that have one. ``O(n log n)``: binary lifting over
    range maxima and minima of ``h`` (``hi[k][i] = max h[i : i + 2**k]``)."""
    n = len(h)
    if n < 2:
        return np.zeros(0, np.int64)
    hi, lo = [h], [h]
    while (1 << len(hi)) <= n:
        half = 1 << (len(hi) - 1)
        hi.append(np.maximum(hi[-1][:-half], hi[-1][half:]))
        lo.append(np.minimum(lo[-1][:-half], lo[-1][half:]))
    start = np.arange(n - 1)
    up, down = h[:-1] + need, h[:-1] - need
    pos = start + 1                 # every frame before pos stays within need of h[t]
    for k in range(len(hi) - 1, -1, -1):
        width = 1 << k
        ok = pos + width <= n
        idx = np.where(ok, pos, 0)
        ok &= (hi[k][np.minimum(idx, len(hi[k]) - 1)] < up) & \
              (lo[k][np.minimum(idx, len(lo[k]) - 1)] > down)
        pos = np.where(ok, pos + width, pos)
    found = pos < n
    return (pos - start)[found]


def _steer_run(bundle, seed, settings, goals_rad, per_goal, warmup, window):
    """Scripted sprites on fixed goals in a wall-less tank: the sprites shown and
    the displacements over the last ``window`` steps, plus the transition record."""
    world = _wide_world(bundle, seed, settings)
    goal = np.repeat(goals_rad, per_goal)
    ids = world.add(len(goal), position=np.zeros((len(goal), 3)), controller="scripted")
    world.set_goal(ids, goal)
    world.step(warmup)
    shown = np.empty((window, len(ids)), np.int64)
    came = np.empty((window, len(ids)), np.int64)
    moved = np.empty((window, len(ids), 2), np.float64)
    cost = np.empty((window, len(ids)), np.float64)
    jump = np.empty((window, len(ids)), bool)
    run = np.asarray(bundle.run)
    n_tiles = len(run)
    for t in range(window):
        world.step(1)
        came_from, went_to, c = world.last_transitions
        shown[t] = went_to
        came[t] = came_from
        cost[t] = c
        nxt = np.minimum(came_from + 1, n_tiles - 1)
        jump[t] = ~((went_to == came_from + 1) & (run[nxt] == run[came_from]))
        moved[t] = world.to_plane(world.position) - world.to_plane(world.previous_position)
    return goal, shown, moved, cost, jump, came


def _turn_latency(bundle, seed, settings, turn_deg, starts=4, warmup=150, limit=200):
    world = _wide_world(bundle, seed, settings)
    first = np.radians(np.repeat(np.arange(8) * 45.0, starts))
    ids = world.add(len(first), position=np.zeros((len(first), 3)), controller="scripted")
    world.set_goal(ids, first)
    world.step(warmup)
    second = first + math.radians(turn_deg)
    world.set_goal(ids, second)
    done = np.full(len(ids), limit, np.float64)
    floor = _speed_floor(bundle)
    for t in range(1, limit + 1):
        world.step(1)
        step = world.to_plane(world.position) - world.to_plane(world.previous_position)
        err = np.abs(_wrap_deg(_angle_deg(step) - np.degrees(second)))
        hit = (err <= TURN_TOLERANCE_DEG) & _moving(step, floor) & (done == limit)
        done[hit] = t
        if (done < limit).all():
            break
    return float(np.median(done))


def pointer_points(world, count: int = 20, seed: int = 0) -> np.ndarray:
    """``count`` plane points of the playable area: one near each wall and each
    corner first (a quarter body inside the area's edge), the rest at random."""
    lo, hi = world.playable_box()
    rng = np.random.default_rng(seed)
    inset = 0.25 * world.body_size
    a, b = lo + inset, hi - inset
    mid = 0.5 * (lo + hi)
    fixed = [(a[0], mid[1]), (b[0], mid[1]), (mid[0], a[1]), (mid[0], b[1]),
             (a[0], a[1]), (b[0], a[1]), (a[0], b[1]), (b[0], b[1])]
    rest = rng.uniform(a, b, size=(max(count - len(fixed), 0), 2))
    return np.concatenate([np.array(fixed[:count], np.float64), rest])


def pointer_reach(bundle, seed=0, settings=None, count=20, limit=None):
    """Share of pointer targets (``pointer_points``) that a mouse sprite, starting
    in the tank's middle, comes within one body length of; and the misses."""
    from ._world import World

    settings = settings or {}
    world = World(bundle, seed=seed, **settings)
    points = pointer_points(world, count, seed)
    lo, hi = world.playable_box()
    if limit is None:
        # Long enough to cross the tank twice at a slow sprite's speed.
        limit = int(4 * np.linalg.norm(hi - lo) / max(0.5 * world.typical_speed, 1e-6)) + 100
    reached, misses = 0, []
    for k, target in enumerate(points):
        w = World(bundle, seed=seed + k, **settings)
        i = w.add(1, controller="mouse")
        w.set_position(i, w.from_plane(0.5 * (lo + hi), like=w.position[0]))
        w.set_pointer(w.from_plane(target, like=w.position[0]))
        # Reached: it stays there, not just swims past (the median distance
        # over the last `settle` steps).
        settle = 60
        w.step(max(limit - settle, 0))
        dist = []
        for _ in range(settle):
            w.step(1)
            dist.append(float(np.linalg.norm(w.to_plane(w.position[0]) - target)))
        best = float(np.median(dist))
        if best <= w.body_size:
            reached += 1
        else:
            misses.append([round(float(target[0]), 1), round(float(target[1]), 1),
                           round(best / w.body_size, 2)])
    return reached / len(points), len(points), misses


def measure(bundle, seed: int = 0, per_goal: int = 8, warmup: int = 200, window: int = 300,
            pointer_count: int = 20, **settings) -> QualityReport:
    """The quality report of ``bundle`` (see module); ``settings`` go to :class:`World`
    (``temperature=``, ``novelty=`` ...)."""
    goals = np.radians(np.array(GOALS_DEG))
    goal, shown, moved, cost, jump, came = _steer_run(bundle, seed, settings, goals, per_goal,
                                                      warmup, window)
    periods = [exact_period(shown[:, k]) for k in range(shown.shape[1])]
    replayed = [replays(shown[:, k]) for k in range(shown.shape[1])]
    replay_periods = [p for _, found in replayed for p in found]
    cycling = [p for p in periods if p]
    floor = _speed_floor(bundle)
    moving = _moving(moved, floor)
    err = np.abs(_wrap_deg(_angle_deg(moved) - np.degrees(goal)[None, :]))
    per_goal_err, swing = [], []
    for g in range(len(goals)):
        cols = slice(g * per_goal, (g + 1) * per_goal)
        e = err[:, cols][moving[:, cols]]
        per_goal_err.append(float(np.median(e)) if e.size else 180.0)
        swing.append(float(np.percentile(e, 90) - np.percentile(e, 10)) if e.size else 180.0)
    hold_s, held = footage_coverage(bundle)
    held_err = [e for e, h in zip(per_goal_err, held) if h]
    change = np.abs(_wrap_deg(_angle_deg(moved[1:]) - _angle_deg(moved[:-1])))
    both = moving[1:] & moving[:-1]
    change = change[both]
    foot = footage_motion(bundle)
    reach, n_points, misses = pointer_reach(bundle, seed, settings, pointer_count)
    from ._world import World

    probe = World(bundle, **settings)
    ident = identity_graph(bundle, probe.identity)
    switches, by_mode = None, {}
    if ident.individuals >= 2:
        switches = float(identity_switches(bundle, came, shown).mean())
        for mode in IDENTITY_MODES:
            if mode == probe.identity:
                by_mode[mode] = switches
                continue
            other = dict(settings, identity=mode)
            _, to, _, _, _, frm = _steer_run(bundle, seed, other, goals, max(per_goal // 2, 1),
                                             warmup, window)
            by_mode[mode] = float(identity_switches(bundle, frm, to).mean())
    return QualityReport(
        sprites=len(bundle.velocity), fps=float(bundle.fps), window=window,
        cycle_share=len(cycling) / len(periods), cycle_periods=sorted(cycling),
        replay_share=float(np.mean([share for share, _ in replayed])),
        replay_period=float(np.median(replay_periods)) if replay_periods else None,
        goals_deg=list(GOALS_DEG), heading_error_deg=[round(e, 2) for e in per_goal_err],
        heading_error_compass_deg=float(np.median(per_goal_err[0::2])),
        heading_error_halfway_deg=float(np.median(per_goal_err[1::2])),
        heading_swing_deg=float(np.median(swing)),
        footage_hold_s=[round(h, 3) for h in hold_s], goal_held=held,
        heading_error_held_max_deg=float(max(held_err)) if held_err else None,
        turn_steps={str(a): _turn_latency(bundle, seed, settings, a) for a in (90, 180)},
        footage_turn_steps={str(a): footage_turn_steps(bundle, a) for a in (90, 180)},
        jitter_deg=float(change.mean()) if change.size else float("nan"),
        footage_jitter_deg=foot["jitter_deg"],
        pops=float((change > POP_DEG).mean()) if change.size else float("nan"),
        footage_pops=foot["pops"],
        jump_share=float(jump.mean()),
        mean_transition_cost=float(cost.mean() / max(bundle.sigma, 1e-12)),
        pointer_reach=reach, pointer_points=n_points, pointer_misses=misses,
        temperature=probe.temperature, novelty=getattr(probe, "novelty", None),
        identity=probe.identity, individuals=ident.individuals, stand_alone=ident.stand_alone,
        identity_switches=switches, identity_switches_by_mode=by_mode,
    )


def format_report(report: QualityReport) -> str:
    """The report as the lines ``vsprite inspect --quality`` prints."""
    r = report

    def ratio(a, b):
        return f" ({a / b:.2f}x)" if b and b == b and b > 0 else ""

    foot90, foot180 = r.footage_turn_steps["90"], r.footage_turn_steps["180"]
    errs = " ".join(f"{g:g}:{e:.1f}" + ("" if h else "*")
                    for g, e, h in zip(r.goals_deg, r.heading_error_deg, r.goal_held))
    lines = [
        f"quality      {r.sprites} sprites at {r.fps:g} fps, temperature {r.temperature:g}"
        + (f", novelty {r.novelty:g}" if r.novelty is not None else ""),
        f"  repetition   {100 * r.cycle_share:.0f}% of steered sprites replay an exact "
        f"cycle over {r.window} steps"
        + (f" (periods {min(r.cycle_periods)}..{max(r.cycle_periods)})" if r.cycle_periods
           else "")
        + f"; {100 * r.replay_share:.0f}% of steps replay a clip of up to {REPLAY_MAX_STEPS} "
        f"steps {REPLAY_COPIES} times in a row"
        + (f" (median period {r.replay_period:g} steps)" if r.replay_period else ""),
        f"  heading      median error {r.heading_error_compass_deg:.1f} deg at compass goals, "
        f"{r.heading_error_halfway_deg:.1f} deg half-way; swing {r.heading_swing_deg:.1f} deg",
        f"               per goal (deg:err) {errs}",
        _coverage_line(r),
        f"  turns        90 deg in {r.turn_steps['90']:g} steps"
        + (f" (footage {foot90:g}{ratio(r.turn_steps['90'], foot90)})" if foot90 else "")
        + f", 180 deg in {r.turn_steps['180']:g}"
        + (f" (footage {foot180:g}{ratio(r.turn_steps['180'], foot180)})" if foot180 else ""),
        f"  smoothness   jitter {r.jitter_deg:.2f} deg/step (footage {r.footage_jitter_deg:.2f}"
        f"{ratio(r.jitter_deg, r.footage_jitter_deg)}), pops {100 * r.pops:.2f}% "
        f"(footage {100 * r.footage_pops:.2f}%), jumps {100 * r.jump_share:.1f}% of "
        f"transitions, mean cost {r.mean_transition_cost:.2f} sigma",
        f"  pointer      {r.pointer_points * r.pointer_reach:.0f}/{r.pointer_points} targets "
        f"reached within one body length",
        _identity_line(r),
    ]
    return "\n".join(lines)


def _coverage_line(r: QualityReport) -> str:
    n_held = sum(r.goal_held)
    worst = (f"; worst held goal {r.heading_error_held_max_deg:.1f} deg"
             if r.heading_error_held_max_deg is not None else "")
    line = (f"               the footage holds {n_held} of {len(r.goals_deg)} goal headings "
            f"(within {HOLD_DEG:g} deg, twice for {HOLD_SECONDS:g} s or more){worst}")
    if n_held < len(r.goals_deg):
        line += ("\n               * not held: the footage only passes these headings, or holds them "
                 "once (film it swimming them; steered there, it alternates between the nearest "
                 "held ones)")
    return line


def _identity_line(r: QualityReport) -> str:
    if r.individuals == 0:
        return "  identity     the bundle records no individuals (one creature)"
    if r.individuals < 2 or r.identity_switches is None:
        return (f"  identity     one individual ({r.stand_alone} can stand alone as a character); "
                f"no switches possible")
    others = ", ".join(f"{m} {100 * v:.1f}%" for m, v in r.identity_switches_by_mode.items())
    return (f"  identity     {r.individuals} individuals, {r.stand_alone} can stand alone as "
            f"characters; {100 * r.identity_switches:.1f}% of transitions switch individual "
            f"in mode {r.identity} (by mode: {others})")
