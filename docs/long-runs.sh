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
# (5fecdf7 or later). Publish as cells finish: `harness publish ~/o2o-runs/SUITE`.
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
for suite in "$@"; do
  from=()
  [ -d "$repo/results/$suite" ] && from=(--from "$repo/results/$suite")
  echo "== $(date -u +%FT%TZ) $suite at $commit" >> ~/o2o-runs/"$suite".log
  (cd "$clone" && .venv/bin/harness run "suites/$suite.yaml" --runs-dir ~/o2o-runs \
    --workers "$workers" "${from[@]}") >> ~/o2o-runs/"$suite".log 2>&1 || true
done
