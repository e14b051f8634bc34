//! Echo synthesis per call (REFERENCE_MODEL §1.3–§1.5).

pub mod shift;
pub mod windows;
