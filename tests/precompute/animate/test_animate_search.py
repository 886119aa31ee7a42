"""The searches on real bundles: path following, timing, poses, collisions, determinism."""

from __future__ import annotations

import numpy as np
import pytest

from vsprite.precompute.animate import (build_problem, load_scene, plan_scene, random_walks)
from vsprite.precompute.animate._terms import CollisionTerm, FrameTerm, PathTerm, TimedPathTerm


def _plan(scene_file, bundle, text, **overrides):
    scene = load_scene(scene_file(text))
    problem = build_problem(scene, bundle)
    return problem, plan_scene(scene, bundle, problem=problem, progress=False, **overrides)


def _follow_path_scene(bundle, body, seconds=None):
    """An S-shaped Catmull-Rom path of about 9 body lengths, untimed, with time to
    swim it at the bundle's median speed plus 40 %."""
    speed = float(np.median(np.hypot(*bundle.velocity.T))) * bundle.fps   # units / s
    duration = seconds or round(1.4 * 9.3 * body / speed, 1)
    return f"""
    units = "body"
    [output]
    duration = {duration}
    [search]
    beam_width = 100
    iterations = 600
    seed = 4
    [[sprites]]
    id = "fish"
    start = [0, 0]
    [[constraints]]
    type = "path"
    curve = "catmull-rom"
    points = [[0, 0], [2, 1], [4, 0], [6, -1], [8, 0]]
    """


def _path_following(scene_file, bundle):
    problem = build_problem(load_scene(scene_file(_follow_path_scene(bundle, 1.0))), bundle)
    text = _follow_path_scene(bundle, problem.body)
    problem, plan = _plan(scene_file, bundle, text)
    term = next(t for t in problem.terms if isinstance(t, PathTerm))
    distance = term.curve.distance(plan.positions[0]) / problem.body
    reached = term.curve.nearest_s(plan.positions[0]).max() / term.curve.length
    return distance.mean(), reached, problem.body


def test_path_following_on_the_default_fish(scene_file, default_bundle):
    mean, reached, body = _path_following(scene_file, default_bundle)
    print(f"default fish: mean distance from the path {mean:.3f} body lengths "
          f"(body length {body:.1f} world units), reached {reached:.0%} of the path")
    assert reached >= 0.95
    assert mean <= 0.5


def test_path_following_on_a_synthetic_fish(scene_file, swim_bundle):
    mean, reached, _ = _path_following(scene_file, swim_bundle)
    assert reached >= 0.95
    assert mean <= 0.5


CROSSING = """
units = "body"
[output]
duration = 6.0
[search]
beam_width = 100
iterations = 1000
seed = 0
[[sprites]]
id = "a"
start = [0, 0]
[[sprites]]
id = "b"
start = [12, 0]
[[constraints]]
type = "path"
sprite = "a"
points = [[0, 0], [12, 0]]
timing = "even"
[[constraints]]
type = "path"
sprite = "b"
points = [[12, 0], [0, 0]]
timing = "even"
[[constraints]]
type = "anti-collision"
min_distance = 1.5
weight = 10
"""


def test_hill_climbing_removes_the_collisions_beam_search_left(scene_file, swim_bundle):
    scene = load_scene(scene_file(CROSSING))
    problem = build_problem(scene, swim_bundle)
    collide = next(t for t in problem.terms if isinstance(t, CollisionTerm))
    beam = plan_scene(scene, swim_bundle, problem=problem, iterations=0, progress=False)
    hill = plan_scene(scene, swim_bundle, problem=problem, trace=True, progress=False)
    beam_collisions = collide.collisions(beam.positions)
    assert beam_collisions > 0, "the scene should make beam search collide"
    assert collide.collisions(hill.positions) == 0
    assert hill.total_cost() < beam.total_cost()
    # Never raises the total cost: the exact total after every accepted replacement.
    trace = np.array(hill.hill.trace)
    assert trace[0] == pytest.approx(beam.total_cost())
    assert hill.hill.accepted == len(trace) - 1 > 0
    assert np.all(np.diff(trace) <= 1e-9 * np.abs(trace[:-1]))
    # ... and the two fish still get where they were going.
    assert np.linalg.norm(hill.positions[0, -1] - [12 * problem.body, 0]) < 1.5 * problem.body


def test_hill_climbing_never_raises_the_cost_of_a_single_sprite(scene_file, swim_bundle):
    text = """
    units = "body"
    [output]
    duration = 5.0
    [search]
    method = "random"
    samples = 8
    iterations = 300
    seed = 3
    [[sprites]]
    id = "fish"
    start = [0, 0]
    [[constraints]]
    type = "location"
    target = [6, 3]
    cap = 4
    [[constraints]]
    type = "velocity"
    heading = 30
    time = [0, 2]
    """
    _, plan = _plan(scene_file, swim_bundle, text, trace=True)
    trace = np.array(plan.hill.trace)
    assert plan.hill.accepted > 0
    assert np.all(np.diff(trace) <= 1e-9 * np.abs(trace[:-1]))
    assert plan.total_cost() == pytest.approx(trace[-1])
    assert plan.stats["initial_cost"] == pytest.approx(trace[0])


def test_even_pace_path_arrives_on_time_without_rushing(scene_file, swim_bundle):
    text = """
    [output]
    duration = 6.0
    [search]
    beam_width = 100
    iterations = 300
    seed = 2
    [[sprites]]
    id = "fish"
    start = [0, 0]
    [[constraints]]
    type = "path"
    curve = "catmull-rom"
    points = [[0, 0], [100, 40], [200, 0], [300, -30]]
    times = [0, 2, 4, 6]
    """
    problem, plan = _plan(scene_file, swim_bundle, text)
    term = next(t for t in problem.terms if isinstance(t, TimedPathTerm))
    s = term.curve.nearest_s(plan.positions[0])
    for knot, when in zip(term.curve.knots, (0, 2, 4, 6)):
        arrival = int(np.argmax(s >= knot - 0.1 * problem.body)) if (
            s >= knot - 0.1 * problem.body).any() else None
        assert arrival is not None
        assert abs(arrival - min(round(when * problem.fps), problem.n - 1)) <= 3
    progress = np.diff(s)
    # An even pace: progress per frame varies little (no rush, then wait).
    assert progress.var() <= (0.25 * progress.mean()) ** 2
    assert progress.min() > 0.25 * progress.mean()


def test_frame_constraint_holds_the_pose_set(scene_file, swim_bundle):
    runs = np.bincount(swim_bundle.run)
    run = int(np.flatnonzero((runs >= 60) & (runs <= 90))[0])
    text = f"""
    units = "body"
    [output]
    duration = 4.0
    [search]
    beam_width = 100
    iterations = 300
    seed = 1
    [[sprites]]
    id = "fish"
    start = [0, 0]
    start_sprite = {int(np.flatnonzero(swim_bundle.run != run)[0])}
    [[constraints]]
    type = "velocity"
    heading = 0
    [[constraints]]
    type = "frame"
    runs = [{run}]
    time = [1.0, 3.0]
    """
    problem, plan = _plan(scene_file, swim_bundle, text)
    term = next(t for t in problem.terms if isinstance(t, FrameTerm))
    held = term.allowed[plan.nodes[0]][term.active].mean()
    assert held >= 0.9
    # Outside the interval the pose set is not forced: the heading wins there.
    assert term.allowed[plan.nodes[0]][: problem.step_of(1.0) - 10].mean() < 0.5


def test_same_seed_same_plan(scene_file, swim_bundle):
    text = CROSSING.replace("iterations = 1000", "iterations = 200")
    for method in ("beam", "random"):
        t = text.replace("[search]", f'[search]\nmethod = "{method}"\nsamples = 16')
        _, a = _plan(scene_file, swim_bundle, t)
        _, b = _plan(scene_file, swim_bundle, t)
        assert np.array_equal(a.nodes, b.nodes)
        assert a.to_json() == b.to_json()
    _, c = _plan(scene_file, swim_bundle, text.replace("seed = 0", "seed = 5"))
    assert not np.array_equal(a.nodes, c.nodes)


def test_backward_playback_only_where_allowed(scene_file, swim_bundle):
    # Poses of a fish swimming east, while the goal heading is west: playing them
    # backward meets both, and is allowed in [1, 3] s only.
    v = swim_bundle.velocity
    east = np.abs(np.degrees(np.arctan2(v[:, 1], v[:, 0]))) < 25
    idx = np.flatnonzero(east)
    breaks = np.flatnonzero(np.diff(idx) > 1)
    ranges = [[int(a), int(b)] for a, b in zip(np.r_[idx[0], idx[breaks + 1]],
                                               np.r_[idx[breaks], idx[-1]])]
    base = f"""
    units = "body"
    [output]
    duration = 4.0
    [search]
    beam_width = 100
    iterations = 300
    seed = 0
    [[sprites]]
    id = "fish"
    start = [0, 0]
    [[constraints]]
    type = "velocity"
    heading = 180
    [[constraints]]
    type = "frame"
    indices = {ranges}
    time = [1.0, 3.0]
    """
    with_back = base + """
    [[constraints]]
    type = "backward"
    weight = 0.2
    time = [1.0, 3.0]
    """
    problem, plan = _plan(scene_file, swim_bundle, with_back)
    _, forward_only = _plan(scene_file, swim_bundle, base)
    back = plan.backward[0]
    allowed = np.zeros(problem.n, bool)
    allowed[problem.step_of(1.0):problem.step_of(3.0) + 1] = True
    assert back[allowed].mean() > 0.5
    assert not back[~allowed].any()
    assert plan.total_cost() < forward_only.total_cost()
    # While playing backward the fish moves against its sprites' velocity.
    steps = np.diff(plan.positions[0], axis=0)[back[1:]]
    assert np.all(steps[:, 0] < 0)


def test_random_walks_draw_exp_minus_f_over_sigma(swim_bundle, scene_file):
    from vsprite.precompute.animate import Evaluator, continuation

    start = int(np.argmax(np.diff(swim_bundle.edge_offsets)))  # the most successors
    text = f"""
    [output]
    frames = 2
    fps = {swim_bundle.fps}
    [[sprites]]
    id = "fish"
    start = [0, 0]
    start_sprite = {start}
    """
    problem = build_problem(load_scene(scene_file(text)), swim_bundle)
    walks = random_walks(problem, 0, 20000, np.random.default_rng(0))
    assert np.isfinite(Evaluator(problem).smoothness(walks)).all()
    targets, costs = swim_bundle.successors(start)
    f = costs + swim_bundle.alpha * swim_bundle.value_free[targets]
    expected = np.exp(-(f - f.min()) / swim_bundle.sigma)
    expected /= expected.sum()
    seen = np.array([(walks[:, 1] == t).mean() for t in targets])
    assert seen.sum() == pytest.approx(1.0)
    np.testing.assert_allclose(seen, expected, atol=0.015)
    # At a temperature near 0, random play is the greedy free play.
    cold = random_walks(problem, 0, 4, np.random.default_rng(1), temperature=1e-9)
    assert np.all(cold[:, 1] == continuation(problem)[start])


def test_follower_keeps_its_place_in_the_formation(scene_file, swim_bundle):
    text = """
    units = "body"
    [output]
    duration = 5.0
    [search]
    beam_width = 60
    iterations = 300
    seed = 0
    [[sprites]]
    id = "wing"
    start = [-1, 1]
    [[sprites]]
    id = "lead"
    start = [0, 0]
    [[constraints]]
    type = "location"
    sprite = "wing"
    target = "lead"
    offset = [-1, 1]
    weight = 2
    [[constraints]]
    type = "path"
    sprite = "lead"
    points = [[0, 0], [8, 2]]
    timing = "even"
    """
    problem, plan = _plan(scene_file, swim_bundle, text)
    assert problem.order == [1, 0]  # the leader is planned first
    gap = plan.positions[0] - plan.positions[1] - np.array([-1, 1]) * problem.body
    assert np.hypot(*gap.T).mean() < 0.6 * problem.body


def test_area_keeps_the_fish_inside(scene_file, swim_bundle):
    text = """
    units = "body"
    [output]
    duration = 5.0
    [search]
    beam_width = 60
    iterations = 200
    seed = 0
    [[sprites]]
    id = "fish"
    start = [0, 0]
    [[constraints]]
    type = "location"
    target = [10, 0]
    cap = 3
    [[constraints]]
    type = "area"
    polygon = [[-2, -2], [3, -2], [3, 2], [-2, 2]]
    weight = 20
    """
    problem, plan = _plan(scene_file, swim_bundle, text)
    u = plan.positions[0, :, 0] / problem.body
    v = plan.positions[0, :, 1] / problem.body
    inside = (u >= -2) & (u <= 3) & (v >= -2) & (v <= 2)
    assert inside.mean() >= 0.95
    assert u.max() > 2.0  # pulled to the side of the target


def test_area_from_a_mask_image(scene_file, swim_bundle, tmp_path):
    from PIL import Image

    # A white disc of radius 60 px on black, 1 world unit per pixel, centred on 0.
    yy, xx = np.mgrid[0:200, 0:200]
    disc = ((xx - 99.5) ** 2 + (yy - 99.5) ** 2 <= 60 ** 2).astype(np.uint8) * 255
    Image.fromarray(disc).save(tmp_path / "disc.png")
    text = """
    [output]
    duration = 5.0
    [search]
    beam_width = 60
    iterations = 200
    seed = 0
    [[sprites]]
    id = "fish"
    start = [0, 0]
    [[constraints]]
    type = "velocity"
    heading = 0
    [[constraints]]
    type = "area"
    mask = "disc.png"
    weight = 20
    """
    problem, plan = _plan(scene_file, swim_bundle, text)
    r = np.hypot(*plan.positions[0].T)
    assert (r <= 62).mean() >= 0.95
    # Without the area the heading takes it far out of the disc.
    _, free = _plan(scene_file, swim_bundle, text.replace('type = "area"', 'type = "area"\n'
                                                          'time = [0, 0]'))
    assert np.hypot(*free.positions[0].T).max() > 150


@pytest.mark.parametrize("plane", ["ground", "image"])
def test_world_positions_use_the_simulations_motion_plane(scene_file, swim_bundle, plane):
    from vsprite.bundle import Bundle
    from vsprite.sim import World

    bundle = Bundle({**swim_bundle.meta, "plane": plane}, swim_bundle.arrays())
    text = """
    [output]
    duration = 1.0
    [search]
    beam_width = 10
    iterations = 0
    [[sprites]]
    id = "fish"
    start = [5, -7, 3]
    [[constraints]]
    type = "velocity"
    heading = 45
    """
    problem, plan = _plan(scene_file, bundle, text)
    world = plan.world_positions()[0]
    np.testing.assert_allclose(World(bundle).to_plane(world), plan.positions[0], atol=1e-9)
    off_plane = world[:, 2] if plane == "image" else world[:, 1]
    assert np.all(off_plane == 3.0)
    # position += velocity of the sprite entered, as World.step integrates.
    np.testing.assert_allclose(np.diff(plan.positions[0], axis=0),
                               bundle.velocity[plan.sprites[0][1:]], atol=1e-6)
