#!/usr/bin/env bash
# The main job's time per stage: each stage of the profile in pipeline order as one `psag run`
# (items one after another: --dask off, or DASK=local for the local cluster), wall and CPU seconds
# from /usr/bin/time, the load average before and after each stage.
#
#   benchmarks/main_job.sh                       # every stage, default profile, into ./main_job/
#   STAGES="corpus shapes" benchmarks/main_job.sh
#   EXECUTE_SCENES="cutting_vegetable_banana rolling_dough_large" EXECUTE_TRIALS=1 benchmarks/main_job.sh
#       execute (and evaluate) on a subset of the trials, every method, to extrapolate per method run
#
# Run it in a clone of its own: it computes whatever the checkout's cache does not hold.
set -uo pipefail
cd "$(dirname "$0")/.."
export PYTHONPATH=$PWD
OUT=${OUT:-main_job}; mkdir -p "$OUT"
STAGES=${STAGES:-"corpus shapes vision perceive depth graph ground transfer execute evaluate report"}
params=params.yaml
if [ -n "${EXECUTE_SCENES:-}" ]; then
  params=$OUT/params_execute_subset.yaml
  .venv/bin/python - "$params" <<PY
import sys, yaml
p = yaml.safe_load(open("params.yaml"))
prof = p["profiles"][p.get("profile", "default")].setdefault("execute", {})
prof["scenes"] = "${EXECUTE_SCENES}".split()
prof["trials_per_scene"] = int("${EXECUTE_TRIALS:-1}")
yaml.safe_dump(p, open(sys.argv[1], "w"), sort_keys=False)
PY
fi
for s in $STAGES; do
  p=params.yaml; case $s in execute|evaluate) p=$params ;; esac
  echo "== $s start $(date -u +%T) load $(cut -d' ' -f1-3 /proc/loadavg)"
  /usr/bin/time -f "TIME $s wall_s %e user_s %U sys_s %S maxrss_kb %M" \
    .venv/bin/psag run "$s" --dask "${DASK:-off}" --params "$p" > "$OUT/$s.log" 2>&1
  echo "rc=$? $(grep '^TIME' "$OUT/$s.log")"
  echo "== $s end $(date -u +%T) load $(cut -d' ' -f1-3 /proc/loadavg)"
done | tee "$OUT/times.txt"
