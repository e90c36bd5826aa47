#!/usr/bin/env bash
# A stand-in for `mhgame run` in the sweep tests and benchmark: takes the same arguments
# (`[OPTIONS] run CONFIG --seed N --set key=value ... --out DIR`) and writes a summary.json whose
# metrics are a deterministic function of the seed, the variant and the parameters.
# OPTIONS (before `run`) inject faults on a matching KEY=VALUE (a --set, or seed=N):
#   --abort-on K=V   abort (SIGABRT) without a summary      --fail-on K=V  exit 1, end sumo_error
#   --hang-on K=V    sleep forever (for timeouts)            --sleep S      sleep S s in every run
#   --spin S         busy CPU for S s in every run           --no-summary-on K=V  exit 0, no file
set -u
abort_on=() fail_on=() hang_on=() nosum_on=()
sleep_s=0 spin_s=0
while [[ $# -gt 0 && "$1" != run ]]; do
  case "$1" in
    --abort-on) abort_on+=("$2"); shift 2 ;;
    --fail-on) fail_on+=("$2"); shift 2 ;;
    --hang-on) hang_on+=("$2"); shift 2 ;;
    --no-summary-on) nosum_on+=("$2"); shift 2 ;;
    --sleep) sleep_s=$2; shift 2 ;;
    --spin) spin_s=$2; shift 2 ;;
    *) echo "fake_worker: unknown option $1" >&2; exit 2 ;;
  esac
done
[[ "${1:-}" == run ]] || { echo "fake_worker: expected 'run'" >&2; exit 2; }
shift
config=$1; shift
seed=23423 out="" variant=game
sets=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --seed) seed=$2; shift 2 ;;
    --set) sets+=("$2"); [[ "$2" == planner.variant=* ]] && variant=${2#planner.variant=}; shift 2 ;;
    --out) out=$2; shift 2 ;;
    *) echo "fake_worker: unknown argument $1" >&2; exit 2 ;;
  esac
done
[[ -n "$out" ]] || { echo "fake_worker: no --out" >&2; exit 2; }
[[ -f "$config" ]] || { echo "fake_worker: no config $config" >&2; exit 2; }
mkdir -p "$out"
echo "fake_worker: config=$config seed=$seed variant=$variant sets=${sets[*]:-}"

matches() {  # matches LIST...: is any K=V of the list among the sets or seed=N?
  local want
  for want in "$@"; do
    [[ "$want" == "seed=$seed" ]] && return 0
    local s
    for s in "${sets[@]:-}"; do [[ "$s" == "$want" ]] && return 0; done
  done
  return 1
}

if [[ ${#abort_on[@]} -gt 0 ]] && matches "${abort_on[@]}"; then
  echo "fake_worker: injected abort" >&2
  kill -ABRT $$
fi
if [[ ${#hang_on[@]} -gt 0 ]] && matches "${hang_on[@]}"; then
  echo "fake_worker: injected hang"
  sleep 100000
fi
[[ "$sleep_s" != 0 ]] && sleep "$sleep_s"
if [[ "$spin_s" != 0 ]]; then
  end=$(awk -v n="${EPOCHREALTIME/,/.}" -v d="$spin_s" 'BEGIN{printf "%.6f", n + d}')
  while awk -v n="${EPOCHREALTIME/,/.}" -v e="$end" 'BEGIN{exit !(n < e)}'; do :; done
fi
if [[ ${#nosum_on[@]} -gt 0 ]] && matches "${nosum_on[@]}"; then
  echo "fake_worker: injected missing summary"
  exit 0
fi

# The parameter value (any numeric --set other than planner.variant) shapes the metrics.
p=0.5
for s in "${sets[@]:-}"; do
  case "$s" in planner.variant=*) ;; *=*) v=${s#*=}; [[ "$v" =~ ^-?[0-9.]+$ ]] && p=$v ;; esac
done
case "$variant" in game) vi=0 ;; ignore) vi=1 ;; cautious) vi=2 ;; predict_then_plan) vi=3 ;; *) vi=4 ;; esac
end_reason=completed code=0
if [[ ${#fail_on[@]} -gt 0 ]] && matches "${fail_on[@]}"; then end_reason=sumo_error code=1; fi
awk -v seed="$seed" -v p="$p" -v vi="$vi" -v variant="$variant" -v er="$end_reason" \
    -v cfg="$config" 'BEGIN {
  h = (seed * 7919 + vi * 104729 + int(p * 1000) * 31) % 1000
  coll = (h % 7 == 0 || (vi == 1 && h % 3 == 0)) ? 1 : 0
  if (coll && er == "completed") er2 = "collision"; else er2 = er
  gap = 2 + (h % 97) / 10.0 + p
  ttc = (seed % 5 == 0) ? "null" : sprintf("%.6f", 1 + (h % 53) / 10.0 + vi * 0.1)
  jerk = 0.5 + (h % 29) / 20.0 + p * 0.3
  speed = 25 + (h % 17) / 4.0 - p
  printf "{\n  \"end_reason\": \"%s\",\n  \"seed\": %d,\n  \"variant\": \"%s\",\n", er2, seed, variant
  printf "  \"metrics\": {\"collisions\": %d, \"collisions_ours\": %d, \"collisions_sumo\": 0,", coll, coll
  printf " \"min_gap_m\": %.6f, \"min_ttc_s\": %s, \"time_headway_below_s\": %.3f, \"max_drac\": %.4f,", gap, ttc, (h % 11) / 10.0, (h % 13) / 5.0
  printf " \"accel_long_rms\": %.6f, \"accel_long_max\": %.6f, \"accel_lat_rms\": %.6f, \"accel_lat_max\": %.6f,", jerk / 2, jerk, jerk / 5, jerk / 2.5
  printf " \"jerk_long_rms\": %.6f, \"jerk_long_max\": %.6f, \"jerk_lat_rms\": %.6f, \"jerk_lat_max\": %.6f,", jerk, jerk * 3, jerk / 3, jerk
  printf " \"mean_speed_mps\": %.6f, \"progress_m\": %.3f, \"time_loss_s\": %.6f, \"lane_changes\": %d,", speed, speed * 60, 30 - speed, h % 3
  printf " \"replans\": 600, \"fallbacks\": %d, \"replan_latency_p50_ms\": %.3f, \"replan_latency_p95_ms\": %.3f, \"replan_latency_max_ms\": %.3f},\n", h % 5, 10 + h % 7, 20 + h % 9, 40 + h % 11
  printf "  \"config\": {\"scenario\": \"%s\", \"seed\": %d, \"p\": %s},\n", cfg, seed, p
  printf "  \"versions\": {\"mhgame\": \"fake-0.1\", \"sumo\": \"1.15.0\"}\n}\n"
}' > "$out/summary.json.tmp" && mv "$out/summary.json.tmp" "$out/summary.json"
echo "fake_worker: wrote $out/summary.json"
exit $code
