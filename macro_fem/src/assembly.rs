//! The discrete model (DOF numbering, constraints, reference loads) and the assembly of the
//! internal force vector and the tangent into a faer sparse matrix.
//!
//! * DOFs: the fields of the formulation ([`fields`]), one after the other: u_x, u_y of
//!   every node of a domain cell, then φ of every φ-node (all nodes for equal-order
//!   micropolar elements, corner nodes for one-order-lower φ); second gradient: u, then the
//!   relaxed gradient ψ (4 components) of every corner node, then the multiplier ρ
//!   (4 components per mode) of every element. An element's local DOFs follow the same
//!   field order (node by node, components contiguous). One assembly path serves every
//!   formulation: only the generalized strain operator and, for multiplier fields, the
//!   constraint terms (`element::mixed_gradient`) differ.
//! * Dirichlet conditions are eliminated: the tangent is assembled for the free DOFs only
//!   (K_ff, symmetric for symmetric materials); prescribed values enter through the internal
//!   forces, and K_fd·ū_d (needed by arc-length) is accumulated alongside.
//! * The CSC pattern of K_ff is computed once, with a per-element map from local (i, j) to the
//!   position in the value array; each assembly refills the values in place.
//! * Elements are evaluated in parallel (rayon) in fixed blocks into preallocated buffers and
//!   scattered serially in element order, so the result is bitwise independent of the thread
//!   count.

use crate::bc::{BoundaryConditions, Component, Load};
use crate::element::mixed_gradient::{self as mixed, MAX_DOFS};
use crate::element::{self, ElementType, MAX_NODES, Shape};
use crate::error::FemError;
use crate::material::{Formulation, GaussPointId, Kinematics, MAX_STRAIN, Material, Response};
use crate::quadrature::{self, Rule};
use meshes::{CellKind, Mesh};
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering as AtomicOrdering};

/// One element of the model.
#[derive(Debug, Clone)]
pub struct Element {
    /// Node indices (gmsh order).
    pub nodes: Vec<usize>,
    /// The file's element id.
    pub id: usize,
    /// Global DOFs in local order: (u_x, u_y) per node, then φ per φ-node.
    pub dofs: Vec<usize>,
    /// Second-gradient elements: bit 2e + i set if local edge e lies on the boundary and the
    /// tangential component of ψ_i· is free there (it gets a slaved edge bubble,
    /// `element::mixed_gradient`).
    pub free_edges: u8,
}

/// The interpolated fields a formulation carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FieldKind {
    /// u (u_x, u_y).
    Displacement,
    /// φ.
    Microrotation,
    /// ψ ≈ ∇u (ψ11, ψ12, ψ21, ψ22), ψ_ij ≈ ∂u_i/∂x_j.
    RelaxedGradient,
    /// The element-bubble part of ψ (4 components per element).
    GradientBubble,
    /// ρ (ρ11, ρ12, ρ21, ρ22) per mode, discontinuous.
    Multiplier,
}

/// Where a field's DOFs live.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Support {
    /// On the first `n` nodes of every cell (continuous).
    Nodes(usize),
    /// `n` modes per element (discontinuous).
    Element(usize),
}

/// One field of the discrete model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FieldDef {
    pub kind: FieldKind,
    pub components: usize,
    pub support: Support,
}

impl FieldDef {
    /// The node component of local component `k` (None for element fields).
    pub fn component(&self, k: usize) -> Option<Component> {
        match self.kind {
            FieldKind::Displacement => Some([Component::Ux, Component::Uy][k]),
            FieldKind::Microrotation => Some(Component::Phi),
            FieldKind::RelaxedGradient => Some(Component::psi(k / 2, k % 2)),
            FieldKind::GradientBubble | FieldKind::Multiplier => None,
        }
    }

    /// Local DOF count on one cell.
    pub fn local_dofs(&self) -> usize {
        self.components
            * match self.support {
                Support::Nodes(n) | Support::Element(n) => n,
            }
    }
}

/// The fields of `formulation` on elements `etype`, in DOF order.
pub fn fields(formulation: Formulation, etype: &ElementType) -> Vec<FieldDef> {
    let u = FieldDef {
        kind: FieldKind::Displacement,
        components: 2,
        support: Support::Nodes(etype.u.nodes()),
    };
    match formulation {
        Formulation::Classical => vec![u],
        Formulation::Micropolar => vec![
            u,
            FieldDef {
                kind: FieldKind::Microrotation,
                components: 1,
                support: Support::Nodes(etype.phi_nodes()),
            },
        ],
        Formulation::Gradient => {
            let mut f = vec![
                u,
                FieldDef {
                    kind: FieldKind::RelaxedGradient,
                    components: 4,
                    support: Support::Nodes(etype.psi_nodes()),
                },
            ];
            if etype.rho_global {
                if etype.psi_bubble {
                    f.push(FieldDef {
                        kind: FieldKind::GradientBubble,
                        components: 4,
                        support: Support::Element(1),
                    });
                }
                f.push(FieldDef {
                    kind: FieldKind::Multiplier,
                    components: 4,
                    support: Support::Element(etype.rho_modes as usize),
                });
            }
            f
        }
    }
}

/// What one DOF is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DofOwner {
    Node {
        node: usize,
        component: Component,
    },
    /// Local index `index` of element field `field` (a multiplier) of element `element`.
    Element {
        element: usize,
        field: usize,
        index: usize,
    },
}

/// DOF numbering.
#[derive(Debug, Clone)]
pub struct DofMap {
    pub n_dofs: usize,
    /// u DOF pair of each mesh node (None for nodes not in any domain cell).
    pub u: Vec<Option<[usize; 2]>>,
    /// φ DOF of each mesh node, if it carries one.
    pub phi: Vec<Option<usize>>,
    /// ψ DOFs (ψ11, ψ12, ψ21, ψ22) of each mesh node, if it carries them.
    pub psi: Vec<Option<[usize; 4]>>,
    /// The fields, in DOF order.
    pub fields: Vec<FieldDef>,
    /// What each DOF is.
    pub owner: Vec<DofOwner>,
}

impl DofMap {
    /// The DOF of `component` at `node`.
    pub fn dof(&self, node: usize, c: Component) -> Option<usize> {
        match c {
            Component::Ux => self.u[node].map(|d| d[0]),
            Component::Uy => self.u[node].map(|d| d[1]),
            Component::Phi => self.phi[node],
            _ => {
                let (i, j) = c.psi_index().expect("ψ component");
                self.psi[node].map(|d| d[2 * i + j])
            }
        }
    }

    /// Whether `dof` belongs to a multiplier field (zero diagonal, no stiffness of its own).
    pub fn is_multiplier(&self, dof: usize) -> bool {
        match self.owner[dof] {
            DofOwner::Element { field, .. } => self.fields[field].kind == FieldKind::Multiplier,
            DofOwner::Node { .. } => false,
        }
    }

    /// Numbers the DOFs of `fields` on `cells` (field by field; nodal fields in node order,
    /// element fields in element order) and returns the map with each cell's local DOF list.
    fn number(nn: usize, cells: &[meshes::Cell], fields: &[FieldDef]) -> (Self, Vec<Vec<usize>>) {
        let mut owner = Vec::new();
        let mut nodal: Vec<Vec<Option<usize>>> = Vec::with_capacity(fields.len());
        let mut cellwise: Vec<Vec<usize>> = Vec::with_capacity(fields.len());
        for (fi, f) in fields.iter().enumerate() {
            match f.support {
                Support::Nodes(k) => {
                    let mut used = vec![false; nn];
                    for c in cells {
                        for &n in &c.nodes[..k] {
                            used[n] = true;
                        }
                    }
                    let first: Vec<Option<usize>> = used
                        .iter()
                        .enumerate()
                        .map(|(n, &u)| {
                            u.then(|| {
                                let d = owner.len();
                                for k in 0..f.components {
                                    owner.push(DofOwner::Node {
                                        node: n,
                                        component: f.component(k).expect("nodal field"),
                                    });
                                }
                                d
                            })
                        })
                        .collect();
                    nodal.push(first);
                    cellwise.push(Vec::new());
                }
                Support::Element(m) => {
                    let first: Vec<usize> = (0..cells.len())
                        .map(|e| {
                            let d = owner.len();
                            for index in 0..m * f.components {
                                owner.push(DofOwner::Element {
                                    element: e,
                                    field: fi,
                                    index,
                                });
                            }
                            d
                        })
                        .collect();
                    nodal.push(Vec::new());
                    cellwise.push(first);
                }
            }
        }
        let find = |kind: FieldKind| fields.iter().position(|f| f.kind == kind);
        let vecs = |kind: FieldKind| -> Vec<Option<usize>> {
            find(kind).map_or_else(|| vec![None; nn], |fi| nodal[fi].clone())
        };
        let u = vecs(FieldKind::Displacement)
            .iter()
            .map(|d| d.map(|d| [d, d + 1]))
            .collect();
        let phi = vecs(FieldKind::Microrotation);
        let quad = |v: Vec<Option<usize>>| -> Vec<Option<[usize; 4]>> {
            v.iter()
                .map(|d| d.map(|d| [d, d + 1, d + 2, d + 3]))
                .collect()
        };
        let psi = quad(vecs(FieldKind::RelaxedGradient));

        let elem_dofs = cells
            .iter()
            .enumerate()
            .map(|(e, c)| {
                let mut d = Vec::new();
                for (fi, f) in fields.iter().enumerate() {
                    match f.support {
                        Support::Nodes(k) => {
                            for &n in &c.nodes[..k] {
                                let first = nodal[fi][n].expect("numbered node");
                                d.extend(first..first + f.components);
                            }
                        }
                        Support::Element(m) => {
                            let first = cellwise[fi][e];
                            d.extend(first..first + m * f.components);
                        }
                    }
                }
                d
            })
            .collect();
        (
            DofMap {
                n_dofs: owner.len(),
                u,
                phi,
                psi,
                fields: fields.to_vec(),
                owner,
            },
            elem_dofs,
        )
    }

    /// (node id or element id, DOF name) of a DOF, for messages.
    pub fn describe(&self, dof: usize, mesh: &Mesh, element_ids: &[usize]) -> (usize, String) {
        match self.owner.get(dof) {
            Some(DofOwner::Node { node, component }) => (
                mesh.node_ids.get(*node).copied().unwrap_or(node + 1),
                component.name().to_string(),
            ),
            Some(DofOwner::Element { element, index, .. }) => (
                element_ids.get(*element).copied().unwrap_or(element + 1),
                format!("multiplier ρ[{index}] of element"),
            ),
            None => (0, "?".into()),
        }
    }
}

/// A prescribed DOF: u_d = fixed + λ · value.
#[derive(Debug, Clone)]
pub struct Prescribed {
    pub dof: usize,
    /// The λ-scaled part (reference value at λ = 1).
    pub value: f64,
    /// The constant part.
    pub fixed: f64,
}

/// The discrete problem: mesh, element type, DOFs, constraints and reference loads.
#[derive(Debug, Clone)]
pub struct Model {
    pub nodes: Vec<[f64; 2]>,
    pub etype: ElementType,
    pub formulation: Formulation,
    pub elements: Vec<Element>,
    pub dofs: DofMap,
    pub rule: Rule,
    /// Free-DOF index of each DOF (None if prescribed).
    pub free: Vec<Option<usize>>,
    pub n_free: usize,
    pub prescribed: Vec<Prescribed>,
    /// Reference external force vector (all DOFs, λ = 1).
    pub f_ref: Vec<f64>,
    /// Constant external force vector (all DOFs; loads held during the path).
    pub f_fixed: Vec<f64>,
    /// Groups with prescribed DOFs, for reactions: (name, DOFs prescribed by it).
    pub reaction_groups: Vec<(String, Vec<usize>)>,
    /// The mesh (kept for output and group queries).
    pub mesh: Mesh,
}

/// Wall times of [`Model::new_timed`] (s).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ModelTimes {
    /// Cell checks, DOF numbering, Dirichlet data and reference loads.
    pub build_s: f64,
}

/// How a [`Pattern`] stores K_ff.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Storage {
    /// Both triangles, rows and columns in the free-DOF numbering (any tangent; LU).
    Full,
    /// The lower triangle (row ≥ column) of the symmetric K_ff in the elimination order of
    /// a fill-reducing permutation, the layout the supernodal Cholesky factorizes directly:
    /// no permuted copy of the matrix per factorization, half the entries to assemble.
    Lower,
}

/// Scatter-map entry of a [`Storage::Lower`] pattern for a local pair that falls in the upper
/// triangle: its mirror, the local pair (j, i), carries the value.
pub const MIRRORED: u32 = u32::MAX - 1;

/// CSC pattern of K_ff and the element scatter maps.
#[derive(Debug, Clone)]
pub struct Pattern {
    pub col_ptr: Vec<usize>,
    pub row_idx: Vec<usize>,
    /// For element e, `map[e * nd² + i * nd + j]` = value position of (row i, col j), or
    /// `u32::MAX` if either DOF is prescribed, or [`MIRRORED`].
    pub map: Vec<u32>,
    pub nd: usize,
    pub storage: Storage,
    /// Matrix index of each free DOF (rows and columns of the stored matrix): the identity
    /// for [`Storage::Full`], the elimination order for [`Storage::Lower`].
    pub pos: Vec<usize>,
}

impl Pattern {
    /// Value position of the diagonal entry of free DOF `j`.
    pub fn diagonal(&self, j: usize) -> Option<usize> {
        let c = self.pos[j];
        let (a, b) = (self.col_ptr[c], self.col_ptr[c + 1]);
        match self.storage {
            // The lower triangle's rows are sorted from the diagonal on.
            Storage::Lower => (a < b && self.row_idx[a] == c).then_some(a),
            Storage::Full => self.row_idx[a..b].binary_search(&c).ok().map(|k| a + k),
        }
    }

    /// y = Kᵀ x for free-DOF vectors x, y (K symmetric if the storage is [`Storage::Lower`]).
    pub fn mul_transpose(&self, values: &[f64], x: &[f64], y: &mut [f64]) {
        let n = self.pos.len();
        match self.storage {
            Storage::Full => {
                for j in 0..n {
                    y[j] = (self.col_ptr[j]..self.col_ptr[j + 1])
                        .map(|k| values[k] * x[self.row_idx[k]])
                        .sum();
                }
            }
            Storage::Lower => {
                let mut xp = vec![0.0; n];
                for j in 0..n {
                    xp[self.pos[j]] = x[j];
                }
                let mut yp = vec![0.0; n];
                for c in 0..n {
                    let mut acc = 0.0;
                    for k in self.col_ptr[c]..self.col_ptr[c + 1] {
                        let r = self.row_idx[k];
                        acc += values[k] * xp[r];
                        if r != c {
                            yp[r] += values[k] * xp[c];
                        }
                    }
                    yp[c] += acc;
                }
                for j in 0..n {
                    y[j] = yp[self.pos[j]];
                }
            }
        }
    }

    /// The CSC pattern of K_ff of `model` (rows sorted) and the element scatter maps, in the
    /// free-DOF numbering with both triangles (`order` None) or as the lower triangle in the
    /// elimination order `order` (position → free DOF). Column c holds the free DOFs of the
    /// elements that contain the DOF of column c; DOFs of one node (or one element)
    /// contained in the same elements share that row list, so it is merged and sorted once
    /// per such group (for the lower triangle a column keeps the list's tail from its own
    /// index); the scatter maps are filled one shared list at a time, its row offsets put in a
    /// scratch array once and read there by every element that contains its columns (no
    /// search per element).
    pub fn new(model: &Model, order: Option<&[usize]>) -> Pattern {
        let nd = model.nd();
        let nf = model.n_free;
        let ne = model.elements.len();
        let nn = model.nodes.len();
        let (storage, pos) = match order {
            None => (Storage::Full, (0..nf).collect::<Vec<_>>()),
            Some(order) => {
                assert_eq!(order.len(), nf, "one position per free DOF");
                let mut pos = vec![usize::MAX; nf];
                for (c, &j) in order.iter().enumerate() {
                    pos[j] = c;
                }
                assert!(pos.iter().all(|&c| c < nf), "not a permutation");
                (Storage::Lower, pos)
            }
        };
        let lower = storage == Storage::Lower;
        // Matrix index of each DOF (None if prescribed).
        let mat: Vec<Option<usize>> = model.free.iter().map(|f| f.map(|j| pos[j])).collect();
        // Elements of each matrix column (CSR, in element order).
        let mut ep = vec![0usize; nf + 1];
        for e in &model.elements {
            for &d in &e.dofs {
                if let Some(c) = mat[d] {
                    ep[c + 1] += 1;
                }
            }
        }
        for c in 0..nf {
            ep[c + 1] += ep[c];
        }
        let mut el = vec![0usize; ep[nf]];
        let mut fill = ep.clone();
        for (k, e) in model.elements.iter().enumerate() {
            for &d in &e.dofs {
                if let Some(c) = mat[d] {
                    el[fill[c]] = k;
                    fill[c] += 1;
                }
            }
        }
        let group = |d: usize| match model.dofs.owner[d] {
            DofOwner::Node { node, .. } => node,
            DofOwner::Element { element, .. } => nn + element,
        };
        // DOF of each matrix column.
        let mut dof_of = vec![0usize; nf];
        for (d, c) in mat.iter().enumerate() {
            if let Some(c) = c {
                dof_of[*c] = d;
            }
        }
        // rep[c]: the first column with the same group and element list as column c; column c
        // stores rep's row list from index shift[c] on.
        let mut first_of_group = vec![usize::MAX; nn + ne];
        let mut rep = vec![0usize; nf];
        let mut shift = vec![0usize; nf];
        let mut col_ptr = Vec::with_capacity(nf + 1);
        let mut row_idx: Vec<usize> = Vec::new();
        let mut mark = vec![usize::MAX; nf];
        col_ptr.push(0);
        for c in 0..nf {
            let g = group(dof_of[c]);
            let r = first_of_group[g];
            if r != usize::MAX && el[ep[r]..ep[r + 1]] == el[ep[c]..ep[c + 1]] {
                rep[c] = r;
                let (a, b) = (col_ptr[r], col_ptr[r + 1]);
                let s = if lower {
                    // rep's list holds the rows ≥ r, c > r among them.
                    row_idx[a..b].partition_point(|&i| i < c)
                } else {
                    0
                };
                shift[c] = s;
                row_idx.extend_from_within(a + s..b);
            } else {
                if r == usize::MAX {
                    first_of_group[g] = c;
                }
                rep[c] = c;
                let first = row_idx.len();
                for &k in &el[ep[c]..ep[c + 1]] {
                    for &di in &model.elements[k].dofs {
                        if let Some(i) = mat[di]
                            && mark[i] != c
                            && (!lower || i >= c)
                        {
                            mark[i] = c;
                            row_idx.push(i);
                        }
                    }
                }
                row_idx[first..].sort_unstable();
            }
            col_ptr.push(row_idx.len());
        }
        // The scatter maps, one shared row list at a time: the offsets of its rows are put in
        // `loc` once, and every element that contains the list's columns reads them there.
        let mut map = vec![u32::MAX; ne * nd * nd];
        let mut loc = vec![usize::MAX; nf];
        for r in 0..nf {
            if rep[r] != r {
                continue;
            }
            let list = &row_idx[col_ptr[r]..col_ptr[r + 1]];
            for (o, &i) in list.iter().enumerate() {
                loc[i] = o;
            }
            for &k in &el[ep[r]..ep[r + 1]] {
                let e = &model.elements[k];
                let m = &mut map[k * nd * nd..(k + 1) * nd * nd];
                for (jl, &dj) in e.dofs.iter().enumerate() {
                    let Some(c) = mat[dj] else { continue };
                    if rep[c] != r {
                        continue;
                    }
                    for (il, &di) in e.dofs.iter().enumerate() {
                        if let Some(i) = mat[di] {
                            m[il * nd + jl] = if lower && i < c {
                                MIRRORED
                            } else {
                                debug_assert!(loc[i] != usize::MAX, "in pattern");
                                (col_ptr[c] + loc[i] - shift[c]) as u32
                            };
                        }
                    }
                }
            }
            for &i in list {
                loc[i] = usize::MAX;
            }
        }
        Pattern {
            col_ptr,
            row_idx,
            map,
            nd,
            storage,
            pos,
        }
    }
}

fn shape_of(kind: CellKind) -> Option<Shape> {
    Some(match kind {
        CellKind::Tri3 => Shape::T3,
        CellKind::Tri6 => Shape::T6,
        CellKind::Quad4 => Shape::Q4,
        CellKind::Quad8 => Shape::Q8,
        CellKind::Quad9 => Shape::Q9,
        _ => return None,
    })
}

impl Model {
    /// Builds the model of `mesh` with elements `etype` for a material of `formulation`, the
    /// conditions `bc`. Errors (exit 2): cells of another kind, inverted or degenerate cells,
    /// groups that do not exist, φ conditions on classical elements, line loads on a group
    /// without lines.
    pub fn new(
        mesh: Mesh,
        etype: ElementType,
        formulation: Formulation,
        bc: &BoundaryConditions,
    ) -> Result<Self, FemError> {
        Self::new_timed(mesh, etype, formulation, bc).map(|(m, _)| m)
    }

    /// [`Self::new`] with its wall time (cell checks, DOF numbering, Dirichlet data, reference
    /// loads). The sparsity pattern is the solver's ([`Pattern::new`]): its storage depends
    /// on the factorization the material's tangent allows.
    pub fn new_timed(
        mesh: Mesh,
        etype: ElementType,
        formulation: Formulation,
        bc: &BoundaryConditions,
    ) -> Result<(Self, ModelTimes), FemError> {
        let t0 = std::time::Instant::now();
        match (formulation, etype.is_gradient()) {
            (Formulation::Gradient, false) => {
                return Err(FemError::Input(format!(
                    "element {} is not a second-gradient element but the material is: use \"Q9F5L1\", \"Q8F5L1\" or \"T6F4L1\"",
                    etype.name()
                )));
            }
            (Formulation::Classical | Formulation::Micropolar, true) => {
                return Err(FemError::Input(format!(
                    "element {} is a second-gradient element but the material is {:?}",
                    etype.name(),
                    formulation
                )));
            }
            _ => {}
        }
        match (formulation, etype.phi) {
            (Formulation::Micropolar, None) => {
                return Err(FemError::Input(format!(
                    "element {} is classical but the material is micropolar: use e.g. \"{}/{}\"",
                    etype.name(),
                    etype.name(),
                    etype.name()
                )));
            }
            (Formulation::Classical, Some(_)) => {
                return Err(FemError::Input(format!(
                    "element {} carries φ but the material is classical",
                    etype.name()
                )));
            }
            _ => {}
        }
        let want = etype.cell_kind();
        let mut cells = Vec::new();
        for c in mesh.domain_cells() {
            if c.kind != want {
                return Err(FemError::Input(format!(
                    "mesh cell {} is {:?} but element {} needs {:?} cells (a mesh must have one cell kind)",
                    c.id,
                    c.kind,
                    etype.name(),
                    want
                )));
            }
            if c.nodes.iter().any(|&n| n >= mesh.nodes.len()) {
                return Err(FemError::Input(format!(
                    "mesh cell {} refers to a node that does not exist",
                    c.id
                )));
            }
            cells.push(c.clone());
        }
        if cells.is_empty() {
            return Err(FemError::Input(format!(
                "the mesh has no {want:?} cells (element {})",
                etype.name()
            )));
        }
        let _ = shape_of(want);
        let rule = etype.stiffness_rule();
        for c in &cells {
            let xs: Vec<[f64; 2]> = c.nodes.iter().map(|&n| mesh.nodes[n]).collect();
            element::check_cell(&etype, &xs, &rule, c.id)
                .map_err(|e| FemError::Input(e.to_string()))?;
        }
        // DOF numbering: field by field (u on every used node in node order, then φ or ψ,
        // then the element multipliers).
        let field_list = fields(formulation, &etype);
        let (dofs, elem_dofs) = DofMap::number(mesh.nodes.len(), &cells, &field_list);
        let elements: Vec<Element> = cells
            .iter()
            .zip(elem_dofs)
            .map(|(c, d)| Element {
                nodes: c.nodes.clone(),
                id: c.id,
                dofs: d,
                free_edges: 0,
            })
            .collect();
        let mut elements = elements;

        // Constraints: every assignment (dof, constant part, λ-scaled part, source) in the order
        // given, then merged; two assignments to one DOF must agree.
        let mut assigned: Vec<(usize, f64, f64, usize)> = Vec::new();
        let mut sources: Vec<String> = Vec::new();
        let mut reaction_groups: Vec<(String, Vec<usize>)> = Vec::new();
        let group_nodes = |name: &str| -> Result<Vec<usize>, FemError> {
            let g = mesh.group(name, None).ok_or_else(|| {
                FemError::Input(format!(
                    "physical group `{name}` does not exist in the mesh (groups: {})",
                    group_list(&mesh)
                ))
            })?;
            Ok(mesh.nodes_in(g))
        };
        let mut set = |name: &str,
                       c: Component,
                       v: &dyn Fn([f64; 2]) -> f64,
                       scaled: bool,
                       source: usize,
                       assigned: &mut Vec<(usize, f64, f64, usize)>|
         -> Result<(), FemError> {
            if c == Component::Phi && formulation != Formulation::Micropolar {
                return Err(FemError::Input(format!(
                    "a rotation condition on `{name}` needs a micropolar element and material"
                )));
            }
            if c.psi_index().is_some() && formulation != Formulation::Gradient {
                return Err(FemError::Input(format!(
                    "a gradient condition ({}) on `{name}` needs a second-gradient element and material",
                    c.name()
                )));
            }
            let nodes = group_nodes(name)?;
            let mut list = Vec::new();
            for n in nodes {
                if let Some(d) = dofs.dof(n, c) {
                    let x = v(mesh.nodes[n]);
                    if !x.is_finite() {
                        return Err(FemError::Input(format!(
                            "prescribed {} on `{name}` is {x} at node {}",
                            c.name(),
                            mesh.node_ids.get(n).copied().unwrap_or(n + 1)
                        )));
                    }
                    let (fixed, lam) = if scaled { (0.0, x) } else { (x, 0.0) };
                    assigned.push((d, fixed, lam, source));
                    list.push(d);
                }
            }
            match reaction_groups.iter_mut().find(|(g, _)| g == name) {
                Some((_, l)) => l.extend(list),
                None => reaction_groups.push((name.to_string(), list)),
            }
            Ok(())
        };
        for s in &bc.symmetry {
            let nodes = group_nodes(&s.group)?;
            let xs: Vec<[f64; 2]> = nodes.iter().map(|&n| mesh.nodes[n]).collect();
            let axis = s.resolve(&xs)?;
            sources.push(format!(
                "symmetry on `{}` (normal {})",
                s.group,
                axis.name()
            ));
            let src = sources.len() - 1;
            set(
                &s.group,
                axis.component(),
                &|_| 0.0,
                true,
                src,
                &mut assigned,
            )?;
            if formulation == Formulation::Micropolar {
                set(&s.group, Component::Phi, &|_| 0.0, true, src, &mut assigned)?;
            }
            if formulation == Formulation::Gradient {
                // The tangential component is even across the mirror: its normal derivative
                // vanishes; u_n = 0 along the line makes its tangential derivative vanish too.
                let (gc, gn) = if axis.component() == Component::Ux {
                    (Component::DuyDx, Component::DuxDy)
                } else {
                    (Component::DuxDy, Component::DuyDx)
                };
                set(&s.group, gc, &|_| 0.0, true, src, &mut assigned)?;
                set(&s.group, gn, &|_| 0.0, true, src, &mut assigned)?;
            }
        }
        for ng in &bc.normal_gradient {
            if formulation != Formulation::Gradient {
                return Err(FemError::Input(format!(
                    "a normal-gradient condition on `{}` needs a second-gradient element and material",
                    ng.group
                )));
            }
            let nodes = group_nodes(&ng.group)?;
            let axis = axis_normal(&mesh, &nodes).ok_or_else(|| {
                FemError::Input(format!(
                    "the normal-gradient condition on `{}` needs an edge parallel to an axis (x = const or y = const); prescribe dux_dx … duy_dy explicitly otherwise",
                    ng.group
                ))
            })?;
            let t = 1 - axis;
            sources.push(format!("normal gradient on `{}`", ng.group));
            let src = sources.len() - 1;
            for i in 0..2 {
                set(
                    &ng.group,
                    Component::psi(i, axis),
                    &|x| ng.value[i].at(x),
                    true,
                    src,
                    &mut assigned,
                )?;
                // Where u_i is prescribed on the edge, its tangential derivative is known:
                // prescribing it too keeps the multiplier free of a surface part
                // (element::mixed_gradient). A field is differentiated by central differences
                // (exact to round-off for polynomials up to degree 2); a constant gives 0.
                let ui = [Component::Ux, Component::Uy][i];
                if let Some(d) = bc
                    .dirichlet
                    .iter()
                    .rev()
                    .find(|d| d.group == ng.group && d.component == ui)
                {
                    let ext = element::size_scale(&mesh.nodes).sqrt().max(1e-300);
                    let h = 1e-4 * ext;
                    let dt = |x: [f64; 2]| match &d.value {
                        crate::bc::Value::Const(_) => 0.0,
                        v => {
                            let (mut a, mut b) = (x, x);
                            a[t] += h;
                            b[t] -= h;
                            (v.at(a) - v.at(b)) / (2.0 * h)
                        }
                    };
                    set(
                        &ng.group,
                        Component::psi(i, t),
                        &dt,
                        d.scaled,
                        src,
                        &mut assigned,
                    )?;
                }
            }
        }
        for d in &bc.dirichlet {
            sources.push(d.describe());
            let src = sources.len() - 1;
            set(
                &d.group,
                d.component,
                &|x| d.value.at(x),
                d.scaled,
                src,
                &mut assigned,
            )?;
        }
        for (_, l) in &mut reaction_groups {
            l.sort_unstable();
            l.dedup();
        }
        // Agreement up to round-off of the largest prescribed value (a field evaluated at a
        // corner shared with a symmetry line is zero only to round-off).
        let vscale = assigned
            .iter()
            .map(|a| a.1.abs().max(a.2.abs()))
            .fold(0.0, f64::max);
        let tol = 1e-9 * vscale;
        let mut value: Vec<Option<(f64, f64, usize)>> = vec![None; dofs.n_dofs];
        for &(d, fixed, lam, src) in &assigned {
            match value[d] {
                None => value[d] = Some((fixed, lam, src)),
                Some((f0, l0, s0)) => {
                    if (f0 - fixed).abs() > tol || (l0 - lam).abs() > tol {
                        let (node, comp) = match dofs.owner[d] {
                            DofOwner::Node { node, component } => (node, component.name()),
                            DofOwner::Element { .. } => (0, "multiplier"),
                        };
                        let show = |f: f64, l: f64| {
                            if f != 0.0 {
                                format!("{f:e} (constant)")
                            } else {
                                format!("{l:e} × λ")
                            }
                        };
                        return Err(FemError::Input(format!(
                            "conflicting conditions on {comp} at node {} ({:.6e}, {:.6e}): {} gives {}, {} gives {}",
                            mesh.node_ids.get(node).copied().unwrap_or(node + 1),
                            mesh.nodes[node][0],
                            mesh.nodes[node][1],
                            sources[s0],
                            show(f0, l0),
                            sources[src],
                            show(fixed, lam)
                        )));
                    }
                    // Agreeing values: the later one stands (as a plain overwrite would).
                    value[d] = Some((fixed, lam, src));
                }
            }
        }
        if formulation == Formulation::Gradient {
            sources.push("the element-wise multiplier of fully prescribed DOFs".into());
            let src = sources.len() - 1;
            drop_idle_multipliers(&etype, &elements, &mut value, src);
            mark_free_edges(&etype, &mesh.nodes, &dofs, &value, &mut elements);
        }
        let mut free = vec![None; dofs.n_dofs];
        let mut n_free = 0;
        let mut prescribed = Vec::new();
        for (d, v) in value.iter().enumerate() {
            match v {
                None => {
                    free[d] = Some(n_free);
                    n_free += 1;
                }
                Some((fixed, lam, _)) => prescribed.push(Prescribed {
                    dof: d,
                    value: *lam,
                    fixed: *fixed,
                }),
            }
        }
        if n_free == 0 {
            return Err(FemError::Input(
                "every DOF is prescribed: nothing to solve".into(),
            ));
        }

        let mut model = Model {
            nodes: mesh.nodes.clone(),
            etype,
            formulation,
            elements,
            dofs,
            rule,
            free,
            n_free,
            prescribed,
            f_ref: Vec::new(),
            f_fixed: Vec::new(),
            reaction_groups,
            mesh,
        };
        model.f_ref = model.reference_loads(&bc.loads)?;
        model.f_fixed = model.reference_loads(&bc.constant_loads)?;
        let times = ModelTimes {
            build_s: t0.elapsed().as_secs_f64(),
        };
        Ok((model, times))
    }

    /// Number of quadrature points per element.
    pub fn gauss_per_element(&self) -> usize {
        self.rule.len()
    }

    /// Total number of Gauss points.
    pub fn n_gauss(&self) -> usize {
        self.elements.len() * self.rule.len()
    }

    /// Whether the system is a saddle point (a global multiplier field: symmetric
    /// indefinite, solved by LU even for a symmetric tangent).
    pub fn is_saddle_point(&self) -> bool {
        self.dofs
            .fields
            .iter()
            .any(|f| f.kind == FieldKind::Multiplier)
    }

    /// Local DOF count of an element.
    pub fn nd(&self) -> usize {
        self.dofs.fields.iter().map(FieldDef::local_dofs).sum()
    }

    /// The reference external force vector (λ = 1) of `loads`.
    fn reference_loads(&self, loads: &[Load]) -> Result<Vec<f64>, FemError> {
        let mut f = vec![0.0; self.dofs.n_dofs];
        let mesh = &self.mesh;
        let line_kind = self.etype.line_kind();
        for load in loads {
            match load {
                Load::DoubleTraction { group, r } => {
                    self.double_traction(group, *r, &mut f)?;
                }
                Load::Traction { group, .. }
                | Load::CoupleTraction { group, .. }
                | Load::TractionField { group, .. } => {
                    let g = mesh.group(group, Some(1)).ok_or_else(|| {
                        FemError::Input(format!(
                            "line group `{group}` (for {load:?}) does not exist in the mesh (groups: {})",
                            group_list(mesh)
                        ))
                    })?;
                    let (t, m) = match load {
                        Load::Traction { t, .. } => (*t, 0.0),
                        Load::CoupleTraction { m, .. } => ([0.0; 2], *m),
                        _ => ([0.0; 2], 0.0),
                    };
                    let field = match load {
                        Load::TractionField { t, .. } => Some(t),
                        _ => None,
                    };
                    if m != 0.0 && self.formulation != Formulation::Micropolar {
                        return Err(FemError::Input(format!(
                            "a couple traction on `{group}` needs a micropolar element and material"
                        )));
                    }
                    let (gx, gw) = quadrature::gauss_legendre(4);
                    for c in mesh.cells_in(g) {
                        if c.kind != line_kind {
                            return Err(FemError::Input(format!(
                                "line {} of `{group}` is {:?} but {} cells need {:?} boundary lines",
                                c.id,
                                c.kind,
                                self.etype.name(),
                                line_kind
                            )));
                        }
                        let s = if line_kind == CellKind::Line3 {
                            Shape::L3
                        } else {
                            Shape::L2
                        };
                        let mut n = [0.0; MAX_NODES];
                        let mut d = [[0.0; 2]; MAX_NODES];
                        for (xi, w) in gx.iter().zip(&gw) {
                            s.eval([*xi, 0.0], &mut n, &mut d);
                            let mut tan = [0.0; 2];
                            let mut xq = [0.0; 2];
                            for (a, &node) in c.nodes.iter().enumerate() {
                                for i in 0..2 {
                                    tan[i] += d[a][0] * mesh.nodes[node][i];
                                    xq[i] += n[a] * mesh.nodes[node][i];
                                }
                            }
                            let ds = tan[0].hypot(tan[1]) * w;
                            let t = field.map_or(t, |f| f(xq));
                            if !(t[0].is_finite() && t[1].is_finite()) {
                                return Err(FemError::Input(format!(
                                    "the traction on `{group}` is not finite at ({:.4e}, {:.4e})",
                                    xq[0], xq[1]
                                )));
                            }
                            for (a, &node) in c.nodes.iter().enumerate() {
                                if let Some(u) = self.dofs.u[node] {
                                    f[u[0]] += n[a] * t[0] * ds;
                                    f[u[1]] += n[a] * t[1] * ds;
                                }
                            }
                            if m != 0.0 {
                                // φ lives on the line's end nodes only when φ is one order
                                // lower (linear along the edge).
                                let lower = self.etype.phi != Some(self.etype.u);
                                let ps = if lower { Shape::L2 } else { s };
                                let mut pn = [0.0; MAX_NODES];
                                ps.eval([*xi, 0.0], &mut pn, &mut d.clone());
                                for (a, &node) in c.nodes.iter().take(ps.nodes()).enumerate() {
                                    if let Some(p) = self.dofs.phi[node] {
                                        f[p] += pn[a] * m * ds;
                                    }
                                }
                            }
                        }
                    }
                }
                Load::Point { group, f: v } => {
                    let g = mesh.group(group, None).ok_or_else(|| {
                        FemError::Input(format!(
                            "group `{group}` (point load) does not exist in the mesh (groups: {})",
                            group_list(mesh)
                        ))
                    })?;
                    for n in mesh.nodes_in(g) {
                        if let Some(u) = self.dofs.u[n] {
                            f[u[0]] += v[0];
                            f[u[1]] += v[1];
                        }
                        if v[2] != 0.0 {
                            match self.dofs.phi[n] {
                                Some(p) => f[p] += v[2],
                                None => {
                                    return Err(FemError::Input(format!(
                                        "a point moment on `{group}` needs a φ DOF at its nodes"
                                    )));
                                }
                            }
                        }
                    }
                }
                Load::Body(b) => {
                    let rule = self.etype.load_rule();
                    for e in &self.elements {
                        let xs: Vec<[f64; 2]> = e.nodes.iter().map(|&n| self.nodes[n]).collect();
                        let scale = element::size_scale(&xs);
                        for (p, w) in rule.points.iter().zip(&rule.weights) {
                            let pd = element::eval_point(&self.etype, &xs, *p, e.id, scale)
                                .map_err(|e| FemError::Input(e.to_string()))?;
                            let v = b(pd.x);
                            let dw = w * pd.det_j;
                            let nu = self.etype.u.nodes();
                            for a in 0..nu {
                                f[e.dofs[2 * a]] += pd.n[a] * v[0] * dw;
                                f[e.dofs[2 * a + 1]] += pd.n[a] * v[1] * dw;
                            }
                            for b2 in 0..self.etype.phi_nodes() {
                                f[e.dofs[2 * nu + b2]] += pd.m[b2] * v[2] * dw;
                            }
                        }
                    }
                }
            }
        }
        Ok(f)
    }

    /// Adds ∮ R̄ · (δψ n) ds over the lines of `group` (the double traction R̄ as m̄ = R̄ ⊗ n
    /// on the relaxed gradient, `element::mixed_gradient`), n the outward normal of the
    /// adjacent cell, ψ linear along the edge (its two end nodes).
    fn double_traction(&self, group: &str, r: [f64; 2], f: &mut [f64]) -> Result<(), FemError> {
        let mesh = &self.mesh;
        if self.formulation != Formulation::Gradient {
            return Err(FemError::Input(format!(
                "a double traction on `{group}` needs a second-gradient element and material"
            )));
        }
        let g = mesh.group(group, Some(1)).ok_or_else(|| {
            FemError::Input(format!(
                "line group `{group}` (double traction) does not exist in the mesh (groups: {})",
                group_list(mesh)
            ))
        })?;
        let line_kind = self.etype.line_kind();
        // Corner-node pair → element, to orient each line's normal outwards.
        let nc = self.etype.u.corners();
        let mut edge_cell = std::collections::HashMap::new();
        for (k, e) in self.elements.iter().enumerate() {
            for a in 0..nc {
                let (p, q) = (e.nodes[a], e.nodes[(a + 1) % nc]);
                edge_cell.insert((p.min(q), p.max(q)), k);
            }
        }
        let (gx, gw) = quadrature::gauss_legendre(2);
        for c in mesh.cells_in(g) {
            if c.kind != line_kind {
                return Err(FemError::Input(format!(
                    "line {} of `{group}` is {:?} but {} cells need {:?} boundary lines",
                    c.id,
                    c.kind,
                    self.etype.name(),
                    line_kind
                )));
            }
            let (a, b) = (c.nodes[0], c.nodes[1]);
            let Some(&k) = edge_cell.get(&(a.min(b), a.max(b))) else {
                return Err(FemError::Input(format!(
                    "line {} of `{group}` is not an edge of a domain cell",
                    c.id
                )));
            };
            let (xa, xb) = (mesh.nodes[a], mesh.nodes[b]);
            let len = (xb[0] - xa[0]).hypot(xb[1] - xa[1]);
            let mut n = [(xb[1] - xa[1]) / len, -(xb[0] - xa[0]) / len];
            let e = &self.elements[k];
            let mut ctr = [0.0; 2];
            for &p in &e.nodes[..nc] {
                ctr[0] += self.nodes[p][0] / nc as f64;
                ctr[1] += self.nodes[p][1] / nc as f64;
            }
            let mid = [0.5 * (xa[0] + xb[0]), 0.5 * (xa[1] + xb[1])];
            if n[0] * (mid[0] - ctr[0]) + n[1] * (mid[1] - ctr[1]) < 0.0 {
                n = [-n[0], -n[1]];
            }
            for (xi, w) in gx.iter().zip(&gw) {
                let ds = 0.5 * len * w;
                for (node, sh) in [(a, 0.5 * (1.0 - xi)), (b, 0.5 * (1.0 + xi))] {
                    if let Some(d) = self.dofs.psi[node] {
                        for i in 0..2 {
                            for j in 0..2 {
                                f[d[2 * i + j]] += sh * r[i] * n[j] * ds;
                            }
                        }
                    }
                }
            }
        }
        Ok(())
    }

    /// The full DOF vector with the prescribed values at load factor `lambda` and the free
    /// values from `u_free`.
    pub fn expand(&self, u_free: &[f64], lambda: f64, out: &mut [f64]) {
        self.expand_with(u_free, lambda, 1.0, out);
    }

    /// [`Self::expand`] with the constant parts scaled by `fixed_scale` (the preload phase).
    pub fn expand_with(&self, u_free: &[f64], lambda: f64, fixed_scale: f64, out: &mut [f64]) {
        for (d, f) in self.free.iter().enumerate() {
            if let Some(i) = f {
                out[d] = u_free[*i];
            }
        }
        for p in &self.prescribed {
            out[p.dof] = fixed_scale * p.fixed + lambda * p.value;
        }
    }

    /// Whether any prescribed value or load is held constant (then a preload phase applies
    /// them before the λ path).
    pub fn has_constant_part(&self) -> bool {
        self.prescribed.iter().any(|p| p.fixed != 0.0) || self.f_fixed.iter().any(|&f| f != 0.0)
    }

    /// Nodal u of the full DOF vector (zero at nodes without DOFs).
    pub fn nodal_u(&self, u: &[f64]) -> Vec<[f64; 2]> {
        self.dofs
            .u
            .iter()
            .map(|d| d.map_or([0.0; 2], |d| [u[d[0]], u[d[1]]]))
            .collect()
    }

    /// Nodal φ (interpolated to every node for lower-order φ, so VTK gets a point field).
    pub fn nodal_phi(&self, u: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.nodes.len()];
        if self.etype.phi.is_none() {
            return out;
        }
        let np = self.etype.phi_nodes();
        let ps = self.etype.phi.expect("micropolar");
        for e in &self.elements {
            for (k, &n) in e.nodes.iter().enumerate() {
                if k < np {
                    out[n] = u[e.dofs[2 * e.nodes.len() + k]];
                } else {
                    let mut m = [0.0; MAX_NODES];
                    ps.eval(
                        self.etype.u.node_coords()[k],
                        &mut m,
                        &mut [[0.0; 2]; MAX_NODES],
                    );
                    out[n] = (0..np)
                        .map(|b| m[b] * u[e.dofs[2 * e.nodes.len() + b]])
                        .sum();
                }
            }
        }
        out
    }

    /// Nodal ψ (ψ11, ψ12, ψ21, ψ22) of the full DOF vector, evaluated at every node from the
    /// element interpolation (corners, bubbles; zero for formulations without ψ).
    pub fn nodal_psi(&self, u: &[f64]) -> Vec<[f64; 4]> {
        let mut out = vec![[0.0; 4]; self.nodes.len()];
        if self.etype.psi.is_none() {
            return out;
        }
        for (k, e) in self.elements.iter().enumerate() {
            let xs: Vec<[f64; 2]> = e.nodes.iter().map(|&n| self.nodes[n]).collect();
            let scale = element::size_scale(&xs);
            let Some(op) = bbar_operator(self, k, &xs) else {
                continue;
            };
            let mx = op.mixed.as_ref().expect("mixed element");
            let ue: Vec<f64> = e.dofs.iter().map(|&d| u[d]).collect();
            for (a, &n) in e.nodes.iter().enumerate() {
                let xi = self.etype.u.node_coords()[a];
                if let Ok(pd) = element::eval_point(&self.etype, &xs, xi, e.id, scale) {
                    let p = mixed::psi_at(mx, &pd, &ue);
                    out[n] = [p[0][0], p[0][1], p[1][0], p[1][1]];
                }
            }
        }
        out
    }

    /// The rigid-mode candidates of the formulation (unit translations, the rotation of u
    /// about the centroid with φ = 0, and — micropolar — a constant φ), as full DOF vectors
    /// with their names.
    pub fn rigid_candidates(&self) -> Vec<(&'static str, Vec<f64>)> {
        let n = self.dofs.n_dofs;
        let mut c = [0.0; 2];
        let mut cnt = 0.0;
        let mut ext: f64 = 0.0;
        for (k, p) in self.nodes.iter().enumerate() {
            if self.dofs.u[k].is_some() {
                c[0] += p[0];
                c[1] += p[1];
                cnt += 1.0;
            }
        }
        c = [c[0] / cnt, c[1] / cnt];
        for p in &self.nodes {
            ext = ext.max((p[0] - c[0]).hypot(p[1] - c[1]));
        }
        let mut tx = vec![0.0; n];
        let mut ty = vec![0.0; n];
        let mut rot = vec![0.0; n];
        let mut ph = vec![0.0; n];
        for (k, p) in self.nodes.iter().enumerate() {
            if let Some(d) = self.dofs.u[k] {
                tx[d[0]] = 1.0;
                ty[d[1]] = 1.0;
                rot[d[0]] = -(p[1] - c[1]) / ext;
                rot[d[1]] = (p[0] - c[0]) / ext;
            }
            if let Some(d) = self.dofs.phi[k] {
                ph[d] = 1.0 / ext;
            }
            // Second gradient: the rigid rotation's ψ = ∇u (translations have ψ = 0).
            if let Some(d) = self.dofs.psi[k] {
                rot[d[1]] = -1.0 / ext;
                rot[d[2]] = 1.0 / ext;
            }
        }
        let mut v = vec![
            ("translation x", tx),
            ("translation y", ty),
            ("rotation", rot),
        ];
        if self.formulation == Formulation::Micropolar {
            v.push(("microrotation", ph));
        }
        v
    }
}

/// Prescribes (to 0) the multiplier components that would tie nothing: an element ρ_ij
/// whose u_i and ψ_ij DOFs in the element are all prescribed (ψ − ∇u is data there; a zero
/// row otherwise). Consistency of such data is the caller's.
fn drop_idle_multipliers(
    etype: &ElementType,
    elements: &[Element],
    value: &mut [Option<(f64, f64, usize)>],
    source: usize,
) {
    let lay = mixed::Layout::of(etype);
    for e in elements {
        for m in 0..lay.nrho {
            for i in 0..2 {
                for j in 0..2 {
                    let free_u = (0..lay.nu).any(|a| value[e.dofs[2 * a + i]].is_none());
                    let free_psi =
                        (0..lay.npsi).any(|a| value[e.dofs[lay.psi + 4 * a + 2 * i + j]].is_none());
                    if !free_u && !free_psi {
                        value[e.dofs[lay.rho + 4 * m + 2 * i + j]] = Some((0.0, 0.0, source));
                    }
                }
            }
        }
    }
}

/// Marks, for every element, its boundary edges (corner pairs of no other element) on which
/// the tangential component of ψ_i· is not prescribed at both end nodes: on an axis-parallel
/// edge the component ψ_i,t; on another edge the edge counts as free unless both ψ_i1 and
/// ψ_i2 are prescribed at both ends.
fn mark_free_edges(
    etype: &ElementType,
    nodes: &[[f64; 2]],
    dofs: &DofMap,
    value: &[Option<(f64, f64, usize)>],
    elements: &mut [Element],
) {
    let nc = etype.u.corners();
    let mut count = std::collections::HashMap::new();
    for e in elements.iter() {
        for a in 0..nc {
            let (p, q) = (e.nodes[a], e.nodes[(a + 1) % nc]);
            *count.entry((p.min(q), p.max(q))).or_insert(0u32) += 1;
        }
    }
    let fixed =
        |n: usize, i: usize, j: usize| dofs.psi[n].is_some_and(|d| value[d[2 * i + j]].is_some());
    for e in elements.iter_mut() {
        let mut mask = 0u8;
        for a in 0..nc {
            let (p, q) = (e.nodes[a], e.nodes[(a + 1) % nc]);
            if count[&(p.min(q), p.max(q))] != 1 {
                continue;
            }
            let (dx, dy) = (nodes[q][0] - nodes[p][0], nodes[q][1] - nodes[p][1]);
            let len = dx.hypot(dy);
            let axis_t = if dy.abs() <= 1e-10 * len {
                Some(0)
            } else if dx.abs() <= 1e-10 * len {
                Some(1)
            } else {
                None
            };
            for i in 0..2 {
                let prescribed = match axis_t {
                    Some(t) => fixed(p, i, t) && fixed(q, i, t),
                    None => (0..2).all(|j| fixed(p, i, j) && fixed(q, i, j)),
                };
                if !prescribed {
                    mask |= 1 << (2 * a + i);
                }
            }
        }
        e.free_edges = mask;
    }
}

/// The axis normal to a straight axis-parallel set of nodes: 0 if x = const, 1 if
/// y = const, None otherwise.
fn axis_normal(mesh: &Mesh, nodes: &[usize]) -> Option<usize> {
    if nodes.is_empty() {
        return None;
    }
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for &n in nodes {
        for i in 0..2 {
            lo[i] = lo[i].min(mesh.nodes[n][i]);
            hi[i] = hi[i].max(mesh.nodes[n][i]);
        }
    }
    let ext = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-300);
    if hi[0] - lo[0] <= 1e-10 * ext {
        Some(0)
    } else if hi[1] - lo[1] <= 1e-10 * ext {
        Some(1)
    } else {
        None
    }
}

fn group_list(mesh: &Mesh) -> String {
    let v: Vec<String> = mesh
        .groups
        .iter()
        .map(|g| {
            g.name
                .clone()
                .unwrap_or_else(|| format!("tag {} (dim {})", g.tag, g.dim))
        })
        .collect();
    if v.is_empty() {
        "none".into()
    } else {
        v.join(", ")
    }
}

/// What an assembly pass produces.
#[derive(Debug, Clone)]
pub struct Assembled {
    /// The pattern K_ff is assembled into.
    pub pattern: Pattern,
    /// Internal forces, all DOFs.
    pub f_int: Vec<f64>,
    /// Values of K_ff in `pattern` (empty if the matrix was not requested).
    pub k_values: Vec<f64>,
    /// K_fd · ū_d (free rows), with ū_d the reference prescribed values.
    pub k_fd_ud: Vec<f64>,
    /// ū_dᵀ · K_df (free columns): the row combination, ≠ K_fd ū_d for a non-symmetric
    /// tangent (dissipation-based path following needs ∂(ū_d · f_int,d)/∂u_f).
    pub ud_k_df: Vec<f64>,
    /// ū_dᵀ K_dd ū_d.
    pub ud_k_dd_ud: f64,
    /// Stored energy ∫ W dA.
    pub energy: f64,
    /// Largest diagonal entry of the element tangents (a stiffness scale).
    pub diag_scale: f64,
}

impl Assembled {
    /// Buffers for the assembly of `model` into the full pattern ([`Storage::Full`]).
    pub fn new(model: &Model) -> Self {
        Self::with_pattern(model, Pattern::new(model, None))
    }

    /// Buffers for the assembly of `model` into `pattern`.
    pub fn with_pattern(model: &Model, pattern: Pattern) -> Self {
        Assembled {
            f_int: vec![0.0; model.dofs.n_dofs],
            k_values: vec![0.0; pattern.row_idx.len()],
            pattern,
            k_fd_ud: vec![0.0; model.n_free],
            ud_k_df: vec![0.0; model.n_free],
            ud_k_dd_ud: 0.0,
            energy: 0.0,
            diag_scale: 0.0,
        }
    }
}

/// A Gauss point that failed, with its element.
#[derive(Debug, Clone)]
pub struct GaussFailure {
    pub gp: GaussPointId,
    pub message: String,
}

/// Number of elements evaluated per parallel block (bounds the buffer size).
const BLOCK: usize = 512;

/// Gathers the element DOF values of element `e` from the full vector `u`.
fn gather(e: &Element, u: &[f64], out: &mut [f64]) {
    for (o, &d) in out.iter_mut().zip(&e.dofs) {
        *o = u[d];
    }
}

/// The per-element operators of the formulation that are not pointwise: the B̄ projection
/// (B̄ elements) or the mixed second-gradient operators (multiplier modes, the slaved bubble;
/// `element::mixed_gradient`).
#[derive(Debug, Clone)]
pub struct Bbar {
    proj: Option<BbarProjection>,
    /// The mixed second-gradient operators of the element.
    pub mixed: Option<mixed::Mixed>,
}

/// The B̄ projection of one element: θ̄(x) = Σ_k p_k(x) Σ_c W[k][c] u_c, the L2 projection
/// of the dilatation tr H onto the pressure modes p = {1, (x − x_c)/L, (y − y_c)/L} (the first
/// `n` of them), computed with the element's stiffness rule.
#[derive(Debug, Clone)]
struct BbarProjection {
    n: usize,
    w: [[f64; 2 * MAX_NODES]; 3],
    center: [f64; 2],
    len: f64,
}

impl BbarProjection {
    fn modes(&self, x: [f64; 2]) -> [f64; 3] {
        [
            1.0,
            (x[0] - self.center[0]) / self.len,
            (x[1] - self.center[1]) / self.len,
        ]
    }

    /// The row of θ̄ over the element's u DOFs at `x`.
    fn theta_row(&self, x: [f64; 2], nu: usize, out: &mut [f64]) {
        let p = self.modes(x);
        for c in 0..2 * nu {
            out[c] = (0..self.n).map(|k| p[k] * self.w[k][c]).sum();
        }
    }
}

/// The per-element operator of element `k` with node coordinates `xs` (None if the element
/// type needs none): its B̄ projection or its mixed second-gradient operators.
pub fn bbar_operator(model: &Model, k: usize, xs: &[[f64; 2]]) -> Option<Bbar> {
    let id = model.elements[k].id;
    if model.etype.is_gradient() {
        return Some(Bbar {
            proj: None,
            mixed: Some(mixed::Mixed::new(
                &model.etype,
                xs,
                &model.rule,
                id,
                model.elements[k].free_edges,
            )),
        });
    }
    bbar_projection(model, xs, id).map(|p| Bbar {
        proj: Some(p),
        mixed: None,
    })
}

fn bbar_projection(model: &Model, xs: &[[f64; 2]], id: usize) -> Option<BbarProjection> {
    let n = model.etype.pressure_modes();
    if n == 0 {
        return None;
    }
    let nu = model.etype.u.nodes();
    let scale = element::size_scale(xs);
    let mut center = [0.0; 2];
    for p in xs {
        center[0] += p[0] / xs.len() as f64;
        center[1] += p[1] / xs.len() as f64;
    }
    let mut op = BbarProjection {
        n,
        w: [[0.0; 2 * MAX_NODES]; 3],
        center,
        len: scale.sqrt(),
    };
    let mut m = [[0.0; 3]; 3];
    let mut g = [[0.0; 2 * MAX_NODES]; 3];
    for (q, w) in model.rule.points.iter().zip(&model.rule.weights) {
        let pd = element::eval_point(&model.etype, xs, *q, id, scale).ok()?;
        let dw = w * pd.det_j;
        let p = op.modes(pd.x);
        for k in 0..n {
            for l in 0..n {
                m[k][l] += p[k] * p[l] * dw;
            }
            for a in 0..nu {
                g[k][2 * a] += p[k] * pd.dn[a][0] * dw;
                g[k][2 * a + 1] += p[k] * pd.dn[a][1] * dw;
            }
        }
    }
    // W = M⁻¹ G by Gauss–Jordan on the small SPD M.
    let mut mi = [[0.0; 3]; 3];
    for (k, row) in mi.iter_mut().enumerate().take(n) {
        row[k] = 1.0;
    }
    for c in 0..n {
        let piv = m[c][c];
        for j in 0..n {
            m[c][j] /= piv;
            mi[c][j] /= piv;
        }
        for r in 0..n {
            if r != c {
                let f = m[r][c];
                for j in 0..n {
                    m[r][j] -= f * m[c][j];
                    mi[r][j] -= f * mi[c][j];
                }
            }
        }
    }
    for k in 0..n {
        for c in 0..2 * nu {
            op.w[k][c] = (0..n).map(|l| mi[k][l] * g[l][c]).sum();
        }
    }
    Some(op)
}

/// Strain-displacement operator row data at one point: B (n_strain × nd), row-major; with
/// B̄ the dilatation part of the ε̄11 and ε̄22 rows is replaced by the projected one.
fn b_matrix(model: &Model, pd: &element::PointData, bbar: Option<&Bbar>, b: &mut [f64]) {
    let nd = model.nd();
    let nu = model.etype.u.nodes();
    b.iter_mut().for_each(|x| *x = 0.0);
    for a in 0..nu {
        let (cx, cy) = (2 * a, 2 * a + 1);
        b[cx] = pd.dn[a][0]; // ε̄11 ← u1,1
        b[nd + cy] = pd.dn[a][1]; // ε̄22 ← u2,2
        b[2 * nd + cx] = pd.dn[a][1]; // ε̄12 ← u1,2
        b[3 * nd + cy] = pd.dn[a][0]; // ε̄21 ← u2,1
    }
    if let Some(op) = bbar.and_then(|b| b.proj.as_ref()) {
        let mut th = [0.0; 2 * MAX_NODES];
        op.theta_row(pd.x, nu, &mut th);
        for c in 0..2 * nu {
            let div = b[c] + b[nd + c];
            let corr = 0.5 * (th[c] - div);
            b[c] += corr;
            b[nd + c] += corr;
        }
    }
    if model.formulation == Formulation::Micropolar {
        for k in 0..model.etype.phi_nodes() {
            let c = 2 * nu + k;
            b[2 * nd + c] = pd.m[k]; // ε̄12 ← +φ
            b[3 * nd + c] = -pd.m[k]; // ε̄21 ← −φ
            b[4 * nd + c] = pd.dm[k][0]; // κ1
            b[5 * nd + c] = pd.dm[k][1]; // κ2
        }
    }
    if let Some(mx) = bbar.and_then(|b| b.mixed.as_ref()) {
        mixed::g_rows(mx, pd, b);
    }
}

/// The kinematics at a point from the element DOF values (with B̄: H's diagonal carries the
/// projected dilatation, H11 + H22 = θ̄).
pub fn kinematics(
    model: &Model,
    pd: &element::PointData,
    ue: &[f64],
    bbar: Option<&Bbar>,
) -> Kinematics {
    let nu = model.etype.u.nodes();
    let mut h = [[0.0; 2]; 2];
    for a in 0..nu {
        for i in 0..2 {
            for j in 0..2 {
                h[i][j] += ue[2 * a + i] * pd.dn[a][j];
            }
        }
    }
    if let Some(op) = bbar.and_then(|b| b.proj.as_ref()) {
        let mut th = [0.0; 2 * MAX_NODES];
        op.theta_row(pd.x, nu, &mut th);
        let theta: f64 = (0..2 * nu).map(|c| th[c] * ue[c]).sum();
        let corr = 0.5 * (theta - h[0][0] - h[1][1]);
        h[0][0] += corr;
        h[1][1] += corr;
    }
    match model.formulation {
        Formulation::Classical => Kinematics::Classical { h },
        Formulation::Micropolar => {
            let mut phi = 0.0;
            let mut kappa = [0.0; 2];
            for k in 0..model.etype.phi_nodes() {
                let v = ue[2 * nu + k];
                phi += pd.m[k] * v;
                kappa[0] += pd.dm[k][0] * v;
                kappa[1] += pd.dm[k][1] * v;
            }
            Kinematics::Micropolar { h, phi, kappa }
        }
        Formulation::Gradient => Kinematics::Gradient {
            h,
            g: bbar
                .and_then(|b| b.mixed.as_ref())
                .map_or([[[0.0; 2]; 2]; 2], |mx| mixed::g_at(mx, pd, ue)),
        },
    }
}

/// Per-element output of the parallel phase.
struct ElementOut {
    ke: Vec<f64>,
    fe: Vec<f64>,
    energy: f64,
    error: Option<GaussFailure>,
    /// Not evaluated: an element with a lower index had failed (the pass fails).
    skipped: bool,
    /// The element's share m_aᵀ K_e m_b (a ≤ b, row-major upper triangle) of the mode Gram
    /// matrix (empty unless modes are requested).
    gram: Vec<f64>,
}

/// m_aᵀ K_e m_b for a ≤ b of element `e` into `gram` (upper triangle, row by row), as
/// (K_eᵀ m_a)·m_b.
fn element_gram(e: &Element, ke: &[f64], modes: &[Vec<f64>], gram: &mut [f64]) {
    let nd = e.dofs.len();
    let k = modes.len();
    let mut me = [[0.0; MAX_DOFS]; MAX_MODES];
    for (a, m) in modes.iter().enumerate() {
        gather(e, m, &mut me[a][..nd]);
    }
    // K_eᵀ m_b once per mode (row axpys, contiguous), then the dot products.
    let mut km = [[0.0; MAX_DOFS]; MAX_MODES];
    for i in 0..nd {
        let row = &ke[i * nd..(i + 1) * nd];
        for b in 0..k {
            let mi = me[b][i];
            if mi == 0.0 {
                continue;
            }
            for (y, x) in km[b][..nd].iter_mut().zip(row) {
                *y += x * mi;
            }
        }
    }
    let mut c = 0;
    for a in 0..k {
        for bb in a..k {
            gram[c] = (0..nd).map(|i| km[a][i] * me[bb][i]).sum();
            c += 1;
        }
    }
}

/// Most modes [`assemble_with_modes`] takes (the rigid candidates plus a scale mode).
pub const MAX_MODES: usize = 6;

/// Evaluates one element: internal force, tangent (if `with_k`), energy; trial states written.
#[allow(clippy::too_many_arguments)]
fn element_kernel<M: Material>(
    model: &Model,
    material: &M,
    k: usize,
    u: &[f64],
    committed: &[M::State],
    trial: &mut [M::State],
    with_k: bool,
    out: &mut ElementOut,
) {
    let e = &model.elements[k];
    let nd = model.nd();
    let ns = model.formulation.n_strain();
    let mut xs = [[0.0; 2]; MAX_NODES];
    for (a, &n) in e.nodes.iter().enumerate() {
        xs[a] = model.nodes[n];
    }
    let xs = &xs[..e.nodes.len()];
    let scale = element::size_scale(xs);
    let mut ue = [0.0; MAX_DOFS];
    gather(e, u, &mut ue[..nd]);
    let mut b = [0.0; MAX_STRAIN * MAX_DOFS];
    let mut cb = [0.0; MAX_STRAIN * MAX_DOFS];
    let weights = model.formulation.work_weights();
    out.fe.iter_mut().for_each(|x| *x = 0.0);
    if with_k {
        out.ke.iter_mut().for_each(|x| *x = 0.0);
    }
    out.energy = 0.0;
    out.error = None;
    let ngp = model.rule.len();
    let bbar = bbar_operator(model, k, xs);
    // The mixed constraint terms are added to the full element matrix point by point.
    let symmetric =
        with_k && material.symmetric_tangent() && bbar.as_ref().is_none_or(|b| b.mixed.is_none());
    let gp_at = |q: usize, x: [f64; 2]| GaussPointId {
        element: k,
        element_id: e.id,
        point: q,
        index: k * ngp + q,
        x,
    };
    // Expensive materials: every point's response first, one task per point
    // (`Material::parallel_points`); the loop below then integrates them in point order, as
    // it does the responses it evaluates itself.
    let mut pre: Vec<Option<Result<Response, crate::material::MaterialError>>> = if ngp > 1
        && material.parallel_points(committed)
    {
        trial
            .par_iter_mut()
            .enumerate()
            .map(|(q, tq)| {
                let pd = element::eval_point(&model.etype, xs, model.rule.points[q], e.id, scale)
                    .ok()?;
                let gp = gp_at(q, pd.x);
                let kin = kinematics(model, &pd, &ue[..nd], bbar.as_ref());
                Some(material.evaluate(&gp, &kin, &committed[q], tq))
            })
            .collect()
    } else {
        Vec::new()
    };
    for q in 0..ngp {
        let pd = match element::eval_point(&model.etype, xs, model.rule.points[q], e.id, scale) {
            Ok(p) => p,
            Err(err) => {
                out.error = Some(GaussFailure {
                    gp: gp_at(q, [0.0; 2]),
                    message: err.to_string(),
                });
                return;
            }
        };
        let gp = gp_at(q, pd.x);
        let evaluated = match pre.get_mut(q).and_then(Option::take) {
            Some(r) => r,
            None => {
                let kin = kinematics(model, &pd, &ue[..nd], bbar.as_ref());
                material.evaluate(&gp, &kin, &committed[q], &mut trial[q])
            }
        };
        let r: Response = match evaluated {
            Ok(r) => r,
            Err(m) => {
                out.error = Some(GaussFailure { gp, message: m.0 });
                return;
            }
        };
        if r.n != ns || !r.stress[..ns].iter().all(|s| s.is_finite()) {
            out.error = Some(GaussFailure {
                gp,
                message: format!(
                    "material returned a non-finite or mis-sized stress (n = {})",
                    r.n
                ),
            });
            return;
        }
        let dw = model.rule.weights[q] * pd.det_j;
        out.energy += r.energy_density * dw;
        b_matrix(model, &pd, bbar.as_ref(), &mut b[..ns * nd]);
        // f_e += Bᵀ W σ dw, row by row of B (contiguous, vectorizable).
        for i in 0..ns {
            let si = weights[i] * r.stress[i] * dw;
            if si == 0.0 {
                continue;
            }
            for (f, bij) in out.fe[..nd].iter_mut().zip(&b[i * nd..(i + 1) * nd]) {
                *f += bij * si;
            }
        }
        if with_k {
            // CB = W C · B (ns × nd, W the work weights) as axpys over the rows of B (dense:
            // the contiguous rows vectorize, which beats skipping B's zeros), then
            // K += Bᵀ CB dw over the nonzero rows of each column of B only (2 of the 6 rows
            // for a displacement DOF, 4 for φ).
            cb[..ns * nd].iter_mut().for_each(|x| *x = 0.0);
            for i in 0..ns {
                let (cbi, ci) = (
                    &mut cb[i * nd..(i + 1) * nd],
                    &r.tangent[i * ns..(i + 1) * ns],
                );
                for l in 0..ns {
                    let c = weights[i] * ci[l];
                    if c == 0.0 {
                        continue;
                    }
                    for (x, bl) in cbi.iter_mut().zip(&b[l * nd..(l + 1) * nd]) {
                        *x += c * bl;
                    }
                }
            }
            let mut nzr = [[0u8; MAX_STRAIN]; MAX_DOFS];
            let mut nzc = [0u8; MAX_DOFS];
            for l in 0..ns {
                for (j, bl) in b[l * nd..(l + 1) * nd].iter().enumerate() {
                    if *bl != 0.0 {
                        nzr[j][nzc[j] as usize] = l as u8;
                        nzc[j] += 1;
                    }
                }
            }
            // A symmetric tangent needs the upper triangle only (mirrored after the loop).
            for i in 0..nd {
                let j0 = if symmetric { i } else { 0 };
                for &l in &nzr[i][..nzc[i] as usize] {
                    let l = l as usize;
                    let f = b[l * nd + i] * dw;
                    let row = &mut out.ke[i * nd + j0..(i + 1) * nd];
                    let cbl = &cb[l * nd + j0..(l + 1) * nd];
                    for (kv, c) in row.iter_mut().zip(cbl) {
                        *kv += f * c;
                    }
                }
            }
        }
        if let Some(mx) = bbar.as_ref().and_then(|b| b.mixed.as_ref()) {
            mixed::add_constraint(
                mx,
                &pd,
                dw,
                &ue[..nd],
                &mut out.fe,
                with_k.then_some(&mut out.ke[..]),
            );
        }
    }
    if symmetric {
        for i in 0..nd {
            for j in i + 1..nd {
                out.ke[j * nd + i] = out.ke[i * nd + j];
            }
        }
    }
}

/// Assembles the internal forces (and, if `with_k`, K_ff and K_fd·ū_d) at the full DOF vector
/// `u`, evaluating every Gauss point from `committed` into `trial`. On a material failure
/// returns the failing Gauss point with the lowest index (deterministic).
pub fn assemble<M: Material>(
    model: &Model,
    material: &M,
    u: &[f64],
    committed: &[M::State],
    trial: &mut [M::State],
    with_k: bool,
    out: &mut Assembled,
) -> Result<(), GaussFailure> {
    assemble_with_modes(model, material, u, committed, trial, with_k, &[], out).map(|_| ())
}

/// [`assemble`] that also returns the energy Gram matrix G_ab = m_aᵀ K m_b of the full
/// (unconstrained) tangent for the full DOF vectors `modes` (at most [`MAX_MODES`]; the
/// tangent is then always assembled), from the same element tangents in the same pass. The
/// element shares are summed in element order (independent of the thread count).
#[allow(clippy::too_many_arguments)]
pub fn assemble_with_modes<M: Material>(
    model: &Model,
    material: &M,
    u: &[f64],
    committed: &[M::State],
    trial: &mut [M::State],
    with_k: bool,
    modes: &[Vec<f64>],
    out: &mut Assembled,
) -> Result<Vec<Vec<f64>>, GaussFailure> {
    assert!(modes.len() <= MAX_MODES, "at most {MAX_MODES} modes");
    let nmodes = modes.len();
    let with_k = with_k || nmodes > 0;
    let ngram = nmodes * (nmodes + 1) / 2;
    let mut g = vec![vec![0.0; nmodes]; nmodes];
    let nd = model.nd();
    let ngp = model.rule.len();
    out.f_int.iter_mut().for_each(|x| *x = 0.0);
    if with_k {
        if out.k_values.len() != out.pattern.row_idx.len() {
            out.k_values = vec![0.0; out.pattern.row_idx.len()];
        }
        out.k_values.iter_mut().for_each(|x| *x = 0.0);
        out.k_fd_ud.iter_mut().for_each(|x| *x = 0.0);
        out.ud_k_df.iter_mut().for_each(|x| *x = 0.0);
        out.ud_k_dd_ud = 0.0;
    }
    out.energy = 0.0;
    out.diag_scale = 0.0;
    let mut ud_ref = vec![0.0; model.dofs.n_dofs];
    for p in &model.prescribed {
        ud_ref[p.dof] = p.value;
    }
    let ne = model.elements.len();
    let mut bufs: Vec<ElementOut> = (0..BLOCK.min(ne))
        .map(|_| ElementOut {
            ke: vec![0.0; if with_k { nd * nd } else { 0 }],
            fe: vec![0.0; nd],
            energy: 0.0,
            error: None,
            skipped: false,
            gram: vec![0.0; ngram],
        })
        .collect();
    // Uneven elements one task each: rayon's adaptive ranges would keep, say, the damaged
    // RVEs of a band together in one thread's range while the other thread runs dry.
    let max_len = if material.uneven_elements() {
        1
    } else {
        usize::MAX
    };
    let mut start = 0;
    while start < ne {
        let end = (start + BLOCK).min(ne);
        let cnt = end - start;
        let tr = &mut trial[start * ngp..end * ngp];
        // Once element j has failed, an element k > j not yet started is skipped: the pass
        // fails with the lowest failing element whatever is skipped (every element below it
        // is evaluated), so the reported failure does not depend on the scheduling, and a
        // failing pass does not pay for the expensive failures of the points after it (an RVE
        // whose relaxation stalls costs about a second).
        let first_failure = AtomicUsize::new(usize::MAX);
        bufs[..cnt]
            .par_iter_mut()
            .zip(tr.par_chunks_mut(ngp))
            .enumerate()
            .with_max_len(max_len)
            .for_each(|(i, (buf, ts))| {
                let k = start + i;
                buf.skipped = k > first_failure.load(AtomicOrdering::Relaxed);
                if buf.skipped {
                    return;
                }
                element_kernel(
                    model,
                    material,
                    k,
                    u,
                    &committed[k * ngp..(k + 1) * ngp],
                    ts,
                    with_k,
                    buf,
                );
                if buf.error.is_some() {
                    first_failure.fetch_min(k, AtomicOrdering::Relaxed);
                } else if nmodes > 0 {
                    element_gram(&model.elements[k], &buf.ke, modes, &mut buf.gram);
                }
            });
        for (i, buf) in bufs[..cnt].iter().enumerate() {
            if let Some(err) = &buf.error {
                return Err(err.clone());
            }
            debug_assert!(!buf.skipped, "a skipped element before the first failure");
            let e = &model.elements[start + i];
            out.energy += buf.energy;
            let mut c = 0;
            for a in 0..nmodes {
                for bb in a..nmodes {
                    g[a][bb] += buf.gram[c];
                    c += 1;
                }
            }
            for (l, &d) in e.dofs.iter().enumerate() {
                out.f_int[d] += buf.fe[l];
            }
            if with_k {
                let map = &out.pattern.map[(start + i) * nd * nd..(start + i + 1) * nd * nd];
                for il in 0..nd {
                    out.diag_scale = out.diag_scale.max(buf.ke[il * nd + il].abs());
                    let fi = model.free[e.dofs[il]];
                    for jl in 0..nd {
                        let pos = map[il * nd + jl];
                        if pos == MIRRORED {
                            continue;
                        }
                        if pos != u32::MAX {
                            out.k_values[pos as usize] += buf.ke[il * nd + jl];
                        } else if let Some(fi) = fi {
                            let dj = e.dofs[jl];
                            if model.free[dj].is_none() {
                                out.k_fd_ud[fi] += buf.ke[il * nd + jl] * ud_ref[dj];
                            }
                        } else if ud_ref[e.dofs[il]] != 0.0 {
                            let (ui, dj) = (ud_ref[e.dofs[il]], e.dofs[jl]);
                            match model.free[dj] {
                                Some(fj) => out.ud_k_df[fj] += ui * buf.ke[il * nd + jl],
                                None => out.ud_k_dd_ud += ui * buf.ke[il * nd + jl] * ud_ref[dj],
                            }
                        }
                    }
                }
            }
        }
        start = end;
    }
    for a in 0..nmodes {
        for bb in 0..a {
            g[a][bb] = g[bb][a];
        }
    }
    Ok(g)
}

/// `vᵀ K_e w` summed over elements for the rigid-mode candidates: the energy Gram matrix
/// G_ij = m_iᵀ K m_j of the full (unconstrained) tangent at `u`.
pub fn mode_gram<M: Material>(
    model: &Model,
    material: &M,
    u: &[f64],
    committed: &[M::State],
    modes: &[Vec<f64>],
) -> Result<Vec<Vec<f64>>, GaussFailure> {
    let nd = model.nd();
    let ngp = model.rule.len();
    let k = modes.len();
    let mut g = vec![vec![0.0; k]; k];
    let mut trial: Vec<M::State> = committed.to_vec();
    let mut buf = ElementOut {
        ke: vec![0.0; nd * nd],
        fe: vec![0.0; nd],
        energy: 0.0,
        error: None,
        skipped: false,
        gram: Vec::new(),
    };
    let mut me = vec![vec![0.0; nd]; k];
    for (ei, e) in model.elements.iter().enumerate() {
        element_kernel(
            model,
            material,
            ei,
            u,
            &committed[ei * ngp..(ei + 1) * ngp],
            &mut trial[ei * ngp..(ei + 1) * ngp],
            true,
            &mut buf,
        );
        if let Some(err) = buf.error.take() {
            return Err(err);
        }
        for (a, m) in modes.iter().enumerate() {
            gather(e, m, &mut me[a]);
        }
        for a in 0..k {
            for bb in a..k {
                let mut s = 0.0;
                for i in 0..nd {
                    let mut r = 0.0;
                    for j in 0..nd {
                        r += buf.ke[i * nd + j] * me[bb][j];
                    }
                    s += me[a][i] * r;
                }
                g[a][bb] += s;
            }
        }
    }
    for a in 0..k {
        for bb in 0..a {
            g[a][bb] = g[bb][a];
        }
    }
    Ok(g)
}
