//! Velocity Verlet: the two per-particle passes around the force evaluation.

use nalgebra::{Matrix3, Vector3};

use super::cell::Images;
use super::contact::ContactLaw;
use super::drift::{Cross, Drift, DriftRun, Kick, KickRun};
use super::kinetic;
use super::neighbors::NeighborList;
use super::particles::PointState;
use super::schedule::add_cross;
use super::team::{Handoff, Par, Slots};
use super::world::{Dimension, Scratch, World};

/// Particles from which the per-particle passes run on all threads.
pub(super) const PARALLEL_MIN: usize = 8192;

/// Particles per piece of a parallel per-particle pass (and per chunk of the sums they make).
pub(super) const PIECE: usize = PARALLEL_MIN / 4;

/// Runs `one((index, (refs...)))` on every particle: in pieces of `PIECE` consecutive
/// particles spread by `par` from `PARALLEL_MIN` particles, and in a plain loop below. Each array
/// is passed `mut` (as `&mut`) or `ref` (as `&`). `one` returns an f64 and the pass the largest
/// (a maximum is the same in any order).
macro_rules! each_particle {
    ($par:expr, $one:expr, $($name:ident: $kind:ident $array:expr),+ $(,)?) => {{
        let par: Par = $par;
        let n = each_particle!(@len $($array),+);
        // Slices of one length: the loop's indexing needs no bounds checks.
        $(let $name = each_particle!(@slice $kind $array, n);)+
        // The closure is written out in each loop: one closure called from both would be a call
        // per particle in the plain loop (two call sites, so it is not inlined).
        if n >= PARALLEL_MIN && par.is_parallel() {
            let count = n.div_ceil(PIECE);
            $(let mut $name = each_particle!(@chunks $kind $name);)+
            let pieces = Handoff::new((0..count).map(|_| ($($name.next().expect("a chunk per piece"),)+)));
            let largest = Slots::new(count);
            par.for_each(count, &|piece| {
                let ($($name,)+) = pieces.take(piece);
                let m = each_particle!(@len $($name),+);
                $(let $name = each_particle!(@slice $kind $name, m);)+
                let one = $one;
                let mut most = 0.0f64;
                for k in 0..m {
                    let value = one((piece * PIECE + k, ($(each_particle!(@one $kind $name, k),)+)));
                    most = each_particle!(@larger value, most);
                }
                largest.set(piece, most);
            });
            largest.into_ordered().fold(0.0f64, f64::max)
        } else {
            let one = $one;
            let mut most = 0.0f64;
            for i in 0..n {
                let value = one((i, ($(each_particle!(@one $kind $name, i),)+)));
                most = each_particle!(@larger value, most);
            }
            most
        }
    }};
    // `most.max(value)` for a `most` that is never NaN (it starts at zero): one `maxsd`, where
    // `f64::max`'s NaN rule added three operations to the loop's carried chain.
    (@larger $value:ident, $most:ident) => { if $value > $most { $value } else { $most } };
    (@len $first:expr $(, $rest:expr)*) => { $first.len() };
    (@slice mut $a:expr, $n:ident) => { &mut $a[..$n] };
    (@slice ref $a:expr, $n:ident) => { &$a[..$n] };
    (@chunks mut $a:ident) => { $a.chunks_mut(PIECE) };
    (@chunks ref $a:ident) => { $a.chunks(PIECE) };
    (@one mut $a:ident, $i:ident) => { &mut $a[$i] };
    (@one ref $a:ident, $i:ident) => { &$a[$i] };
}

/// Runs `run(first, (slices...))` over runs of consecutive particles (`first` the index of a run's
/// first particle): the pieces of `each_particle` from `PARALLEL_MIN` particles, spread by `par`,
/// and one run of all below. Returns what each run returned, in the runs' order.
macro_rules! each_run {
    ($par:expr, $run:expr, $($name:ident: $kind:ident $array:expr),+ $(,)?) => {{
        let par: Par = $par;
        let n = each_particle!(@len $($array),+);
        $(let $name = each_particle!(@slice $kind $array, n);)+
        let run = $run;
        if n >= PARALLEL_MIN && par.is_parallel() {
            let count = n.div_ceil(PIECE);
            $(let mut $name = each_particle!(@chunks $kind $name);)+
            let pieces = Handoff::new((0..count).map(|_| ($($name.next().expect("a chunk per piece"),)+)));
            let results = Slots::new(count);
            par.for_each(count, &|piece| results.set(piece, run(piece * PIECE, pieces.take(piece))));
            results.into_ordered().collect::<Vec<_>>()
        } else {
            vec![run(0, ($($name,)+))]
        }
    }};
}

/// One particle's state as the first pass takes it.
type ParticleRefs<'a> = (
    &'a mut Vector3<f64>,
    &'a mut Vector3<f64>,
    &'a mut Vector3<f64>,
    &'a mut Vector3<f64>,
    &'a mut PointState,
    &'a mut Vector3<f64>,
    &'a mut Vector3<f64>,
    &'a mut Vector3<f64>,
    &'a f64,
    &'a f64,
    &'a Vector3<f64>,
);

/// The cross-block pairs' force and torque slots.
type CrossSlots<'a> = (&'a [Vector3<f64>], &'a [Vector3<f64>]);

impl Scratch {
    /// The slots the particles sum their cross-block pairs from, unless the last pair loop added
    /// those pairs itself.
    fn cross_slots(&self) -> Option<CrossSlots<'_>> {
        (!self.cross_applied).then_some((&self.pair_force[..], &self.pair_torque[..]))
    }
}

/// The last touches on a particle's force once the pair loop is done: its cross-block pairs (from
/// their slots, unless the pair loop added them itself: `None`), local damping (against the
/// velocity at the force time), and the plane constraint of disks.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn finish_forces(
    i: usize,
    list: &NeighborList,
    slots: Option<CrossSlots>,
    blocked: bool,
    alpha: f64,
    planar: bool,
    state: &PointState,
    f: &mut Vector3<f64>,
    t: &mut Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    // On copies, stored once and returned: a whole-vector load after stores of its components
    // waits for them.
    let (mut fa, mut ta) = (*f, *t);
    if let Some((forces, torques)) = slots {
        add_cross(i, list, forces, torques, blocked, &mut fa, &mut ta);
    }
    damp_and_plane(alpha, planar, &state.velocity, &mut fa, &mut ta);
    *f = fa;
    *t = ta;
    (fa, ta)
}

/// Local damping of a particle's force (against `velocity`, the velocity at the force time) and
/// the plane constraint of disks.
#[inline(always)]
pub(super) fn damp_and_plane(
    alpha: f64,
    planar: bool,
    velocity: &Vector3<f64>,
    fa: &mut Vector3<f64>,
    ta: &mut Vector3<f64>,
) {
    if alpha > 0.0 {
        for k in 0..3 {
            // sign(v), zero at rest; without a branch, since the signs are random.
            let v = velocity[k];
            let sign = f64::from(u8::from(v > 0.0)) - f64::from(u8::from(v < 0.0));
            fa[k] -= alpha * fa[k].abs() * sign;
        }
    }
    if planar {
        fa.z = 0.0;
        ta.x = 0.0;
        ta.y = 0.0;
    }
}

/// The first pass for a particle whose rotation is blocked: half kick, drift (then the cell's
/// `wrap`) and the contact state; its force then starts from gravity. Returns the new position
/// (a copy: reading it back through `x` right after the store made the pass 10 % slower).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(super) fn drift_blocked(
    x: &mut Vector3<f64>,
    v: &mut Vector3<f64>,
    s: &mut PointState,
    f: &mut Vector3<f64>,
    im: f64,
    h: f64,
    lead: f64,
    dt: f64,
    gravity: Vector3<f64>,
    wrap: impl FnOnce(&mut Vector3<f64>),
) -> Vector3<f64> {
    // On copies, as in `finish_forces`.
    let velocity = *v + *f * (h * im);
    let mut position = *x + velocity * dt;
    wrap(&mut position);
    *v = velocity;
    *x = position;
    s.position = position;
    s.velocity = velocity + *f * (lead * im);
    *f = gravity * s.mass;
    position
}

/// What the first pass changes of a turning particle: position, velocity, angular velocity,
/// rotation, contact state, spin at contact, force, torque.
pub(super) type Turning<'a> = (
    &'a mut Vector3<f64>,
    &'a mut Vector3<f64>,
    &'a mut Vector3<f64>,
    &'a mut Vector3<f64>,
    &'a mut PointState,
    &'a mut Vector3<f64>,
    &'a mut Vector3<f64>,
    &'a mut Vector3<f64>,
);

/// The first pass for a turning particle: half kicks, drift (then the cell's `wrap`), rotation
/// and the contact state.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(super) fn drift_turning(
    (x, v, w, a, s, spin, f, t): Turning,
    im: f64,
    ii: f64,
    h: f64,
    lead: f64,
    dt: f64,
    gravity: Vector3<f64>,
    wrap: impl FnOnce(&mut Vector3<f64>),
) {
    *v += *f * (h * im);
    *w += *t * (h * ii);
    *x += *v * dt;
    *a += *w * dt;
    wrap(x);
    begin_contact_state(s, spin, f, t, x, v, w, im, ii, lead, false, gravity);
}

/// What the first pass takes of a particle whose rotation is blocked.
type TranslationDrift<'a> = (
    &'a mut Vector3<f64>,
    &'a mut Vector3<f64>,
    &'a mut PointState,
    &'a mut Vector3<f64>,
    &'a f64,
    &'a Vector3<f64>,
);

/// A run of particles as the second pass of blocked particles takes it.
type KickSlices<'a> = (
    &'a mut [Vector3<f64>],
    &'a mut [Vector3<f64>],
    &'a [PointState],
    &'a [f64],
    &'a [f64],
);

/// One particle's state as the second pass takes it.
type KickRefs<'a> = (
    &'a mut Vector3<f64>,
    &'a mut Vector3<f64>,
    &'a mut Vector3<f64>,
    &'a mut Vector3<f64>,
    &'a PointState,
    &'a f64,
    &'a f64,
);

/// What the contact loops read of one particle. The drift leaves half-step velocities; the viscous
/// terms need those at the new time, so they are predicted `h` ahead with the last forces (a
/// first-order lag in every damped contact otherwise: Δt/2 in the rise of a damped friction
/// force). The tangential spring advances by the same velocity times Δt, which is centred only
/// without the prediction: an undamped world predicts nothing (`h` = 0), so its springs are
/// second order (with the prediction an undamped friction force leads by about Δt/2 while it
/// builds up, measured as 0.76 Δt of ω̇ on a soft disk). Then the force starts from gravity and the
/// torque from zero.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn begin_contact_state(
    state: &mut PointState,
    spin: &mut Vector3<f64>,
    force: &mut Vector3<f64>,
    torque: &mut Vector3<f64>,
    position: &Vector3<f64>,
    velocity: &Vector3<f64>,
    angular_velocity: &Vector3<f64>,
    inv_mass: f64,
    inv_inertia: f64,
    h: f64,
    blocked: bool,
    gravity: Vector3<f64>,
) {
    state.position = *position;
    state.velocity = velocity + *force * (h * inv_mass);
    *force = gravity * state.mass;
    *spin = if blocked {
        Vector3::zeros()
    } else {
        angular_velocity + *torque * (h * inv_inertia)
    };
    *torque = Vector3::zeros();
}

impl<L: ContactLaw> World<L> {
    /// How far ahead the contact loops see the velocities (`h`, half a step, or nothing): see
    /// `begin_contact_state`.
    pub(super) fn lead(&self, h: f64) -> f64 {
        if self.law.viscous() || self.params.local_damping > 0.0 {
            h
        } else {
            0.0
        }
    }

    /// Half kick, drift (with the cell's affine map and the wrap) and the state the contact loops
    /// read, in one pass: then the forces start from gravity.
    pub(super) fn first_half(&mut self, dt: f64, par: Par) {
        let h = 0.5 * dt;
        let lead = self.lead(h);
        let (blocked, gravity) = (self.params.rotations_blocked, self.params.gravity);
        let mut factor = Vector3::repeat(1.0);
        let mut frame = None;
        if let Some(cell) = self.cell.as_mut() {
            factor = cell.stretch(dt);
            frame = Some(cell.clone());
        }
        let frame = frame.as_ref();
        let p = &mut self.particles;
        // The neighbour list's displacement check rides along: each particle's drift from where
        // it was at the list's build (to zero, with no list to compare with yet).
        let n = p.len();
        let built = self.neighbors.reference_for(n);
        let (_, scale) = self.neighbors.stretch(frame);
        // Zeros kept between steps: a world too small for a list (one body on a plane) drifts
        // without one every step, and an allocation per step is a fifth of such a step.
        let unbuilt = &mut self.scratch.unbuilt_reference;
        let reference = match built {
            Some(r) => {
                if !unbuilt.is_empty() {
                    *unbuilt = Vec::new();
                }
                r
            }
            None => {
                unbuilt.resize(n, Vector3::zeros());
                &unbuilt[..]
            }
        };
        let checked = built.is_some();
        // A cell periodic on every axis (the FCC's) is read by value, its half lengths computed
        // once: through `Cell` the pass reloaded the flags and lengths at every particle (a
        // tenth of it). Each pass is written once, for the two forms of `wrap` and `moved`.
        let images = frame.and_then(Images::of);
        let wrap_by_cell = |position: &mut Vector3<f64>| {
            if let Some(c) = frame {
                *position = position.component_mul(&factor);
                c.wrap(position);
            }
        };
        let moved_by_cell = |x: &Vector3<f64>, x0: &Vector3<f64>| NeighborList::moved(x, x0, &scale, frame);
        if blocked {
            // Spins and torques stay zero: the pass reads and writes only what translates.
            if !self.scratch.turning_cleared {
                p.spin_at_contact.fill(Vector3::zeros());
                p.torque.fill(Vector3::zeros());
                self.scratch.turning_cleared = true;
            }
            macro_rules! drift_pass {
                ($wrap:expr, $moved:expr) => {
                    each_particle!(
                        par,
                        |(_, (x, v, s, f, im, x0)): (usize, TranslationDrift)| {
                            let position = drift_blocked(x, v, s, f, *im, h, lead, dt, gravity, $wrap);
                            if checked {
                                $moved(&position, x0)
                            } else {
                                0.0
                            }
                        },
                        x: mut p.position,
                        v: mut p.velocity,
                        s: mut p.at_contact,
                        f: mut p.force,
                        im: ref p.inv_mass,
                        x0: ref reference,
                    )
                };
            }
            let worst = match images {
                Some(images) => {
                    let drift = Drift {
                        h,
                        lead,
                        dt,
                        gravity,
                        factor,
                        scale,
                        images,
                        checked,
                    };
                    each_run!(
                        par,
                        |_, (x, v, s, f, im, x0)| drift.run(DriftRun { x, v, s, f, im, x0 }),
                        x: mut p.position,
                        v: mut p.velocity,
                        s: mut p.at_contact,
                        f: mut p.force,
                        im: ref p.inv_mass,
                        x0: ref reference,
                    )
                    .into_iter()
                    .fold(0.0f64, f64::max)
                }
                None => drift_pass!(wrap_by_cell, moved_by_cell),
            };
            self.scratch.moved = checked.then_some(worst);
            return;
        }
        self.scratch.turning_cleared = false;
        macro_rules! drift_pass {
            ($wrap:expr, $moved:expr) => {
                each_particle!(
                    par,
                    |(_, (x, v, w, a, s, spin, f, t, im, ii, x0)): (usize, ParticleRefs)| {
                        drift_turning((&mut *x, v, w, a, s, spin, f, t), *im, *ii, h, lead, dt, gravity, $wrap);
                        if checked {
                            $moved(x, x0)
                        } else {
                            0.0
                        }
                    },
                    x: mut p.position,
                    v: mut p.velocity,
                    w: mut p.angular_velocity,
                    a: mut p.rotation,
                    s: mut p.at_contact,
                    spin: mut p.spin_at_contact,
                    f: mut p.force,
                    t: mut p.torque,
                    im: ref p.inv_mass,
                    ii: ref p.inv_inertia,
                    x0: ref reference,
                )
            };
        }
        let worst = match images {
            Some(c) => drift_pass!(c.wrapping(factor), c.moved(scale)),
            None => drift_pass!(wrap_by_cell, moved_by_cell),
        };
        self.scratch.moved = checked.then_some(worst);
    }

    /// The cross-block pair forces, local damping, the plane constraint of disks, and the second
    /// half kick, in one pass. With `Requests::kinetic`, particles whose rotation is blocked also
    /// sum their Σ m v ⊗ v on the way (returned; `None` when not summed).
    pub(super) fn second_half(&mut self, dt: f64, par: Par) -> Option<Matrix3<f64>> {
        let h = 0.5 * dt;
        let (alpha, blocked, planar) = (
            self.params.local_damping,
            self.params.rotations_blocked,
            self.params.dimension == Dimension::Two,
        );
        let p = &mut self.particles;
        let list = &self.neighbors;
        let slots = self.scratch.cross_slots();
        if blocked {
            let kick = Kick { h, alpha, planar };
            let kinetic = self.requests.kinetic;
            let parts = each_run!(
                par,
                |first, (v, f, s, im, m): KickSlices| {
                    let cross = slots.map(|(forces, _)| Cross { list, forces });
                    kick.run(first, KickRun { v: &mut *v, f, s, im }, cross);
                    // While the run's velocities are still in this core's cache.
                    if kinetic {
                        kinetic::chunks(v, m).collect::<Vec<Matrix3<f64>>>()
                    } else {
                        Vec::new()
                    }
                },
                v: mut p.velocity,
                f: mut p.force,
                s: ref p.at_contact,
                im: ref p.inv_mass,
                m: ref p.mass,
            );
            return kinetic.then(|| kinetic::total(parts.into_iter().flatten()));
        }
        each_particle!(
            par,
            |(i, (v, w, f, t, s, im, ii)): (usize, KickRefs)| {
                let (force, torque) = finish_forces(i, list, slots, blocked, alpha, planar, s, f, t);
                *v += force * (h * im);
                if !blocked {
                    *w += torque * (h * ii);
                }
                0.0
            },
            v: mut p.velocity,
            w: mut p.angular_velocity,
            f: mut p.force,
            t: mut p.torque,
            s: ref p.at_contact,
            im: ref p.inv_mass,
            ii: ref p.inv_inertia,
        );
        None
    }

    /// Forces at the current state: contact state (velocities predicted `h` ahead), walls, pairs,
    /// damping. `prepare` uses it; a step does the first part in `first_half` (or `alone`'s loop).
    pub(super) fn compute_forces_from_rest(&mut self, h: f64) {
        let (blocked, gravity) = (self.params.rotations_blocked, self.params.gravity);
        let p = &mut self.particles;
        for i in 0..p.len() {
            begin_contact_state(
                &mut p.at_contact[i],
                &mut p.spin_at_contact[i],
                &mut p.force[i],
                &mut p.torque[i],
                &p.position[i],
                &p.velocity[i],
                &p.angular_velocity[i],
                p.inv_mass[i],
                p.inv_inertia[i],
                h,
                blocked,
                gravity,
            );
        }
        self.compute_forces(2.0 * h, Par::Rayon);
        let (alpha, planar) = (self.params.local_damping, self.params.dimension == Dimension::Two);
        let p = &mut self.particles;
        let list = &self.neighbors;
        let slots = self.scratch.cross_slots();
        for (i, (f, (t, s))) in p
            .force
            .iter_mut()
            .zip(p.torque.iter_mut().zip(&p.at_contact))
            .enumerate()
        {
            finish_forces(i, list, slots, blocked, alpha, planar, s, f, t);
        }
    }
}
