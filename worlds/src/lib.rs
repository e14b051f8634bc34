//! Worlds for Brooks agents.
//!
//! - [`toy`]: a geometric echo world with no acoustics: objects become envelope bumps at the
//!   bin of their range, louder in the ear they face. Fast and transparent; used by the
//!   framework's end-to-end tests and the first demo.

pub mod toy;
