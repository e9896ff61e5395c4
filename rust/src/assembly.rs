//! Element matrices (paper Eq. 8) and the rows of the global tridiagonal system (Eq. 9) for one
//! modal equation `m eta'' + c eta' + k eta = F(t)`, on uniform or non-uniform time meshes.
//!
//! The element matrix of linear time elements is
//!
//! ```text
//! k_e = m/h [[1, -1], [-1, 1]] - c [[-1/2, 1/2], [-1/2, 1/2]] - k h [[1/3, 1/6], [1/6, 1/3]]
//! ```
//!
//! Assembled, interior row `i` reads `A eta_{i-1} + D eta_i + S eta_{i+1} = f_i`. Forming the
//! diagonal `D = 2m/h - 2kh/3` in floating point throws away `k` once `k h^2 / m` nears the
//! rounding unit, and forming `A` and `S` separately throws away `c` (it lives in `A - S`). So the
//! rows are kept in *difference form*: with `Delta_i = eta_{i+1} - eta_i`,
//!
//! ```text
//! S Delta_i - A Delta_{i-1} + r eta_i = f_i,      r = A + D + S = -k (h_l + h_r) / 2,
//! ```
//!
//! and every row carries `g = A - S` computed from `c` and the mesh, never by subtracting the two
//! rounded numbers. The solvers in [`crate::modal_solver`] only combine these quantities.

use crate::error::{value_error, CoreError, CoreResult};

/// Coefficients of one modal equation `mass eta'' + damping eta' + stiffness eta = F`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModalCoefficients {
    pub mass: f64,
    pub damping: f64,
    pub stiffness: f64,
}

impl ModalCoefficients {
    pub fn validate(&self) -> CoreResult<()> {
        if !(self.mass.is_finite() && self.mass > 0.0) {
            return Err(value_error(
                "mass",
                format!("must be finite and > 0, got {}", self.mass),
            ));
        }
        if !self.damping.is_finite() {
            return Err(value_error("damping", "must be finite"));
        }
        if !self.stiffness.is_finite() {
            return Err(value_error("stiffness", "must be finite"));
        }
        Ok(())
    }
}

/// The time mesh: `n` equal elements on `[t0, t1]`, or explicit node times.
#[derive(Debug, Clone, Copy)]
pub enum Mesh<'a> {
    Uniform { t0: f64, t1: f64, n_elements: usize },
    Nodes(&'a [f64]),
}

impl<'a> Mesh<'a> {
    pub fn n_elements(&self) -> usize {
        match self {
            Mesh::Uniform { n_elements, .. } => *n_elements,
            Mesh::Nodes(t) => t.len().saturating_sub(1),
        }
    }

    pub fn n_nodes(&self) -> usize {
        self.n_elements() + 1
    }

    /// Time of node `i`.
    #[inline]
    pub fn node(&self, i: usize) -> f64 {
        match self {
            Mesh::Uniform {
                t0, t1, n_elements, ..
            } => {
                if i == *n_elements {
                    *t1
                } else {
                    t0 + (t1 - t0) * (i as f64 / *n_elements as f64)
                }
            }
            Mesh::Nodes(t) => t[i],
        }
    }

    /// Length of element `e` (1-based: element `e` joins nodes `e - 1` and `e`).
    #[inline]
    pub fn element_length(&self, e: usize) -> f64 {
        match self {
            Mesh::Uniform {
                t0, t1, n_elements, ..
            } => (t1 - t0) / *n_elements as f64,
            Mesh::Nodes(t) => t[e] - t[e - 1],
        }
    }

    /// `h_e - h_{e+1}`, exact zero on a uniform mesh.
    #[inline]
    fn length_jump(&self, e: usize) -> f64 {
        match self {
            Mesh::Uniform { .. } => 0.0,
            Mesh::Nodes(t) => (t[e] - t[e - 1]) - (t[e + 1] - t[e]),
        }
    }

    pub fn horizon(&self) -> f64 {
        self.node(self.n_elements()) - self.node(0)
    }

    pub fn validate(&self) -> CoreResult<()> {
        match self {
            Mesh::Uniform { t0, t1, n_elements } => {
                if !(t0.is_finite() && t1.is_finite()) {
                    return Err(value_error("t_span", "must be finite"));
                }
                if !(t1 > t0) {
                    return Err(value_error(
                        "t_span",
                        format!("must satisfy t1 < t2, got ({t0}, {t1})"),
                    ));
                }
                if *n_elements == 0 {
                    return Err(value_error("n_elements", "must be >= 1"));
                }
                let h = (t1 - t0) / *n_elements as f64;
                // Nodes closer than a few ulps of the end times cannot be told apart.
                if !(h > 4.0 * f64::EPSILON * t0.abs().max(t1.abs())) || !(h > 0.0) {
                    return Err(value_error(
                        "n_elements",
                        format!("{n_elements} elements are too many to resolve in float64 on ({t0}, {t1})"),
                    ));
                }
                Ok(())
            }
            Mesh::Nodes(t) => {
                if t.len() < 2 {
                    return Err(CoreError::Shape {
                        argument: "nodes",
                        expected: 2,
                        got: t.len(),
                    });
                }
                for (i, w) in t.windows(2).enumerate() {
                    if !(w[0].is_finite() && w[1].is_finite()) {
                        return Err(value_error("nodes", format!("entry {i} is not finite")));
                    }
                    if !(w[1] > w[0]) {
                        return Err(value_error(
                            "nodes",
                            format!("must be strictly increasing (entries {i} and {})", i + 1),
                        ));
                    }
                }
                Ok(())
            }
        }
    }
}

/// The element matrix of paper Eq. 8 (Table 2's damping sign corrected).
pub fn element_matrix(coef: &ModalCoefficients, h: f64) -> [[f64; 2]; 2] {
    let (m, c, k) = (coef.mass, coef.damping, coef.stiffness);
    [
        [
            m / h + c / 2.0 - k * h / 3.0,
            -m / h - c / 2.0 - k * h / 6.0,
        ],
        [
            -m / h + c / 2.0 - k * h / 6.0,
            m / h - c / 2.0 - k * h / 3.0,
        ],
    ]
}

/// One row of the global system in difference form (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row {
    /// `A`, the coefficient of `eta_{i-1}`.
    pub lower: f64,
    /// `S`, the coefficient of `eta_{i+1}`.
    pub upper: f64,
    /// `g = A - S`, computed from the damping and the mesh without cancellation.
    pub gap: f64,
    /// `r = A + D + S`, the row sum.
    pub sum: f64,
    /// The consistent load `f_i = -integral(F N_i)`.
    pub load: f64,
}

/// One modal equation on a mesh, with an optional nodal load `F(t_i)`.
#[derive(Debug, Clone, Copy)]
pub struct ModalSystem<'a> {
    pub coef: ModalCoefficients,
    pub mesh: Mesh<'a>,
    pub load: Option<&'a [f64]>,
}

impl<'a> ModalSystem<'a> {
    pub fn new(
        coef: ModalCoefficients,
        mesh: Mesh<'a>,
        load: Option<&'a [f64]>,
    ) -> CoreResult<Self> {
        coef.validate()?;
        mesh.validate()?;
        if let Some(f) = load {
            if f.len() != mesh.n_nodes() {
                return Err(CoreError::Shape {
                    argument: "load",
                    expected: mesh.n_nodes(),
                    got: f.len(),
                });
            }
            if let Some(i) = f.iter().position(|x| !x.is_finite()) {
                return Err(value_error("load", format!("entry {i} is not finite")));
            }
        }
        let sys = ModalSystem { coef, mesh, load };
        sys.check_off_diagonals()?;
        Ok(sys)
    }

    pub fn n_elements(&self) -> usize {
        self.mesh.n_elements()
    }

    /// `b(h) = -(m/h + k h / 6)`, the part of the off-diagonal shared by both neighbours.
    #[inline]
    fn base(&self, h: f64) -> f64 {
        -(self.coef.mass / h + self.coef.stiffness * h / 6.0)
    }

    #[inline]
    fn nodal_load(&self, i: usize) -> f64 {
        self.load.map_or(0.0, |f| f[i])
    }

    /// Interior row `i` (1 <= i <= n_elements - 1).
    #[inline]
    pub fn interior_row(&self, i: usize) -> Row {
        let (m, c, k) = (self.coef.mass, self.coef.damping, self.coef.stiffness);
        let hl = self.mesh.element_length(i);
        let hr = self.mesh.element_length(i + 1);
        let jump = self.mesh.length_jump(i);
        let lower = self.base(hl) + 0.5 * c;
        let upper = self.base(hr) - 0.5 * c;
        // b(hl) - b(hr) = (hl - hr) (m / (hl hr) - k / 6), then + c.
        let gap = if jump == 0.0 {
            c
        } else {
            c + jump * (m / (hl * hr) - k / 6.0)
        };
        let sum = -0.5 * k * (hl + hr);
        let load = match self.load {
            None => 0.0,
            Some(f) => -(hl * (f[i - 1] + 2.0 * f[i]) + hr * (2.0 * f[i] + f[i + 1])) / 6.0,
        };
        Row {
            lower,
            upper,
            gap,
            sum,
            load,
        }
    }

    /// First row of the element system (node 0), whose right side is `-m eta'(t1)`.
    /// Returns `(S_0, r_0, f_0)` with `S_0 Delta_0 + r_0 eta_0 = f_0 - m eta'(t1)`.
    pub fn first_row(&self) -> (f64, f64, f64) {
        let h = self.mesh.element_length(1);
        let upper = self.base(h) - 0.5 * self.coef.damping;
        let sum = -0.5 * self.coef.stiffness * h;
        let load = match self.load {
            None => 0.0,
            Some(_) => -h * (2.0 * self.nodal_load(0) + self.nodal_load(1)) / 6.0,
        };
        (upper, sum, load)
    }

    /// The system in standard tridiagonal form `(lower, diag, upper, rhs)` for the equations
    /// of the two-point problem, with the Dirichlet rows in place: the textbook assembly, kept
    /// for tests and comparisons. It loses accuracy at large element counts (module docs).
    pub fn standard_form_boundary(
        &self,
        start: f64,
        end: f64,
    ) -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
        let n = self.n_elements();
        let mut lower = vec![0.0; n + 1];
        let mut diag = vec![0.0; n + 1];
        let mut upper = vec![0.0; n + 1];
        let mut rhs = vec![0.0; n + 1];
        diag[0] = 1.0;
        rhs[0] = start;
        diag[n] = 1.0;
        rhs[n] = end;
        for i in 1..n {
            let row = self.interior_row(i);
            lower[i] = row.lower;
            upper[i] = row.upper;
            diag[i] = row.sum - row.lower - row.upper;
            rhs[i] = row.load;
        }
        (lower, diag, upper, rhs)
    }

    /// Refuse meshes on which an off-diagonal vanishes (only possible with negative stiffness
    /// or damping large against `m / h`): the difference form divides by them.
    fn check_off_diagonals(&self) -> CoreResult<()> {
        let n = self.n_elements();
        let check = |value: f64, what: &str| -> CoreResult<()> {
            let scale = self.coef.mass / self.mesh.element_length(1).max(f64::MIN_POSITIVE);
            if !value.is_finite() || value.abs() <= 1e-12 * scale {
                Err(value_error(
                    "n_elements",
                    format!("the {what} coefficient of the element system vanishes: refine the mesh (damping or stiffness too large for the element length)"),
                ))
            } else {
                Ok(())
            }
        };
        check(self.first_row().0, "upper")?;
        // Uniform meshes have constant rows: checking one interior row suffices.
        let rows: Box<dyn Iterator<Item = usize>> = match self.mesh {
            Mesh::Uniform { .. } => Box::new((1..n).take(1)),
            Mesh::Nodes(_) => Box::new(1..n),
        };
        for i in rows {
            let row = self.interior_row(i);
            check(row.lower, "lower")?;
            check(row.upper, "upper")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn coef() -> ModalCoefficients {
        ModalCoefficients {
            mass: 1.3,
            damping: 0.7,
            stiffness: 5.0,
        }
    }

    #[test]
    fn element_matrix_matches_eq8_and_integrals() {
        let h = 0.25;
        let k = element_matrix(&coef(), h);
        // Row sums: only the stiffness part survives, -k h / 2.
        for row in k {
            assert!((row[0] + row[1] + 5.0 * h / 2.0).abs() < 1e-14);
        }
        // Damping enters antisymmetrically: k12 - k21 = -c.
        assert!(((k[0][1] - k[1][0]) + 0.7).abs() < 1e-14);
    }

    #[test]
    fn interior_rows_assemble_two_elements() {
        let t = [0.0, 0.3, 0.7, 1.2];
        let sys = ModalSystem::new(coef(), Mesh::Nodes(&t), None).unwrap();
        let row = sys.interior_row(1);
        let kl = element_matrix(&coef(), 0.3);
        let kr = element_matrix(&coef(), 0.4);
        assert!((row.lower - kl[1][0]).abs() < 1e-13);
        assert!((row.upper - kr[0][1]).abs() < 1e-13);
        let diag = kl[1][1] + kr[0][0];
        assert!((row.sum - (row.lower + diag + row.upper)).abs() < 1e-12);
        assert!((row.gap - (row.lower - row.upper)).abs() < 1e-12);
    }

    #[test]
    fn uniform_and_node_meshes_agree() {
        let n = 8;
        let t: Vec<f64> = (0..=n).map(|i| 2.0 * i as f64 / n as f64).collect();
        let a = ModalSystem::new(coef(), Mesh::Nodes(&t), None).unwrap();
        let b = ModalSystem::new(
            coef(),
            Mesh::Uniform {
                t0: 0.0,
                t1: 2.0,
                n_elements: n,
            },
            None,
        )
        .unwrap();
        for i in 1..n {
            let (ra, rb) = (a.interior_row(i), b.interior_row(i));
            assert!((ra.lower - rb.lower).abs() < 1e-12);
            assert!((ra.gap - rb.gap).abs() < 1e-12);
            assert!((ra.sum - rb.sum).abs() < 1e-12);
        }
    }

    #[test]
    fn consistent_load_integrates_constant_force() {
        let n = 4;
        let f = vec![2.0; n + 1];
        let sys = ModalSystem::new(
            coef(),
            Mesh::Uniform {
                t0: 0.0,
                t1: 1.0,
                n_elements: n,
            },
            Some(&f),
        )
        .unwrap();
        // -integral(F N_i) = -F h for interior hat functions.
        assert!((sys.interior_row(2).load + 2.0 * 0.25).abs() < 1e-15);
        assert!((sys.first_row().2 + 2.0 * 0.25 / 2.0).abs() < 1e-15);
    }

    #[test]
    fn bad_inputs_are_errors() {
        let bad = ModalCoefficients {
            mass: 0.0,
            ..coef()
        };
        assert!(bad.validate().is_err());
        let t = [0.0, 1.0, 1.0];
        assert!(Mesh::Nodes(&t).validate().is_err());
        assert!(Mesh::Uniform {
            t0: 1.0,
            t1: 0.0,
            n_elements: 3
        }
        .validate()
        .is_err());
        let f = [1.0, f64::NAN, 0.0];
        assert!(ModalSystem::new(
            coef(),
            Mesh::Uniform {
                t0: 0.0,
                t1: 1.0,
                n_elements: 2
            },
            Some(&f)
        )
        .is_err());
    }
}
