//! The LQ gain of eq. (31)-(32): fixed point, stability, and agreement with python-control's dlqr.

#![allow(clippy::unwrap_used)] // tests: a failed unwrap is a failed test

use nalgebra::{Matrix2x4, Matrix4};
use rodr_controller::nominal_model::{NominalModel, NominalMotorParams};
use rodr_controller::riccati_gain::RiccatiGain;
use std::io::Write;
use std::process::{Command, Stdio};

fn model(sigma_s: f64) -> NominalModel {
    NominalModel::new(&NominalMotorParams::default(), sigma_s).unwrap()
}

fn converged(sigma_s: f64) -> RiccatiGain {
    let m = model(sigma_s);
    let g = RiccatiGain::new(m.a, m.b, [1e8; 4], [1.0; 2])
        .unwrap()
        .converged(10_000_000);
    assert!(g.is_converged(), "not converged after {} steps", g.steps());
    g
}

#[test]
fn converged_p_solves_the_discrete_algebraic_riccati_equation() {
    for sigma in [0.0005, 0.001, 0.005] {
        let g = converged(sigma);
        let res = g.dare_relative_residual();
        assert!(res < 1e-12, "σ = {sigma}: relative DARE residual {res}");
        for ev in g.closed_loop_eigenvalues() {
            assert!(
                ev.norm() < 1.0,
                "σ = {sigma}: eigenvalue {ev} of A − BK outside the unit circle"
            );
        }
    }
}

#[test]
fn gain_starts_from_p_minus_one_zero_and_converges_over_seconds() {
    let m = model(0.001);
    let mut g = RiccatiGain::new(m.a, m.b, [1e8; 4], [1.0; 2]).unwrap();
    let k0 = *g.advance();
    // p_0 = Q, K_0 = (R + BᵀQB)⁻¹BᵀQA
    let q = Matrix4::from_diagonal_element(1e8);
    let expect = (nalgebra::Matrix2::identity() + m.b.transpose() * q * m.b)
        .try_inverse()
        .unwrap()
        * m.b.transpose()
        * q
        * m.a;
    assert!((k0 - expect).amax() <= 1e-9 * expect.amax());
    let end = converged(0.001);
    // DESIGN.md: K_k converges over about 12 s at σ = 1 ms; the start is far from the fixed point.
    assert!((k0 - end.gain()).amax() > 0.1 * end.gain().amax());
    assert!(
        end.steps() > 1_000 && end.steps() < 100_000,
        "{} steps",
        end.steps()
    );
    // After convergence nothing changes any more.
    let mut after = end;
    let k_end = *after.gain();
    for _ in 0..10 {
        assert_eq!(*after.advance(), k_end);
    }
    assert_eq!(after.steps(), end.steps());
}

fn to_json(m: &[Vec<f64>]) -> String {
    serde_json::to_string(m).unwrap()
}

fn rows<const R: usize, const C: usize>(m: &nalgebra::SMatrix<f64, R, C>) -> Vec<Vec<f64>> {
    (0..R)
        .map(|i| (0..C).map(|j| m[(i, j)]).collect())
        .collect()
}

#[test]
fn converged_gain_agrees_with_python_control_dlqr() {
    let m = model(0.001);
    let g = converged(0.001);
    let input = format!(
        r#"{{"a": {}, "b": {}, "q": {}, "r": {}}}"#,
        to_json(&rows(&m.a)),
        to_json(&rows(&m.b)),
        to_json(&rows(&Matrix4::from_diagonal_element(1e8))),
        to_json(&rows(&nalgebra::Matrix2::<f64>::identity())),
    );
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/py/dlqr.py");
    let mut child = Command::new(test_support::python())
        .arg(script)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(input.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "dlqr.py failed");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let k_py = Matrix2x4::from_fn(|i, j| v["k"][i][j].as_f64().unwrap());
    let s_py = Matrix4::from_fn(|i, j| v["s"][i][j].as_f64().unwrap());
    let rel_k = (k_py - g.gain()).amax() / k_py.amax();
    let rel_p = (s_py - g.p()).amax() / s_py.amax();
    assert!(
        rel_k < 1e-8,
        "K differs from dlqr by {rel_k} (relative)\nours {}\ndlqr {k_py}",
        g.gain()
    );
    assert!(rel_p < 1e-8, "P differs from dlqr by {rel_p} (relative)");
}

#[test]
fn weights_that_are_not_positive_definite_are_refused() {
    let m = model(0.001);
    assert!(RiccatiGain::new(m.a, m.b, [1e8, 0.0, 1e8, 1e8], [1.0; 2]).is_err());
    assert!(RiccatiGain::new(m.a, m.b, [1e8; 4], [-1.0, 1.0]).is_err());
    assert!(RiccatiGain::new(m.a, m.b, [f64::NAN, 1.0, 1.0, 1.0], [1.0; 2]).is_err());
}
