#!/usr/bin/env bash
# Pack warp 1.0.2 and Taichi 1.7.4 (+ dill) for the GPU machine (Python 3.12, no network, 64 MiB tree).
#
#   scripts/gpu_wheels.sh            # -> .cache/gpu_wheels/{warp-cuda,taichi,warp-clang}.tar.xz
#
# warp-cuda.tar.xz: warp 1.0.2 without bin/warp-clang.so (its CPU compiler: no CPU device then),
#                   examples and tests. warp-clang.tar.xz: that one file, for a CPU run there.
# taichi.tar.xz:    taichi 1.7.4 cp312 without _lib/c_api, assets, examples, its core .so stripped
#                   of debug symbols (strip --strip-unneeded), plus dill (rich and colorama are on the image).
# Sizes seen: warp-cuda 19.4 MB, taichi 19.9 MB, warp-clang 14.9 MB: with a ~35 MiB working tree no
# two of warp-cuda + (taichi or warp-clang) fit the 64 MiB a call carries, hence benchmarks/gpu_run.sh's
# three calls on one warm machine. On the device: tar -xJf each carried tarball into one folder on PYTHONPATH.
set -euo pipefail
cd "$(dirname "$0")/.."
out=.cache/gpu_wheels
dl=$out/dl
site=$out/site
mkdir -p "$dl"
pyplat=(--no-deps --only-binary=:all: --python-version 3.12 --implementation cp
        --platform manylinux_2_28_x86_64 --platform manylinux_2_27_x86_64 --platform manylinux_2_17_x86_64
        --platform manylinux2014_x86_64 -d "$dl")
for spec in warp-lang==1.0.2 taichi==1.7.4 dill==0.4.1; do
  name=${spec%%==*}; ver=${spec##*==}
  ls "$dl"/"${name//-/_}"-"$ver"-*.whl >/dev/null 2>&1 || python3 -m pip download -q "${pyplat[@]}" "$spec"
done
rm -rf "$site"; mkdir -p "$site/warp" "$site/taichi" "$site/clang"
(cd "$site/warp" && unzip -q ../../dl/warp_lang-1.0.2-*.whl)
(cd "$site/taichi" && unzip -q ../../dl/taichi-1.7.4-cp312-*.whl && unzip -q ../../dl/dill-0.4.1-*.whl)
mkdir -p "$site/clang/warp/bin"
mv "$site/warp/warp/bin/warp-clang.so" "$site/clang/warp/bin/"
rm -rf "$site/warp/warp/examples" "$site/warp/warp/tests"
rm -rf "$site/taichi/taichi/_lib/c_api" "$site/taichi/taichi/assets" "$site/taichi/taichi/examples" \
       "$site"/taichi/taichi-1.7.4.data "$site/taichi/dill/tests"
strip --strip-unneeded "$site"/taichi/taichi/_lib/core/taichi_python.cpython-312-x86_64-linux-gnu.so
for part in warp taichi clang; do
  name=$part; [ $part = warp ] && name=warp-cuda; [ $part = clang ] && name=warp-clang
  (cd "$site/$part" && XZ_OPT="-9 -T2" tar -cJf "../../$name.tar.xz" .) &
done
wait
ls -la "$out"/*.tar.xz
