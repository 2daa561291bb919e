#!/usr/bin/env bash
# Builds the libFuzzer targets of tests/fuzz with /usr/bin/clang++ in BUILD_DIR and runs each
# for SECONDS (default 20) on a copy of its seed corpus plus the kept regression inputs.
# A crash, sanitizer report, timeout or out-of-memory fails (the input is left in
# BUILD_DIR/artifacts_<target>/: copy it to tests/fuzz/regressions/<target>/ with the fix).
# Exit 77 (skipped) when clang or its libFuzzer runtime (libclang-rt-dev) is missing.
#   usage: run_fuzzers.sh BUILD_DIR [SECONDS]
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
out=$1
secs=${2:-20}
if [[ ! -x /usr/bin/clang++ ]]; then
  echo "run_fuzzers: /usr/bin/clang++ not found (Debian package clang): skipped"
  exit 77
fi
mkdir -p "$out"
printf '#include <cstdint>\n#include <cstddef>\nextern "C" int LLVMFuzzerTestOneInput(const uint8_t*, size_t) { return 0; }\n' > "$out/probe.cpp"
if ! /usr/bin/clang++ -fsanitize=fuzzer "$out/probe.cpp" -o "$out/probe" 2> "$out/probe.log"; then
  echo "run_fuzzers: clang++ -fsanitize=fuzzer does not link (Debian package libclang-rt-dev): skipped"
  cat "$out/probe.log"
  exit 77
fi
cmake -S "$here" -B "$out" -DCMAKE_CXX_COMPILER=/usr/bin/clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo > "$out/configure.log"
cmake --build "$out" -j2 > "$out/build.log" || { tail -40 "$out/build.log"; exit 1; }
status=0
for t in stl obj dxf check_surface; do
  rm -rf "$out/corpus_$t" "$out/artifacts_$t"
  mkdir -p "$out/corpus_$t" "$out/artifacts_$t"
  cp "$here/corpus/$t"/* "$out/corpus_$t"/ 2> /dev/null || true
  dict=()
  [[ -f "$here/$t.dict" ]] && dict=(-dict="$here/$t.dict")
  if "$out/hexmesh_fuzz_$t" "${dict[@]}" -max_total_time="$secs" -max_len=8192 -timeout=10 -rss_limit_mb=2048 \
       -print_final_stats=1 -artifact_prefix="$out/artifacts_$t/" "$out/corpus_$t" "$here/regressions/$t" \
       > "$out/$t.log" 2>&1; then
    echo "run_fuzzers: $t: $(grep -E '^stat::number_of_executed_units' "$out/$t.log" | awk '{print $2}') runs in ${secs} s, no crash"
  else
    echo "run_fuzzers: $t: FAILED; the input is in $out/artifacts_$t/"
    grep -E -A40 'ERROR|runtime error|deadly signal|timeout|out-of-memory' "$out/$t.log" | head -80
    status=1
  fi
done
exit $status
