#!/usr/bin/env bash
# What a SIGKILL of the recorder loses, against its flush interval
# (docs/reliability.md, "Loss at a kill"). For each interval: a realtime
# run (plant --ignore-target, so it keeps going), the recorder SIGKILLed
# at a random 2.5-3.5 s, and from the cut file (Python's streaming reader,
# independent of the Rust writer): the time between the last recorded
# state and the kill, and the messages of that time (at the file's own
# message rate). Also the size of a whole 6 s file per interval (chunks
# cost compression). Prints a Markdown table and the load.
#
#   bash benches/kill_loss.sh [TRIALS] [INTERVALS...]   # default 4 trials; 1 0.5 0.25 0.1
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${BIN:-target/release/minmax-mpc}
PY=${PY:-.venv/bin/python}
TRIALS=${1:-4}
shift || true
INTERVALS=("${@:-1 0.5 0.25 0.1}")
read -r -a INTERVALS <<< "${INTERVALS[*]}"
export IOX2_LOG_LEVEL=Error
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
cat > "$WORK/scenario.toml" <<TOML
mode = "realtime"
policy = "kaux"
x0 = [0.7, 0.5, 2.5]
t_max = 30.0
disturbance = "none"
TOML

# Messages in the file, first and last log_time (ns), last state log_time.
summarise() {
  "$PY" - "$1" <<'PY'
import sys
from mcap.stream_reader import StreamReader
from mcap.records import Channel, Message
topics, n, first, last, last_state = {}, 0, None, 0, 0
try:
    for r in StreamReader(open(sys.argv[1], "rb"), skip_magic=False).records:
        if isinstance(r, Channel):
            topics[r.id] = r.topic
        elif isinstance(r, Message):
            n += 1
            first = r.log_time if first is None else min(first, r.log_time)
            last = max(last, r.log_time)
            if topics.get(r.channel_id) == "/plant/state":
                last_state = max(last_state, r.log_time)
except Exception:
    pass
print(n, first or 0, last, last_state)
PY
}

# Starts recorder (interval $3, file $2), controller and plant of run $1;
# sets rec, ctl and plant to their pids.
start_run() {
  "$BIN" recorder record --run-id "$1" --output "$2" --scenario "$WORK/scenario.toml" \
    --flush-interval-s "$3" 2>/dev/null & rec=$!
  sleep 0.5
  "$BIN" controller --run-id "$1" --scenario "$WORK/scenario.toml" 2>/dev/null & ctl=$!
  "$BIN" plant --run-id "$1" --scenario "$WORK/scenario.toml" --ignore-target 2>/dev/null & plant=$!
}

echo "| flush interval | trials | time lost at SIGKILL, s (mean / max) | messages lost (mean / max) | bytes of a 6 s run |"
echo "|---|---|---|---|---|"
for interval in "${INTERVALS[@]}"; do
  lost_t=(); lost_n=()
  for trial in $(seq 1 "$TRIALS"); do
    id="kill-loss-$$-$trial-${interval/./_}"
    out="$WORK/$id.mcap"
    start_run "$id" "$out" "$interval"
    sleep "$(awk -v s="$RANDOM" 'BEGIN { printf "%.3f", 2.5 + (s % 1000) / 1000 }')"
    kill_ns=$(date +%s%N); kill -KILL "$rec"
    kill -TERM "$ctl" "$plant" 2>/dev/null || true
    wait "$rec" "$ctl" "$plant" 2>/dev/null || true
    read -r n first last last_state < <(summarise "$out")
    lost_t+=("$(awk -v k="$kill_ns" -v l="$last_state" 'BEGIN { printf "%.3f", (k - l) / 1e9 }')")
    lost_n+=("$(awk -v k="$kill_ns" -v l="$last" -v f="$first" -v n="$n" \
      'BEGIN { r = (l > f) ? n / ((l - f) / 1e9) : 0; printf "%.0f", r * (k - l) / 1e9 }')")
  done
  # A whole run of 6 s: what the interval costs in file size.
  id="kill-loss-$$-size-${interval/./_}"
  out="$WORK/$id.mcap"
  start_run "$id" "$out" "$interval"
  sleep 6
  kill -TERM "$ctl" "$plant" 2>/dev/null || true
  wait "$ctl" "$plant" 2>/dev/null || true
  kill -TERM "$rec"; wait "$rec" 2>/dev/null || true
  size=$(stat -c %s "$out")
  stats() { printf '%s\n' "$@" | awk '{ s += $1; if ($1 > m) m = $1 } END { printf "%.3g / %.3g", s / NR, m }'; }
  echo "| $interval s | $TRIALS | $(stats "${lost_t[@]}") | $(stats "${lost_n[@]}") | $size |"
done
echo
echo "load: $(uptime | sed 's/.*load average: //')"
