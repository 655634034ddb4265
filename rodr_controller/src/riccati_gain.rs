//! The discrete LQ gain K_k of section 4: eq. (31) and the Riccati recursion (32), started at
//! p_{-1} = 0 and advanced one step per sample. Once p_k stops changing, the gain stays at the fixed
//! point and no further work is done.

use crate::error::{invalid, ControllerError};
use nalgebra::{Complex, Matrix2, Matrix4, Matrix4x2, SMatrix};

/// Relative change of p_k below which the recursion counts as converged.
pub const CONVERGENCE_TOLERANCE: f64 = 1e-14;

/// The time-varying LQ gain of an N-state, 2-input model (N = 4: the paper's E_k; N = 6: E_k
/// augmented with the previous command, for a known actuation delay).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RiccatiGain<const N: usize = 4> {
    a: SMatrix<f64, N, N>,
    b: SMatrix<f64, N, 2>,
    q: SMatrix<f64, N, N>,
    r: Matrix2<f64>,
    /// p_{k-1} before the next advance, p_k after it.
    p: SMatrix<f64, N, N>,
    k: SMatrix<f64, 2, N>,
    steps: u64,
    converged: bool,
}

impl RiccatiGain<4> {
    /// A recursion at p_{-1} = 0 with weights Q = diag(q_diag), R = diag(r_diag) (eq. 30).
    pub fn new(
        a: Matrix4<f64>,
        b: Matrix4x2<f64>,
        q_diag: [f64; 4],
        r_diag: [f64; 2],
    ) -> Result<Self, ControllerError> {
        if let Some(v) = q_diag.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
            return Err(invalid(
                "lq.q_diag",
                format!("{v}: Q must be positive definite (every entry finite and > 0)"),
            ));
        }
        if let Some(v) = r_diag.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
            return Err(invalid(
                "lq.r_diag",
                format!("{v}: R must be positive definite (every entry finite and > 0)"),
            ));
        }
        Ok(Self::with_weights(
            a,
            b,
            Matrix4::from_diagonal(&q_diag.into()),
            Matrix2::from_diagonal(&r_diag.into()),
        ))
    }

    /// Eigenvalues of A − BK.
    pub fn closed_loop_eigenvalues(&self) -> [Complex<f64>; 4] {
        let ev = self.closed_loop().complex_eigenvalues();
        [ev[0], ev[1], ev[2], ev[3]]
    }
}

impl RiccatiGain<6> {
    /// The recursion on the model augmented with the previous command's LQ part, for a command
    /// that acts a fraction δ = d/σ of a period late (`LqDesign::DelayAugmented`):
    /// z_k = [E_k; W_{k-1}], z_{k+1} = [A, δB; 0, 0] z_k + [(1−δ)B; I] W_k, Q_z = diag(Q, 0, 0),
    /// R as in eq. (30). δ = 0 gives the paper's gain with a zero block.
    pub fn delay_augmented(
        a4: &Matrix4<f64>,
        b4: &Matrix4x2<f64>,
        weights: &crate::params::LqWeights,
        delta: f64,
    ) -> Self {
        let mut a = SMatrix::<f64, 6, 6>::zeros();
        a.fixed_view_mut::<4, 4>(0, 0).copy_from(a4);
        a.fixed_view_mut::<4, 2>(0, 4).copy_from(&(b4 * delta));
        let mut b = SMatrix::<f64, 6, 2>::zeros();
        b.fixed_view_mut::<4, 2>(0, 0)
            .copy_from(&(b4 * (1.0 - delta)));
        b.fixed_view_mut::<2, 2>(4, 0)
            .copy_from(&Matrix2::identity());
        let mut q = SMatrix::<f64, 6, 6>::zeros();
        for (i, w) in weights.q_diag.iter().enumerate() {
            q[(i, i)] = *w;
        }
        Self::with_weights(a, b, q, Matrix2::from_diagonal(&weights.r_diag.into()))
    }

    /// Eigenvalues of the augmented closed loop A_z − B_z K.
    pub fn closed_loop_eigenvalues(&self) -> [Complex<f64>; 6] {
        let ev = self.closed_loop().complex_eigenvalues();
        std::array::from_fn(|i| ev[i])
    }
}

impl<const N: usize> RiccatiGain<N> {
    /// A recursion at p_{-1} = 0 with weights Q (positive semidefinite) and R (positive
    /// definite), already checked by the caller.
    pub fn with_weights(
        a: SMatrix<f64, N, N>,
        b: SMatrix<f64, N, 2>,
        q: SMatrix<f64, N, N>,
        r: Matrix2<f64>,
    ) -> Self {
        Self {
            a,
            b,
            q,
            r,
            p: SMatrix::zeros(),
            k: SMatrix::zeros(),
            steps: 0,
            converged: false,
        }
    }

    /// K_k for the next sample: advances (32) once from p_{k-1} to p_k, then K_k from (31).
    pub fn advance(&mut self) -> &SMatrix<f64, 2, N> {
        if self.converged {
            return &self.k;
        }
        let (a, b, p) = (&self.a, &self.b, &self.p);
        let pb = p * b;
        let s = self.r + b.transpose() * pb;
        let s_inv = inverse2(&s);
        let pa = p * a;
        // eq. (32): p_k = Q + AᵀpA − AᵀpB (R + BᵀpB)⁻¹ BᵀpA
        let mut p_next =
            self.q + a.transpose() * pa - a.transpose() * pb * s_inv * (b.transpose() * pa);
        p_next = (p_next + p_next.transpose()) * 0.5;
        // eq. (31): K_k = (R + Bᵀp_kB)⁻¹ Bᵀp_kA
        let pnb = p_next * b;
        let k = inverse2(&(self.r + b.transpose() * pnb)) * (pnb.transpose() * a);
        let change = (p_next - self.p).amax();
        let scale = p_next.amax();
        self.converged = self.steps > 0 && change <= CONVERGENCE_TOLERANCE * scale;
        self.p = p_next;
        self.k = k;
        self.steps += 1;
        &self.k
    }

    /// The gain of the last advance.
    pub fn gain(&self) -> &SMatrix<f64, 2, N> {
        &self.k
    }

    /// p_k of the last advance.
    pub fn p(&self) -> &SMatrix<f64, N, N> {
        &self.p
    }

    /// Recursion steps done (stops counting at convergence).
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// True once p_k has reached its fixed point.
    pub fn is_converged(&self) -> bool {
        self.converged
    }

    /// Runs the recursion to its fixed point (at most `max_steps`) and returns a copy there.
    pub fn converged(mut self, max_steps: u64) -> Self {
        for _ in 0..max_steps {
            if self.converged {
                break;
            }
            self.advance();
        }
        self
    }

    /// Residual of the discrete algebraic Riccati equation at p, relative to |p|:
    /// |Q + AᵀpA − AᵀpB(R + BᵀpB)⁻¹BᵀpA − p| / |p|.
    pub fn dare_relative_residual(&self) -> f64 {
        let (a, b, p) = (&self.a, &self.b, &self.p);
        let pb = p * b;
        let rhs = self.q + a.transpose() * p * a
            - a.transpose() * pb * inverse2(&(self.r + b.transpose() * pb)) * (pb.transpose() * a);
        (rhs - p).amax() / p.amax()
    }

    /// A − BK for the last gain, the closed loop of eq. (35).
    pub fn closed_loop(&self) -> SMatrix<f64, N, N> {
        self.a - self.b * self.k
    }
}

/// Inverse of a symmetric positive definite 2×2 matrix (R + BᵀpB with R > 0 always is).
fn inverse2(m: &Matrix2<f64>) -> Matrix2<f64> {
    let det = m[(0, 0)] * m[(1, 1)] - m[(0, 1)] * m[(1, 0)];
    Matrix2::new(m[(1, 1)], -m[(0, 1)], -m[(1, 0)], m[(0, 0)]) / det
}
