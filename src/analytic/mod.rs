//! Closed-form solutions: pure functions of parameters, independent of the engine.

pub mod affine;
pub mod hertz;
pub mod impact;
pub mod incline;
pub mod thornton;
pub mod undamped;
