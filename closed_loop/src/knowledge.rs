//! What a law is told about the actuator, the same for every law: the study axes `lag_model` and
//! `compensate_delay`, `rodr-offline --lag-model` and `rodr-bag compare --offline
//! SCENARIO:LAW:lag` go through [`Scenario::with_lag_model`] (`rodr-offline --known-lag` tells a
//! given λ through the same [`rodr_controller::ControllerParams::know_lag`]; `rodr-offline
//! --compensate-delay` without `--lag-model` sets only the estimate's booking).

use crate::error::invalid;
use crate::offline::Scenario;
use crate::ClosedLoopError;
use rodr_controller::armature_lag::equivalent_dead_time_s;

/// Which lag the laws know.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LagModel {
    /// The paper's laws: no lag model; a compensated actuation delay d is the only lag known.
    #[default]
    None,
    /// The armature's lag as well, τ = L/R of the plant's slower motor (what
    /// `rodr-driver-check` measures on a real arm), turned into one lag λ with a compensated
    /// delay d by [`rodr_controller::armature_lag`]'s rule (0.415 ms for Table 2's motors).
    Armature,
}

impl LagModel {
    pub const NAMES: [&'static str; 2] = ["none", "armature"];

    pub fn name(self) -> &'static str {
        match self {
            LagModel::None => "none",
            LagModel::Armature => "armature",
        }
    }

    /// `none` or `armature`; the error names the option.
    pub fn parse(option: &str, value: &str) -> Result<Self, ClosedLoopError> {
        match value {
            "none" => Ok(LagModel::None),
            "armature" => Ok(LagModel::Armature),
            other => Err(invalid(option, format!("`{other}`: use none or armature"))),
        }
    }
}

impl Scenario {
    /// τ = L/R of the plant's slower motor, s.
    pub fn armature_time_constant_s(&self) -> f64 {
        let m = &self.plant.motor;
        (0..2)
            .map(|j| m.inductance_h[j] / m.resistance_ohm[j])
            .fold(0.0, f64::max)
    }

    /// The lag the laws are told under `model`, with `known_delay_s` the actuation delay they
    /// know of (0 when it is not compensated), s.
    pub fn known_lag_s(&self, model: LagModel, known_delay_s: f64) -> f64 {
        let sigma = self.controller.sigma_s;
        match model {
            LagModel::None => known_delay_s,
            LagModel::Armature => {
                equivalent_dead_time_s(self.armature_time_constant_s(), sigma, known_delay_s)
            }
        }
    }

    /// Tells every law the lag of `model` ([`rodr_controller::ControllerParams::know_lag`]);
    /// call after σ, the motors and the delay are set.
    pub fn with_lag_model(mut self, model: LagModel, known_delay_s: f64) -> Self {
        let lag = self.known_lag_s(model, known_delay_s);
        self.controller.know_lag(lag);
        self
    }

    /// Multiplies the position entries of RODR's LQ weight Q (eq. 30) by `k` (velocity entries
    /// and R unchanged). With Q ≫ R the gain is near its cheap-control limit, where R no longer
    /// matters and the position error decays as e_{k+1} ≈ (1 − σ√(q_p/q_v)) e_k: the paper's
    /// Q = 1e8·I gives a 1 s time constant, `k` makes it 1/√k s.
    pub fn with_q_position_scale(mut self, k: f64) -> Self {
        self.controller.lq.q_diag[0] *= k;
        self.controller.lq.q_diag[1] *= k;
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::offline::scenario;

    #[test]
    fn the_armature_model_tells_both_laws_the_rule_s_lag() {
        let s = scenario("paper-sim1").unwrap_or_else(|e| panic!("{e}"));
        assert!((s.armature_time_constant_s() - 0.000625).abs() < 1e-12);
        let told = s.clone().with_lag_model(LagModel::Armature, 0.0).controller;
        assert!((told.rtomndr_lag_s - 0.000_415_0).abs() < 1e-7);
        assert_eq!(told.actuation_delay_s, told.rtomndr_lag_s);
        let plain = s.with_lag_model(LagModel::None, 0.0002).controller;
        assert_eq!(
            (plain.actuation_delay_s, plain.rtomndr_lag_s),
            (0.0002, 0.0002)
        );
        assert!(LagModel::parse("--lag-model", "soon").is_err());
    }
}
