#!/usr/bin/env bash
# Memory over a long realtime run (docs/reliability.md, "Memory over a long
# run"): a whole `minmax-mpc run` (launcher, recorder, controller) with an
# external simulator plant started with --ignore-target, so the run goes on
# whatever the controller does. The scenario's t_max is a day (what a long
# run allocates for, e.g. a per-sample buffer sized by t_max), and the run
# is stopped with SIGTERM after SECONDS. Every second it reads each
# process's VmRSS and RssAnon (private memory; VmRSS also counts the
# iceoryx2 shared-memory pages a process has touched so far, which grows
# until every page of its segments has been touched, then stops) from
# /proc/PID/status; at the end it prints, per process, the RSS after the
# warm-up and at the end, the least-squares slopes after the warm-up (kB
# per minute, and bytes per sample) and the largest rise of RssAnon between
# two readings after the warm-up: a slope made by one such step (a buffer
# reaching its high-water mark) is not a leak, which a longer run tells
# apart. The goal is 0 growth. Prints a Markdown table and the load.
#
#   bash benches/soak.sh [SECONDS] [DELTA] [WARMUP_S]   # default 60 s, δ = 0.005 s, 15 s
#   BIN=/other/target/release/minmax-mpc bash benches/soak.sh   # another build, same run
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${BIN:-target/release/minmax-mpc}
SECONDS_RUN=${1:-60}
DELTA=${2:-0.005}
WARMUP=${3:-15}
export IOX2_LOG_LEVEL=Error
WORK=$(mktemp -d)
ID="soak-$$"
trap 'kill -TERM "${launcher:-}" "${plant:-}" 2>/dev/null || true; rm -rf "$WORK"' EXIT

"$BIN" run --plant external --mode realtime --policy kaux --delta "$DELTA" \
  --t-max "${T_MAX:-86400}" --run-id "$ID" --output-dir "$WORK" --json \
  > "$WORK/summary.json" 2> "$WORK/launcher.err" & launcher=$!
for _ in $(seq 1 200); do
  [ -s "$WORK/$ID/scenario.toml" ] && break
  sleep 0.05
done
"$BIN" plant --run-id "$ID" --scenario "$WORK/$ID/scenario.toml" --ignore-target \
  --stats "$WORK/plant-stats.json" 2> "$WORK/plant.err" & plant=$!

role_of() { # the role of a child of the launcher: its first argument
  { tr '\0' ' ' < "/proc/$1/cmdline"; } 2>/dev/null | awk '{ print $2 }' || true
}
rss_of() { # VmRSS and RssAnon, kB
  { awk '/^VmRSS:/ { v = $2 } /^RssAnon:/ { a = $2 } END { if (v != "") print v, a }' < "/proc/$1/status"; } 2>/dev/null || true
}

start=$(date +%s.%N)
: > "$WORK/rss.tsv"
while kill -0 "$launcher" 2>/dev/null; do
  now=$(date +%s.%N)
  t=$(awk -v a="$start" -v b="$now" 'BEGIN { printf "%.2f", b - a }')
  if awk -v t="$t" -v s="$SECONDS_RUN" 'BEGIN { exit !(t >= s) }'; then
    kill -TERM "$launcher" 2>/dev/null || true
    break
  fi
  for pid in "$launcher" "$plant" $(pgrep -P "$launcher" || true); do
    case $pid in
      "$launcher") role=launcher ;;
      "$plant") role=plant ;;
      *) role=$(role_of "$pid") ;;
    esac
    rss=$(rss_of "$pid")
    [ -n "$rss" ] && [ -n "$role" ] && printf '%s\t%s\t%s\t%s\n' "$role" "$t" ${rss} >> "$WORK/rss.tsv"
  done
  sleep 1
done
wait "$launcher" || true
kill -TERM "$plant" 2>/dev/null || true
wait "$plant" || true

samples_per_s=$(awk -v d="$DELTA" 'BEGIN { printf "%.1f", 1 / d }')
echo "binary: $BIN; realtime, δ = $DELTA s ($samples_per_s samples/s), $SECONDS_RUN s, warm-up $WARMUP s"
echo
echo "| process | VmRSS after warm-up → end, kB | VmRSS slope, kB/min (B/sample) | RssAnon after warm-up → end, kB | RssAnon slope, kB/min (B/sample) | largest RssAnon step, kB (at s) |"
echo "|---|---|---|---|---|---|"
for role in launcher recorder controller plant; do
  awk -F'\t' -v r="$role" -v w="$WARMUP" -v sps="$samples_per_s" '
    $1 == r && $2 >= w { n++; sx += $2; sxx += $2 * $2
                         sy += $3; sxy += $2 * $3; sa += $4; sxa += $2 * $4
                         if (n == 1) { first = $3; firsta = $4 }
                         else if ($4 - lasta > step) { step = $4 - lasta; step_t = $2 }
                         last = $3; lasta = $4 }
    END {
      if (n < 3) { printf "| %s | too few samples (%d) | | | | |\n", r, n; exit }
      d = n * sxx - sx * sx
      slope = (n * sxy - sx * sy) / d; slopea = (n * sxa - sx * sa) / d   # kB per s
      printf "| %s | %d → %d | %.1f (%.2f) | %d → %d | %.1f (%.2f) | %d (%s) |\n", r, first, last, slope * 60,
        slope * 1024 / sps, firsta, lasta, slopea * 60, slopea * 1024 / sps, step, (step > 0 ? step_t : "-")
    }' "$WORK/rss.tsv"
done
echo
if [ -s "$WORK/plant-stats.json" ]; then
  echo "plant: $(tr -d '\n' < "$WORK/plant-stats.json" | grep -o '"samples": *[0-9]*') published"
fi
echo "launcher: $(grep -o '"samples_dropped":[^}]*}' "$WORK/summary.json" || echo "no samples_dropped field")"
echo "load: $(uptime | sed 's/.*load average: //')"
