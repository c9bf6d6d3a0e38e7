#!/usr/bin/env bash
# Retrain the learned models on the current database: the matching-feature autoencoder (a few
# minutes; rebuilds retrieval's artifacts) and the blending transformer with its two ablations
# (about an hour on 2 cores; writes services/blender/checkpoints/, commit them with their card).
set -euo pipefail
cd "$(dirname "$0")/.."
.venv/bin/storymotion train features --json
.venv/bin/storymotion train blender --json
