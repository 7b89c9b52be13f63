#!/usr/bin/env bash
# Long runs (issues 46, 48) from their own clone at a fixed commit, the store outside every work
# tree, restarted with the same command whenever work starts, on this machine or a new one:
#
#   bash docs/long-runs.sh COMMIT WORKERS SUITE [SUITE ...]   # e.g. 9b076f0 2 thesis-lift-mh
#
# Makes ~/o2o-clone-COMMIT (a clone of this repository at COMMIT, with its own .venv) where it
# is missing, then runs each suite in turn into ~/o2o-runs (log: ~/o2o-runs/SUITE.log). A rerun
# skips finished cells and resumes the rest from their checkpoints; on a new machine, where the
# store is gone, `--from results/SUITE` first takes the published finished cells whose config
# equals the suite's, so only what the evidence lacks reruns. COMMIT must have `run --from`
# (5fecdf7 or later).
#
# Every 10 minutes, and when a suite ends, a store with a finished cell that results/SUITE lacks
# is published into this repository's results/SUITE (`harness publish`): machines here are lost
# without warning, and a finished cell left uncommitted in the work tree survives a cut-off
# session where one only in ~/o2o-runs does not. Commit results/ after each publish.
#
# Suites side by side, each on its own core (C4 and C5 since 2026-12-25, so that both have a
# seed-0 comparison before either has its last seeds): one invocation per suite, WORKERS 1,
#
#   bash docs/long-runs.sh b6e3832 1 thesis-lift-mh & bash docs/long-runs.sh b6e3832 1 thesis-can-mg &
#
# (one `harness run` per suite folder: the second of two invocations naming one suite stops at
# its lock). When one ends, restart the other with WORKERS 2.
set -euo pipefail
[ $# -ge 3 ] || { echo "usage: bash docs/long-runs.sh COMMIT WORKERS SUITE [SUITE ...]" >&2; exit 2; }
repo=$(cd "$(dirname "$0")/.." && pwd)
commit=$1 workers=$2
shift 2
clone=~/o2o-clone-$commit
if [ ! -x "$clone/.venv/bin/harness" ]; then
  [ -d "$clone" ] || git clone -q "$repo" "$clone"
  git -C "$clone" checkout -q "$commit"
  make -C "$clone" venv
fi
mkdir -p ~/o2o-runs
publisher=$clone/.venv/bin/harness
[ -x "$repo/.venv/bin/harness" ] && publisher=$repo/.venv/bin/harness
publish_new() {  # SUITE: publish its store if it has a finished cell results/SUITE lacks
  local store=~/o2o-runs/$1 out=$repo/results/$1
  [ -f "$store/manifest.json" ] || return 0
  "$clone/.venv/bin/python" - "$store" "$out" <<'PY' || return 0
import sys
from pathlib import Path
from harness import store
run, out = map(Path, sys.argv[1:])
def cells(folder):
    manifest = store.read_manifest(folder)
    return manifest.get("cell_order") or list(manifest.get("cells", {}))
done = {c for c in cells(run) if store.read_status(run / c)["status"] in store.FINISHED}
shown = set(cells(out)) if (out / store.MANIFEST).is_file() else set()
sys.exit(0 if done - shown else 1)
PY
  (cd "$repo" && "$publisher" publish "$store" --out "$out") >> ~/o2o-runs/"$1".log 2>&1 || true
}
(while sleep 600; do for suite in "$@"; do publish_new "$suite"; done; done) &
watcher=$!
trap 'kill "$watcher" 2>/dev/null || true' EXIT
for suite in "$@"; do
  from=()
  [ -d "$repo/results/$suite" ] && from=(--from "$repo/results/$suite")
  echo "== $(date -u +%FT%TZ) $suite at $commit" >> ~/o2o-runs/"$suite".log
  (cd "$clone" && .venv/bin/harness run "suites/$suite.yaml" --runs-dir ~/o2o-runs \
    --workers "$workers" "${from[@]}") >> ~/o2o-runs/"$suite".log 2>&1 || true
done
for suite in "$@"; do publish_new "$suite"; done
