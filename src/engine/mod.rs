//! The DEM engine: particles, walls, contact laws and time integration. It knows nothing of
//! cases, tolerances or reports.

pub mod cell;
pub mod contact;
pub mod neighbors;
pub mod pairs;
pub mod servo;
pub mod stability;
pub mod world;

pub use cell::Cell;
pub use contact::{ContactLaw, HertzMindlin, LinearSpring};
pub use servo::StressServo;
pub use world::{Dimension, Instability, PairOut, Particles, Wall, World};
