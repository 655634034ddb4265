//! A node's parameters by name ([`ParamMap`]) and reading typed values out of it, with errors
//! that name the parameter.

use crate::ParamValue;
use std::collections::BTreeMap;

/// A node's parameters by name.
pub type ParamMap = BTreeMap<String, ParamValue>;

/// The value of `name`, or an error naming it.
pub fn get<'a>(m: &'a ParamMap, name: &str) -> Result<&'a ParamValue, String> {
    m.get(name)
        .ok_or_else(|| format!("parameter `{name}` missing"))
}

/// A double (integers accepted).
pub fn f64_of(m: &ParamMap, name: &str) -> Result<f64, String> {
    get(m, name)?
        .as_f64()
        .ok_or_else(|| format!("`{name}` must be a double"))
}

/// A double array of any length.
pub fn f64_vec(m: &ParamMap, name: &str) -> Result<Vec<f64>, String> {
    get(m, name)?
        .as_f64_array()
        .ok_or_else(|| format!("`{name}` must be a double array"))
}

/// A double array of exactly `N` values.
pub fn f64_array<const N: usize>(m: &ParamMap, name: &str) -> Result<[f64; N], String> {
    let v = f64_vec(m, name)?;
    <[f64; N]>::try_from(v.as_slice())
        .map_err(|_| format!("`{name}` must have {N} values, got {}", v.len()))
}
