//! Boundary conditions and loads on physical groups (by name or tag).
//!
//! * [`Dirichlet`]: a prescribed component (u_x, u_y or φ) on every node of a group (points,
//!   lines, or a 2D group: "u_y = 0 on every node of domain");
//! * [`Symmetry`] of an axis-parallel boundary: u_n = 0 and, for micropolar elements, φ = 0 (a
//!   mirror maps φ to −φ);
//! * [`Load`]: uniform traction t̄ and couple traction m̄ on boundary lines, point forces and
//!   moments on point groups, body force f and body couple c as functions of position;
//! * second-gradient elements (`element::mixed_gradient`): the relaxed-gradient components
//!   ψ_ij ≈ ∂u_i/∂x_j as Dirichlet components (`dux_dx`, `dux_dy`, `duy_dx`, `duy_dy`),
//!   [`NormalGradient`] (∂u/∂x_n on an axis-parallel edge: the normal components only), the
//!   double traction R on boundary lines ([`Load::DoubleTraction`]) and corner forces as
//!   point loads.
//!
//! Proportional loading: a value is either *scaled* by the solver's load factor λ (the load
//! path, u_d = λ ū_d, f = λ f̄) or *constant* (held at its value during the whole path, e.g. a
//! confining pressure; it is applied first, by a preload phase at λ = 0). Loads are dead
//! loads (small strains: the reference configuration carries them).
//!
//! Dirichlet conditions are imposed by elimination, which keeps the reduced system symmetric
//! when the material tangent is. Two conditions on the same DOF must agree (else the model is
//! refused naming both); see [`crate::assembly::Model::new`].

use crate::error::FemError;
use std::sync::Arc;

/// A DOF component of a node.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Component {
    Ux,
    Uy,
    Phi,
    /// Relaxed gradient ψ11 ≈ ∂u_x/∂x (second-gradient elements).
    DuxDx,
    /// ψ12 ≈ ∂u_x/∂y.
    DuxDy,
    /// ψ21 ≈ ∂u_y/∂x.
    DuyDx,
    /// ψ22 ≈ ∂u_y/∂y.
    DuyDy,
}

impl Component {
    pub fn name(self) -> &'static str {
        match self {
            Component::Ux => "ux",
            Component::Uy => "uy",
            Component::Phi => "phi",
            Component::DuxDx => "dux_dx",
            Component::DuxDy => "dux_dy",
            Component::DuyDx => "duy_dx",
            Component::DuyDy => "duy_dy",
        }
    }

    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "ux" => Some(Component::Ux),
            "uy" => Some(Component::Uy),
            "phi" => Some(Component::Phi),
            "dux_dx" => Some(Component::DuxDx),
            "dux_dy" => Some(Component::DuxDy),
            "duy_dx" => Some(Component::DuyDx),
            "duy_dy" => Some(Component::DuyDy),
            _ => None,
        }
    }

    /// The relaxed-gradient component ψ_ij (i: displacement component, j: derivative).
    pub fn psi(i: usize, j: usize) -> Self {
        [
            [Component::DuxDx, Component::DuxDy],
            [Component::DuyDx, Component::DuyDy],
        ][i][j]
    }

    /// (i, j) of a relaxed-gradient component.
    pub fn psi_index(self) -> Option<(usize, usize)> {
        match self {
            Component::DuxDx => Some((0, 0)),
            Component::DuxDy => Some((0, 1)),
            Component::DuyDx => Some((1, 0)),
            Component::DuyDy => Some((1, 1)),
            _ => None,
        }
    }
}

/// A function of position.
pub type Field = Arc<dyn Fn([f64; 2]) -> f64 + Send + Sync>;
/// A body load (f_x, f_y, c) as a function of position.
pub type BodyLoad = Arc<dyn Fn([f64; 2]) -> [f64; 3] + Send + Sync>;
/// A traction (t_x, t_y) as a function of position.
pub type TractionLoad = Arc<dyn Fn([f64; 2]) -> [f64; 2] + Send + Sync>;

/// A prescribed value: a constant or a function of the node position (reference value at
/// λ = 1).
#[derive(Clone)]
pub enum Value {
    Const(f64),
    Field(Field),
}

impl Value {
    pub fn at(&self, x: [f64; 2]) -> f64 {
        match self {
            Value::Const(v) => *v,
            Value::Field(f) => f(x),
        }
    }
}

impl std::fmt::Debug for Value {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Value::Const(v) => write!(f, "{v}"),
            Value::Field(_) => write!(f, "<field>"),
        }
    }
}

/// A prescribed DOF component on every node of a group.
#[derive(Debug, Clone)]
pub struct Dirichlet {
    pub group: String,
    pub component: Component,
    pub value: Value,
    /// true: the value is multiplied by the load factor λ; false: held constant.
    pub scaled: bool,
    /// Where the condition comes from (e.g. a scene key, "bc[2]"), for messages.
    pub source: Option<String>,
}

impl Dirichlet {
    /// How the condition is named in messages: "uy = -0.01 (× λ) on `top`", prefixed by its
    /// source if it has one.
    pub fn describe(&self) -> String {
        let what = format!(
            "{} = {:?}{} on `{}`",
            self.component.name(),
            self.value,
            if self.scaled { " (× λ)" } else { "" },
            self.group
        );
        match &self.source {
            Some(s) => format!("{s} ({what})"),
            None => what,
        }
    }
}

/// A coordinate axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Axis {
    X,
    Y,
}

impl Axis {
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "x" => Some(Axis::X),
            "y" => Some(Axis::Y),
            _ => None,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Axis::X => "x",
            Axis::Y => "y",
        }
    }

    /// The displacement component along the axis.
    pub fn component(self) -> Component {
        match self {
            Axis::X => Component::Ux,
            Axis::Y => Component::Uy,
        }
    }
}

/// A symmetry line: u_n = 0 (n the normal of the line) and, micropolar, φ = 0.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Symmetry {
    pub group: String,
    /// The normal of the line; `None`: taken from the geometry of the group.
    pub normal: Option<Axis>,
}

impl Symmetry {
    /// A symmetry line whose normal is read off the group's geometry.
    pub fn auto(group: &str) -> Self {
        Symmetry {
            group: group.to_string(),
            normal: None,
        }
    }

    /// The normal of the line through the nodes `xs` of the group: the group must lie on a
    /// line x = const (normal x) or y = const (normal y), and agree with `normal` if given.
    pub fn resolve(&self, xs: &[[f64; 2]]) -> Result<Axis, FemError> {
        if xs.is_empty() {
            return Err(FemError::Input(format!(
                "symmetry group `{}` has no nodes",
                self.group
            )));
        }
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in xs {
            for i in 0..2 {
                lo[i] = lo[i].min(p[i]);
                hi[i] = hi[i].max(p[i]);
            }
        }
        let ext = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-300);
        let flat_x = hi[0] - lo[0] <= 1e-10 * ext;
        let flat_y = hi[1] - lo[1] <= 1e-10 * ext;
        let found = match (flat_x, flat_y) {
            (true, false) => Some(Axis::X),
            (false, true) => Some(Axis::Y),
            // A single node: either normal fits.
            (true, true) => self.normal,
            (false, false) => None,
        };
        match (found, self.normal) {
            (Some(a), None) => Ok(a),
            (Some(a), Some(n)) if a == n => Ok(a),
            (Some(a), Some(n)) => Err(FemError::Input(format!(
                "symmetry on `{}` with normal {}: the group lies on a line {} = const (normal {})",
                self.group,
                n.name(),
                a.name(),
                a.name()
            ))),
            (None, _) => Err(FemError::Input(format!(
                "symmetry on `{}` needs a straight boundary parallel to an axis (x = const or y = const); its nodes span [{:.4e}, {:.4e}] × [{:.4e}, {:.4e}]",
                self.group, lo[0], hi[0], lo[1], hi[1]
            ))),
        }
    }
}

/// The derivative of u along the coordinate axis normal to an axis-parallel edge group
/// (x = const: ∂u/∂x; y = const: ∂u/∂y), i.e. ∂_n u up to the sign of the outward normal:
/// the essential "clamped gradient" condition of second-gradient elements. The normal
/// components of ψ get `value`; for each u component prescribed on the same group (by a
/// [`Dirichlet`] entry of that group) the tangential component of ψ gets the tangential
/// derivative of the prescribed u (see `element::mixed_gradient`).
#[derive(Debug, Clone)]
pub struct NormalGradient {
    pub group: String,
    /// (∂u_x/∂x_n, ∂u_y/∂x_n).
    pub value: [Value; 2],
}

/// A load.
#[derive(Clone)]
pub enum Load {
    /// Uniform traction t̄ = T·n on the lines of a group.
    Traction { group: String, t: [f64; 2] },
    /// Uniform couple traction m̄ = M·n on the lines of a group.
    CoupleTraction { group: String, m: f64 },
    /// Force (f_x, f_y) and moment on every node of a point group.
    Point { group: String, f: [f64; 3] },
    /// Body force and body couple per unit area.
    Body(BodyLoad),
    /// Traction t̄(x) = T·n varying along the lines of a group.
    TractionField { group: String, t: TractionLoad },
    /// Uniform double traction R̄ (R_i = Q_ijk n_j n_k, work-conjugate to ∂_n u) on the lines
    /// of a group (second-gradient elements).
    DoubleTraction { group: String, r: [f64; 2] },
}

impl std::fmt::Debug for Load {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Load::Traction { group, t } => write!(f, "traction {t:?} on {group}"),
            Load::CoupleTraction { group, m } => write!(f, "couple traction {m} on {group}"),
            Load::Point { group, f: v } => write!(f, "point load {v:?} on {group}"),
            Load::Body(_) => write!(f, "body load"),
            Load::DoubleTraction { group, r } => write!(f, "double traction {r:?} on {group}"),
            Load::TractionField { group, .. } => write!(f, "traction field on {group}"),
        }
    }
}

/// Everything applied to a model.
#[derive(Debug, Clone, Default)]
pub struct BoundaryConditions {
    pub dirichlet: Vec<Dirichlet>,
    /// Symmetry lines (u_n = 0, φ = 0; second gradient: u_n = 0 and ∂u_t/∂x_n = 0).
    pub symmetry: Vec<Symmetry>,
    /// Loads scaled by the load factor λ.
    pub loads: Vec<Load>,
    /// Loads held constant during the path (applied by the preload phase).
    pub constant_loads: Vec<Load>,
    /// Prescribed normal gradients, scaled by λ (second-gradient elements).
    pub normal_gradient: Vec<NormalGradient>,
}

impl BoundaryConditions {
    /// Adds a prescribed constant, scaled by λ.
    pub fn fix(&mut self, group: &str, component: Component, value: f64) -> &mut Self {
        self.dirichlet.push(Dirichlet {
            group: group.to_string(),
            component,
            value: Value::Const(value),
            scaled: true,
            source: None,
        });
        self
    }

    /// Clamps the gradient of an axis-parallel edge group: ∂u/∂x_n = 0 (and the tangential
    /// derivative of u where u is prescribed on the group).
    pub fn clamp_gradient(&mut self, group: &str) -> &mut Self {
        self.normal_gradient.push(NormalGradient {
            group: group.to_string(),
            value: [Value::Const(0.0), Value::Const(0.0)],
        });
        self
    }

    /// Adds a prescribed field, scaled by λ.
    pub fn prescribe(&mut self, group: &str, component: Component, f: Field) -> &mut Self {
        self.dirichlet.push(Dirichlet {
            group: group.to_string(),
            component,
            value: Value::Field(f),
            scaled: true,
            source: None,
        });
        self
    }

    /// Adds a symmetry line whose normal is read off the group's geometry.
    pub fn symmetric(&mut self, group: &str) -> &mut Self {
        self.symmetry.push(Symmetry::auto(group));
        self
    }

    /// Appends every condition of `other` (after the present ones).
    pub fn extend(&mut self, other: BoundaryConditions) -> &mut Self {
        self.dirichlet.extend(other.dirichlet);
        self.symmetry.extend(other.symmetry);
        self.loads.extend(other.loads);
        self.constant_loads.extend(other.constant_loads);
        self.normal_gradient.extend(other.normal_gradient);
        self
    }

    /// Every group the conditions name, with what names it (for checks against a mesh).
    pub fn groups(&self) -> Vec<(String, String)> {
        let mut v: Vec<(String, String)> = Vec::new();
        for d in &self.dirichlet {
            v.push((d.group.clone(), d.describe()));
        }
        for s in &self.symmetry {
            let normal = s
                .normal
                .map_or(String::new(), |a| format!(" (normal {})", a.name()));
            v.push((
                s.group.clone(),
                format!("symmetry on `{}`{normal}", s.group),
            ));
        }
        for l in self.loads.iter().chain(&self.constant_loads) {
            if let Some(g) = l.group() {
                v.push((g.to_string(), format!("{l:?}")));
            }
        }
        for n in &self.normal_gradient {
            v.push((
                n.group.clone(),
                format!(
                    "normal gradient ∂u/∂x_n = ({:?}, {:?}) on `{}`",
                    n.value[0], n.value[1], n.group
                ),
            ));
        }
        v
    }
}

impl Load {
    /// The group a load acts on (None for body loads).
    pub fn group(&self) -> Option<&str> {
        match self {
            Load::Traction { group, .. }
            | Load::CoupleTraction { group, .. }
            | Load::Point { group, .. }
            | Load::TractionField { group, .. }
            | Load::DoubleTraction { group, .. } => Some(group),
            Load::Body(_) => None,
        }
    }
}
