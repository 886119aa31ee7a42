#!/usr/bin/env bash
# Rebuild assets/fish.vsb, the bundle `vsprite play` uses when given none:
# the default synthetic fish-tank footage (60 s, one fish, seed 1), extracted and
# built with default options, tiles compressed to keep the file a few MB.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cd "$work"
vsprite synth fishtank -o tank.mp4 --seed 1
vsprite make tank.mp4 -o fish.vsb --compress
mv fish.vsb "$here/fish.vsb"
vsprite inspect "$here/fish.vsb"
