#!/usr/bin/env bash
# Retrain the learned models on the current database: the matching-feature autoencoder (a few
# minutes; rebuilds retrieval's artifacts) and the blending transformer with its two ablations
# (58 minutes on 2 cores; writes services/blender/checkpoints/, commit them with their card).
set -euo pipefail
cd "$(dirname "$0")/.."
.venv/bin/storymotion train features --json
# the recipe of the committed checkpoints (services/blender/checkpoints/README.md), then their card
.venv/bin/storymotion train blender --steps 5000 --max-minutes 58 --json
.venv/bin/storymotion eval blend --card --json \
  --methods zero_velocity,interpolation,inertialization,pmt,pmt_no_pg,pmt_no_pg_no_dam,pmt@r1,pmt@r2,pmt@r4
