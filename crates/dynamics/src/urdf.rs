//! URDF loading. (Being written.)
use crate::error::{DynamicsError, Result};
use crate::model::Model;
/// Builds a model from URDF text.
pub fn from_urdf_str(_text: &str, _tip: Option<&str>) -> Result<Model> {
    Err(DynamicsError::Urdf("not yet".into()))
}
