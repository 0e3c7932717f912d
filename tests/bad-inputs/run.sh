#!/bin/bash
# Runs every row of expected.tsv through the sdfkit binary: bad_inputs (ctest).
# usage: run.sh SDFKIT SOURCE_DIR TMP_DIR
# A row: input <TAB> arguments <TAB> exit code <TAB> message. The input is a file of this folder,
# gen/NAME (made by generate.sh at test time) or missing/NAME (a path that does not exist).
# In the arguments and the message, {in} stands for the input's path, {out} for an output path
# in an empty folder. Each run must: exit with the code; print on stderr one short line
# (< 1000 bytes) holding "sdfkit: error: " + the message, never "internal error"; leave the output
# folder empty (nothing written, no temporary left); finish within 30 s.
# BAD_INPUTS_ONLY=REGEX runs the rows whose input matches; BAD_INPUTS_SHOW=1 prints each row as
# it runs today (input, arguments, exit code, first stderr line) instead of checking it, which is
# how a new row's message is written down (after reading it: is it the message a user needs?).
set -u
sdfkit=$(realpath "$1")
src=$2/tests/bad-inputs
tmp=$3/bad-inputs
rm -rf "$tmp"
mkdir -p "$tmp/gen" "$tmp/out"
if ! "$src/generate.sh" "$sdfkit" "$tmp/gen" >"$tmp/generate.log" 2>&1; then
  echo "generate.sh failed:"; cat "$tmp/generate.log"; exit 1
fi
failures=0 rows=0
while IFS=$'\t' read -r input args code message; do
  [[ -z "$input" || "$input" == \#* ]] && continue
  [[ -n "${BAD_INPUTS_ONLY:-}" && ! "$input" =~ $BAD_INPUTS_ONLY ]] && continue
  rows=$((rows + 1))
  case "$input" in
    gen/*) path="$tmp/$input" ;;
    missing/*) path="$tmp/$input" ;;
    *) path="$src/$input" ;;
  esac
  out="$tmp/out/result"
  a=${args//\{in\}/$path}; a=${a//\{out\}/$out}
  m=${message//\{in\}/$path}; m=${m//\{out\}/$out}; m=${m//\{src\}/$src}
  start=$(date +%s.%N)
  # shellcheck disable=SC2086  # the arguments are split as a shell would split them
  timeout 30 "$sdfkit" $a >"$tmp/stdout" 2>"$tmp/stderr"
  rc=$?
  secs=$(echo "$(date +%s.%N) - $start" | bc)
  err=$(head -c 2000 "$tmp/stderr")
  bytes=$(wc -c < "$tmp/stderr")
  lines=$(wc -l < "$tmp/stderr")
  problems=()
  [[ $rc == 124 ]] && problems+=("timed out after 30 s")
  [[ $rc != "$code" ]] && problems+=("exit $rc, expected $code")
  [[ "$err" != *"sdfkit: error: $m"* ]] && problems+=("message: expected 'sdfkit: error: $m'")
  (( bytes >= 1000 )) && problems+=("stderr is $bytes bytes")
  (( lines > 1 )) && problems+=("stderr has $lines lines")
  [[ "$err" == *"internal error"* ]] && problems+=("internal error")
  if [[ -n "$(ls -A "$tmp/out")" ]]; then problems+=("wrote $(ls -A "$tmp/out" | tr '\n' ' ')"); rm -rf "$tmp/out"/*; fi
  if [[ -n "${BAD_INPUTS_SHOW:-}" ]]; then
    printf '%s\t%s\t%s\t%s\n' "$input" "$args" "$rc" "$(head -n1 "$tmp/stderr" | head -c 400 | sed "s|^sdfkit: error: ||; s|$path|{in}|g")"
    rm -rf "$tmp/out"/*
    continue
  fi
  if (( ${#problems[@]} )); then
    failures=$((failures + 1))
    echo "FAIL $input: sdfkit $args (${secs}s)"
    for p in "${problems[@]}"; do echo "    $p"; done
    echo "    stderr: $(echo "$err" | head -c 300)"
  fi
done < "$src/expected.tsv"
echo "$rows rows, $failures failed"
[[ -n "${BAD_INPUTS_ONLY:-}${BAD_INPUTS_SHOW:-}" ]] && exit $((failures > 0))
(( rows >= 60 && failures == 0 ))
