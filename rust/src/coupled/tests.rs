use super::*;

/// 2-DOF paper model.
const M2: [f64; 4] = [425.0, 0.0, 0.0, 225.0];
const B2: [f64; 4] = [21.0, -20.0, -20.0, 20.0];
const K2: [f64; 4] = [12850.0, -7500.0, -7500.0, 7500.0];

fn sys<'a>(
    m: &'a [f64],
    b: &'a [f64],
    k: &'a [f64],
    d: usize,
    t1: f64,
    n: usize,
) -> CoupledSystem<'a> {
    CoupledSystem::uniform(d, (m, b, k), (0.0, t1), n)
}

/// A chain of `d` masses `mass(i)` (row-major `d x d` mass, damping, stiffness): tridiagonal
/// stiffness and damping with the given (diagonal, off-diagonal) entries.
fn chain(
    d: usize,
    mass: impl Fn(usize) -> f64,
    (k_diag, k_off): (f64, f64),
    (b_diag, b_off): (f64, f64),
) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let mut m = vec![0.0; d * d];
    let mut k = vec![0.0; d * d];
    let mut b = vec![0.0; d * d];
    for i in 0..d {
        m[i * d + i] = mass(i);
        k[i * d + i] = k_diag;
        b[i * d + i] = b_diag;
        if i + 1 < d {
            k[i * d + i + 1] = k_off;
            k[(i + 1) * d + i] = k_off;
            b[i * d + i + 1] = b_off;
            b[(i + 1) * d + i] = b_off;
        }
    }
    (m, b, k)
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn one_dof_matches_scalar_core() {
    use crate::modal_solver::{solve_modal, Conditions, SolveOptions};
    use crate::{Mesh, ModalCoefficients, ModalSystem};
    let (m, c, k) = ([2.0], [0.3], [5.0]);
    let s = sys(&m, &c, &k, 1, 3.0, 400);
    let (x, _) = solve_coupled(
        &s,
        CoupledConditions::Initial {
            value: &[1.0],
            rate: &[0.5],
        },
        CoupledMethod::Auto,
        false,
    )
    .unwrap();
    let ms = ModalSystem::new(
        ModalCoefficients {
            mass: 2.0,
            damping: 0.3,
            stiffness: 5.0,
        },
        Mesh::Uniform {
            t1: 0.0,
            t2: 3.0,
            n_elements: 400,
        },
        None,
    )
    .unwrap();
    let r = solve_modal(
        &ms,
        Conditions::Initial {
            value: 1.0,
            rate: 0.5,
        },
        &SolveOptions::default(),
    )
    .unwrap();
    assert!(max_diff(&x, &r.eta) < 1e-13, "{}", max_diff(&x, &r.eta));
    let bnd = CoupledConditions::Boundary {
        start: &[1.0],
        end: &[-0.5],
    };
    let (xs, _) = solve_coupled(&s, bnd, CoupledMethod::Shooting, false).unwrap();
    let rb = solve_modal(
        &ms,
        Conditions::Boundary {
            start: 1.0,
            end: -0.5,
        },
        &SolveOptions::default(),
    )
    .unwrap();
    assert!(max_diff(&xs, &rb.eta) < 1e-12);
}

/// The 1-DOF coupled solve with a load, order 2/3 and explicit nodes against the scalar
/// core (an independent implementation of the same elements).
#[test]
fn one_dof_loaded_orders_and_nodes_match_scalar_core() {
    use crate::modal_solver::{solve_modal, Conditions, SolveOptions};
    use crate::{Mesh, ModalCoefficients, ModalSystem};
    let (m, c, k) = ([2.0], [0.3], [5.0]);
    let n = 300;
    let nodes: Vec<f64> = (0..=n)
        .map(|i| {
            let s = i as f64 / n as f64;
            3.0 * (s + 0.05 * (6.0 * s).sin() * (1.0 - s) * s)
        })
        .collect();
    let f: Vec<f64> = nodes.iter().map(|t| (2.0 * t).cos() + 0.5 * t).collect();
    for order in 1..=3 {
        for explicit in [false, true] {
            let mut s = sys(&m, &c, &k, 1, 3.0, n);
            s.order = order;
            s.load = Some(CoupledLoad::Nodal(&f));
            let mesh = if explicit {
                s.nodes = Some(&nodes);
                Mesh::Nodes(&nodes)
            } else {
                Mesh::Uniform {
                    t1: 0.0,
                    t2: 3.0,
                    n_elements: n,
                }
            };
            let coef = ModalCoefficients {
                mass: 2.0,
                damping: 0.3,
                stiffness: 5.0,
            };
            let ms = ModalSystem::new(coef, mesh, Some(&f))
                .unwrap()
                .with_order(order)
                .unwrap();
            let (x, _) = solve_coupled(
                &s,
                CoupledConditions::Initial {
                    value: &[1.0],
                    rate: &[0.5],
                },
                CoupledMethod::Auto,
                false,
            )
            .unwrap();
            let r = solve_modal(
                &ms,
                Conditions::Initial {
                    value: 1.0,
                    rate: 0.5,
                },
                &SolveOptions::default(),
            )
            .unwrap();
            let tag = format!("order {order} nodes {explicit}");
            assert!(
                max_diff(&x, &r.eta) < 1e-12,
                "{tag} {}",
                max_diff(&x, &r.eta)
            );
            let bnd = CoupledConditions::Boundary {
                start: &[1.0],
                end: &[-0.5],
            };
            let rb = solve_modal(
                &ms,
                Conditions::Boundary {
                    start: 1.0,
                    end: -0.5,
                },
                &SolveOptions::default(),
            )
            .unwrap();
            for method in [
                CoupledMethod::Shooting,
                CoupledMethod::BlockThomas,
                CoupledMethod::SparseLu,
            ] {
                let (xs, rep) = solve_coupled(&s, bnd, method, true).unwrap();
                assert!(
                    max_diff(&xs, &rb.eta) < 1e-11,
                    "{tag} {method:?} {}",
                    max_diff(&xs, &rb.eta)
                );
                assert!(rep.scaled_residual < 50.0, "{tag} {method:?}");
            }
            // Flux velocities against the scalar core's.
            let mut v = vec![0.0; n + 1];
            recover_rates(
                &s,
                bnd,
                CoupledRates::Flux,
                &rb.eta,
                None,
                &mut v,
                None,
                true,
            )
            .unwrap();
            let opts = SolveOptions {
                derivatives: crate::modal_solver::Derivatives::Flux,
                ..SolveOptions::default()
            };
            let rv = solve_modal(
                &ms,
                Conditions::Boundary {
                    start: 1.0,
                    end: -0.5,
                },
                &opts,
            )
            .unwrap();
            let vs = rv.eta_dot.unwrap();
            assert!(max_diff(&v, &vs) < 1e-10, "{tag} {}", max_diff(&v, &vs));
        }
    }
}

#[test]
fn gauss_load_of_a_linear_force_equals_the_nodal_load() {
    let n = 50;
    let t: Vec<f64> = (0..=n).map(|i| 2.0 * i as f64 / n as f64).collect();
    let force = |t: f64| [3.0 + t, -2.0 * t];
    let nodal: Vec<f64> = t.iter().flat_map(|&ti| force(ti)).collect();
    for order in 1..=3 {
        let pts = gauss_legendre(order + 1);
        let mut gauss = Vec::new();
        for e in 0..n {
            for &(s, _) in &pts {
                gauss.extend(force(t[e] + (t[e + 1] - t[e]) * s));
            }
        }
        let mut a = sys(&M2, &B2, &K2, 2, 2.0, n);
        a.order = order;
        let mut b = a;
        a.load = Some(CoupledLoad::Nodal(&nodal));
        b.load = Some(CoupledLoad::Gauss(&gauss));
        let cond = CoupledConditions::Initial {
            value: &[0.0, 0.0],
            rate: &[0.0, 0.0],
        };
        let (xa, _) = solve_coupled(&a, cond, CoupledMethod::Auto, false).unwrap();
        let (xb, _) = solve_coupled(&b, cond, CoupledMethod::Auto, false).unwrap();
        let scale = xa.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(max_diff(&xa, &xb) < 1e-13 * scale, "{order}");
        let short = vec![0.0; 3];
        b.load = Some(CoupledLoad::Gauss(&short));
        assert!(matches!(
            solve_coupled(&b, cond, CoupledMethod::Auto, false),
            Err(CoreError::Shape {
                argument: "load",
                ..
            })
        ));
    }
}

#[test]
fn boundary_solvers_agree_and_match_ivp() {
    let s = sys(&M2, &B2, &K2, 2, 5.0, 2000);
    // IVP, then its end value as the far boundary: the BVP must give the IVP back.
    let (xi, _) = solve_coupled(
        &s,
        CoupledConditions::Initial {
            value: &[0.05, 0.02],
            rate: &[0.1, -0.3],
        },
        CoupledMethod::Auto,
        false,
    )
    .unwrap();
    let end = [xi[2000 * 2], xi[2000 * 2 + 1]];
    let bnd = CoupledConditions::Boundary {
        start: &[0.05, 0.02],
        end: &end,
    };
    let mut outs = Vec::new();
    for (method, solver) in [
        (CoupledMethod::Shooting, CoupledSolver::Shooting),
        (CoupledMethod::BlockThomas, CoupledSolver::BlockThomas),
        (CoupledMethod::SparseLu, CoupledSolver::SparseLu),
    ] {
        let (x, r) = solve_coupled(&s, bnd, method, true).unwrap();
        assert_eq!(r.solver, solver);
        assert!(r.scaled_residual < 50.0, "{method:?} {}", r.scaled_residual);
        // Conditioning of the BVP amplifies rounding modestly here; 1e-10 of 0.05 m.
        assert!(
            max_diff(&x, &xi) < 1e-10,
            "{method:?} {}",
            max_diff(&x, &xi)
        );
        outs.push(x);
    }
}

#[test]
fn long_horizon_uses_several_segments() {
    // Damping x 100: decay rates of several 1/s, so 40 s needs segments (e^-40 each).
    let b: Vec<f64> = B2.iter().map(|v| 100.0 * v).collect();
    let s = sys(&M2, &b, &K2, 2, 40.0, 200_000);
    let bnd = CoupledConditions::Boundary {
        start: &[0.05, 0.02],
        end: &[0.0, 0.0],
    };
    let (x, r) = solve_coupled(&s, bnd, CoupledMethod::Auto, true).unwrap();
    assert!(r.segments > 1);
    assert!(x.iter().all(|v| v.is_finite()));
    assert_eq!(&x[x.len() - 2..], &[0.0, 0.0]);
}

#[test]
fn singular_pivot_block_forces_sparse_lu() {
    // Negative stiffness of size 3 M / h^2 makes D = 2M/h - 2Kh/3 = 0: the first pivot
    // block of block Thomas is singular, while the system itself is not.
    // With an odd element count the even and odd nodes decouple and the system is regular.
    let h = 0.1;
    let kk = [3.0 / (h * h), 0.0, 0.0, 2.0];
    let m = [1.0, 0.0, 0.0, 1.0];
    let b = [0.0, 0.0, 0.0, 0.0];
    let s = sys(&m, &b, &kk, 2, 1.1, 11);
    let bnd = CoupledConditions::Boundary {
        start: &[1.0, 1.0],
        end: &[0.5, 0.0],
    };
    let (x, r) = solve_coupled(&s, bnd, CoupledMethod::BlockThomas, true).unwrap();
    assert_eq!(r.solver, CoupledSolver::SparseLu);
    assert!(r.fell_back);
    assert!(r.scaled_residual < 50.0, "{}", r.scaled_residual);
    assert!(x.iter().all(|v| v.is_finite()));
}

#[test]
fn singular_system_is_an_error_not_a_panic() {
    // Two elements with D = 2M/h - 2Kh/3 = 0: the only interior row, A x0 + 0 x1 + S x2 = 0,
    // does not involve x1 (the discrete horizon is a half period): singular.
    let h = 0.5;
    let k = [3.0 / (h * h)];
    let (m, b) = ([1.0], [0.0]);
    let s = sys(&m, &b, &k, 1, 1.0, 2);
    let bnd = CoupledConditions::Boundary {
        start: &[0.0],
        end: &[1.0],
    };
    for method in [CoupledMethod::SparseLu, CoupledMethod::BlockThomas] {
        let r = solve_coupled(&s, bnd, method, false);
        assert!(
            matches!(r, Err(CoreError::Singular { .. })),
            "{method:?} {r:?}"
        );
    }
}

#[test]
fn fixed_and_dynamic_kernels_agree() {
    // d = 7 runs the dynamic kernel: its IVP, fed back as a BVP, must come back from the
    // shooting (same kernel) and from the sparse LU (no kernel at all).
    let d = 7;
    let (m, b, k) = chain(d, |i| 1.0 + i as f64, (200.0, -100.0), (0.4, -0.2));
    let s = sys(&m, &b, &k, d, 2.0, 500);
    let z = vec![0.0; d];
    let e0: Vec<f64> = (0..d).map(|i| (i as f64 * 0.3).sin()).collect();
    let (xa, _) = solve_coupled(
        &s,
        CoupledConditions::Initial {
            value: &e0,
            rate: &z,
        },
        CoupledMethod::Auto,
        false,
    )
    .unwrap();
    let bnd = CoupledConditions::Boundary {
        start: &e0,
        end: &xa[500 * d..],
    };
    let (xb, r) = solve_coupled(&s, bnd, CoupledMethod::Shooting, false).unwrap();
    assert_eq!(r.solver, CoupledSolver::Shooting);
    assert!(max_diff(&xa, &xb) < 1e-10, "{}", max_diff(&xa, &xb));
    let (xc, _) = solve_coupled(&s, bnd, CoupledMethod::SparseLu, false).unwrap();
    assert!(max_diff(&xa, &xc) < 1e-9, "{}", max_diff(&xa, &xc));
}

#[test]
fn bad_inputs_are_errors() {
    let s = sys(&M2, &B2, &K2, 2, 1.0, 10);
    let r = solve_coupled(
        &s,
        CoupledConditions::Initial {
            value: &[1.0],
            rate: &[0.0, 0.0],
        },
        CoupledMethod::Auto,
        false,
    );
    assert!(matches!(r, Err(CoreError::Shape { .. })));
    let bad = [1.0, f64::NAN, 0.0, 1.0];
    let s = sys(&bad, &B2, &K2, 2, 1.0, 10);
    assert!(s.validate().is_err());
    let s = sys(&M2, &B2, &K2, 2, 1.0, 0);
    assert!(s.validate().is_err());
}

#[test]
fn batch_matches_single_solves() {
    let s = sys(&M2, &B2, &K2, 2, 2.0, 20_000);
    let starts = [[0.05, 0.02], [0.0, 0.01], [1.0, -1.0]];
    let z = [0.0, 0.0];
    let items: Vec<CoupledItem> = starts
        .iter()
        .map(|st| CoupledItem {
            cond: CoupledConditions::Boundary { start: st, end: &z },
        })
        .collect();
    let block = 20_001 * 2;
    let mut x = vec![0.0; 3 * block];
    let res = solve_coupled_batch(&s, &items, CoupledMethod::Auto, false, &mut x, Some(2)).unwrap();
    for (i, r) in res.iter().enumerate() {
        assert!(r.is_ok());
        let (xi, _) = solve_coupled(&s, items[i].cond, CoupledMethod::Auto, false).unwrap();
        assert_eq!(&x[i * block..(i + 1) * block], &xi[..]);
    }
}

/// The load terms formed in the march on a uniform mesh (taps on the load values) against the
/// rows formed beforehand on the same mesh given as explicit nodes, and against the sparse LU
/// of the assembled standard-form system: nodal and Gauss-point loads, orders 1 to 3.
#[test]
fn fused_load_terms_match_the_assembled_load() {
    let n = 400;
    let t_end = 4.0;
    let nodes: Vec<f64> = (0..=n).map(|i| t_end * i as f64 / n as f64).collect();
    let force = |t: f64| [300.0 * (3.1 * t).sin() + 40.0 * t, -150.0 * (5.3 * t).cos()];
    let nodal: Vec<f64> = nodes.iter().flat_map(|&ti| force(ti)).collect();
    for order in 1..=3 {
        let pts = gauss_legendre(order + 1);
        let mut gauss = Vec::new();
        for e in 0..n {
            for &(s, _) in &pts {
                gauss.extend(force(nodes[e] + (nodes[e + 1] - nodes[e]) * s));
            }
        }
        for load in [CoupledLoad::Nodal(&nodal), CoupledLoad::Gauss(&gauss)] {
            let mut uni = sys(&M2, &B2, &K2, 2, t_end, n);
            uni.order = order;
            uni.load = Some(load);
            let mut expl = uni;
            expl.nodes = Some(&nodes);
            let tag = format!("order {order} {load:?}")
                .chars()
                .take(40)
                .collect::<String>();
            let ivp = CoupledConditions::Initial {
                value: &[0.01, -0.02],
                rate: &[0.1, 0.0],
            };
            let (xu, _) = solve_coupled(&uni, ivp, CoupledMethod::Auto, false).unwrap();
            let (xe, _) = solve_coupled(&expl, ivp, CoupledMethod::Auto, false).unwrap();
            let scale = xu.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            assert!(scale > 1e-3, "{tag}");
            assert!(
                max_diff(&xu, &xe) < 1e-12 * scale,
                "{tag} {}",
                max_diff(&xu, &xe)
            );
            let bnd = CoupledConditions::Boundary {
                start: &[0.01, -0.02],
                end: &[0.0, 0.005],
            };
            let (xs, _) = solve_coupled(&uni, bnd, CoupledMethod::Shooting, false).unwrap();
            let (xl, _) = solve_coupled(&uni, bnd, CoupledMethod::SparseLu, false).unwrap();
            let scale = xs.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            // The standard form rounds D = -(A + S + R): about eps M / (K h^2) relative.
            assert!(
                max_diff(&xs, &xl) < 1e-9 * scale,
                "{tag} {}",
                max_diff(&xs, &xl)
            );
        }
    }
}

/// A load given through a load map (`f = W u`, two inputs per point) against the same load
/// formed beforehand: the taps of a uniform mesh, the rows of explicit nodes, the sparse LU and
/// the flux velocities, nodal and Gauss-point values, orders 1 to 3.
#[test]
fn load_map_equals_the_formed_load() {
    let n = 300;
    let t_end = 3.0;
    let nodes: Vec<f64> = (0..=n).map(|i| t_end * i as f64 / n as f64).collect();
    // u = (z, z') of a ground input; W = [K 1, B 1] (2 x 2, row-major).
    let kr = [K2[0] + K2[1], K2[2] + K2[3]];
    let br = [B2[0] + B2[1], B2[2] + B2[3]];
    let map = [kr[0], br[0], kr[1], br[1]];
    let input = |t: f64| [0.02 * (4.0 * t).sin(), 0.08 * (4.0 * t).cos()];
    let formed = |u: [f64; 2]| [map[0] * u[0] + map[1] * u[1], map[2] * u[0] + map[3] * u[1]];
    let u_nodal: Vec<f64> = nodes.iter().flat_map(|&t| input(t)).collect();
    let f_nodal: Vec<f64> = nodes.iter().flat_map(|&t| formed(input(t))).collect();
    // The same inputs at the nodes, one slice per input (the force formed in the recovery).
    let u_planes: Vec<Vec<f64>> = (0..2)
        .map(|j| nodes.iter().map(|&t| input(t)[j]).collect())
        .collect();
    let planes = [&u_planes[0][..], &u_planes[1][..]];
    let mut bad_plane = u_planes[1].clone();
    bad_plane[7] = f64::NAN;
    let bad_planes = [&u_planes[0][..], &bad_plane[..]];
    for order in 1..=3 {
        let pts = gauss_legendre(order + 1);
        let (mut u_gauss, mut f_gauss) = (Vec::new(), Vec::new());
        for e in 0..n {
            for &(s, _) in &pts {
                let t = nodes[e] + (nodes[e + 1] - nodes[e]) * s;
                u_gauss.extend(input(t));
                f_gauss.extend(formed(input(t)));
            }
        }
        let pairs = [
            (CoupledLoad::Nodal(&u_nodal), CoupledLoad::Nodal(&f_nodal)),
            (CoupledLoad::Gauss(&u_gauss), CoupledLoad::Gauss(&f_gauss)),
        ];
        for (mapped_load, formed_load) in pairs {
            for explicit in [false, true] {
                let mut a = sys(&M2, &B2, &K2, 2, t_end, n);
                a.order = order;
                if explicit {
                    a.nodes = Some(&nodes);
                }
                let mut b = a;
                a.load = Some(formed_load);
                b.load = Some(mapped_load);
                b.load_map = Some(&map);
                let tag = format!("order {order} explicit {explicit}");
                let ivp = CoupledConditions::Initial {
                    value: &[0.0, 0.0],
                    rate: &[0.0, 0.0],
                };
                let bnd = CoupledConditions::Boundary {
                    start: &[0.0, 0.0],
                    end: &[0.001, 0.002],
                };
                for (cond, method) in [
                    (ivp, CoupledMethod::Auto),
                    (bnd, CoupledMethod::Shooting),
                    (bnd, CoupledMethod::SparseLu),
                ] {
                    let (xa, _) = solve_coupled(&a, cond, method, false).unwrap();
                    let (xb, _) = solve_coupled(&b, cond, method, false).unwrap();
                    let scale = xa.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                    assert!(scale > 1e-4, "{tag}");
                    assert!(
                        max_diff(&xa, &xb) < 1e-12 * scale,
                        "{tag} {method:?} {}",
                        max_diff(&xa, &xb)
                    );
                    let mut va = vec![0.0; (n + 1) * 2];
                    let mut vb = va.clone();
                    let mut aa = va.clone();
                    let mut ab = va.clone();
                    let rates = CoupledRates::Flux;
                    recover_rates(
                        &a,
                        cond,
                        rates,
                        &xa,
                        Some(NodalForce::Values(&f_nodal)),
                        &mut va,
                        Some(&mut aa),
                        false,
                    )
                    .unwrap();
                    recover_rates(
                        &b,
                        cond,
                        rates,
                        &xa,
                        Some(NodalForce::Values(&f_nodal)),
                        &mut vb,
                        Some(&mut ab),
                        false,
                    )
                    .unwrap();
                    let vs = va.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                    assert!(max_diff(&va, &vb) < 1e-12 * vs, "{tag} v");
                    // The nodal force as inputs through the map: the same accelerations (M^-1 W
                    // applied to u instead of M^-1 to W u: a rounding apart).
                    let mut ai = va.clone();
                    recover_rates(
                        &b,
                        cond,
                        rates,
                        &xa,
                        Some(NodalForce::Inputs(&planes)),
                        &mut vb,
                        Some(&mut ai),
                        false,
                    )
                    .unwrap();
                    let sa = aa.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                    assert!(max_diff(&aa, &ai) < 1e-12 * sa, "{tag} a from inputs");
                    for (inputs, arg, what) in [
                        (&bad_planes[..], "load", "input 1 at node 7 is not finite"),
                        (
                            &planes[..1],
                            "force_inputs",
                            "one slice per column of load_map expected (2), got 1",
                        ),
                    ] {
                        let err = recover_rates(
                            &b,
                            cond,
                            rates,
                            &xa,
                            Some(NodalForce::Inputs(inputs)),
                            &mut vb,
                            Some(&mut ai),
                            false,
                        );
                        assert!(
                            matches!(&err, Err(CoreError::Value { argument, message }) if *argument == arg && message == what),
                            "{tag}: {err:?}"
                        );
                    }
                    // without the nodal force, the accelerations are refused (not the formed load's)
                    assert!(recover_rates(
                        &b,
                        cond,
                        rates,
                        &xa,
                        None,
                        &mut vb,
                        Some(&mut ab),
                        false
                    )
                    .is_err());
                }
            }
        }
    }
    let mut bad = sys(&M2, &B2, &K2, 2, t_end, n);
    bad.load = Some(CoupledLoad::Nodal(&u_nodal));
    bad.load_map = Some(&map[..3]);
    assert!(matches!(
        bad.validate(),
        Err(CoreError::Value {
            argument: "load_map",
            ..
        })
    ));
}

/// Gauss-point inputs given one slice per input (`GaussInputs`) are read as the same values
/// side by side (`Gauss` through the same map): bit for bit the same displacements (initial
/// values, both two-point solvers, uniform and explicit nodes, orders 1-3) and rates; a wrong
/// count, length, a non-finite value or no map are errors naming `load`.
#[test]
fn input_planes_equal_the_inputs_side_by_side() {
    let n = 300;
    let t_end = 3.0;
    let nodes: Vec<f64> = (0..=n).map(|i| t_end * i as f64 / n as f64).collect();
    let map = [K2[0] + K2[1], B2[0] + B2[1], K2[2] + K2[3], B2[2] + B2[3]];
    let input = |t: f64| [0.02 * (4.0 * t).sin(), 0.08 * (4.0 * t).cos()];
    let bits = |s: &[f64]| s.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    for order in 1..=3 {
        let pts = gauss_legendre(order + 1);
        let mut side = Vec::new();
        let (mut z, mut dz) = (Vec::new(), Vec::new());
        for e in 0..n {
            for &(s, _) in &pts {
                let u = input(nodes[e] + (nodes[e + 1] - nodes[e]) * s);
                side.extend(u);
                z.push(u[0]);
                dz.push(u[1]);
            }
        }
        let planes = [&z[..], &dz[..]];
        for explicit in [false, true] {
            let mut a = sys(&M2, &B2, &K2, 2, t_end, n);
            a.order = order;
            a.load_map = Some(&map);
            if explicit {
                a.nodes = Some(&nodes);
            }
            let mut b = a;
            a.load = Some(CoupledLoad::Gauss(&side));
            b.load = Some(CoupledLoad::GaussInputs(&planes));
            let ivp = CoupledConditions::Initial {
                value: &[0.0, 0.0],
                rate: &[0.0, 0.0],
            };
            let bnd = CoupledConditions::Boundary {
                start: &[0.0, 0.0],
                end: &[0.001, 0.002],
            };
            let force = vec![1.0; (n + 1) * 2];
            for (cond, method) in [
                (ivp, CoupledMethod::Auto),
                (bnd, CoupledMethod::Shooting),
                (bnd, CoupledMethod::SparseLu),
            ] {
                let tag = format!("order {order} explicit {explicit} {method:?}");
                let (xa, _) = solve_coupled(&a, cond, method, false).unwrap();
                let (xb, _) = solve_coupled(&b, cond, method, false).unwrap();
                assert!(xa.iter().any(|v| v.abs() > 1e-4), "{tag}");
                assert_eq!(bits(&xa), bits(&xb), "{tag}: x");
                for rates in [CoupledRates::Flux, CoupledRates::Central] {
                    let mut out = [vec![0.0; (n + 1) * 2], vec![0.0; (n + 1) * 2]];
                    for (s, o) in [a, b].iter().zip(out.iter_mut()) {
                        recover_rates(
                            s,
                            cond,
                            rates,
                            &xa,
                            Some(NodalForce::Values(&force)),
                            o,
                            None,
                            false,
                        )
                        .unwrap();
                    }
                    assert_eq!(bits(&out[0]), bits(&out[1]), "{tag} {rates:?}: v");
                }
            }
        }
        let mut bad = sys(&M2, &B2, &K2, 2, t_end, n);
        bad.order = order;
        let nan = {
            let mut v = dz.clone();
            v[7] = f64::NAN;
            v
        };
        let one = [&z[..]];
        let short = [&z[..], &dz[1..]];
        let with_nan = [&z[..], &nan[..]];
        for (planes, with_map) in [
            (&planes[..], false),
            (&one[..], true),
            (&short[..], true),
            (&with_nan[..], true),
        ] {
            bad.load = Some(CoupledLoad::GaussInputs(planes));
            bad.load_map = with_map.then_some(&map[..]);
            let err = bad.validate().unwrap_err();
            assert!(
                matches!(
                    err,
                    CoreError::Value {
                        argument: "load",
                        ..
                    } | CoreError::Shape {
                        argument: "load",
                        ..
                    }
                ),
                "{err:?}"
            );
        }
    }
}

/// The segments marched side by side (uniform mesh without load, many rows) give the
/// row-by-row march's answer: orders 1-3, widths with a fixed lockstep kernel (2, 3, 10) and
/// past them (11, the per-segment fallback); and the same values bit for bit whatever the threads.
/// The two differ only through the segments' start states (a transfer map, compensated):
/// measured 1e-16 to 2e-16 of the solution, against the 1e-14 allowed; a wrong row count,
/// map or state exceeds it by orders. Loaded systems of these widths (nodal loads, and for the
/// two-coordinate model Gauss-point inputs through a load map) march each segment's particular
/// response and lay its homogeneous response over it: within the same 1e-14 of the solution
/// (each node's sum rounds once, at the size of its larger part), and the first segment, which
/// starts from the true state with the row kernel's load terms, bit for bit. Past the widths
/// (11), loaded systems march row by row, bit for bit.
#[test]
fn lockstep_segments_equal_the_row_by_row_march() {
    let n = 140_000;
    let t_end = 4.0;
    let chain = |d: usize| {
        chain(
            d,
            |i| 100.0 + 30.0 * i as f64,
            (9000.0, -4000.0),
            (40.0, -15.0),
        )
    };
    let models = [
        (2, (M2.to_vec(), B2.to_vec(), K2.to_vec())),
        (3, chain(3)),
        (10, chain(10)),
        (11, chain(11)),
    ];
    let force = |t: f64, i: usize| 300.0 * (2.0 * t + i as f64).sin() + 50.0 * i as f64;
    let map = [K2[0] + K2[1], B2[0] + B2[1], K2[2] + K2[3], B2[2] + B2[3]];
    let input = |t: f64| [0.02 * (4.0 * t).sin(), 0.08 * (4.0 * t).cos()];
    // The first segment's rows: a sixteenth of them.
    let first = (n - 1) / 16;
    for (d, (m, b, k)) in &models {
        let d = *d;
        let nodal: Vec<f64> = (0..=n)
            .flat_map(|j| (0..d).map(move |i| force(t_end * j as f64 / n as f64, i)))
            .collect();
        let x0: Vec<f64> = (0..d).map(|i| 0.01 * (i as f64 + 1.0)).collect();
        let v0: Vec<f64> = (0..d).map(|i| -0.02 * i as f64).collect();
        for order in 1..=3 {
            let pts = gauss_legendre(order + 1);
            let (mut z, mut dz) = (Vec::new(), Vec::new());
            for e in 0..n {
                for &(s, _) in &pts {
                    let u = input(t_end * (e as f64 + s) / n as f64);
                    z.push(u[0]);
                    dz.push(u[1]);
                }
            }
            let planes = [&z[..], &dz[..]];
            let mut loads = vec![(None, None), (Some(CoupledLoad::Nodal(&nodal)), None)];
            if d == 2 {
                loads.push((Some(CoupledLoad::GaussInputs(&planes)), Some(&map[..])));
            }
            for (load, load_map) in loads {
                let mut s = sys(m, b, k, d, t_end, n);
                s.order = order;
                s.load = load;
                s.load_map = load_map;
                let tag = format!(
                    "d {d} order {order} load {} map {}",
                    load.is_some(),
                    load_map.is_some()
                );
                let total = (n + 1) * d;
                let (mut rows, mut seq, mut par) =
                    (vec![0.0; total], vec![0.0; total], vec![0.0; total]);
                marching::march_initial_with(&s, &x0, &v0, &mut rows, false, false).unwrap();
                marching::march_initial_with(&s, &x0, &v0, &mut seq, false, true).unwrap();
                marching::march_initial_with(&s, &x0, &v0, &mut par, true, true).unwrap();
                assert_eq!(seq, par, "{tag}: threads change the answer");
                if load.is_some() && d > 10 {
                    assert_eq!(rows, seq, "{tag}: a loaded system marches row by row");
                    continue;
                }
                if load.is_some() {
                    let head = (first + 2) * d;
                    assert_eq!(rows[..head], seq[..head], "{tag}: the first segment");
                }
                let scale = rows.iter().fold(0.0f64, |a, v| a.max(v.abs()));
                let diff = max_diff(&rows, &seq);
                assert!(diff <= 1e-14 * scale, "{tag}: {diff:e} of {scale:e}");
                assert!(diff > 0.0 || d > 10, "{tag}: the lockstep path did not run");
            }
        }
    }
}

/// The two-point shooting with its unloaded uniform segments side by side (one transfer map
/// for all, from a short march squared in compensated arithmetic; a lockstep final march with
/// the row kernel's operations) gives the one-after-the-other shooting's answer to 1e-14 of the
/// solution (measured: bit for bit, the rounded map being the marched one), the same whatever
/// the threads, over three segments.
#[test]
fn shooting_side_by_side_equals_one_after_the_other() {
    // Segments are at most 2^20 rows: three here, the last shorter.
    let n = (1 << 21) + 12_345;
    for (order, t_end) in [(1, 5.0), (3, 5.0)] {
        let mut s = sys(&M2, &B2, &K2, 2, t_end, n);
        s.order = order;
        let (start, end) = ([0.1, 0.0], [0.0, 0.02]);
        let total = (n + 1) * 2;
        let (mut one, mut side, mut single) =
            (vec![0.0; total], vec![0.0; total], vec![0.0; total]);
        let r = shooting::shooting_with(&s, &start, &end, &mut one, false).unwrap();
        assert!(
            r.segments > 2,
            "order {order} T {t_end}: {} segments",
            r.segments
        );
        let r2 = shooting::shooting_with(&s, &start, &end, &mut side, true).unwrap();
        assert_eq!(r.segments, r2.segments);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        pool.install(|| shooting::shooting_with(&s, &start, &end, &mut single, true))
            .unwrap();
        assert_eq!(
            side, single,
            "order {order} T {t_end}: threads change the answer"
        );
        let scale = one.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let diff = max_diff(&one, &side);
        assert!(
            diff <= 1e-14 * scale,
            "order {order} T {t_end}: {diff:e} of {scale:e}"
        );
        let rel = (r.condition_estimate - r2.condition_estimate).abs() / r.condition_estimate;
        assert!(
            rel < 1e-6,
            "condition estimates {} {}",
            r.condition_estimate,
            r2.condition_estimate
        );
    }
}

/// An initial value problem's load is scanned for finiteness only when the solution is not
/// finite (every load value enters a marched row, and a non-finite one makes every later node
/// so): a NaN or an infinity anywhere, the first, a middle or the last load point, row by row
/// (300 elements, uniform and explicit nodes) and in the lockstep lanes (140,000), nodal values
/// and Gauss-point inputs, gives the error the full check gives, naming the load, not an
/// overflow of the solution, nor a non-finite initial value given with it.
#[test]
fn a_non_finite_load_of_an_initial_value_problem_is_named() {
    let map = [K2[0] + K2[1], B2[0] + B2[1], K2[2] + K2[3], B2[2] + B2[3]];
    let ivp = CoupledConditions::Initial {
        value: &[0.01, 0.0],
        rate: &[0.0, 0.0],
    };
    for n in [300, 140_000] {
        let t_end = 3.0;
        let nodes: Vec<f64> = (0..=n).map(|i| t_end * i as f64 / n as f64).collect();
        for order in [1, 3] {
            let points = n * (order + 1);
            let nodal: Vec<f64> = (0..(n + 1) * 2).map(|k| (0.01 * k as f64).sin()).collect();
            let plane: Vec<f64> = (0..points).map(|k| (0.003 * k as f64).cos()).collect();
            for (bad, at) in [(f64::NAN, 0.0), (f64::INFINITY, 0.5), (f64::NAN, 1.0)] {
                for gauss in [false, true] {
                    let len = if gauss { points } else { nodal.len() };
                    let k = ((len - 1) as f64 * at) as usize;
                    let mut values = if gauss { plane.clone() } else { nodal.clone() };
                    values[k] = bad;
                    let planes = [&plane[..], &values[..]];
                    for explicit in [false, true] {
                        let mut s = sys(&M2, &B2, &K2, 2, t_end, n);
                        s.order = order;
                        if explicit {
                            s.nodes = Some(&nodes);
                        }
                        if gauss {
                            s.load = Some(CoupledLoad::GaussInputs(&planes));
                            s.load_map = Some(&map);
                        } else {
                            s.load = Some(CoupledLoad::Nodal(&values));
                        }
                        let tag =
                            format!("n {n} order {order} gauss {gauss} at {k} explicit {explicit}");
                        let want = s.validate().unwrap_err();
                        assert!(
                            matches!(
                                &want,
                                CoreError::Value {
                                    argument: "load",
                                    ..
                                }
                            ),
                            "{tag}: {want:?}"
                        );
                        let got = solve_coupled(&s, ivp, CoupledMethod::Auto, false).unwrap_err();
                        assert_eq!(got, want, "{tag}");
                        // Named before a non-finite initial value too.
                        let bad_start = CoupledConditions::Initial {
                            value: &[f64::NAN, 0.0],
                            rate: &[0.0, 0.0],
                        };
                        let got = solve_coupled(&s, bad_start, CoupledMethod::Auto, false);
                        assert_eq!(got.unwrap_err(), want, "{tag}: a NaN start");
                    }
                }
            }
        }
    }
}

/// The accelerations from inputs at the nodes through the load map equal those from the force
/// formed beforehand, to rounding (`(M^-1 W) u` against `M^-1 (W u)`: within 8 eps of the
/// terms' size, `|M^-1| (|W| |u| + |B| |v| + |K| |x|)`), for widths with a fixed kernel (3) and
/// past them (11, the kernel of any width), on any displacements; a non-finite force value is
/// named.
#[test]
fn nodal_inputs_equal_the_formed_force_at_every_width() {
    let n = 500;
    for d in [3, 11] {
        let (m, b, k) = chain(
            d,
            |i| 50.0 + 10.0 * i as f64,
            (4000.0, -1500.0),
            (30.0, -10.0),
        );
        let map: Vec<f64> = (0..d * 2).map(|e| 100.0 * (1.0 + e as f64).sin()).collect();
        let u: Vec<Vec<f64>> = (0..2)
            .map(|j| {
                (0..=n)
                    .map(|s| (0.01 * s as f64 + j as f64).cos())
                    .collect()
            })
            .collect();
        let planes = [&u[0][..], &u[1][..]];
        let force: Vec<f64> = (0..=n)
            .flat_map(|s| {
                let map = &map;
                let u = &u;
                (0..d).map(move |i| map[2 * i] * u[0][s] + map[2 * i + 1] * u[1][s])
            })
            .collect();
        let x: Vec<f64> = (0..(n + 1) * d).map(|e| (0.003 * e as f64).sin()).collect();
        let mut s = sys(&m, &b, &k, d, 2.0, n);
        s.load_map = Some(&map);
        let x0 = vec![0.0; d];
        let cond = CoupledConditions::Initial {
            value: &x0,
            rate: &x0,
        };
        let (mut v1, mut v2) = (vec![0.0; x.len()], vec![0.0; x.len()]);
        let (mut a1, mut a2) = (vec![0.0; x.len()], vec![0.0; x.len()]);
        let formed = Some(NodalForce::Values(&force));
        recover_rates(
            &s,
            cond,
            CoupledRates::Central,
            &x,
            formed,
            &mut v1,
            Some(&mut a1),
            false,
        )
        .unwrap();
        let inputs = Some(NodalForce::Inputs(&planes));
        recover_rates(
            &s,
            cond,
            CoupledRates::Central,
            &x,
            inputs,
            &mut v2,
            Some(&mut a2),
            false,
        )
        .unwrap();
        assert_eq!(v1, v2, "d {d}");
        // The terms' size at each node and coordinate (the mass is diagonal):
        // (|W| |u| + |B| |v| + |K| |x|) / m; the two groupings differ by a few units in its
        // last place.
        let size = |node: usize, i: usize| {
            let row = |a: &[f64], y: &[f64]| -> f64 {
                (0..d).map(|j| (a[i * d + j] * y[node * d + j]).abs()).sum()
            };
            let f = (map[2 * i] * u[0][node]).abs() + (map[2 * i + 1] * u[1][node]).abs();
            (f + row(&b, &v1) + row(&k, &x)) / m[i * d + i]
        };
        let mut worst = 0.0f64;
        for node in 0..=n {
            for i in 0..d {
                let e = (a1[node * d + i] - a2[node * d + i]).abs();
                worst = worst.max(e / (f64::EPSILON * size(node, i)));
            }
        }
        assert!(
            worst > 0.0 && worst <= 8.0,
            "d {d}: {worst} units of the terms' size"
        );
        // A non-finite force value is named (the argument and the node), not an overflow.
        let mut bad = force.clone();
        bad[7 * d + 1] = f64::NAN;
        let err = recover_rates(
            &s,
            cond,
            CoupledRates::Central,
            &x,
            Some(NodalForce::Values(&bad)),
            &mut v1,
            Some(&mut a1),
            false,
        );
        assert!(
            matches!(&err, Err(CoreError::Value { argument: "force", message }) if message == "value 1 of node 7 is not finite"),
            "d {d}: {err:?}"
        );
    }
}
