#!/usr/bin/env bash
# What a SIGKILL of the recorder loses, against its flush interval
# (docs/reliability.md, "Loss at a kill"). For each interval: a realtime
# run (plant --ignore-target, so it keeps going); once the recorder's file
# holds a state sample (the run is up and has been flushed at least once;
# on a loaded machine the start-up alone can take seconds), the recorder is
# SIGKILLed at a random 1.5-2.5 s (a 1 s spread: a whole number of every
# interval, so the kill falls at a uniformly random point of a flush
# window). From the cut file (Python's streaming reader, independent of the
# Rust writer): the time between the last recorded state and the kill, and
# the messages of that time (at the file's own message rate). Also the
# size of a whole file of 6 s after its first flushed state, per interval (chunks cost compression). Prints a
# Markdown table and the load.
#
# A trial whose figures are impossible (a cut file with no state, a last
# state after the kill, a loss longer than the recorder ran) stops the
# bench with exit 1 and a message naming the trial; its files are kept.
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
# Longest wait for the first recorded state of a run, s.
START_TIMEOUT_S=${START_TIMEOUT_S:-60}
export IOX2_LOG_LEVEL=Error
WORK=$(mktemp -d)
cleanup() {
  local status=$?
  kill -TERM ${rec:-} ${ctl:-} ${plant:-} 2>/dev/null || true
  if [ "$status" -eq 0 ]; then rm -rf "$WORK"; else echo "kill_loss: files kept in $WORK" >&2; fi
}
trap cleanup EXIT
cat > "$WORK/scenario.toml" <<TOML
mode = "realtime"
policy = "kaux"
x0 = [0.7, 0.5, 2.5]
t_max = 30.0
disturbance = "none"
TOML

# Messages in the file, first and last log_time (ns), last state log_time;
# "0 0 0 0" for a file with no message. A cut file ends in a broken record:
# the reader stops there.
summarise() {
  "$PY" - "$1" <<'PY'
import sys
from mcap.stream_reader import StreamReader
from mcap.records import Channel, Message
topics, n, first, last, last_state = {}, 0, None, 0, 0
try:
    with open(sys.argv[1], "rb") as f:
        for r in StreamReader(f, skip_magic=False).records:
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
print(n, 0 if first is None else first, last, last_state)
PY
}

# Waits (at most START_TIMEOUT_S) until file $1 holds a state sample that
# the streaming reader can read; exit 1 if it never does.
wait_for_state() {
  "$PY" - "$1" "$START_TIMEOUT_S" <<'PY'
import sys, time
from mcap.stream_reader import StreamReader
from mcap.records import Channel, Message
path, deadline = sys.argv[1], time.monotonic() + float(sys.argv[2])
def has_state():
    topics = {}
    try:
        with open(path, "rb") as f:
            for r in StreamReader(f, skip_magic=False).records:
                if isinstance(r, Channel):
                    topics[r.id] = r.topic
                elif isinstance(r, Message) and topics.get(r.channel_id) == "/plant/state":
                    return True
    except Exception:
        pass
    return False
while not has_state():
    if time.monotonic() > deadline:
        sys.exit(1)
    time.sleep(0.05)
PY
}

# The last lines of each process's stderr for trial file $1.
stderr_tails() {
  local role
  for role in rec ctl plant; do
    echo "  $role stderr: $(tail -n 3 "$1.$role.err" 2>/dev/null | tr '\n' ' ')"
  done
}

# Stops the bench: trial $1 (a description) is impossible for reason $2.
impossible() {
  echo "kill_loss: IMPOSSIBLE result in $1: $2" >&2
  stderr_tails "$3" >&2
  exit 1
}

# Starts recorder (interval $3, file $2), controller and plant of run $1;
# sets rec, ctl and plant to their pids and rec_start_ns.
start_run() {
  rec_start_ns=$(date +%s%N)
  "$BIN" recorder record --run-id "$1" --output "$2" --scenario "$WORK/scenario.toml" \
    --flush-interval-s "$3" 2>"$2.rec.err" & rec=$!
  sleep 0.5
  "$BIN" controller --run-id "$1" --scenario "$WORK/scenario.toml" 2>"$2.ctl.err" & ctl=$!
  "$BIN" plant --run-id "$1" --scenario "$WORK/scenario.toml" --ignore-target \
    2>"$2.plant.err" & plant=$!
}

stop_run() {
  kill -TERM "$ctl" "$plant" 2>/dev/null || true
  wait "$ctl" "$plant" 2>/dev/null || true
}

echo "| flush interval | trials | time lost at SIGKILL, s (mean / max) | messages lost (mean / max) | bytes of a 6 s run |"
echo "|---|---|---|---|---|"
for interval in "${INTERVALS[@]}"; do
  lost_t=(); lost_n=()
  for trial in $(seq 1 "$TRIALS"); do
    id="kill-loss-$$-$trial-${interval/./_}"
    what="trial $trial of flush interval $interval s (run id $id)"
    out="$WORK/$id.mcap"
    start_run "$id" "$out" "$interval"
    if ! wait_for_state "$out"; then
      impossible "$what" "no state sample recorded within ${START_TIMEOUT_S} s of the start" "$out"
    fi
    sleep "$(awk -v s="$RANDOM" 'BEGIN { printf "%.3f", 1.5 + (s % 1000) / 1000 }')"
    kill_ns=$(date +%s%N); kill -KILL "$rec"
    wait "$rec" 2>/dev/null || true
    stop_run
    read -r n first last last_state < <(summarise "$out")
    # Every check in ns, exact integers (bash arithmetic is 64-bit).
    if [ "$n" -eq 0 ] || [ "$last_state" -eq 0 ]; then
      impossible "$what" "the cut file holds no state sample ($n messages), yet one was read before the kill" "$out"
    fi
    if [ "$last_state" -gt "$kill_ns" ]; then
      impossible "$what" "last state log_time $last_state ns is after the kill at $kill_ns ns" "$out"
    fi
    if [ $((kill_ns - last_state)) -gt $((kill_ns - rec_start_ns)) ]; then
      impossible "$what" "loss $((kill_ns - last_state)) ns is longer than the recorder ran ($((kill_ns - rec_start_ns)) ns)" "$out"
    fi
    if [ "$last" -le "$first" ]; then
      impossible "$what" "no message rate: first log_time $first ns, last $last ns ($n messages)" "$out"
    fi
    lost_t+=("$(awk -v d="$((kill_ns - last_state))" 'BEGIN { printf "%.3f", d / 1e9 }')")
    lost_n+=("$(awk -v d="$((kill_ns - last))" -v span="$((last - first))" -v n="$n" \
      'BEGIN { printf "%.0f", n / (span / 1e9) * d / 1e9 }')")
  done
  # A whole run of 6 s: what the interval costs in file size.
  id="kill-loss-$$-size-${interval/./_}"
  out="$WORK/$id.mcap"
  start_run "$id" "$out" "$interval"
  if ! wait_for_state "$out"; then
    impossible "the 6 s run of flush interval $interval s (run id $id)" "no state sample recorded within ${START_TIMEOUT_S} s of the start" "$out"
  fi
  sleep 6
  stop_run
  kill -TERM "$rec"; wait "$rec" 2>/dev/null || true
  read -r n _ _ last_state < <(summarise "$out")
  if [ "$last_state" -eq 0 ]; then
    impossible "the 6 s run of flush interval $interval s (run id $id)" "its file holds no state sample ($n messages)" "$out"
  fi
  size=$(stat -c %s "$out")
  stats() { printf '%s\n' "$@" | awk '{ s += $1; if ($1 > m) m = $1 } END { printf "%.3g / %.3g", s / NR, m }'; }
  echo "| $interval s | $TRIALS | $(stats "${lost_t[@]}") | $(stats "${lost_n[@]}") | $size |"
done
echo
echo "load: $(uptime | sed 's/.*load average: //')"
