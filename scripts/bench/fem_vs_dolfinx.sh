#!/usr/bin/env bash
# fedem against dolfinx 0.5.2 on the plate with a hole (FE_PROBLEMS.md H, the exact Cosserat
# far field as Dirichlet data on the outer edges, so the SCF error is the discretization error):
# the same gmsh meshes (meshes/geo/plate_hole.geo, n elements per 45° of the hole arc),
# the same element orders (T6/T3 = P2/P1 and Q9/Q4 = Q2/Q1), in one run:
#   - fedem: `cargo run --release -p macro_fem --example bench_hole`, 1 and 2 rayon threads;
#   - dolfinx: scripts/bench/fem_vs_dolfinx.py (one process per mesh; JIT warm-up run excluded),
#     with MUMPS LU (dolfinx's usual direct solve) and MUMPS LDLᵀ (the SPD matrix), in one
#     process and on two MPI processes (`mpirun -n 2`, one BLAS thread each: two cores, as
#     fedem's two threads),
#     run mesh by mesh back to back with fedem, the load average logged (load.txt);
#   - table (Markdown), series (JSON) and plot (PNG) of wall time against DOFs and against the
#     SCF error (the two codes solve the same discrete problem: their SCFs agree to 1e-8,
#     checked).
#
#   bash scripts/bench/fem_vs_dolfinx.sh [OUT_DIR] [N_LIST] [REPEAT]
#   (defaults: out/bench_fem_vs_dolfinx, "4 8 16 32 64", 3)
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/../.." && pwd)"
OUT="${1:-$ROOT/out/bench_fem_vs_dolfinx}"
NS="${2:-4 8 16 32 64}"
REPEAT="${3:-3}"
PY=/usr/bin/python3
mkdir -p "$OUT"
"$PY" -c "import dolfinx" 2>/dev/null || { echo "dolfinx is not importable on $PY: run scripts/install_fenicsx.sh"; exit 1; }
(cd "$ROOT" && cargo build --release -p macro_fem --example bench_hole)
BIN="$ROOT/target/release/examples/bench_hole"
: > "$OUT/fedem.jsonl"
: > "$OUT/dolfinx.jsonl"
: > "$OUT/load.txt"
# dolfinx's MUMPS runs its dense kernels through the system BLAS: the reference netlib one
# (libblas3) makes it 2.4× slower than OpenBLAS (scripts/install_fenicsx.sh installs it).
BLAS="$(readlink -f /usr/lib/x86_64-linux-gnu/libblas.so.3 2>/dev/null || echo unknown)"
echo "BLAS of dolfinx: $BLAS" | tee -a "$OUT/load.txt"
case "$BLAS" in *openblas*) ;; *) echo "WARNING: dolfinx does not use OpenBLAS here; its times are not its best" | tee -a "$OUT/load.txt";; esac
for spec in "T6/T3 0" "Q9/Q4 1"; do
  set -- $spec
  el=$1; quads=$2
  meshes=()
  for n in $NS; do
    m="$OUT/hole_q${quads}_n$n.msh"
    gmsh -2 -v 0 "$ROOT/meshes/geo/plate_hole.geo" -setnumber n "$n" -setnumber quads "$quads" -format msh41 -bin -o "$m"
    meshes+=("$m")
  done
  # Mesh by mesh, dolfinx and fedem back to back, so that a change of the machine's load
  # during the run affects both sides of a ratio alike; the load average is logged.
  for m in "${meshes[@]}"; do
    echo "$(date -u +%H:%M:%S) $el $(basename "$m") load $(cut -d' ' -f1-3 /proc/loadavg)" | tee -a "$OUT/load.txt"
    echo "== $el $(basename "$m"): dolfinx"
    "$PY" "$ROOT/scripts/bench/fem_vs_dolfinx.py" dolfinx "$el" exact "$REPEAT" "$m" | tee -a "$OUT/dolfinx.jsonl"
    echo "== $el $(basename "$m"): dolfinx, MUMPS Cholesky"
    "$PY" "$ROOT/scripts/bench/fem_vs_dolfinx.py" dolfinx-cholesky "$el" exact "$REPEAT" "$m" | tee -a "$OUT/dolfinx.jsonl"
    for f in dolfinx dolfinx-cholesky; do
      echo "== $el $(basename "$m"): $f, 2 MPI processes"
      OPENBLAS_NUM_THREADS=1 OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 \
        mpirun -n 2 --bind-to none "$PY" "$ROOT/scripts/bench/fem_vs_dolfinx.py" $f "$el" exact "$REPEAT" "$m" | tee -a "$OUT/dolfinx.jsonl"
    done
    for t in 1 2; do
      echo "== $el $(basename "$m"): fedem, $t thread(s)"
      RAYON_NUM_THREADS=$t "$BIN" --element "$el" --loading exact --repeat "$REPEAT" "$m" | tee -a "$OUT/fedem.jsonl"
    done
  done
done
echo "$(date -u +%H:%M:%S) end load $(cut -d' ' -f1-3 /proc/loadavg)" | tee -a "$OUT/load.txt"
"$PY" "$ROOT/scripts/bench/fem_vs_dolfinx.py" report "$OUT/fedem.jsonl" "$OUT/dolfinx.jsonl" "$OUT/fem_vs_dolfinx"
