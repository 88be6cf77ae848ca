#!/usr/bin/env bash
# The installed package, end to end: installs BUILD into a folder inside BUILD, builds
# tests/package/consumer against it twice (find_package(segcat 0.2) and pkg-config segcat) and runs
# both on the first frame of a real recording in ../shared/data. Exit 77 (CTest: skipped) when the
# data is absent, unless SEGCAT_REQUIRE_DATA is set (CI), then a failure.
# Usage: run_consumer.sh SOURCE_DIR BUILD_DIR
set -euo pipefail
src=$1
build=$2
work=$build/package-test
recording_name=7scenes-redkitchen-tsdf
if [ -n "${SEGCAT_SHARED_DATA:-}" ]; then data=$SEGCAT_SHARED_DATA; else data=$src/../shared/data; fi
recording=$data/$recording_name
if [ ! -d "$recording" ]; then
  if [ -n "${SEGCAT_REQUIRE_DATA:-}" ]; then
    echo "shared data missing: $recording (SEGCAT_REQUIRE_DATA is set)" >&2
    exit 1
  fi
  echo "shared data absent: $recording; skipping"
  exit 77
fi
rm -rf "$work"
mkdir -p "$work"
prefix=$work/prefix
cmake --install "$build" --prefix "$prefix" > "$work/install.log"

launcher=()
if command -v ccache > /dev/null; then launcher=(ccache); fi

# 1. CMake: find_package(segcat 0.2 CONFIG REQUIRED), target segcat::segcat.
cmake_args=(-S "$src/tests/package/consumer" -B "$work/consumer-cmake" -DCMAKE_PREFIX_PATH="$prefix")
if [ ${#launcher[@]} -gt 0 ]; then cmake_args+=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi
cmake "${cmake_args[@]}" > "$work/consumer-cmake.log"
cmake --build "$work/consumer-cmake" >> "$work/consumer-cmake.log"
echo "find_package: $("$work/consumer-cmake/consumer" "$recording")"

# 2. pkg-config segcat.
export PKG_CONFIG_PATH=$(dirname "$(find "$prefix" -name segcat.pc)")
echo "pkg-config: segcat $(pkg-config --modversion segcat)"
"${launcher[@]}" c++ -std=c++20 -o "$work/consumer-pkgconfig" "$src/tests/package/consumer/consumer.cpp" \
  $(pkg-config --cflags segcat) -Wl,--as-needed $(pkg-config --libs segcat)
echo "pkg-config: $("$work/consumer-pkgconfig" "$recording")"
