#!/usr/bin/env bash
# `make down`: stop what `make up` started (the processes named by the pid files under .run/),
# Redis only if make up started it. Each is sent SIGTERM, then SIGKILL after 15 s.
set -uo pipefail
cd "$(dirname "$0")/.."
RUN=.run
[ -d "$RUN" ] || { echo "nothing to stop"; exit 0; }
stop() {  # pid file
  local file=$1 name pid
  name=$(basename "$file" .pid)
  pid=$(cat "$file" 2>/dev/null) || return 0
  if [ -n "$pid" ] && kill -0 "$pid" 2>/dev/null; then
    kill "$pid" 2>/dev/null
    for _ in $(seq 1 30); do kill -0 "$pid" 2>/dev/null || break; sleep 0.5; done
    if kill -0 "$pid" 2>/dev/null; then kill -9 "$pid" 2>/dev/null; echo "$name: killed (pid $pid)"; else echo "$name: stopped (pid $pid)"; fi
  fi
  rm -f "$file"
}
# The gateway and workers first (they call the stages), Redis last.
for f in "$RUN"/gateway.pid "$RUN"/worker-*.pid "$RUN"/scheduler.pid "$RUN"/retrieval.pid "$RUN"/blender.pid "$RUN"/redis.pid; do
  [ -f "$f" ] && stop "$f"
done
exit 0
