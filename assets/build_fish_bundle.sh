#!/usr/bin/env bash
# Rebuild assets/fish.vsb, the bundle `vsprite play` uses when given none:
# synthetic fish-tank footage (75 s, one fish, seed 1, swimming 16 headings, the
# compass and the half-way ones, so that it is held and steered at every goal of
# `vsprite inspect --quality`), extracted and
# built with default options, tiles compressed to keep the file a few MB.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cd "$work"
vsprite synth fishtank -o tank.mp4 --seed 1 --headings 16 --frames 2250
vsprite make tank.mp4 -o fish.vsb --compress
mv fish.vsb "$here/fish.vsb"
vsprite inspect "$here/fish.vsb"
