//! Choosing the law at run time: [`build`] makes the one `ControllerParams::controller` names.

use crate::error::ControllerError;
use crate::law::Controller;
use crate::params::{ControllerKind, ControllerParams};

/// The law `params.controller` names, at k = 0.
pub fn build(params: ControllerParams) -> Result<Controller, ControllerError> {
    Ok(match params.controller {
        ControllerKind::Rodr => Box::new(crate::rodr::RodrController::new(params)?),
        ControllerKind::Rtomndr => Box::new(crate::rtomndr::RtomndrController::new(params)?),
        ControllerKind::Pd => Box::new(crate::pd::PdController::new(params)?),
    })
}
