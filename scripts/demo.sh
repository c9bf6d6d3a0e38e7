#!/usr/bin/env bash
# The main job: generate the example story in the example scene into out/ as BVH and JSON.
set -euo pipefail
cd "$(dirname "$0")/.."
SM=.venv/bin/storymotion
mkdir -p out
if $SM generate --help >/dev/null 2>&1; then
  $SM generate examples/stories/park.txt --scene examples/scenes/park.json -o out/park.bvh --seed 0
  $SM generate examples/stories/park.txt --scene examples/scenes/park.json -o out/park.json --seed 0
  echo "wrote out/park.bvh and out/park.json"
else
  $SM db info
fi
