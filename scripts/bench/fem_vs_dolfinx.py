#!/usr/bin/python3
"""dolfinx's side of fem_vs_dolfinx.sh, and the table and plot of the comparison.

    fem_vs_dolfinx.py dolfinx ELEMENT VARIANT REPEAT MESH...   -> one JSON line per mesh
    fem_vs_dolfinx.py dolfinx-cholesky ELEMENT VARIANT REPEAT MESH...  (MUMPS LDL^T)
    mpirun -n 2 fem_vs_dolfinx.py dolfinx[-cholesky] ...   (the same on 2 MPI processes)
    fem_vs_dolfinx.py report FEDEM.jsonl DOLFINX.jsonl OUT_PREFIX

The reference is dolfinx's usual direct solve (preonly + MUMPS LU); the same problem with
MUMPS's symmetric factorization (the matrix flagged SPD) is the second, stronger reference,
reported next to it when its lines are in DOLFINX.jsonl.

Timed scopes (stage for stage):

  stage                         dolfinx (timed)                     fedem (timed)
  sparsity pattern              in assemble_matrix                   lower-triangle pattern in the
                                                                     elimination order + scatter maps
  ordering / symbolic           MUMPS analysis (in ksp.solve)        node-graph AMD + symbolic Cholesky
  assembly of K and f, BCs      assemble_matrix, assemble_vector,    K_ff and f (Dirichlet
                                apply_lifting, set_bc                eliminated), with the
                                                                     rigid-mode/stiffness checks
  numeric factorization         MUMPS LU (or LDL^T)                  faer supernodal Cholesky
  solve                         MUMPS solve                          triangular solves
  convergence check             -- (residual computed after timer)   one residual assembly

Not timed on either side: the mesh reading; dolfinx's function space (DOF map), boundary
conditions (dof location, interpolation of the far field) and form creation (JIT, FFCx
cache), and fedem's model build (`model_s`: cell Jacobian checks, DOF numbering, evaluation
of the Dirichlet data, reference loads), reported in its own column. dolfinx runs each mesh
once untimed first (JIT/FFCx cache warm-up), then REPEAT times timed; the median and the min
are reported. fedem (examples/bench_hole.rs in macro_fem) times the same REPEAT way and
reports its stages.
Same problem as the references
(scripts/reference/plate_hole.py): E = 2600, nu = 0.3, N = 0.5, l_b = a/1.063, T = 1;
VARIANT "exact" (exact Cosserat far field on right/top) or "traction".
"""
import json
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "reference"))


def scf_exact(element):
    from plate_hole import scf_closed_form
    micro = "/" in element
    return scf_closed_form(0.3, 0.5 if micro else 0.0, 0.216 / 1.063 if micro else 0.0, 0.216)


def run_dolfinx(element, variant, repeat, meshes, factor="lu"):
    from mpi4py import MPI
    from cosserat_ref import ELEMENTS, Problem, material
    from plate_hole import HoleField
    _, _, pphi = ELEMENTS[element]
    micro = pphi is not None
    mat = material(2600.0, 0.3, 0.5 if micro else 0.0, 0.216 / 1.063 if micro else 0.0)
    q = 4 if ELEMENTS[element][1] == 2 else 2

    def once(path):
        pr = Problem(path, element, mat, q)
        a = float(np.hypot(pr.msh_data.x[:, 0], pr.msh_data.x[:, 1]).min())
        pr.fix("left", "ux")
        pr.fix("bottom", "uy")
        if micro:
            pr.fix("left", "phi")
            pr.fix("bottom", "phi")
        if variant == "exact":
            field = HoleField(mat["mu"], mat["nu"], mat["N"], mat["l_b"], a, 1.0)
            for g in ("right", "top"):
                pr.fix_function(g, "ux", lambda x: field(x)[0])
                pr.fix_function(g, "uy", lambda x: field(x)[1])
                if micro:
                    pr.fix_function(g, "phi", lambda x: field(x)[2])
            pr.solve(factor=factor)
        else:
            pr.solve(traction={"right": (1.0, 0.0)}, factor=factor)
        return pr, a

    for path in meshes:
        once(path)  # warm-up: JIT and caches, untimed
        times, asm, sol = [], [], []
        for _ in range(repeat):
            pr, a = once(path)
            t = pr.timing
            times.append(t["assemble_s"] + t["solve_s"])
            asm.append(t["assemble_s"])
            sol.append(t["solve_s"])
        comm = pr.mesh.comm
        # The SCF recovery averages over the cells at the node; under MPI each process
        # holds some (or none) of them as owned cells, so the sums are combined.
        mean, count = pr.stress_at_node((0.0, a), (0, 0))
        total = comm.allreduce(mean * count)
        count = comm.allreduce(count)
        a = comm.allreduce(a, op=MPI.MIN)
        scf = total / count
        # A process's timers stop at the closing barrier: its times are the run's.
        if comm.rank != 0:
            continue
        print(json.dumps({"mesh": path, "element": element, "dofs": pr.timing["dofs"],
                          "median_s": float(np.median(times)), "min_s": float(min(times)),
                          "max_s": float(max(times)), "assemble_s": float(np.median(asm)),
                          "solve_s": float(np.median(sol)), "jit_s_first_run_excluded": True,
                          "factor": factor, "processes": comm.size,
                          "scf": scf}), flush=True)


def report(fedem_path, dolfinx_path, prefix):
    rows = {}
    for line in open(fedem_path):
        r = json.loads(line)
        rows.setdefault((r["element"], r["mesh"]), {})["fedem_" + r["threads"]] = r
    for line in open(dolfinx_path):
        r = json.loads(line)
        key = "dolfinx_chol" if r.get("factor") == "cholesky" else "dolfinx"
        if r.get("processes", 1) > 1:
            key += "_mpi"
        rows.setdefault((r["element"], r["mesh"]), {})[key] = r
    lines = ["Wall times: median (min) of the repeats, seconds; ratio = fedem / dolfinx (median to median, min to min). "
             "dolfinx: MUMPS LU (its usual direct solve); dolfinx chol.: MUMPS LDLᵀ of the SPD matrix; ratio chol. = fedem 1 thread / dolfinx chol.", "",
             "| element | mesh | DOFs | SCF | SCF error | dolfinx | dolfinx chol. | fedem 1 thread | ratio | ratio chol. | fedem 2 threads | ratio | fedem model build, untimed (1 thread) |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    stages = ["", "Stages (medians, seconds, 1 thread). dolfinx: assembly (pattern, matrix, vector, lifting, BCs) | MUMPS (analysis, factorization, solve). "
              "fedem: pattern + scatter maps | ordering + symbolic | assembly (+ checks, residual) | numeric Cholesky | solve; factor entries and flops (ordering in brackets).", "",
              "| element | mesh | dolfinx assembly | dolfinx MUMPS | fedem pattern | fedem analysis | fedem assembly | fedem factor | fedem solve | factor nnz | factor flops |",
              "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    two = ["", "Two cores on both sides: fedem on 2 threads against dolfinx on 2 MPI processes "
           "(`mpirun -n 2`, OPENBLAS_NUM_THREADS=1), MUMPS LU and LDLᵀ; median (min), seconds; ratio = fedem / dolfinx.", "",
           "| element | mesh | dolfinx 2 proc. LU | dolfinx 2 proc. LDLᵀ | fedem 2 threads | ratio LU | ratio LDLᵀ |",
           "|---|---|---:|---:|---:|---:|---:|"]
    series = {}
    for (element, mesh), r in sorted(rows.items(), key=lambda kv: (kv[0][0], kv[1]["dolfinx"]["dofs"])):
        d, f1, f2 = r["dolfinx"], r.get("fedem_1"), r.get("fedem_2")
        if abs(f1["scf"] - d["scf"]) > 1e-8 * abs(d["scf"]):
            raise SystemExit(f"{mesh} {element}: fedem SCF {f1['scf']} != dolfinx {d['scf']}")
        err = abs(d["scf"] / scf_exact(element) - 1)
        t = lambda x: f"{x['median_s']:.4f} ({x['min_s']:.4f})"
        q = lambda x: f"{x['median_s'] / d['median_s']:.2f} ({x['min_s'] / d['min_s']:.2f})"
        model = f"{f1['model_s']:.4f}" if "model_s" in f1 else "–"
        dc = r.get("dolfinx_chol")
        if dc is not None and abs(dc["scf"] - d["scf"]) > 1e-8 * abs(d["scf"]):
            raise SystemExit(f"{mesh} {element}: dolfinx Cholesky SCF {dc['scf']} != LU {d['scf']}")
        tc = t(dc) if dc else "–"
        qc = f"{f1['median_s'] / dc['median_s']:.2f} ({f1['min_s'] / dc['min_s']:.2f})" if dc else "–"
        lines.append(f"| {element} | {os.path.basename(mesh)} | {d['dofs']} | {d['scf']:.6f} | {err:.2e} | "
                     f"{t(d)} | {tc} | {t(f1)} | {q(f1)} | {qc} | {t(f2)} | {q(f2)} | {model} |")
        dm, dmc = r.get("dolfinx_mpi"), r.get("dolfinx_chol_mpi")
        for x in (dm, dmc):
            if x is not None and abs(x["scf"] - d["scf"]) > 1e-8 * abs(d["scf"]):
                raise SystemExit(f"{mesh} {element}: dolfinx MPI SCF {x['scf']} != {d['scf']}")
        if dm or dmc:
            q2 = lambda x: f"{f2['median_s'] / x['median_s']:.2f} ({f2['min_s'] / x['min_s']:.2f})" if x else "–"
            two.append(f"| {element} | {os.path.basename(mesh)} | {t(dm) if dm else '–'} | {t(dmc) if dmc else '–'} | "
                       f"{t(f2)} | {q2(dm)} | {q2(dmc)} |")
        if "stages" in f1:
            st = f1["stages"]
            stages.append(f"| {element} | {os.path.basename(mesh)} | {d['assemble_s']:.4f} | {d['solve_s']:.4f} | "
                          f"{st['pattern_s']:.4f} | {st['analysis_s']:.4f} | {st['assembly_s']:.4f} | "
                          f"{st['factor_s']:.4f} | {st['solve_s']:.4f} | {f1['factor_nnz']} | "
                          f"{f1['factor_flops']:.3e} ({f1.get('ordering', '?')}) |")
        s = series.setdefault(element, {"dofs": [], "err": [], "dolfinx": [], "dolfinx_chol": [], "dolfinx_mpi": [],
                                        "dolfinx_chol_mpi": [], "fedem_1": [], "fedem_2": []})
        s["dolfinx_mpi"].append(dm["median_s"] if dm else float("nan"))
        s["dolfinx_chol_mpi"].append(dmc["median_s"] if dmc else float("nan"))
        s["dofs"].append(d["dofs"])
        s["err"].append(err)
        s["dolfinx"].append(d["median_s"])
        s["dolfinx_chol"].append(dc["median_s"] if dc else float("nan"))
        s["fedem_1"].append(f1["median_s"])
        s["fedem_2"].append(f2["median_s"])
    load = os.path.join(os.path.dirname(os.path.abspath(prefix)), "load.txt")
    if os.path.exists(load):
        stages += ["", "Load average (1, 5, 15 min) before each mesh:", "", "```"]
        stages += [l.rstrip() for l in open(load)] + ["```"]
    table = "\n".join(lines + (two if len(two) > 4 else []) + stages)
    with open(prefix + ".md", "w") as f:
        f.write(table + "\n")
    with open(prefix + ".json", "w") as f:
        json.dump(series, f, indent=1)
    print(table)
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib not available: no PNG")
        return
    fig, ax = plt.subplots(1, 2, figsize=(12, 5))
    for element, s in series.items():
        for key, style, label in [("dolfinx", "o-", "dolfinx 0.5.2 (1 process, MUMPS LU)"),
                                  ("dolfinx_chol", "x-", "dolfinx 0.5.2 (1 process, MUMPS LDLᵀ)"),
                                  ("dolfinx_mpi", "o-.", "dolfinx 0.5.2 (2 processes, MUMPS LU)"),
                                  ("dolfinx_chol_mpi", "x-.", "dolfinx 0.5.2 (2 processes, MUMPS LDLᵀ)"),
                                  ("fedem_1", "s--", "fedem, 1 thread"),
                                  ("fedem_2", "^:", "fedem, 2 threads")]:
            if all(np.isnan(s[key])):
                continue
            ax[0].loglog(s["dofs"], s[key], style, label=f"{element} {label}")
            ax[1].loglog(s["err"], s[key], style, label=f"{element} {label}")
    ax[0].set_xlabel("DOFs")
    ax[1].set_xlabel("|SCF / closed form - 1| (the same for both codes)")
    ax[1].invert_xaxis()
    for a in ax:
        a.set_ylabel("assembly + solve wall time (s)")
        a.grid(True, which="both", alpha=0.3)
    ax[0].legend(fontsize=7)
    fig.suptitle("Plate with a hole (exact far field), same gmsh mesh and element order; dolfinx JIT warm-up excluded")
    fig.tight_layout()
    fig.savefig(prefix + ".png", dpi=110)
    print(f"wrote {prefix}.md, {prefix}.json, {prefix}.png")


if __name__ == "__main__":
    if sys.argv[1] in ("dolfinx", "dolfinx-cholesky"):
        run_dolfinx(sys.argv[2], sys.argv[3], int(sys.argv[4]), sys.argv[5:],
                    "cholesky" if sys.argv[1] == "dolfinx-cholesky" else "lu")
    elif sys.argv[1] == "report":
        report(sys.argv[2], sys.argv[3], sys.argv[4])
    else:
        raise SystemExit(__doc__)
