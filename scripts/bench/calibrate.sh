#!/usr/bin/env bash
# Wall time of each calibration method on the default material (scenes/calibrate.toml: the
# [rve] of the FE² default scene, 6 realizations, 1000 bootstrap resamples), median of RUNS
# runs of `fedem calibrate` with one method selected at a time, one thread.
#   scripts/bench/calibrate.sh [RUNS]        (default 5; needs a release build)
set -euo pipefail
cd "$(dirname "$0")/../.."
RUNS=${1:-5}
BIN=target/release/fedem
[ -x "$BIN" ] || cargo build --release --bin fedem
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT
median() { sort -g | awk '{a[NR]=$1} END {print (NR%2 ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2)}'; }
printf "%-16s %12s %12s\n" method "median_s" "method_s"
for m in probes shear_layer size_effect control_volume all; do
  if [ "$m" = all ]; then set_m='calibrate.methods=["probes","shear_layer","size_effect","control_volume"]'
  else set_m="calibrate.methods=[\"$m\"]"; fi
  walls=(); inner=()
  for r in $(seq "$RUNS"); do
    FEDEM_PROGRESS=0 "$BIN" calibrate scenes/calibrate.toml --out "$OUT/$m" \
      --set "$set_m" --set "calibrate.primary=\"${m/all/probes}\"" --set run.threads=1 >/dev/null
    walls+=("$(python3 -c "import json;print(json.load(open('$OUT/$m/summary.json'))['wall_s'])")")
    inner+=("$(python3 -c "import json;w=json.load(open('$OUT/$m/summary.json'))['throughput']['method_wall_s'];print(sum(w.values()))")")
  done
  printf "%-16s %12.3f %12.3f\n" "$m" "$(printf '%s\n' "${walls[@]}" | median)" "$(printf '%s\n' "${inner[@]}" | median)"
done
