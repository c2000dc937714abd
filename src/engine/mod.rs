//! The DEM engine: particles, walls, contact laws and time integration. It knows nothing of
//! cases, tolerances or reports.

pub mod contact;
pub mod stability;
pub mod world;

pub use contact::{ContactLaw, HertzMindlin, LinearSpring};
pub use world::{Dimension, Instability, Particles, Wall, World};
