//! How the pair loop is scheduled over the threads: blocks of particles with their inner pairs,
//! the pairs across blocks through per-pair slots (straight in on one thread), and the sums in a
//! fixed order.

use nalgebra::{Matrix3, Vector3};

use super::contact::ContactLaw;
use super::neighbors::NeighborList;
use super::pairs::{effective, run_chunk, ChunkSums, Frame, Inputs};
use super::particles::PairOut;
use super::team::{Handoff, Par, Slots};
use super::world::{clock, lap, World};

/// whatever the number of threads.
const PAIR_CHUNK: usize = 1024;

/// or a run of cross pairs, writing their slots.
enum Work<'a> {
    Block {
        base: usize,
        pairs: &'a [[u32; 2]],
        history: &'a mut [Vector3<f64>],
        out: &'a mut [PairOut],
        force: &'a mut [Vector3<f64>],
        torque: &'a mut [Vector3<f64>],
    },
    Cross {
        pairs: &'a [[u32; 2]],
        history: &'a mut [Vector3<f64>],
        out: &'a mut [PairOut],
        slots: &'a [[u32; 2]],
        forces: Scatter<'a>,
        torques: Scatter<'a>,
    },
}

/// Slot arrays every thread's runs of cross pairs write into at once: each pair writes only its
/// own two slots (the list's `slots` are a permutation), so no two writes meet.
#[derive(Clone, Copy)]
struct Scatter<'a> {
    at: *mut Vector3<f64>,
    len: usize,
    _slots: std::marker::PhantomData<&'a mut [Vector3<f64>]>,
}

// SAFETY: the writes go to distinct slots (see `Scatter`) of an array borrowed for 'a.
unsafe impl Send for Scatter<'_> {}

impl<'a> Scatter<'a> {
    fn new(slots: &'a mut [Vector3<f64>]) -> Self {
        Scatter {
            at: slots.as_mut_ptr(),
            len: slots.len(),
            _slots: std::marker::PhantomData,
        }
    }

    #[inline(always)]
    fn put(&self, slot: u32, value: Vector3<f64>) {
        let slot = slot as usize;
        assert!(slot < self.len, "cross slot {slot} of {}", self.len);
        // SAFETY: in bounds; no other write goes to this slot (see `Scatter`).
        unsafe { self.at.add(slot).write(value) }
    }
}

impl Work<'_> {
    /// The item's pairs: its chunks' sums, in list order.
    fn run<L: ContactLaw, const BLOCKED: bool, const DIAG: bool, const STIFF: bool>(
        self,
        inputs: &Inputs<L>,
    ) -> Vec<ChunkSums> {
        match self {
            Work::Block {
                base,
                pairs,
                history,
                out,
                force,
                torque,
            } => block_item::<L, BLOCKED, DIAG, STIFF>(inputs, base, pairs, history, out, (force, torque)),
            Work::Cross {
                pairs,
                history,
                out,
                slots,
                forces,
                torques,
            } => vec![cross_item::<L, BLOCKED, DIAG, STIFF>(
                inputs,
                pairs,
                history,
                out,
                slots,
                (forces, torques),
            )],
        }
    }
}

/// Adds particle `i`'s cross-block pair forces and torques (from its slots, in list order) to its
/// force and torque. A j's slot holds −f: x + (−y) is x − y to the bit.
#[inline(always)]
pub(super) fn add_cross(
    i: usize,
    list: &NeighborList,
    forces: &[Vector3<f64>],
    torques: &[Vector3<f64>],
    blocked: bool,
    f: &mut Vector3<f64>,
    t: &mut Vector3<f64>,
) {
    // Register accumulators: adding through memory chains every term on a store.
    let (mut fa, mut ta) = (*f, *t);
    for k in list.cross_slots(i) {
        fa += forces[k];
        if !blocked {
            ta += torques[k];
        }
    }
    *f = fa;
    *t = ta;
}

impl<L: ContactLaw> World<L> {
    /// Pair forces from the neighbour list (see `pair_loop` for the order of the sums, which does
    /// not depend on the thread count). The lever arm is the full radius on each side (as in
    /// LAMMPS' granular pair styles).
    pub(super) fn compute_pair_forces(&mut self, dt: f64, worst: &mut (f64, usize), par: Par) {
        let n = self.particles.len();
        if n < 2 {
            return;
        }
        let max_radius = self.particles.max_radius;
        if self.neighbors.skin == 0.0 {
            self.neighbors.skin = 0.2 * max_radius;
        }
        let cell = self.cell.as_ref();
        let start = clock(&self.timing);
        let rebuild = match self.scratch.moved.take() {
            Some(worst) => {
                let (stretch, _) = self.neighbors.stretch(cell);
                self.neighbors.beyond_skin(worst, stretch, max_radius)
            }
            None => self
                .neighbors
                .needs_rebuild_on(par, &self.particles.position, max_radius, cell),
        };
        if rebuild {
            if let Some(t) = self.timing.as_mut() {
                t.rebuilds += 1;
            }
            // The per-pair buffers go first: the new list is built beside the old one only.
            self.scratch.pair_out = Vec::new();
            self.scratch.pair_force = Vec::new();
            self.scratch.pair_torque = Vec::new();
            self.neighbors
                .build(&self.particles.position, &self.particles.radius, cell);
            let n = self.neighbors.pairs.len();
            self.scratch.pair_out = vec![PairOut::default(); n];
        }
        lap(&mut self.timing, start, |t| &mut t.neighbors);
        let start = clock(&self.timing);
        let sums = match (
            self.params.rotations_blocked,
            self.requests.diagnostics,
            self.requests.stiffness,
        ) {
            (true, false, false) => self.pair_loop::<true, false, false>(dt, par),
            (true, false, true) => self.pair_loop::<true, false, true>(dt, par),
            (true, true, false) => self.pair_loop::<true, true, false>(dt, par),
            (true, true, true) => self.pair_loop::<true, true, true>(dt, par),
            (false, false, false) => self.pair_loop::<false, false, false>(dt, par),
            (false, false, true) => self.pair_loop::<false, false, true>(dt, par),
            (false, true, false) => self.pair_loop::<false, true, false>(dt, par),
            (false, true, true) => self.pair_loop::<false, true, true>(dt, par),
        };
        if self.requests.stiffness {
            self.sums.stiffness = Matrix3::zeros();
            self.sums.damping = Matrix3::zeros();
        }
        if !self.requests.diagnostics {
            for (a, b) in [(0, 1), (0, 2), (1, 0), (1, 2), (2, 0), (2, 1)] {
                self.sums.virial[(a, b)] = f64::NAN;
            }
        }
        let mut pair_virial = Matrix3::zeros();
        let counted = self.requests.stiffness && self.requests.sliding;
        if counted {
            self.sums.sliding = 0;
        }
        for (virial, [stiffness, damping], w, sliding) in sums {
            pair_virial += virial;
            self.sums.virial += virial;
            if self.requests.stiffness {
                self.sums.stiffness += stiffness;
                self.sums.damping += damping;
            }
            if counted {
                self.sums.sliding += sliding;
            }
            if w.0 > worst.0 {
                *worst = w;
            }
            self.sums.peak_pair_overlap_ratio = self.sums.peak_pair_overlap_ratio.max(w.0);
        }
        if self.requests.stiffness {
            // The stress carried along by the strain: V σ_aa (1 − 2 δ_ab), what the contacts'
            // stretch, the normals' turn and the volume's change add to V dσ_aa/dε_b beside the
            // f_n/l the pair loop put on the cross term.
            for a in 0..3 {
                for b in 0..3 {
                    let carried = if a == b { -1.0 } else { 1.0 };
                    self.sums.stiffness[(a, b)] += carried * pair_virial[(a, a)];
                }
            }
        }
        lap(&mut self.timing, start, |t| &mut t.pairs);
    }

    /// The pair loop for one combination of what is wanted; returns the sums of each chunk of
    /// `PAIR_CHUNK` pairs, in list order. Blocks of particles run in parallel, each adding its
    /// inner pairs straight into its particles; the pairs across blocks then go through per-pair
    /// slots that each particle sums in list order (on one thread they are added straight in, in
    /// that order). The same order on any number of threads.
    fn pair_loop<const BLOCKED: bool, const DIAG: bool, const STIFF: bool>(
        &mut self,
        dt: f64,
        par: Par,
    ) -> Vec<ChunkSums> {
        let p = &mut self.particles;
        let inputs = Inputs {
            law: &self.law,
            frame: Frame::new(self.cell.as_ref()),
            states: &p.at_contact,
            spins: &p.spin_at_contact,
            common_radius: p.common_radius(),
            common_effective: p.common_size().map(|(r, m)| effective(r, r, m, m)),
            dt,
            count_sliding: self.requests.sliding,
        };
        let list = &mut self.neighbors;
        let cross_start = list.cross_start();
        let (inner_pairs, cross_pairs) = list.pairs.split_at(cross_start);
        let (mut inner_history, cross_history) = list.history.split_at_mut(cross_start);
        let (mut inner_out, cross_out) = self.scratch.pair_out.split_at_mut(cross_start);
        let block = list.block;
        let mut work = Vec::with_capacity(list.interior.len());
        for (b, (force, torque)) in p
            .force
            .chunks_mut(block)
            .zip(p.torque.chunks_mut(block))
            .enumerate()
        {
            let range = list.interior[b]..list.interior[b + 1];
            let (history, rest) = std::mem::take(&mut inner_history).split_at_mut(range.len());
            inner_history = rest;
            let (out, rest) = std::mem::take(&mut inner_out).split_at_mut(range.len());
            inner_out = rest;
            work.push(Work::Block {
                base: b * block,
                pairs: &inner_pairs[range],
                history,
                out,
                force,
                torque,
            });
        }
        if !par.is_parallel() {
            // One thread: the blocks, then the cross pairs straight into their particles, in list
            // order. Those are the additions `add_cross` makes from the slots, in its order (each
            // particle's inner pairs first, then its cross pairs by list position), so the bits
            // are those of any thread count, without the slots' stores and their gather.
            let mut sums = Vec::with_capacity(list.pairs.len().div_ceil(PAIR_CHUNK) + work.len());
            for item in work {
                sums.extend(item.run::<L, BLOCKED, DIAG, STIFF>(&inputs));
            }
            let chunks = cross_pairs
                .chunks(PAIR_CHUNK)
                .zip(cross_history.chunks_mut(PAIR_CHUNK))
                .zip(cross_out.chunks_mut(PAIR_CHUNK));
            for ((pairs, history), out) in chunks {
                sums.push(cross_straight::<L, BLOCKED, DIAG, STIFF>(
                    &inputs,
                    pairs,
                    history,
                    out,
                    (&mut p.force, &mut p.torque),
                ));
            }
            self.scratch.cross_applied = true;
            return sums;
        }
        self.scratch.cross_applied = false;
        let m = 2 * cross_pairs.len();
        if self.scratch.pair_force.len() != m {
            self.scratch.pair_force = vec![Vector3::zeros(); m];
        }
        // No torque slots while rotations are blocked (48 bytes a cross pair, never read).
        let torque_slots = if BLOCKED { 0 } else { m };
        if self.scratch.pair_torque.len() != torque_slots {
            self.scratch.pair_torque = vec![Vector3::zeros(); torque_slots];
        }
        // The cross pairs join the same parallel loop, one chunk per work item.
        let forces = Scatter::new(&mut self.scratch.pair_force);
        let torques = Scatter::new(&mut self.scratch.pair_torque);
        let slots = &list.slots;
        assert_eq!(slots.len(), cross_pairs.len(), "two slots a cross pair");
        let pieces = cross_pairs
            .chunks(PAIR_CHUNK)
            .zip(cross_history.chunks_mut(PAIR_CHUNK))
            .zip(cross_out.chunks_mut(PAIR_CHUNK))
            .zip(slots.chunks(PAIR_CHUNK));
        for (((pairs, history), out), slots) in pieces {
            work.push(Work::Cross {
                pairs,
                history,
                out,
                slots,
                forces,
                torques,
            });
        }
        let inputs = &inputs;
        // Claimed from the front by this thread and from the back by the others, the first half
        // of the blocks, the shorter runs of cross pairs, then the second half: each thread starts
        // on its own blocks (the particles it kicks and drifts) and the short runs come last, so
        // the threads finish together. The sums keep the list's order.
        let (items, blocks) = (work.len(), list.interior.len() - 1);
        let half = blocks.div_ceil(2);
        let order: Vec<usize> = (0..half).chain(blocks..items).chain(half..blocks).collect();
        let sums = Slots::new(items);
        let work = Handoff::new(work);
        par.for_each(items, &|claim| {
            let k = order[claim];
            let item_sums = work.take(k).run::<L, BLOCKED, DIAG, STIFF>(inputs);
            sums.set(k, item_sums);
        });
        sums.into_ordered().flatten().collect()
    }
}

/// A block's inner pairs, chunk by chunk, added straight into its particles (`base` is its first).
fn block_item<L: ContactLaw, const BLOCKED: bool, const DIAG: bool, const STIFF: bool>(
    inputs: &Inputs<L>,
    base: usize,
    pairs: &[[u32; 2]],
    history: &mut [Vector3<f64>],
    out: &mut [PairOut],
    (force, torque): (&mut [Vector3<f64>], &mut [Vector3<f64>]),
) -> Vec<ChunkSums> {
    let chunks = pairs.chunks(PAIR_CHUNK).zip(history.chunks_mut(PAIR_CHUNK));
    chunks
        .zip(out.chunks_mut(PAIR_CHUNK))
        .map(|((some, history), out)| {
            let (force, torque) = (&mut *force, &mut *torque);
            // `move`: the base by value (by reference it was reloaded through a pointer at every
            // pair).
            run_chunk::<L, _, BLOCKED, DIAG, STIFF>(inputs, some, history, out, move |k, c| {
                if let Some(c) = c {
                    let [i, j] = some[k];
                    let (i, j) = (i as usize - base, j as usize - base);
                    force[i] += c.force;
                    force[j] -= c.force;
                    if !BLOCKED {
                        torque[i] += c.torque[0];
                        torque[j] += c.torque[1];
                    }
                }
            })
        })
        .collect()
}

/// One chunk of cross pairs added straight into their particles: what `add_cross` adds from the
/// slots, zeros for pairs apart included (−0 + 0 is +0), in the same order.
fn cross_straight<L: ContactLaw, const BLOCKED: bool, const DIAG: bool, const STIFF: bool>(
    inputs: &Inputs<L>,
    pairs: &[[u32; 2]],
    history: &mut [Vector3<f64>],
    out: &mut [PairOut],
    (force, torque): (&mut [Vector3<f64>], &mut [Vector3<f64>]),
) -> ChunkSums {
    run_chunk::<L, _, BLOCKED, DIAG, STIFF>(inputs, pairs, history, out, |k, c| {
        let [i, j] = pairs[k];
        let (i, j) = (i as usize, j as usize);
        let (f, t) = match c {
            Some(c) => (c.force, c.torque),
            None => (Vector3::zeros(), [Vector3::zeros(); 2]),
        };
        force[i] += f;
        force[j] -= f;
        if !BLOCKED {
            torque[i] += t[0];
            torque[j] += t[1];
        }
    })
}

/// One chunk of cross pairs, each written to its i's slot and its j's (`slots`): f and −f, and the
/// torques on each (no torque slots while rotations are blocked).
fn cross_item<L: ContactLaw, const BLOCKED: bool, const DIAG: bool, const STIFF: bool>(
    inputs: &Inputs<L>,
    pairs: &[[u32; 2]],
    history: &mut [Vector3<f64>],
    out: &mut [PairOut],
    slots: &[[u32; 2]],
    (forces, torques): (Scatter, Scatter),
) -> ChunkSums {
    run_chunk::<L, _, BLOCKED, DIAG, STIFF>(inputs, pairs, history, out, |k, c| {
        let [si, sj] = slots[k];
        // Zeros for pairs apart: −0 on j's side, as −f would be.
        let (f, t) = match c {
            Some(c) => (c.force, c.torque),
            None => (Vector3::zeros(), [Vector3::zeros(); 2]),
        };
        forces.put(si, f);
        forces.put(sj, -f);
        if !BLOCKED {
            torques.put(si, t[0]);
            torques.put(sj, t[1]);
        }
    })
}
