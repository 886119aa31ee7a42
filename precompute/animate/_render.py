"""Rendering a plan with the engine's headless billboard renderer."""

from __future__ import annotations

import numpy as np


_DEFAULT_COLOUR = (0.08, 0.10, 0.14)


def scene_camera(plan):
    """The camera of the scene (a :class:`vsprite.render.Camera`).

    ``fixed``: the scene's position and target. ``box``: frames a rectangle of the
    motion plane (``"plate"``: the background plate's, one world unit per plate
    pixel, centred on the origin, as the real-time world's default tank) at
    margin 1, so that a screen-filling plate lines up with world positions when
    the output has the plate's aspect ratio. ``auto``: frames the box around all
    trajectories, grown by half a billboard, at margin 1.15. ``box = "plate"`` on
    floor footage whose bundle records the footage's camera is that camera.
    Framing looks from
    ``direction`` (default: straight on for an image-plane bundle, from above and
    in front for a ground plane).
    """
    from vsprite.render import Camera, frame_box

    p = plan.problem
    cam = p.scene.camera
    size = p.scene.output.size
    sc = p.scale
    if cam.mode == "fixed":
        return Camera(position=np.asarray(cam.position) * sc,
                      target=np.asarray(cam.target) * sc, fov_y=cam.fov,
                      near=0.05 * p.body, far=1e4 * p.body + 1e3, size=size, up=cam.up)
    if cam.mode == "box":
        footage = p.bundle.meta.get("camera")
        if cam.box == "plate" and p.plane == "ground" and footage and cam.direction is None \
                and p.bundle.meta.get("frame_size"):
            # Floor footage: the footage's own camera lines the plate up with the
            # floor (a motion-plane point (X, F) is where the footage showed it).
            from vsprite.render import footage_camera
            return footage_camera(footage, p.bundle.meta["frame_size"], size)
        if cam.box == "plate":
            plate = getattr(p.bundle, "background", None)
            if plate is None:
                raise p.scene.error(("camera", "box"), "this bundle has no background plate "
                                                       "to frame; give [[u0, v0], [u1, v1]]")
            h, w = plate.shape[:2]
            corners = np.array([[-w / 2, -h / 2], [w / 2, h / 2]])
        else:
            corners = np.asarray(cam.box, dtype=np.float64) * sc
        world = np.stack([p.world_positions(corners, i) for i in range(p.n_sprites)])
        world = world.reshape(-1, 3)
        margin = 1.0 if cam.margin is None else cam.margin
    else:
        world = plan.world_positions().reshape(-1, 3)
        half = 0.5 * p.bundle.tile_size / p.bundle.tile_scale
        world = np.concatenate([world.min(axis=0, keepdims=True) - half,
                                world.max(axis=0, keepdims=True) + half])
        margin = 1.15 if cam.margin is None else cam.margin
    lo, hi = world.min(axis=0), world.max(axis=0)
    direction = cam.direction
    if direction is None:
        direction = (0.0, 0.0, 1.0) if p.plane == "image" else (0.0, 1.6, 1.0)
    return frame_box(lo, hi, size=size, fov_y=cam.fov, direction=direction, margin=margin,
                     up=cam.up)


def _background(plan):
    p = plan.problem
    bg = p.scene.output.background
    has_plate = getattr(p.bundle, "background", None) is not None
    if bg == "auto":
        return "plate" if has_plate else _DEFAULT_COLOUR
    if bg == "plate":
        if not has_plate:
            raise p.scene.error(("output", "background"),
                                "this bundle has no background plate; use a colour "
                                "[r, g, b] or an image file")
        return "plate"
    if isinstance(bg, tuple):
        return bg
    from vsprite.errors import VspriteError
    from vsprite.io import read_image

    path = p.scene.base_dir / bg
    try:
        # A regular file only, within the pixel budget, 16-bit samples by their high byte.
        return read_image(path, "an image file")
    except VspriteError as exc:  # missing, not a regular file, unreadable, too large
        raise p.scene.error(("output", "background"), str(exc)) from None


def frame_schedule(plan, fps: float | None = None):
    """For every output frame: ``(step, fraction)`` into the plan's steps.

    The plan steps at the bundle's frame rate; output frame ``k`` at time
    ``k / fps`` shows step ``floor(k * fps_bundle / fps)``'s sprite at the
    position interpolated between that step and the next.
    """
    p = plan.problem
    fps = float(fps or p.scene.output.fps or p.fps)
    count = max(1, int(round(p.scene.output.duration * fps)))
    tau = np.arange(count) * (p.fps / fps)
    step = np.minimum(np.floor(tau + 1e-9).astype(np.int64), p.n - 1)
    frac = np.where(step < p.n - 1, tau - step, 0.0)
    return step, np.clip(frac, 0.0, 1.0), fps


def render_frames(plan, ctx=None, fps=None, progress: bool | None = None):
    """Yield the rendered frames of a plan as ``(H, W, 3)`` uint8 arrays."""
    from vsprite.io import progress as tqdm

    from vsprite.render import Renderer, create_headless_context

    p = plan.problem
    own_ctx = ctx is None
    ctx = create_headless_context() if own_ctx else ctx
    renderer = None
    try:
        renderer = Renderer(ctx, p.bundle, size=p.scene.output.size, background=_background(plan),
                            shadows=(0.0 if p.plane == "ground" else True)
                            if p.scene.output.shadows else None)
        camera = scene_camera(plan)
        world = plan.world_positions()                       # (S, n, 3)
        sprites = plan.sprites                               # (S, n)
        step, frac, _ = frame_schedule(plan, fps)
        nxt = np.minimum(step + 1, p.n - 1)
        for k in tqdm(range(step.shape[0]), desc="rendering", unit="frame",
                      disable=None if progress is None else not progress, leave=False):
            a, b, f = step[k], nxt[k], frac[k]
            pos = world[:, a] * (1.0 - f) + world[:, b] * f
            renderer.render(camera, pos.astype(np.float32), sprites[:, a])
            yield renderer.read_pixels()
    finally:
        if renderer is not None:
            renderer.release()
        if own_ctx:
            ctx.release()


def render_plan(plan, output, fps=None, ctx=None, progress: bool | None = None) -> int:
    """Render a plan to ``output`` (mp4 / gif / PNG folder, written atomically).

    Returns the number of frames written.

    Raises
    ------
    VspriteError
        No OpenGL context, or an output path that cannot be written.
    """
    from vsprite.io import open_video_writer

    _, _, fps = frame_schedule(plan, fps)
    with open_video_writer(output, fps) as writer:
        for frame in render_frames(plan, ctx=ctx, fps=fps, progress=progress):
            writer.write(frame)
        return writer.frames_written
