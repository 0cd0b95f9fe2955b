"""Reference solutions of the fedem FE benchmark problems with dolfinx 0.5.2 (Debian's
python3-dolfinx on /usr/bin/python3), on the same gmsh .msh file fedem reads.

The discrete problem is the one of FE_PROBLEMS.md ("common" convention of
reference-solutions.md section 0, = fedem's DESIGN.md):

    e = grad u + eps phi      (e_xy = u_x,y + phi, e_yx = u_y,x - phi)
    sigma = lambda tr(e) I + (mu + mu_c) e + (mu - mu_c) e^T,   m = D grad phi
    a((u, phi), (v, psi)) = int sigma(u, phi) : e(v, psi) + D grad phi . grad psi dA

with the element pairs T6/T3 (P2/P1), T6/T6 (P2/P2), Q9/Q4 (Q2/Q1), Q9/Q9 (Q2/Q2) for the
micropolar problem, T3/T6/Q4/Q9 for classical plane strain (phi dropped), the geometry of
the .msh itself (second-order cells are curved), a stated quadrature degree for every
integral, and a direct solver (MUMPS LU), so the result is the exact discrete solution up
to round-off.

Material constants (FE_PROBLEMS.md): mu = E/(2(1+nu)), lambda = E nu/((1+nu)(1-2nu)),
mu_c = mu N^2/(1-N^2), D = 4 mu l_b^2.
"""

import json
import logging
import time

import numpy as np
import ufl
from dolfinx import fem
from dolfinx import __version__ as dolfinx_version
from dolfinx.fem.petsc import (apply_lifting, assemble_matrix, assemble_vector,
                               set_bc)
from dolfinx.io import gmshio
from mpi4py import MPI
from petsc4py import PETSc

import gmsh

# FFCx reports every JIT compilation at INFO level on the root logger.
logging.disable(logging.INFO)

# Element names of FE_PROBLEMS.md -> (cell, degree of u, degree of phi or None).
ELEMENTS = {
    "T6/T3": ("triangle", 2, 1),
    "T6/T6": ("triangle", 2, 2),
    "Q9/Q4": ("quadrilateral", 2, 1),
    "Q9/Q9": ("quadrilateral", 2, 2),
    "T3": ("triangle", 1, None),
    "T6": ("triangle", 2, None),
    "Q4": ("quadrilateral", 1, None),
    "Q9": ("quadrilateral", 2, None),
}


def material(E, nu, N, l_b):
    """The constants of FE_PROBLEMS.md from the engineering ones."""
    if not (E > 0 and -1 < nu < 0.5 and 0 <= N < 1 and l_b >= 0):
        raise SystemExit(f"non-physical material E={E} nu={nu} N={N} l_b={l_b}")
    mu = E / (2 * (1 + nu))
    lam = E * nu / ((1 + nu) * (1 - 2 * nu))
    mu_c = mu * N * N / (1 - N * N)
    D = 4 * mu * l_b * l_b
    return {"E": E, "nu": nu, "N": N, "l_b": l_b, "lambda": lam, "mu": mu,
            "mu_c": mu_c, "D": D}


class MshData:
    """What the .msh holds, read with the gmsh API: node tags and coordinates of the nodes
    that 2D elements use (sorted by tag = fedem's node order), the physical groups by name,
    and the element order."""

    def __init__(self, path):
        gmsh.initialize()
        gmsh.option.setNumber("General.Verbosity", 0)
        gmsh.open(str(path))
        used = set()
        kinds = set()
        for etype in gmsh.model.mesh.getElementTypes(2):
            kinds.add(gmsh.model.mesh.getElementProperties(etype)[0])
            _, nodes = gmsh.model.mesh.getElementsByType(etype)
            used.update(int(n) for n in nodes)
        tags, xyz, _ = gmsh.model.mesh.getNodes()
        xyz = np.asarray(xyz).reshape(-1, 3)
        keep = [i for i, t in enumerate(tags) if int(t) in used]
        order = sorted(keep, key=lambda i: int(tags[i]))
        self.tags = np.array([int(tags[i]) for i in order])
        self.x = xyz[order, :2].copy()
        if np.abs(xyz[:, 2]).max() > 0:
            raise SystemExit(f"{path}: not a plane mesh (z != 0)")
        self.groups = {}
        for dim, tag in gmsh.model.getPhysicalGroups():
            self.groups[(dim, gmsh.model.getPhysicalName(dim, tag))] = tag
        self.kinds = sorted(kinds)
        gmsh.finalize()

    def tag(self, name, dim):
        try:
            return self.groups[(dim, name)]
        except KeyError:
            have = ", ".join(f'"{n}" (dim {d})' for (d, n) in sorted(self.groups))
            raise SystemExit(f'no physical group "{name}" of dim {dim}; the mesh has {have}')


def read_msh(path):
    """(mesh, cell tags, facet tags) of a .msh file. Debian's dolfinx 0.5.2
    `gmshio.read_from_msh` fails with `NameError: name 'msh' is not defined` (its body lost
    the `model_to_mesh` call), so this does what it means to: load the file into a gmsh
    model and convert that with `gmshio.model_to_mesh`."""
    gmsh.initialize()
    gmsh.option.setNumber("General.Verbosity", 0)
    gmsh.model.add("fedem reference")
    gmsh.merge(str(path))
    try:
        return gmshio.model_to_mesh(gmsh.model, MPI.COMM_WORLD, 0, gdim=2)
    finally:
        gmsh.finalize()


def match_nodes(x_ref, x_dof, size):
    """Index into x_dof of each point of x_ref, matched by coordinates (tolerance
    1e-12 * size); every reference node must be found exactly once."""
    from scipy.spatial import cKDTree
    d, idx = cKDTree(x_dof).query(x_ref)
    if d.max() > 1e-12 * size:
        k = int(np.argmax(d))
        raise SystemExit(f"node {x_ref[k]} has no dof within {1e-12 * size:g} (nearest {d[k]:g})")
    if len(set(idx.tolist())) != len(idx):
        raise SystemExit("two mesh nodes matched the same dof")
    return idx


class Problem:
    """One discrete problem on one mesh: spaces, forms, boundary conditions, solution."""

    def __init__(self, msh_path, element, mat, quadrature_degree):
        if element not in ELEMENTS:
            raise SystemExit(f"element {element!r} is not one of {sorted(ELEMENTS)}")
        self.path = str(msh_path)
        self.element = element
        self.mat = mat
        self.q = quadrature_degree
        self.msh_data = MshData(msh_path)
        cell, pu, pphi = ELEMENTS[element]
        self.micropolar = pphi is not None
        self.mesh, self.ct, self.ft = read_msh(self.path)
        if self.mesh.ufl_cell().cellname() != cell:
            raise SystemExit(f"{element} needs a {cell} mesh, {msh_path} has "
                             f"{self.mesh.ufl_cell().cellname()} cells")
        geo_degree = self.mesh.ufl_domain().ufl_coordinate_element().degree()
        if geo_degree != pu:
            raise SystemExit(f"{element}: the mesh geometry has degree {geo_degree}, the "
                             f"displacement {pu}; fedem's elements are isoparametric in u")
        Ve = ufl.VectorElement("Lagrange", self.mesh.ufl_cell(), pu)
        if self.micropolar:
            Fe = ufl.FiniteElement("Lagrange", self.mesh.ufl_cell(), pphi)
            self.W = fem.FunctionSpace(self.mesh, ufl.MixedElement([Ve, Fe]))
            self.Vu = self.W.sub(0)
        else:
            self.W = fem.FunctionSpace(self.mesh, Ve)
            self.Vu = self.W
        md = {"quadrature_degree": quadrature_degree}
        self.dx = ufl.Measure("dx", domain=self.mesh, metadata=md)
        self.ds = ufl.Measure("ds", domain=self.mesh, subdomain_data=self.ft, metadata=md)
        # Material constants as fem.Constant: one compiled form serves every value, and
        # mu_c = 0 is not folded away by UFL (FFCx 0.5 fails on the folded form).
        self.c = {k: fem.Constant(self.mesh, PETSc.ScalarType(mat[k]))
                  for k in ("lambda", "mu", "mu_c", "D")}
        self.bcs = []
        self.size = float(np.ptp(self.msh_data.x, axis=0).max())

    # --- kinematics and stresses (FE_PROBLEMS.md) -------------------------------------
    def split(self, w):
        if self.micropolar:
            u, phi = ufl.split(w)
            return u, phi
        return w, None

    def strain(self, u, phi):
        """e = grad u + eps phi: e_xy = u_x,y + phi, e_yx = u_y,x - phi."""
        e = ufl.grad(u)
        if phi is not None:
            e = e + phi * ufl.as_matrix([[0, 1], [-1, 0]])
        return e

    def stress(self, u, phi):
        m = self.c
        e = self.strain(u, phi)
        if phi is None:
            eps = ufl.sym(e)
            return m["lambda"] * ufl.tr(eps) * ufl.Identity(2) + 2 * m["mu"] * eps
        return (m["lambda"] * ufl.tr(e) * ufl.Identity(2) + (m["mu"] + m["mu_c"]) * e
                + (m["mu"] - m["mu_c"]) * e.T)

    def energy_density(self, w1, w2):
        """sigma(w1) : e(w2) + D grad phi1 . grad phi2 (the bilinear form's integrand)."""
        u1, p1 = self.split(w1)
        u2, p2 = self.split(w2)
        s = ufl.inner(self.stress(u1, p1), self.strain(u2, p2))
        if p1 is not None:
            s = s + self.c["D"] * ufl.dot(ufl.grad(p1), ufl.grad(p2))
        return s

    # --- boundary conditions ------------------------------------------------------------
    def facets(self, name):
        tag = self.msh_data.tag(name, 1)
        f = self.ft.indices[self.ft.values == tag]
        # Under MPI a process may hold none of a group's facets; the group may not be empty.
        if self.mesh.comm.allreduce(len(f)) == 0:
            raise SystemExit(f'physical group "{name}" has no facets in dolfinx\'s facet tags')
        return f

    def sub(self, what):
        """The (non-collapsed) subspace of 'ux', 'uy' or 'phi'."""
        if what == "phi":
            return self.W.sub(1)
        return self.Vu.sub({"ux": 0, "uy": 1}[what])

    def fix(self, group, what, value=0.0):
        """Dirichlet condition what = value on the facets of a physical curve; returns the
        constrained dofs (indices into W)."""
        V = self.sub(what)
        dofs = fem.locate_dofs_topological(V, 1, self.facets(group))
        self.bcs.append(fem.dirichletbc(PETSc.ScalarType(value), dofs, V))
        return dofs

    def fix_function(self, group, what, func):
        """Dirichlet condition what = func(x) (nodal interpolation: the value at every dof
        point, i.e. at the mesh nodes) on the facets of a physical curve."""
        V = self.sub(what)
        Vc, _ = V.collapse()
        g = fem.Function(Vc)
        g.interpolate(func)
        dofs = fem.locate_dofs_topological((V, Vc), 1, self.facets(group))
        self.bcs.append(fem.dirichletbc(g, dofs, V))
        return dofs[0]

    def fix_everywhere(self, what, value=0.0):
        V = self.sub(what)
        tdim = self.mesh.topology.dim
        ncells = self.mesh.topology.index_map(tdim).size_local
        dofs = fem.locate_dofs_topological(V, tdim, np.arange(ncells, dtype=np.int32))
        self.bcs.append(fem.dirichletbc(PETSc.ScalarType(value), dofs, V))
        return dofs

    # --- solution -------------------------------------------------------------------------
    def solve(self, traction=None, factor="lu"):
        """Assembles and solves a(w, v) = sum of int t . v ds over `traction`
        ({group: (tx, ty)}); returns the solution and the timings. The forms are compiled
        (JIT) before the timers start. `factor`: MUMPS "lu" (dolfinx's usual direct solve)
        or "cholesky" (MUMPS LDL^T of the symmetric positive definite matrix: the lifting
        keeps the assembled matrix symmetric)."""
        w, v = ufl.TrialFunction(self.W), ufl.TestFunction(self.W)
        a = self.energy_density(w, v) * self.dx
        vu, _ = self.split(v)
        zero = fem.Constant(self.mesh, PETSc.ScalarType((0.0, 0.0)))
        L = ufl.inner(zero, vu) * self.dx
        for group, t in (traction or {}).items():
            L = L + ufl.inner(ufl.as_vector(t), vu) * self.ds(self.msh_data.tag(group, 1))
        t0 = time.perf_counter()
        self.a_form, self.L_form = fem.form(a), fem.form(L)
        jit = time.perf_counter() - t0

        # Under MPI the timers start together (a no-op in one process).
        self.mesh.comm.Barrier()
        t0 = time.perf_counter()
        A = assemble_matrix(self.a_form, bcs=self.bcs)
        A.assemble()
        b = assemble_vector(self.L_form)
        apply_lifting(b, [self.a_form], bcs=[self.bcs])
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        set_bc(b, self.bcs)
        self.mesh.comm.Barrier()
        t_asm = time.perf_counter() - t0

        t0 = time.perf_counter()
        ksp = PETSc.KSP().create(self.mesh.comm)
        ksp.setOperators(A)
        ksp.setType("preonly")
        pc = ksp.getPC()
        if factor == "cholesky":
            A.setOption(PETSc.Mat.Option.SPD, True)
        pc.setType(factor)
        pc.setFactorSolverType("mumps")
        self.w = fem.Function(self.W)
        ksp.solve(b, self.w.vector)
        self.w.x.scatter_forward()
        self.mesh.comm.Barrier()
        t_solve = time.perf_counter() - t0
        reason = ksp.getConvergedReason()
        if reason < 0:
            raise SystemExit(f"the direct solver failed (PETSc reason {reason})")
        r = A.createVecLeft()
        A.mult(self.w.vector, r)
        r.axpy(-1.0, b)
        self.linear_residual = r.norm() / max(b.norm(), 1e-300)
        self.traction = traction or {}
        self.timing = {"jit_s": jit, "assemble_s": t_asm, "solve_s": t_solve,
                       "dofs": int(self.W.dofmap.index_map.size_global * self.W.dofmap.index_map_bs)}
        return self.w

    def reaction_vector(self):
        """K w - f without boundary conditions: at constrained dofs, the reaction forces."""
        v = ufl.TestFunction(self.W)
        vu, _ = self.split(v)
        R = self.energy_density(self.w, v) * self.dx
        for group, t in self.traction.items():
            R = R - ufl.inner(ufl.as_vector(t), vu) * self.ds(self.msh_data.tag(group, 1))
        r = assemble_vector(fem.form(R))
        r.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        return r.array.copy()

    def energy(self):
        return 0.5 * fem.assemble_scalar(fem.form(self.energy_density(self.w, self.w) * self.dx))

    def stress_at_node(self, point, component):
        """The recovery of results.scf: sigma[component] at the mesh node `point`, the mean
        over the cells that share the node of each cell's stress evaluated at that node."""
        cell, _, _ = ELEMENTS[self.element]
        # Reference vertices in basix order (the first entries of the geometry dofmap).
        verts = (np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]) if cell == "triangle"
                 else np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]]))
        u, phi = self.split(self.w)
        i, j = component
        # Compiled on every process (collective) before any returns.
        expr = fem.Expression(self.stress(u, phi)[i, j], verts)
        x = self.mesh.geometry.x[:, :2]
        k = int(np.argmin(np.linalg.norm(x - np.asarray(point), axis=1)))
        parallel = self.mesh.comm.size > 1
        if np.linalg.norm(x[k] - point) > 1e-12 * self.size:
            if parallel:
                return 0.0, 0  # the node is on another process
            raise SystemExit(f"no mesh node at {point}")
        dm = self.mesh.geometry.dofmap
        ncells = self.mesh.topology.index_map(2).size_local
        vals = []
        for c in range(ncells):
            links = list(dm.links(c))
            if k in links[:len(verts)]:
                vals.append(expr.eval(np.array([c], dtype=np.int32))[0][links.index(k)])
        if not vals:
            if parallel:
                return 0.0, 0  # its cells are owned by another process
            raise SystemExit(f"the node at {point} is not a vertex of any cell")
        return float(np.mean(vals)), len(vals)

    # --- output -----------------------------------------------------------------------------
    def nodal_fields(self):
        """u at every mesh node (.msh tag order) and phi at the nodes phi lives on."""
        xs = self.msh_data.x
        if self.micropolar:
            Vu, _ = self.W.sub(0).collapse()
            Vp, _ = self.W.sub(1).collapse()
            uh = self.w.sub(0).collapse()
            ph = self.w.sub(1).collapse()
        else:
            Vu, uh, Vp, ph = self.W, self.w, None, None
        xu = Vu.tabulate_dof_coordinates()[:, :2]
        idx = match_nodes(xs, xu, self.size)
        uvals = uh.x.array.reshape(-1, 2)[idx]
        out = {"nodes": xs.tolist(), "u": uvals.tolist()}
        if Vp is not None:
            xp = Vp.tabulate_dof_coordinates()[:, :2]
            # phi's dofs sit on a subset of the nodes (the vertices for P1/Q1).
            from scipy.spatial import cKDTree
            d, node_of_dof = cKDTree(xs).query(xp)
            if d.max() > 1e-12 * self.size:
                raise SystemExit("a phi dof is not at a mesh node")
            order = np.argsort(node_of_dof)
            out["phi_nodes"] = node_of_dof[order].tolist()
            out["phi"] = ph.x.array[order].tolist()
        return out

    def quadrature_record(self):
        import basix
        cell, _, _ = ELEMENTS[self.element]
        ct = basix.CellType.triangle if cell == "triangle" else basix.CellType.quadrilateral
        p, w = basix.make_quadrature(ct, self.q)
        return {"degree": self.q, "reference_cell": "unit " + cell + " (basix: vertices at 0 and 1)",
                "points": p.tolist(), "weights": w.tolist()}

    def record(self, problem, variant, load, scalars, mesh_rel):
        rec = {"problem": problem, "variant": variant, "mesh": mesh_rel,
               "element": self.element, "quadrature_degree": self.q,
               "quadrature": self.quadrature_record(), "material": self.mat,
               "load": load, "dolfinx_version": dolfinx_version,
               "solver": "PETSc preonly + LU (MUMPS)",
               "linear_residual": self.linear_residual}
        rec.update(self.nodal_fields())
        rec["scalars"] = scalars
        rec["timing"] = self.timing
        return rec


def write_json(path, rec):
    with open(path, "w") as f:
        json.dump(rec, f, indent=None, separators=(",", ":"))
        f.write("\n")
