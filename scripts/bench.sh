#!/usr/bin/env bash
# Every benchmark, one JSON object each, into out/bench/<name>.json (record them in
# bench/RESULTS.md with the date and machine). The load test starts its own Redis, gateway
# and workers and stops them.
set -euo pipefail
cd "$(dirname "$0")/.."
mkdir -p out/bench
for name in db scheduler retrieval blend pipeline load; do
  echo "bench $name" >&2
  .venv/bin/storymotion bench "$name" --json > "out/bench/$name.json"
  cat "out/bench/$name.json"; echo
done
