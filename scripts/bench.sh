#!/usr/bin/env bash
# Every benchmark, one JSON object each, into out/bench/<name>.json (record them in
# bench/RESULTS.md with the date and machine). The load test starts its own Redis, gateway
# and workers and stops them.
set -euo pipefail
cd "$(dirname "$0")/.."
mkdir -p out/bench
for name in db scheduler retrieval blend pipeline load edit; do
  echo "bench $name" >&2
  .venv/bin/storymotion bench "$name" --json > "out/bench/$name.json"
  cat "out/bench/$name.json"; echo
done
echo "bench foot_lock" >&2  # foot skate before/after locking and its cost (bench/bench_foot_lock.py)
.venv/bin/python -m bench.bench_foot_lock > out/bench/foot_lock.json
cat out/bench/foot_lock.json; echo
echo "bench cli_start" >&2  # CLI generate of a short story after the first build (bench/bench_cli_start.py)
.venv/bin/python -m bench.bench_cli_start > out/bench/cli_start.json
cat out/bench/cli_start.json; echo
echo "bench embedded_speed" >&2  # a story's embedded generation speed (bench/bench_embedded_speed.py)
.venv/bin/python -m bench.bench_embedded_speed > out/bench/embedded_speed.json
cat out/bench/embedded_speed.json; echo
echo "eval stories" >&2  # the story benchmark, both splits, every rig row (evaluation/stories.py; test is frozen)
for split in validation test; do
  .venv/bin/storymotion eval stories --json --split "$split" --report "out/bench/stories-$split" > "out/bench/stories-$split.json"
  cat "out/bench/stories-$split.json"; echo
  # the wide split (new stories and layouts, bench/stories/wide.json)
  .venv/bin/storymotion eval stories --json --split "$split" --manifest bench/stories/wide.json > "out/bench/wide-$split.json"
  cat "out/bench/wide-$split.json"; echo
done
echo "eval language" >&2  # the language benchmark, both splits (evaluation/language.py; test is frozen), with plan speed
for split in validation test; do
  .venv/bin/storymotion eval language --json --split "$split" $([ "$split" = test ] && echo --timing) > "out/bench/language-$split.json"
  cat "out/bench/language-$split.json"; echo
done
