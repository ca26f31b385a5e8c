#!/usr/bin/env bash
# 1 vs 2 workers of the local engine, alternating, REPS times (default 4), on two batches:
# 200 runs of acmommt at 5/20 and 24 runs of mpc-coop at 2/8 (R_work 20000, T 200).
# Prints per batch the compute time the command reports and the sum of the stored per-run
# wall times (how long the runs themselves took), so that host contention (runs slower
# when both cores are busy) can be told apart from the engine's own overhead.
# With SOURCES="DIR1 DIR2 ..." (source folders of cmommt checkouts, e.g. two commits'
# worktrees' src/), each batch runs with each of them in turn (PYTHONPATH=DIR).
# Usage: [SOURCES="A/src B/src"] bash benchmarks/scale_workers.sh [REPS] [OUTDIR]
set -euo pipefail
reps=${1:-4}
out=${2:-$(mktemp -d)}
py=${PYTHON:-python}
sources=${SOURCES:-""}
for rep in $(seq 1 "$reps"); do
  for batch in "acmommt 5 20 200" "mpc-coop 2 8 24"; do
    read -r ctl nr nt runs <<<"$batch"
    for src in ${sources:-"-"}; do
      for w in 1 2; do
        tag=$([ "$src" = "-" ] && echo "" || echo "_$(basename "$(dirname "$src")")")
        d="$out/${ctl}${tag}_w${w}_r${rep}"
        rm -rf "$d"
        line=$( ( [ "$src" = "-" ] || export PYTHONPATH="$src"
          "$py" -m cmommt experiment fig3 --controllers "$ctl" --robots "$nr" \
            --work-radius 20000 --runs "$runs" --steps 200 --workers "$w" --no-progress \
            --out "$d" ) 2>&1 | grep "new run")
        t=$(sed -E 's/.* in ([0-9.]+) s,.*/\1/' <<<"$line")
        s=$(sqlite3 "$d/results.sqlite" \
          "select round(sum(wall_time), 2) || ' ' || round(avg(a_metric), 5) from runs")
        echo "rep $rep $ctl${tag} workers $w compute_s $t runs_sum_s_and_mean_A $s" \
          "load $(cut -d' ' -f1 /proc/loadavg)"
      done
    done
  done
done
