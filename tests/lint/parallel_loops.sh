#!/bin/sh
# Every parallel loop of the library and the CLI goes through lib/core/parallel.h, so that TSan
# builds see its fork and join edges (docs/testing.md, "Sanitizers"). Fails naming each direct
# TBB algorithm call.
set -u
ROOT=$1
hits=$(grep -rnE 'tbb::(parallel_for|parallel_for_each|parallel_reduce|parallel_deterministic_reduce|parallel_sort|parallel_invoke|parallel_scan|parallel_pipeline|task_group)\b' \
         "$ROOT/lib" "$ROOT/apps" --include='*.cpp' --include='*.h' | grep -v "^$ROOT/lib/core/parallel.h:")
if [ -n "$hits" ]; then
  echo "direct TBB loops (use sdfkit::core::parallelFor / parallelForIndex / parallelSort from core/parallel.h):"
  echo "$hits"
  exit 1
fi
echo "every parallel loop goes through core/parallel.h"
