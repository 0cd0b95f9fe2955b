#!/usr/bin/env bash
# FE² benchmarks (b) wall time per load step vs Gauss points and RVE size, 1 vs 2 threads, and
# (c) speed versus error against a fine FE² reference, both for the micropolar and the second-gradient coupling. About 15 minutes on 2 cores ((b) alone about 9).
# Writes scripts/bench/results/fe2/{fe2.md, fe2_scaling.csv, fe2_speed_error.csv, *.png}; --b-only or --c-only runs one of them;
# --c-periodic runs (c) for periodic RVE cells (fe2_c_periodic.md, fe2_speed_error_periodic.csv, *_periodic.png).
set -euo pipefail
cd "$(dirname "$0")/../.."
FEDEM_PROGRESS=0 cargo bench -p coupling --bench fe2 -- "$PWD/scripts/bench/results/fe2" "$@"
