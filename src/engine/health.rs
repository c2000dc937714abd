//! Detecting a run that has left the physics.

use rayon::prelude::*;

use super::contact::ContactLaw;
use super::integrate::{PARALLEL_MIN, PIECE};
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
        // A branch-free sweep decides whether any particle fails (non-finite state makes `sick`
        // NaN; the ratios are the search's own, so the largest exceeds the limit exactly when
        // one does). The search for the first failing particle, about 10 ns a particle (1.5 % of
        // an FCC step when it ran at every check), runs only then.
        let sweep = |range: std::ops::Range<usize>| {
            let (mut most, mut sick) = (0.0f64, 0.0f64);
            for i in range {
                let (x, v, w, r) = (
                    &p.position[i],
                    &p.velocity[i],
                    &p.angular_velocity[i],
                    p.radius[i],
                );
                sick += (x.x + x.y + x.z + v.x + v.y + v.z + w.x + w.y + w.z) * 0.0;
                let ratio = (v.norm() + w.norm() * r) * dt / r;
                most = if ratio > most { ratio } else { most };
            }
            (most, sick)
        };
        let n = p.len();
        let (most, sick) = if n >= PARALLEL_MIN {
            (0..n.div_ceil(PIECE))
                .into_par_iter()
                .map(|c| sweep(c * PIECE..n.min((c + 1) * PIECE)))
                .reduce(|| (0.0, 0.0), |a, b| (a.0.max(b.0), a.1 + b.1))
        } else {
            sweep(0..n)
        };
        if !sick.is_nan() && most <= MAX_OVERLAP_RATIO {
            return Ok(());
        }
        // The first failing particle in index order, on any number of threads.
        let found = if n >= PARALLEL_MIN {
            (0..n).into_par_iter().with_min_len(PIECE).find_map_first(check)
        } else {
            (0..n).find_map(check)
        };
        match found {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::{Dimension, LinearSpring};
    use nalgebra::Vector3;

    /// `n` spheres of radius 1 mm in a row, apart, moving slowly (a ratio of 1e-4 at 1 µs).
    fn row(n: usize) -> World<LinearSpring> {
        let law = LinearSpring {
            normal_stiffness: 1e5,
            shear_stiffness: 1e5,
            damping_ratio: 0.0,
            friction: 0.5,
        };
        let mut world = World::new(Dimension::Three, law, 1e-6);
        for i in 0..n {
            let at = Vector3::new(3e-3 * i as f64, 0.0, 0.0);
            let k = world.particles.push(at, 1e-3, 1e-5, 4e-12);
            world.particles.velocity[k] = Vector3::new(0.1, -0.05, 0.02);
        }
        world
    }

    #[test]
    fn the_first_failing_particle_is_named_at_any_size() {
        for n in [5, 3000, PARALLEL_MIN + 3] {
            assert_eq!(row(n).check_health(), Ok(()), "{n} spheres");
            let (early, late) = (n / 3, n - 1);
            for field in 0..3 {
                let mut world = row(n);
                let p = &mut world.particles;
                // A NaN spin gives no ratio above the limit: only the finiteness test finds it.
                let bad = [f64::INFINITY, f64::NEG_INFINITY, f64::NAN][field];
                match field {
                    0 => p.position[late].y = bad,
                    1 => p.velocity[late].z = bad,
                    _ => p.angular_velocity[late].x = bad,
                }
                p.angular_velocity[early].y = if field == 2 { f64::NAN } else { 0.0 };
                let first = if field == 2 { early } else { late };
                assert_eq!(
                    world.check_health(),
                    Err(Instability::NonFinite { particle: first }),
                    "{n} spheres, field {field}"
                );
            }
            // Just past the limit in a step, by the spin's surface speed alone.
            let mut world = row(n);
            world.particles.velocity[late] = Vector3::zeros();
            world.particles.angular_velocity[late].z = 1.001 * MAX_OVERLAP_RATIO / 1e-6;
            match world.check_health() {
                Err(Instability::TooFast { particle, ratio }) => {
                    assert_eq!(particle, late);
                    assert!((ratio / MAX_OVERLAP_RATIO - 1.001).abs() < 1e-9, "{ratio}");
                }
                other => panic!("{n} spheres: {other:?}"),
            }
            world.particles.angular_velocity[late].z = 0.999 * MAX_OVERLAP_RATIO / 1e-6;
            assert_eq!(world.check_health(), Ok(()), "{n} spheres, just below");
        }
    }
}
