#!/usr/bin/env python3
"""Critical band directions of the default scene's RVE (scenes/rve_beam.toml) over its breaking
rule: for each compression rule, phi_max, eps_max and lateral-to-axial strain ratio nu, the
probe `fedem rve --H nu*s,0,0,-s --json` is loaded at growing s from the intact state, and the
localization indicator (acoustic ratio and critical band line against the loading axis y) is
reported when 3 and when 15 bonds have broken. About 30 s.

    cargo build --release && python3 scripts/studies/rve_critical_band.py > scripts/bench/results/rve_critical_band.txt
"""
import itertools
import json
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
FEDEM = os.path.join(ROOT, "target", "release", "fedem")
SCENE = os.path.join(ROOT, "scenes", "rve_beam.toml")


def probe(sets, h):
    args = [FEDEM, "rve", SCENE, "--H", ",".join("%g" % x for x in h), "--json"]
    for s in sets:
        args += ["--set", s]
    r = subprocess.run(args, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"fedem rve failed ({r.returncode}): {r.stderr.strip()}")
    return json.loads(r.stdout)


def fmt(g):
    if g is None:
        return "not reached by s = 0.03"
    return "s = %.4f, %2d bonds, ratio %.3g, band line %.1f°" % g


def main():
    print("# compression phi_max_deg eps_max nu | at >= 3 broken bonds | at >= 15 broken bonds")
    for comp, phi, eps, nu in itertools.product(
        ["full", "bending", "never"], [0.05, 0.1, 0.3, 1.0], [0.001, 0.003, 0.01], [0.1, 0.25, 0.4]
    ):
        sets = [
            f'rve.beam.compression="{comp}"',
            f"rve.beam.phi_max_deg={phi}",
            f"rve.beam.eps_max={eps}",
        ]
        s, first, fifteen = 0.0, None, None
        while s < 0.03:
            s += 0.0005 * max(eps / 0.003, 0.3)
            d = probe(sets, [nu * s, 0, 0, -s])
            nb, loc = d["broken_bonds"], d["localization"]
            if loc is None:
                continue
            g = (s, nb, loc["acoustic_ratio"], loc["band_angle_to_y_deg"])
            if nb >= 3 and first is None:
                first = g
            if nb >= 15:
                fifteen = g
                break
        print(f"{comp:8s} {phi:<5} {eps:<6} {nu:<5}| {fmt(first)} | {fmt(fifteen)}", flush=True)


if __name__ == "__main__":
    main()
