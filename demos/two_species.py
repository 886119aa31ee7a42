"""Two species in one tank: a school of fish and a few big ones of another bundle,
in one World, drawn by one renderer in one depth-sorted pass.

    python demos/two_species.py [--fish FISH.vsb] [--other OTHER.vsb] [--count 40]

The World holds both bundles: each sprite plays its own bundle's graph
(``world.bundle_index`` says whose), the school flocks with its own kind only
(``species="apart"``) while keeping clear of the big ones, and the renderer
takes the same bundles and indices, so a fish swimming behind a big one is
hidden by it, whichever bundle it comes from. Without ``--other`` the second
species is a stand-in: the shipped fish, tinted red. Esc quits.
"""

import argparse

import numpy as np

import vsprite


def tinted(bundle):
    """The bundle with red-tinted tiles (a stand-in second species)."""
    arrays = bundle.arrays()
    tiles = arrays["tiles"].astype(np.float32)
    tiles[..., 0] = np.minimum(tiles[..., 3], tiles[..., 0] * 1.4 + 40 * (tiles[..., 3] / 255))
    tiles[..., 1:3] *= 0.6
    arrays["tiles"] = tiles.astype(np.uint8)
    return vsprite.Bundle(bundle.meta, arrays)


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--fish", help="the school's bundle (default: the shipped fish)")
    parser.add_argument("--other", help="the second species' bundle (default: tinted fish)")
    parser.add_argument("--count", type=int, default=40, help="fish in the school (default 40)")
    parser.add_argument("--frames", type=int, help="quit after this many frames")
    args = parser.parse_args()

    fish = vsprite.load_bundle(args.fish)
    other = vsprite.load_bundle(args.other) if args.other else tinted(fish)
    world = vsprite.World([fish, other], seed=1)
    world.add(args.count, controller="flock", scale=0.5)
    world.add(3, controller="free", scale=1.5, bundle=other)
    world.set_flocking(vsprite.app.school_settings(world.body_size * 0.5), species="apart")

    with vsprite.Window(title="vsprite: two species") as window:
        renderer = vsprite.Renderer(window.ctx, world.bundles, size=None,
                                   background=vsprite.background_for(fish))
        window.on_key(lambda key, action, mods: window.request_close()
                      if action == "press" and key == "escape" else None)

        counts = np.bincount(world.bundle_index, minlength=2)

        def frame(dt):
            size = window.framebuffer_size
            alpha = world.advance(dt)
            renderer.render(vsprite.camera_for(world, size), world.draw_positions(alpha),
                            world.sprite, scale=world.scale, bundle_index=world.bundle_index,
                            target=window.framebuffer, size=size,
                            text=f"{window.fps:.0f} fps   {counts[0]} + {counts[1]} fish")

        window.run(frame, max_frames=args.frames)


if __name__ == "__main__":
    vsprite.run_script(main)    # a bad bundle or no display: one line, exit 2
