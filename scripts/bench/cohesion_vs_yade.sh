#!/usr/bin/env bash
# Bonded DEM throughput: fedem's beam-bonded `compression_beam` (1000 Voronoi particles, 2876
# beams) and interface-bonded `tension_interface` (1600 particles, 4646 interfaces, n_ip = 4)
# against Yade's CohFrictMat bonded disks with the moment law on (scripts/bench/yade_cohfrict.py)
# of the same particle counts — particle-steps per second on 1 and 2 threads, medians of REPS
# runs of STEPS steps (stepping loop only, as summary.json's throughput reports it) — and the
# integration points per second of the interface law (criterion bench `interface_law`).
#
#   scripts/bench/cohesion_vs_yade.sh                 # STEPS=3000 REPS=3, writes out/bench_cohesion/
#   STEPS=5000 REPS=5 scripts/bench/cohesion_vs_yade.sh
set -euo pipefail
cd "$(dirname "$0")/../.."
STEPS=${STEPS:-3000}
REPS=${REPS:-3}
OUT=${OUT:-out/bench_cohesion}
mkdir -p "$OUT"
cargo build --release --bin fedem >/dev/null 2>&1
export FEDEM_PROGRESS=0

median() { python3 -c 'import sys,statistics; v=[float(x) for x in sys.stdin.read().split()]; print(statistics.median(v))'; }

results="$OUT/results.jsonl"
: > "$results"
for case in "compression_beam:1000" "tension_interface:1600"; do
  IFS=: read -r SCENE N <<< "$case"
  for T in 1 2; do
    f=$(for _ in $(seq "$REPS"); do
      d="$OUT/fedem_${SCENE}_${T}"
      target/release/fedem dem "scenes/$SCENE.toml" --out "$d" \
        --set run.threads="$T" --set run.max_steps="$STEPS" \
        --set output.png=false --set output.contacts=false --set output.vtk_every=0 \
        --set output.curve_every=1000 >/dev/null 2>&1 || true
      python3 -c "import json;print(json.load(open('$d/summary.json'))['throughput']['particle_steps_per_s'])"
    done | median)
    y=$(for _ in $(seq "$REPS"); do
      yade -j"$T" -n -x scripts/bench/yade_cohfrict.py "$N" "$STEPS" 2>/dev/null | grep '^{' | \
        python3 -c "import json,sys;print(json.loads(sys.stdin.read())['particle_steps_per_s'])"
    done | median)
    echo "{\"scene\": \"$SCENE\", \"particles\": $N, \"threads\": $T, \"steps\": $STEPS, \"fedem\": $f, \"yade\": $y}" >> "$results"
  done
done

# Integration points per second of the interface law (one core), per regime of the return.
cargo bench -p micro_dem --bench interface_law -- --warm-up-time 1 --measurement-time 3 2>/dev/null \
  | tee "$OUT/interface_law.txt" >/dev/null || true

python3 - "$results" "$OUT/interface_law.txt" <<'PY'
import json, re, sys
rows = [json.loads(l) for l in open(sys.argv[1])]
print("| scene | particles | threads | fedem particle-steps/s | per core | Yade CohFrictMat particle-steps/s | per core | fedem/Yade |")
print("|---|---:|---:|---:|---:|---:|---:|---:|")
for r in rows:
    t = r["threads"]
    print(f"| {r['scene']} | {r['particles']} | {t} | {r['fedem']:.3e} | {r['fedem']/t:.3e} | {r['yade']:.3e} | {r['yade']/t:.3e} | {r['fedem']/r['yade']:.2f} |")
name = None
print()
print("| interface law regime | integration points/s (median) |")
print("|---|---:|")
for line in open(sys.argv[2]):
    m = re.match(r"^(interface_law/\S+)", line.strip())
    if m:
        name = m.group(1)
    m = re.search(r"thrpt:\s+\[\S+ \S+ (\S+) (\S+)", line)
    if m and name:
        v, unit = float(m.group(1)), m.group(2)
        scale = {"Kelem/s": 1e3, "Melem/s": 1e6, "Gelem/s": 1e9, "elem/s": 1.0}[unit]
        print(f"| {name} | {v * scale:.3e} |")
        name = None
PY
