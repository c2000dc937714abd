//! The DEM engine: particles, walls, contact laws and time integration. It knows nothing of
//! cases, tolerances or reports.

mod alone;
pub mod cell;
pub mod contact;
mod drift;
pub mod health;
mod integrate;
mod kinetic;
pub mod neighbors;
pub mod pairs;
pub mod particles;
mod schedule;
pub mod servo;
pub mod stability;
mod team;
pub mod walls;
pub mod world;

pub use cell::Cell;
pub use contact::{ContactLaw, HertzMindlin, LinearSpring};
pub use health::{Instability, MAX_OVERLAP_RATIO};
pub use particles::{PairOut, Particles, PointState};
pub use servo::StressServo;
pub use team::Sharing;
pub use walls::{Wall, WallContact};
pub use world::{ContactSums, Dimension, Params, PhaseTimes, Requests, World};
