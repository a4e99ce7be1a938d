#!/usr/bin/env bash
# Reproduces the analysis figures of docs/results.md on the real CMU calisthenics:
# builds a motion database on one sequence and reports the paper's tables and
# recognition accuracy on the other, both ways, with the improved defaults
# and with the paper's literal algorithms. Output in out/paper/.
set -euo pipefail
cd "$(dirname "$0")/.."
shared=${MOCAP_SHARED_DIR:-$(pwd)/../shared}
data="$shared/data/cmu_calisthenics"
[ -f "$data/13.asf" ] || { echo "paper_report: $data not found (set MOCAP_SHARED_DIR)"; exit 1; }
mocap=${MOCAP_BIN:-build/release/apps/mocap}
[ -x "$mocap" ] || { cmake -S . -B build/release -G Ninja >/dev/null && cmake --build build/release -j 2 --target mocap; }
out=out/paper
mkdir -p "$out"
for variant in improved literal; do
  flag=""; [ $variant = literal ] && flag="--literal"
  for pair in "13_29 13_30" "13_30 13_29"; do
    set -- $pair
    train=$1; test=$2
    db="$out/$variant-$train.db"
    rm -f "$db"
    "$mocap" db build --db "$db" --skeleton "$data/13.asf" $flag \
      --labels "$data/$train.labels.txt" --label-names "$data/BehaviorNames.txt" \
      "$data/$train.amc" >/dev/null 2>"$out/$variant-$train.build.log"
    "$mocap" report paper --db "$db" --skeleton "$data/13.asf" --test "$data/$test.amc" \
      --test-labels "$data/$test.labels.txt" --label-names "$data/BehaviorNames.txt" \
      -o "$out/$variant-train-$train-test-$test" >/dev/null 2>>"$out/$variant-$train.build.log"
    echo "== $variant: built on $train, tested on $test ($out/$variant-train-$train-test-$test/report.md)"
    sed -n '/## Table 1/,$p' "$out/$variant-train-$train-test-$test/report.md" | grep -v '^!\['
  done
done
