//! Vehicle parameters out of range.

/// A vehicle parameter out of range (`field`: the parameter's name in its
/// struct; callers say where the struct came from).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    #[error("{field} must be positive, got {value}")]
    NotPositive { field: String, value: f64 },
    #[error("{field} must be ≥ 0, got {value}")]
    Negative { field: String, value: f64 },
    #[error("{field} must lie in [{min}, {max}), got {value}")]
    OutOfRange { field: &'static str, min: f64, max: f64, value: f64 },
    #[error("the rotors cannot lift this vehicle: hover needs {:.0} % of full thrust (at most 90 %)", hover * 100.0)]
    CannotHover { hover: f64 },
    #[error("wheelbase ({wheelbase}) cannot exceed length ({length})")]
    WheelbaseTooLong { wheelbase: f64, length: f64 },
}

impl ParamError {
    /// Positive and finite, or an error naming `field`.
    pub fn positive(field: impl Into<String>, value: f64) -> Result<(), ParamError> {
        if value.is_finite() && value > 0.0 {
            Ok(())
        } else {
            Err(ParamError::NotPositive { field: field.into(), value })
        }
    }

    /// At least 0 and finite, or an error naming `field`.
    pub fn non_negative(field: impl Into<String>, value: f64) -> Result<(), ParamError> {
        if value.is_finite() && value >= 0.0 {
            Ok(())
        } else {
            Err(ParamError::Negative { field: field.into(), value })
        }
    }
}
