#!/usr/bin/env bash
# DEM throughput: fedem (polygons, scenes/biaxial_dense.toml) against Yade (disks) — the
# particle-steps per second per core of the same number of particles over the same number
# of steps, on 1 and 2 threads, medians of REPS runs.
#
#   scripts/bench/dem_vs_yade.sh            # STEPS=3000 REPS=3, writes out/bench/
#   STEPS=5000 REPS=5 scripts/bench/dem_vs_yade.sh
#
# fedem: `fedem dem scenes/biaxial_dense.toml` (2560 particles; the 10 000-particle case is
# the same scene 80 cm × 125 cm), throughput as summary.json reports it (stepping loop only,
# no set-up, no output). The first STEPS steps are the consolidation under the side pressure
# and the start of the platen ramp: every Voronoi neighbour pair is in contact.
# Yade: scripts/bench/yade_biaxial.py — the same count of frictional disks on a hexagonal
# lattice of the same spacing (six contacts each, like the Voronoi cells), platens, same Δt.
set -euo pipefail
cd "$(dirname "$0")/../.."
STEPS=${STEPS:-3000}
REPS=${REPS:-3}
OUT=${OUT:-out/bench}
mkdir -p "$OUT"
cargo build --release --bin fedem >/dev/null
export FEDEM_PROGRESS=0

median() { python3 -c 'import sys,statistics; v=[float(x) for x in sys.stdin.read().split()]; print(statistics.median(v))'; }

results="$OUT/results.jsonl"
: > "$results"
for case in "2560:40:64" "10000:80:125"; do
  IFS=: read -r N W H <<< "$case"
  for T in 1 2; do
    f=$(for _ in $(seq "$REPS"); do
      d="$OUT/fedem_${N}_${T}"
      target/release/fedem dem scenes/biaxial_dense.toml --out "$d" \
        --set run.threads="$T" --set run.max_steps="$STEPS" \
        --set specimen.width="$W" --set specimen.height="$H" \
        --set output.png=false --set output.contacts=false --set output.vtk_every=0 \
        --set output.curve_every=1000 >/dev/null
      python3 -c "import json;print(json.load(open('$d/summary.json'))['throughput']['particle_steps_per_s'])"
    done | median)
    y=$(for _ in $(seq "$REPS"); do
      yade -j"$T" -n -x scripts/bench/yade_biaxial.py "$N" "$STEPS" 2>/dev/null | grep '^{' | \
        python3 -c "import json,sys;print(json.loads(sys.stdin.read())['particle_steps_per_s'])"
    done | median)
    load=$(cut -d' ' -f1 /proc/loadavg)
    echo "{\"particles\": $N, \"threads\": $T, \"steps\": $STEPS, \"fedem\": $f, \"yade\": $y, \"load1\": $load}" >> "$results"
  done
done

python3 - "$results" <<'PY'
import json, sys
rows = [json.loads(l) for l in open(sys.argv[1])]
print("| particles | threads | fedem particle-steps/s | per core | Yade particle-steps/s | per core | fedem/Yade | load avg (1 min) |")
print("|---:|---:|---:|---:|---:|---:|---:|---:|")
for r in rows:
    t = r["threads"]
    print(f"| {r['particles']} | {t} | {r['fedem']:.3e} | {r['fedem']/t:.3e} | {r['yade']:.3e} | {r['yade']/t:.3e} | {r['fedem']/r['yade']:.2f} | {r['load1']:.2f} |")
PY
