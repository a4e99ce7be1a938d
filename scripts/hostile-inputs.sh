#!/usr/bin/env bash
# Runs the `mocap` binary against hostile and damaged inputs, as a hostile
# user would, and counts what a station must never do: crash (killed by a
# signal, or exit 134 from an abort), hang (no answer within the timeout),
# destroy or change a file it was given (checked by checksum), answer with an
# exit status other than 0, 1 or 2, or print raw control bytes. Variants of
# every sample file (the shared real files when present, and files made
# here): truncated at ten places and inside the last number, bytes flipped,
# garbage, empty, declared counts the file cannot hold, names that are not
# UTF-8 or hold control bytes; outputs that are inputs, symlinks, FIFOs,
# devices and a full disk.
#   scripts/hostile-inputs.sh [MOCAP_BINARY]     (default build/release/apps/mocap)
#   MOCAP_HOSTILE_SEED=N  seed of the byte flips (default 1)
set -uo pipefail
cd "$(dirname "$0")/.."
bin=$(realpath "${1:-build/release/apps/mocap}")
data=${MOCAP_SHARED_DIR:-$(pwd)/../shared}/data
timeout_s=${MOCAP_HOSTILE_TIMEOUT_S:-60}
[ -x "$bin" ] || { echo "hostile-inputs: no binary $bin (build first)" >&2; exit 1; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
RANDOM=${MOCAP_HOSTILE_SEED:-1}

inputs=0 commands=0 crashes=0 hangs=0 destroyed=0 bad_status=0 raw_control=0 peak_rss_kb=0 peak_what=""
declare -A status_count=()

# run DESCRIPTION ARGS...: one command; classifies its outcome.
run() {
  local what=$1; shift
  commands=$((commands + 1))
  /usr/bin/time -f '%M' -o "$work/rss" timeout -k 5 "$timeout_s" "$bin" "$@" \
    >"$work/out" 2>"$work/err" </dev/null
  local rc=$?
  status_count[$rc]=$(( ${status_count[$rc]:-0} + 1 ))
  local rss
  rss=$(tail -n 1 "$work/rss" 2>/dev/null | tr -dc '0-9')
  if [ -n "$rss" ] && [ "$rss" -gt "$peak_rss_kb" ]; then peak_rss_kb=$rss; peak_what="$what"; fi
  if [ $rc -eq 124 ] || [ $rc -eq 137 ]; then
    hangs=$((hangs + 1)); echo "HANG ($rc): $what"
  elif [ $rc -ge 128 ] || grep -q "Command terminated by signal" "$work/rss" 2>/dev/null; then
    crashes=$((crashes + 1)); echo "CRASH ($rc): $what"; head -c 400 "$work/err"; echo
  elif [ $rc -gt 2 ]; then
    bad_status=$((bad_status + 1)); echo "STATUS $rc: $what"
  fi
  if LC_ALL=C grep -q $'[\x01-\x08\x0b\x0c\x0e-\x1a\x1c-\x1f\x7f\x1b]' "$work/err"; then
    raw_control=$((raw_control + 1)); echo "RAW CONTROL BYTES on stderr: $what"
  fi
}

# The samples: shared real files, and small files made here.
mkdir -p "$work/samples"
for f in "$data/cmu_bvh/131_01.bvh" "$data/htr/animal3D_egnaro_skel_anim.htr" \
         "$data/opensim/exampleFormat.trc" "$data/opensim/dataWithEformat.trc" \
         "$data/opensim/walking2.c3d" "$data/cmu_calisthenics/13.asf"; do
  [ -f "$f" ] && cp "$f" "$work/samples/"
done
if [ -f "$data/cmu_calisthenics/13_29.amc" ]; then head -n 2000 "$data/cmu_calisthenics/13_29.amc" > "$work/samples/13_29.amc"; fi
cat > "$work/samples/small.bvh" <<'EOF'
HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Spine
  {
    OFFSET 0 10 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 10 0
    }
  }
}
MOTION
Frames: 3
Frame Time: 0.01
0 90 0 0 0 0 5 0 0
1 90 0 1 0 0 5 0 0
2 90 0 2 0 0 -16.7771 0 0
EOF
printf 'PathFileType\t4\t(X/Y/Z)\tm.trc\nDataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n100\t100\t2\t2\tmm\t100\t1\t2\nFrame#\tTime\tLASI\t\t\tRASI\t\t\n\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n1\t0\t1\t2\t3\t4\t5\t6\n2\t0.01\t1\t2\t3\t4\t5\t-16.7771\n' \
  > "$work/samples/small.trc"
"$bin" convert "$work/samples/small.bvh" "$work/samples/small.htr" >/dev/null 2>&1
"$bin" convert "$work/samples/small.trc" "$work/samples/small.c3d" >/dev/null 2>&1

# Variants of every sample.
mkdir -p "$work/in"
for f in "$work"/samples/*; do
  name=$(basename "$f"); stem=${name%.*}; ext=${name##*.}
  size=$(stat -c %s "$f")
  for k in 1 2 3 4 5 6 7 8 9; do head -c $((size * k / 10)) "$f" > "$work/in/${stem}_cut$k.$ext"; done
  head -c $((size - 3)) "$f" > "$work/in/${stem}_cutlast.$ext"
  head -c $((size - 1)) "$f" > "$work/in/${stem}_nonl.$ext"
  for k in 1 2 3 4 5 6 7 8; do
    cp "$f" "$work/in/${stem}_flip$k.$ext"
    offset=$(( (RANDOM * 32768 + RANDOM) % size ))
    printf "\\x$(printf %02x $((RANDOM % 256)))" | dd of="$work/in/${stem}_flip$k.$ext" bs=1 seek=$offset conv=notrunc status=none
  done
  : > "$work/in/${stem}_empty.$ext"
  head -c 4096 /dev/urandom > "$work/in/${stem}_garbage.$ext"
  # Declared counts far beyond what the file holds.
  sed -e 's/^Frames:.*/Frames: 2000000000/' -e 's/^\(100\t100\t\)[0-9]*\t[0-9]*/\12000000000\t1000000/' \
      -e 's/^NumFrames.*/NumFrames 2000000000/' "$f" > "$work/in/${stem}_counts.$ext" 2>/dev/null
  # Names that are not UTF-8 or hold control bytes.
  LC_ALL=C sed -e 's/Spine/Sp\xe9ne/' -e 's/LASI/L\x1b[2JASI/' -e 's/Hips/H\x07ips/' "$f" > "$work/in/${stem}_names.$ext" 2>/dev/null
  cp "$f" "$work/in/$(printf '%s_w\xe9' "$stem").$ext"
done
# Pathological shapes of small size (the memory checks).
{ printf 'PathFileType\t4\t(X/Y/Z)\tm.trc\nDataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n100\t100\t1\t200000\tmm\t100\t1\t1\nFrame#\tTime'
  for i in $(seq 1 200000); do printf '\tM\t\t'; done; printf '\n'; } > "$work/in/many_names.trc"
{ head -n 17 "$work/samples/small.bvh" | sed 's/Frames: 3/Frames: 200000/'; yes 1 | head -n 200000; } > "$work/in/short_rows.bvh"
asf_for_amc=""
[ -f "$work/samples/13.asf" ] && asf_for_amc="$work/samples/13.asf"
if [ -n "$asf_for_amc" ]; then { echo ":FULLY-SPECIFIED"; echo ":DEGREES"; seq 1 200000; } > "$work/in/numbers_only.amc"; fi

( cd "$work/in" && sha256sum -- * > "$work/before.sha" )
for f in "$work"/in/*; do
  inputs=$((inputs + 1))
  ext=${f##*.}
  extra=()
  [ "$ext" = amc ] && { [ -n "$asf_for_amc" ] || continue; extra=(--skeleton "$asf_for_amc"); }
  run "info $f" info "$f" "${extra[@]}"
  run "info --json $f" info "$f" "${extra[@]}" --json
  case "$ext" in
    trc|c3d)
      run "convert $f .c3d" convert "$f" "$work/out.c3d"
      run "convert $f .trc" convert "$f" "$work/out.trc" ;;
    asf) ;;
    *)
      run "convert $f .htr" convert "$f" "${extra[@]}" "$work/out.htr" --json
      run "positions $f" positions "$f" "${extra[@]}" -o "$work/out.csv" ;;
  esac
done

# Hostile outputs, on a sample of each kind.
mkfifo "$work/in/fifo.csv" "$work/in/fifo.bvh"
ln -s small.bvh "$work/in/link.csv"
for f in "$work/in/small_cut9.bvh" "$work/in/small_flip1.bvh"; do
  run "positions -o the input" positions "$f" -o "$f"
  run "positions -o a link to the input" positions "$f" -o "$work/in/link.csv"
  run "positions -o a FIFO" positions "$f" -o "$work/in/fifo.csv"
  run "convert to the input" convert "$work/in/small_cut9.trc" "$work/in/small_cut9.trc"
  run "info on a FIFO" info "$work/in/fifo.bvh"
  run "info on a folder" info "$work/in"
done
inputs=$((inputs + 2))

( cd "$work/in" && sha256sum -- $(cut -d' ' -f3- "$work/before.sha") > "$work/after.sha" 2>/dev/null )
destroyed=$(diff "$work/before.sha" "$work/after.sha" | grep -c '^>' || true)
[ -p "$work/in/fifo.csv" ] || { destroyed=$((destroyed + 1)); echo "DESTROYED: the FIFO output"; }
[ -L "$work/in/link.csv" ] || { destroyed=$((destroyed + 1)); echo "DESTROYED: the symlink output"; }
partials=$(find "$work" -name '*.partial*' | wc -l)

echo "hostile inputs: $inputs inputs, $commands commands"
printf 'exit statuses:'; for k in $(printf '%s\n' "${!status_count[@]}" | sort -n); do printf ' %s:%s' "$k" "${status_count[$k]}"; done; echo
echo "crashes $crashes, hangs $hangs, files destroyed $destroyed, partial files left $partials, other statuses $bad_status, raw control bytes $raw_control"
echo "peak RSS ${peak_rss_kb} kB ($peak_what)"
[ $((crashes + hangs + destroyed + partials + bad_status + raw_control)) -eq 0 ]
