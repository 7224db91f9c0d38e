#!/usr/bin/env bash
# The device-machine runs behind reports/bench/mpm.md. Wheels: scripts/gpu_wheels.sh (here, first).
# The 64 MiB working-tree limit does not hold warp, its CPU compiler and Taichi at once, so three
# calls follow each other on the same warm machine; what one unpacks (.cache/gpu_site, ignored) stays
# for the next.
#
#   benchmarks/gpu_run.sh gpu    # carry .cache/gpu_wheels/warp-cuda.tar.xz
#       the engine on cuda:0 (all sizes); peak memory against rollout length on cuda:0 (48)
#   benchmarks/gpu_run.sh peer   # carry .cache/gpu_wheels/taichi.tar.xz
#       the Taichi peer on cuda and on the CPU (all threads, one thread), the engine on cuda:0 again
#       in the same run when warp is still unpacked there
#   benchmarks/gpu_run.sh peer-gpu   # carry warp-cuda and taichi (fits once reports/robot's recording
#       is left behind): peer then engine on cuda:0 at every size (SIZES=...) in one run, the engine's
#       fwd+bwd with hand-written and with warp's adjoints, the per-kernel profile (PROFILE=size,
#       default 128), then test_cuda_graphs and (PSAG_TEST_DEVICE=cuda:0) test_gradients, test_adjoints
#   benchmarks/gpu_run.sh segment-gpu   # carry warp-cuda: the engine on cuda:0 with SEGMENT (50)
#       substeps between checkpoints, and its peak memory against the rollout length on the card
#   benchmarks/gpu_run.sh cpu    # carry .cache/gpu_wheels/warp-clang.tar.xz
#       the engine on the CPU (twin, 48) beside the peer on the CPU when Taichi is still there;
#       peak memory against rollout length on the CPU (twin), lengths in parallel processes
set -uo pipefail
export PYTHONUNBUFFERED=1
cd "$(dirname "$0")/.."
OUT=${OUT:-/tmp/mpm_out}; mkdir -p "$OUT"
S=$PWD/.cache/gpu_site; mkdir -p "$S"
B="python3 benchmarks/mpm.py"
nvidia-smi --query-gpu=name,memory.total,driver_version,clocks.max.memory --format=csv,noheader
echo "host $(hostname) cpus $(nproc) $(python3 --version) $(python3 -c 'import numpy; print("numpy", numpy.__version__)')"
for t in .cache/gpu_wheels/*.tar.xz; do
  m="$S/.unpacked_$(basename "$t")"
  [ -f "$m" ] || { tar -xJf "$t" -C "$S" && touch "$m" && echo "unpacked $t"; } || exit 3
done
have_warp=0; [ -f "$S/warp/bin/warp.so" ] && have_warp=1
have_clang=0; [ -f "$S/warp/bin/warp-clang.so" ] && have_clang=1
have_ti=0; [ -d "$S/taichi" ] && have_ti=1
echo "present: warp $have_warp, warp-clang $have_clang, taichi $have_ti"
# the engine compiles unchanged on warp 1.0.2: the checkout itself goes on the path
export PYTHONPATH=$PWD:$S
case "${1:-}" in
gpu)
  [ $have_warp = 1 ] || exit 5
  timeout 560 $B --devices cuda:0 --gpu-sizes twin,48,96,128 --repeat 2 --peer none --memory cuda:0:48:1000,5000,10000 \
    --json "$OUT/gpu.json" 2>&1 | tee "$OUT/gpu.log"
  ;;
peer)
  devs=none; [ $have_warp = 1 ] && devs=cuda:0
  timeout 560 $B --devices $devs --gpu-sizes twin,48,96,128 --sizes twin,48 --peer cuda,cpu,cpu1 \
    --json "$OUT/peer.json" 2>&1 | grep -v '^\[Taichi\]' | tee "$OUT/peer.log"
  ;;
peer-gpu)
  # the short form of `peer` when little device time is left: the peer on cuda:0 first, then the
  # engine on the same card, each in its own file so a cut-off run still returns the first
  [ $have_warp = 1 ] && [ $have_ti = 1 ] || exit 5
  timeout 170 $B --devices none --gpu-sizes ${SIZES:-twin,48,96,128} --repeat 2 --peer cuda \
    --json "$OUT/peer.json" 2>&1 | grep -v '^\[Taichi\]' | tee "$OUT/peer.log"
  timeout 280 $B --devices cuda:0 --gpu-sizes ${SIZES:-twin,48,96,128} --repeat 2 --peer none \
    --profile ${PROFILE:-128} --profile-device cuda:0 --json "$OUT/engine.json" 2>&1 | tee "$OUT/engine.log"
  timeout 60 python3 -m pytest -q -p no:cacheprovider tests/sim/test_cuda_graphs.py 2>&1 | tail -5 | tee "$OUT/test.log"
  # the finite-difference and hand-vs-warp adjoint tests with their simulators on the card
  PSAG_TEST_DEVICE=cuda:0 timeout 40 python3 -m pytest -q -p no:cacheprovider -W ignore --tb=line \
    tests/sim/test_gradients.py tests/sim/test_adjoints.py 2>&1 | grep -v '^  ' | tail -12 | tee -a "$OUT/test.log"
  ;;
segment-gpu)
  # the engine alone on cuda:0 with checkpoints every SEGMENT substeps (a multiple of the 25 substeps
  # of an action step leaves the grad rollout one run length, so one CUDA graph), then its peak
  # memory against the rollout length on the card
  [ $have_warp = 1 ] || exit 5
  timeout 300 $B --devices cuda:0 --gpu-sizes ${SIZES:-twin,48,96,128} --repeat 2 --peer none \
    --segment ${SEGMENT:-50} --json "$OUT/segment.json" 2>&1 | tee "$OUT/segment.log"
  timeout 200 $B --devices none --peer none --segment ${SEGMENT:-50} --memory cuda:0:48:1000,5000,10000 \
    --json "$OUT/mem_cuda.json" 2>&1 | tee "$OUT/mem_cuda.log"
  ;;
cpu)
  [ $have_clang = 1 ] || exit 5
  export PSAG_WARP_CACHE=/tmp/wcache_cpu
  timeout 300 $B --devices none --peer none --memory cpu:twin:25 2>&1 | tee "$OUT/cpu.log"  # compile once
  for L in 1000 5000 10000; do
    timeout 540 $B --devices none --peer none --memory cpu:twin:$L --json "$OUT/mem_cpu_$L.json" >> "$OUT/cpu_mem.log" 2>&1 &
  done
  peer=none; [ $have_ti = 1 ] && peer=cpu,cpu1
  timeout 540 $B --devices cpu --sizes twin,48 --peer $peer --json "$OUT/cpu.json" 2>&1 | grep -v '^\[Taichi\]' | tee -a "$OUT/cpu.log"
  wait
  cat "$OUT/cpu_mem.log"
  ;;
*) echo "usage: $0 gpu|peer|peer-gpu|segment-gpu|cpu"; exit 2 ;;
esac
