//! Detecting a run that has left the physics.

use rayon::prelude::*;

use super::contact::ContactLaw;
use super::integrate::PARALLEL_MIN;
use super::world::World;

#[derive(Clone, Debug, PartialEq)]
pub enum Instability {
    NonFinite {
        particle: usize,
    },
    Overlap {
        particle: usize,
        ratio: f64,
    },
    /// Moved (centre or surface) by more than the largest admissible overlap in one step.
    TooFast {
        particle: usize,
        ratio: f64,
    },
}

impl std::fmt::Display for Instability {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Instability::NonFinite { particle } => {
                write!(f, "particle {particle} has a non-finite position or velocity")
            }
            Instability::Overlap { particle, ratio } => write!(
                f,
                "particle {particle} overlaps by {:.3} of its radius (limit {MAX_OVERLAP_RATIO})",
                ratio
            ),
            Instability::TooFast { particle, ratio } => write!(
                f,
                "particle {particle} moves by {ratio:.3} of its radius in one step (limit {MAX_OVERLAP_RATIO}): its contacts are not resolved"
            ),
        }
    }
}

/// Overlaps beyond this fraction of the radius are outside any small-strain contact law: the run
/// has gone unstable (or the load is absurd) and its numbers mean nothing.
pub const MAX_OVERLAP_RATIO: f64 = 0.05;

impl<L: ContactLaw> World<L> {
    /// Detects a run that has left the physics: non-finite state, absurd overlap since the last
    /// call, or a particle that moves by more than an admissible overlap in one step (a lattice
    /// blown apart by a too-large step may never press its contacts past the overlap limit).
    pub fn check_health(&mut self) -> Result<(), Instability> {
        let (ratio, particle) = std::mem::replace(&mut self.scratch.max_overlap_ratio, (0.0, 0));
        if ratio > MAX_OVERLAP_RATIO || ratio.is_nan() {
            return Err(Instability::Overlap { particle, ratio });
        }
        let p = &self.particles;
        let dt = self.params.dt;
        let check = |i: usize| {
            let finite = p.position[i].iter().all(|c| c.is_finite())
                && p.velocity[i].iter().all(|c| c.is_finite())
                && p.angular_velocity[i].iter().all(|c| c.is_finite());
            if !finite {
                return Some(Instability::NonFinite { particle: i });
            }
            let r = p.radius[i];
            let speed = p.velocity[i].norm() + p.angular_velocity[i].norm() * r;
            let ratio = speed * dt / r;
            (ratio > MAX_OVERLAP_RATIO).then_some(Instability::TooFast { particle: i, ratio })
        };
        // The first failing particle in index order, on any number of threads.
        let found = if p.len() >= PARALLEL_MIN {
            (0..p.len())
                .into_par_iter()
                .with_min_len(PARALLEL_MIN / 4)
                .find_map_first(check)
        } else {
            (0..p.len()).find_map(check)
        };
        match found {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }
}
