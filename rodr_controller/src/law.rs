//! The seam between the control laws and everything that runs them (the node, the offline
//! runner, `rodr-bag replay` and `report`): [`ControlLaw`]. A law is a plain struct whose step
//! takes the sample (with its time) and returns the command; no clock, no I/O.
//! [`crate::builder::build`] makes the one `ControllerParams::controller` names.

use crate::command::{check_sample, Command, Sample};
use crate::error::{invalid, ControllerError};
use crate::params::{ControllerKind, ControllerParams};
use crate::trajectory::{DesiredState, Trajectory, TrajectorySpec};

/// A control law of the arm: what the node, the offline runner and replay know about it.
pub trait ControlLaw: Send + std::fmt::Debug {
    /// Which law this is.
    fn kind(&self) -> ControllerKind;
    /// The parameters in force.
    fn params(&self) -> &ControllerParams;
    /// Answers one sample. A refused sample leaves the law's state untouched.
    fn step(&mut self, sample: &Sample) -> Result<Command, ControllerError>;
    /// Changes the trajectory at run time (`built` = `spec.build()`), blending from `t_now_s`.
    fn set_built_trajectory(
        &mut self,
        spec: TrajectorySpec,
        built: Trajectory,
        t_now_s: f64,
    ) -> Result<(), ControllerError>;
    /// Changes the blend time of later trajectory changes.
    fn set_blend_s(&mut self, blend_s: f64) -> Result<(), ControllerError>;
    /// Changes the law's clip, V.
    fn set_voltage_limit_v(&mut self, limit_v: f64) -> Result<(), ControllerError>;
    /// Forgets the law's memory of the last sample (the next is answered as a first one).
    fn reset_memory(&mut self);
    /// The next sample follows a gap of more than one σ.
    fn bridge_gap(&mut self);
    /// The desired state at `t_s`, without stepping.
    fn desired_at(&mut self, t_s: f64) -> DesiredState;
    /// Samples answered so far.
    fn samples(&self) -> u64;
    /// A copy of the law with its whole state.
    fn clone_law(&self) -> Box<dyn ControlLaw>;

    /// As [`set_built_trajectory`](Self::set_built_trajectory), building `spec` first.
    fn set_trajectory(
        &mut self,
        spec: TrajectorySpec,
        t_now_s: f64,
    ) -> Result<(), ControllerError> {
        let built = spec.build()?;
        self.set_built_trajectory(spec, built, t_now_s)
    }
}

/// A law chosen at run time.
pub type Controller = Box<dyn ControlLaw>;

impl Clone for Box<dyn ControlLaw> {
    fn clone(&self) -> Self {
        self.clone_law()
    }
}

/// What every law keeps besides its own memory: its parameters, its trajectory, the last
/// sample's time and the count of samples answered.
#[derive(Debug, Clone)]
pub(crate) struct LawBase {
    pub params: ControllerParams,
    pub reference: crate::trajectory::ReferenceGenerator,
    pub last_t_s: Option<f64>,
    pub samples: u64,
}

impl LawBase {
    /// Checks `params` and builds the trajectory.
    pub fn new(params: ControllerParams) -> Result<Self, ControllerError> {
        params.validate()?;
        let reference = crate::trajectory::ReferenceGenerator::new(params.trajectory.clone())?;
        Ok(Self {
            params,
            reference,
            last_t_s: None,
            samples: 0,
        })
    }

    /// Checks the sample and returns the desired state at its time.
    pub fn begin(&mut self, sample: &Sample) -> Result<DesiredState, ControllerError> {
        check_sample(sample, self.last_t_s)?;
        Ok(self.reference.sample(sample.t_s))
    }

    /// The sample at `t_s` was answered.
    pub fn answered(&mut self, t_s: f64) {
        self.last_t_s = Some(t_s);
        self.samples += 1;
    }

    pub fn set_built_trajectory(
        &mut self,
        spec: TrajectorySpec,
        built: Trajectory,
        t_now_s: f64,
    ) -> Result<(), ControllerError> {
        self.reference
            .set_built(spec.clone(), built, t_now_s, self.params.blend_s)?;
        self.params.trajectory = spec;
        Ok(())
    }
}

/// The [`ControlLaw`] methods a law with a `base: LawBase` field answers from it.
macro_rules! answer_from_base {
    () => {
        fn params(&self) -> &ControllerParams {
            &self.base.params
        }
        fn set_built_trajectory(
            &mut self,
            spec: TrajectorySpec,
            built: Trajectory,
            t_now_s: f64,
        ) -> Result<(), ControllerError> {
            self.base.set_built_trajectory(spec, built, t_now_s)
        }
        fn set_blend_s(&mut self, blend_s: f64) -> Result<(), ControllerError> {
            self.base.params.blend_s = crate::law::checked_blend_s(blend_s)?;
            Ok(())
        }
        fn set_voltage_limit_v(&mut self, limit_v: f64) -> Result<(), ControllerError> {
            self.base.params.voltage_limit_v = crate::law::checked_voltage_limit_v(limit_v)?;
            Ok(())
        }
        fn desired_at(&mut self, t_s: f64) -> DesiredState {
            self.base.reference.sample(t_s)
        }
        fn samples(&self) -> u64 {
            self.base.samples
        }
        fn clone_law(&self) -> Box<dyn ControlLaw> {
            Box::new(self.clone())
        }
    };
}
pub(crate) use answer_from_base;

/// A blend time a law accepts at run time.
pub(crate) fn checked_blend_s(blend_s: f64) -> Result<f64, ControllerError> {
    if blend_s.is_finite() && blend_s >= 0.0 {
        Ok(blend_s)
    } else {
        Err(invalid(
            "trajectory.blend_s",
            format!("{blend_s} must be finite and >= 0"),
        ))
    }
}

/// A voltage limit a law accepts at run time.
pub(crate) fn checked_voltage_limit_v(limit_v: f64) -> Result<f64, ControllerError> {
    if limit_v.is_finite() && limit_v > 0.0 {
        Ok(limit_v)
    } else {
        Err(invalid(
            "voltage_limit_v",
            format!("{limit_v} must be finite and > 0"),
        ))
    }
}
