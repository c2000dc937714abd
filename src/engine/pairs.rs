//! The pair loop: the forces of every listed pair, `W` pairs at a time. Each step of the contact
//! computation is a loop over the lanes without branches, which the compiler turns into vector
//! instructions; on x86-64 the loop is compiled again for AVX2 and for AVX-512 and the widest the
//! CPU has is picked at run time (on Zen 4 the AVX-512 build is twice the AVX2 one: eight lanes in
//! one register). Both fill their lanes with whole-record loads and in-register transposes. Lanes never mix, the
//! products that are summed are fused multiply-adds written out (`mad`, rounded once everywhere) and
//! the compiler never contracts or reorders anything else, so every version gives the same bits,
//! and so does the one-contact `resolve` the walls use (a test compares the builds bit for bit).

// Lane loops index several arrays by the lane: that is what turns them into vector instructions.
#![allow(clippy::needless_range_loop)]

use nalgebra::{Matrix3, Vector3};

use super::cell::Cell;
use super::contact::{mad, resolve_lanes, ContactLaw, Lanes};
use super::health::MAX_OVERLAP_RATIO;
use super::particles::{PairOut, PointState};

/// Pairs per block.
pub const W: usize = 8;

/// What one chunk of pairs adds up: virial (its off-diagonal terms only with diagnostics), affine
/// stiffness and damping, worst overlap (ratio to the smaller radius, and a particle of that
/// pair: see `Inputs::common_radius` for when it is named).
/// The virial, the stiffness and damping sums, the worst overlap ratio and its particle, and the
/// count of sliding contacts (the last two only where asked: the stiffness's evaluations count).
pub type ChunkSums = (Matrix3<f64>, [Matrix3<f64>; 2], (f64, usize), u64);

/// The periodic frame as the pair loop reads it: a non-periodic axis (or no cell) has infinite
/// length and no strain rate, so the minimum-image test never fires on it.
#[derive(Clone, Copy, Debug)]
pub struct Frame {
    length: [f64; 3],
    half: [f64; 3],
    rate: [f64; 3],
}

impl Frame {
    /// The minimum image of `d` along axis `c` (positions are wrapped into the cell, so one shift
    /// suffices).
    #[inline(always)]
    fn nearest(&self, d: f64, c: usize) -> f64 {
        if d > self.half[c] {
            d - self.length[c]
        } else if d < -self.half[c] {
            d + self.length[c]
        } else {
            d
        }
    }

    pub fn new(cell: Option<&Cell>) -> Frame {
        let mut f = Frame {
            length: [f64::INFINITY; 3],
            half: [f64::INFINITY; 3],
            rate: [0.0; 3],
        };
        if let Some(c) = cell {
            for k in 0..3 {
                if c.periodic[k] {
                    f.length[k] = c.lengths[k];
                    f.half[k] = 0.5 * c.lengths[k];
                    f.rate[k] = c.strain_rate[k];
                }
            }
        }
        f
    }
}

/// What the pair loop reads and which sums it keeps.
pub struct Inputs<'a, L> {
    pub law: &'a L,
    pub frame: Frame,
    pub states: &'a [PointState],
    pub spins: &'a [Vector3<f64>],
    /// The radius of every particle when they all have one: the worst overlap ratio is then the
    /// deepest overlap over it, read from a running minimum of the squared centre distances per
    /// lane (a tenth of the pair loop's time went to comparing ratios and keeping each lane's
    /// pair; the masked overlaps' running maximum that followed cost 3–4 % of it, on the
    /// contact's chain after the root). The pair is named again only
    /// for a chunk past `MAX_OVERLAP_RATIO` (the one reader of the particle, `check_health`);
    /// other chunks give their first particle.
    pub common_radius: Option<f64>,
    /// R* and m* of every pair (`effective`) when all particles have one radius and one mass:
    /// the same bits as each pair's own, without its division.
    pub common_effective: Option<(f64, f64)>,
    pub dt: f64,
    /// Count the sliding contacts (at stiffness evaluations): `ContactSums::sliding`.
    pub count_sliding: bool,
}

/// R* = ri rj / (ri + rj) and m* = mi mj / (mi + mj), from one division.
#[inline(always)]
pub fn effective(ri: f64, rj: f64, mi: f64, mj: f64) -> (f64, f64) {
    let (reach, mass_sum) = (ri + rj, mi + mj);
    let inv_sums = 1.0 / (reach * mass_sum);
    (ri * rj * (mass_sum * inv_sums), mi * mj * (reach * inv_sums))
}

/// What one touching pair gives its particles: the force on i (j gets the opposite) and the
/// torques on i and on j (zero when rotations are blocked).
#[derive(Clone, Copy, Debug)]
pub struct PairContact {
    pub force: Vector3<f64>,
    pub torque: [Vector3<f64>; 2],
}

/// The instruction set the pair loop runs with on this CPU: "avx512", "avx2" or "baseline".
pub fn instruction_set() -> &'static str {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            return "avx512";
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            return "avx2";
        }
    }
    "baseline"
}

/// Runs one chunk of pairs in list order; `emit(k, contact)` is called for every pair of the chunk
/// in order, with `None` for pairs apart. Returns the chunk's sums.
#[inline]
pub fn run_chunk<L, F, const BLOCKED: bool, const DIAG: bool, const STIFF: bool>(
    inputs: &Inputs<L>,
    pairs: &[[u32; 2]],
    history: &mut [Vector3<f64>],
    out: &mut [PairOut],
    emit: F,
) -> ChunkSums
where
    L: ContactLaw,
    F: FnMut(usize, Option<PairContact>),
{
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU has just been found to have AVX-512F.
            return unsafe { chunk_avx512::<L, F, BLOCKED, DIAG, STIFF>(inputs, pairs, history, out, emit) };
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has just been found to have AVX2.
            return unsafe { chunk_avx2::<L, F, BLOCKED, DIAG, STIFF>(inputs, pairs, history, out, emit) };
        }
    }
    chunk::<L, F, Scalar, BLOCKED, DIAG, STIFF>(Scalar, inputs, pairs, history, out, emit)
}

/// `chunk` compiled for one instruction set: the same code, so the same bits.
macro_rules! chunk_for {
    ($name:ident, $feature:literal, $loader:expr) => {
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = $feature)]
        unsafe fn $name<L, F, const BLOCKED: bool, const DIAG: bool, const STIFF: bool>(
            inputs: &Inputs<L>,
            pairs: &[[u32; 2]],
            history: &mut [Vector3<f64>],
            out: &mut [PairOut],
            emit: F,
        ) -> ChunkSums
        where
            L: ContactLaw,
            F: FnMut(usize, Option<PairContact>),
        {
            chunk::<L, F, _, BLOCKED, DIAG, STIFF>($loader, inputs, pairs, history, out, emit)
        }
    };
}

// SAFETY: the function the token goes to only runs on a CPU with AVX-512F.
chunk_for!(chunk_avx512, "avx512f", unsafe { Avx512::new() });
chunk_for!(chunk_avx2, "avx2,fma", unsafe { Avx2::new() });

/// Lane-wise sums of a chunk, reduced lane by lane at its end.
struct Sums {
    virial: [[f64; W]; 9],
    stiffness: [[f64; W]; 6],
    /// The same sum with the viscous coefficients (only for a viscous law).
    damping: [[f64; W]; 6],
    /// The worst overlap of each lane and the smaller radius of its pair.
    worst: [f64; W],
    worst_radius: [f64; W],
    /// The pair (index in the chunk) of each lane's worst overlap: a lane counter, where the
    /// particle index would be a gather.
    worst_pair: [usize; W],
    /// Each lane's smallest squared distance between centres, with a common radius (instead of
    /// the three above): the deepest overlap is read from it once, at the chunk's end.
    nearest: [f64; W],
    /// Sliding contacts (with the stiffness).
    sliding: u64,
}

#[inline(always)]
fn chunk<L, F, G, const BLOCKED: bool, const DIAG: bool, const STIFF: bool>(
    loader: G,
    inputs: &Inputs<L>,
    pairs: &[[u32; 2]],
    history: &mut [Vector3<f64>],
    out: &mut [PairOut],
    mut emit: F,
) -> ChunkSums
where
    L: ContactLaw,
    F: FnMut(usize, Option<PairContact>),
    G: Loader,
{
    let mut sums = Sums {
        virial: [[0.0; W]; 9],
        stiffness: [[0.0; W]; 6],
        damping: [[0.0; W]; 6],
        worst: [0.0; W],
        worst_radius: [1.0; W],
        worst_pair: [0; W],
        nearest: [f64::INFINITY; W],
        sliding: 0,
    };
    // One bounds check for the chunk: the loaders then read the records unchecked.
    let highest = pairs.iter().fold(0u32, |m, &[i, j]| m.max(i).max(j));
    assert!(pairs.is_empty() || (highest as usize) < inputs.states.len());
    // One block ahead: the geometry of the next block (its loads, the roots of its distances) is
    // issued before the contacts of this one, so that the two chains of dependent operations
    // overlap; a block's instructions alone fill more than the processor's reordering window.
    // Only with 32 vector registers: in AVX2's 16 the second block's values spilled (15 % slower).
    if !G::WIDE {
        let mut block = Geometry::empty();
        let mut start = 0;
        while start < pairs.len() {
            geometry::<L, G, BLOCKED>(loader, inputs, pairs, history, start, &mut sums, &mut block);
            contacts::<L, F, G, BLOCKED, DIAG, STIFF>(
                loader, inputs, &block, history, out, &mut sums, &mut emit,
            );
            start += block.count;
        }
    } else if !pairs.is_empty() {
        let mut buffers = [Geometry::empty(), Geometry::empty()];
        let (first, second) = buffers.split_at_mut(1);
        let (mut current, mut ahead) = (&mut first[0], &mut second[0]);
        geometry::<L, G, BLOCKED>(loader, inputs, pairs, history, 0, &mut sums, current);
        loop {
            let next = current.start + current.count;
            let more = next < pairs.len();
            if more {
                geometry::<L, G, BLOCKED>(loader, inputs, pairs, history, next, &mut sums, ahead);
            }
            contacts::<L, F, G, BLOCKED, DIAG, STIFF>(
                loader, inputs, current, history, out, &mut sums, &mut emit,
            );
            if !more {
                break;
            }
            std::mem::swap(&mut current, &mut ahead);
        }
    }
    let mut virial = Matrix3::zeros();
    let mut stiffness = Matrix3::zeros();
    let mut damping = Matrix3::zeros();
    let viscous = inputs.law.viscous();
    let mut worst = (0.0f64, 0usize);
    const SYMMETRIC: [(usize, usize); 6] = [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)];
    for l in 0..W {
        for a in 0..3 {
            for b in 0..3 {
                virial[(a, b)] += sums.virial[3 * a + b][l];
            }
        }
        if STIFF {
            for (s, &(a, b)) in SYMMETRIC.iter().enumerate() {
                stiffness[(a, b)] += sums.stiffness[s][l];
                if viscous {
                    damping[(a, b)] += sums.damping[s][l];
                }
            }
        }
        if inputs.common_radius.is_none() {
            let ratio = sums.worst[l] / sums.worst_radius[l];
            if ratio > worst.0 {
                worst = (ratio, pairs[sums.worst_pair[l]][0] as usize);
            }
        }
    }
    if let Some(radius) = inputs.common_radius {
        let nearest = sums
            .nearest
            .iter()
            .fold(f64::INFINITY, |m, &d| if d < m { d } else { m });
        // fl(reach − fl(√d²)) never grows with d², so this is the largest of the touching pairs'
        // overlaps, bit for bit (pairs apart have d² ≥ reach², so no overlap above zero; lanes
        // past a short block repeat a pair of it), and zero with none touching.
        let overlap = (radius + radius) - nearest.sqrt();
        let deepest = if overlap > 0.0 { overlap } else { 0.0 };
        let ratio = deepest / radius;
        let particle = if ratio > MAX_OVERLAP_RATIO {
            deepest_pair(inputs, pairs, deepest)
        } else {
            pairs.first().map_or(0, |p| p[0] as usize)
        };
        worst = (ratio, particle);
    }
    if STIFF {
        for &(a, b) in &SYMMETRIC[3..] {
            stiffness[(b, a)] = stiffness[(a, b)];
            damping[(b, a)] = damping[(a, b)];
        }
    }
    (virial, [stiffness, damping], worst, sums.sliding)
}

/// One block's pairs (`start..start + count`, count ≤ W) between its geometry and its contacts.
/// Lanes past `count` repeat the last pair and are dropped.
struct Geometry {
    start: usize,
    count: usize,
    /// The branch vector l (minimum image), for the virial.
    branch: [[f64; W]; 3],
    radii: [[f64; W]; 2],
    /// The tangential histories as loaded.
    history: [[f64; W]; 3],
    /// All ones where the pair touches: a select by a mask of the lanes' own width (bools, a
    /// byte each, were packed and unpacked at every use).
    touching: [u64; W],
    dist: [f64; W],
    inv_len: [f64; W],
    geo: Lanes<W>,
}

impl Geometry {
    fn empty() -> Geometry {
        Geometry {
            start: 0,
            count: 0,
            branch: [[0.0; W]; 3],
            radii: [[0.0; W]; 2],
            history: [[0.0; W]; 3],
            touching: [0; W],
            dist: [0.0; W],
            inv_len: [0.0; W],
            geo: Lanes {
                overlap: [0.0; W],
                normal: [[0.0; W]; 3],
                rel_velocity: [[0.0; W]; 3],
                eff_radius: [0.0; W],
                eff_mass: [0.0; W],
            },
        }
    }
}

/// The geometry of the block of pairs from `start` into `to`, and its worst overlap into `sums`.
#[inline(always)]
fn geometry<L, G, const BLOCKED: bool>(
    loader: G,
    inputs: &Inputs<L>,
    pairs: &[[u32; 2]],
    history: &[Vector3<f64>],
    start: usize,
    sums: &mut Sums,
    to: &mut Geometry,
) where
    L: ContactLaw,
    G: Loader,
{
    let frame = &inputs.frame;
    let count = (pairs.len() - start).min(W);
    let lanes: [[u32; 2]; W] = match pairs[start..].first_chunk::<W>() {
        Some(full) => *full,
        None => std::array::from_fn(|l| pairs[start + l.min(count - 1)]),
    };
    let index: [[usize; 2]; W] = lanes.map(|[i, j]| [i as usize, j as usize]);
    // SAFETY: `chunk` has checked every index of its pairs against the records.
    let [a, b] = unsafe { loader.states(inputs.states, &index) };
    // Plain loops, not `array::from_fn`: its closures are compiled out of line, without this
    // function's instruction set, and `mad` there became a call to the library's `fma`.
    let mut branch = [[0.0; W]; 3];
    let mut rel = [[0.0; W]; 3];
    for c in 0..3 {
        for l in 0..W {
            branch[c][l] = a[c][l] - b[c][l];
            rel[c][l] = a[4 + c][l] - b[4 + c][l];
        }
    }
    let (ri, rj, mi, mj) = (a[3], b[3], a[7], b[7]);
    let h = loader.history(&history[start..start + count]);
    let mut touching = [0u64; W];
    let mut squared = [0.0; W];
    let mut dist = [0.0; W];
    let mut inv_len = [0.0; W];
    // Written into `to` in place, field by field: built as a local and assigned whole, it became
    // a stack temporary copied in with `memcpy` (576 bytes, twice a block) in some instances of
    // the chunk. Every lane of `geo` is written below.
    let geo = &mut to.geo;
    for l in 0..W {
        for c in 0..3 {
            branch[c][l] = frame.nearest(branch[c][l], c);
        }
        let reach = ri[l] + rj[l];
        let d2 = mad(
            branch[0][l],
            branch[0][l],
            mad(branch[1][l], branch[1][l], branch[2][l] * branch[2][l]),
        );
        touching[l] = 0u64.wrapping_sub(u64::from(d2 < reach * reach && l < count));
        squared[l] = d2;
        dist[l] = d2.sqrt();
        // 1/|l| as |l| / l², so the division runs beside the root instead of after it (the
        // normal heads the contact's longest chain of dependent operations).
        let inv_dist = dist[l] * (1.0 / d2);
        inv_len[l] = inv_dist;
        for c in 0..3 {
            geo.normal[c][l] = branch[c][l] * inv_dist;
            geo.rel_velocity[c][l] = mad(frame.rate[c], branch[c][l], rel[c][l]);
        }
        geo.overlap[l] = reach - dist[l];
    }
    match inputs.common_effective {
        Some((r, m)) => {
            geo.eff_radius = [r; W];
            geo.eff_mass = [m; W];
        }
        None => {
            for l in 0..W {
                (geo.eff_radius[l], geo.eff_mass[l]) = effective(ri[l], rj[l], mi[l], mj[l]);
            }
        }
    }
    // The worst overlap before the contact law, so that no geometry stays live across it (a
    // common radius's running extreme placed after it ran 10 % slower, from spills). Each lane
    // array is stored whole: a lane kept in place compiles to a masked store, slow on AMD.
    if inputs.common_radius.is_some() {
        // On the squared distances, which come before the root: off the contact's chain, and no
        // mask (see `chunk`).
        let mut nearest = [0.0; W];
        for l in 0..W {
            nearest[l] = if squared[l] < sums.nearest[l] {
                squared[l]
            } else {
                sums.nearest[l]
            };
        }
        sums.nearest = nearest;
    } else {
        // δ/r > δw/rw compared without dividing (the divider is the bottleneck).
        let (mut worst, mut worst_radius, mut worst_pair) = ([0.0; W], [0.0; W], [0usize; W]);
        for l in 0..W {
            let overlap = masked(geo.overlap[l], touching[l]);
            let radius = ri[l].min(rj[l]);
            let worse = overlap * sums.worst_radius[l] > sums.worst[l] * radius;
            worst[l] = if worse { overlap } else { sums.worst[l] };
            worst_radius[l] = if worse { radius } else { sums.worst_radius[l] };
            worst_pair[l] = if worse { start + l } else { sums.worst_pair[l] };
        }
        sums.worst = worst;
        sums.worst_radius = worst_radius;
        sums.worst_pair = worst_pair;
    }
    if !BLOCKED {
        for (l, &[i, j]) in index.iter().enumerate() {
            let n = [geo.normal[0][l], geo.normal[1][l], geo.normal[2][l]];
            let (wi, wj) = (inputs.spins[i], inputs.spins[j]);
            // ω_i × (−r_i n) − ω_j × (r_j n)
            let (a, b) = (-ri[l], rj[l]);
            geo.rel_velocity[0][l] += (wi.y * n[2] - wi.z * n[1]) * a - (wj.y * n[2] - wj.z * n[1]) * b;
            geo.rel_velocity[1][l] += (wi.z * n[0] - wi.x * n[2]) * a - (wj.z * n[0] - wj.x * n[2]) * b;
            geo.rel_velocity[2][l] += (wi.x * n[1] - wi.y * n[0]) * a - (wj.x * n[1] - wj.y * n[0]) * b;
        }
    }
    to.start = start;
    to.count = count;
    to.branch = branch;
    to.radii = [ri, rj];
    to.history = h;
    to.touching = touching;
    to.dist = dist;
    to.inv_len = inv_len;
}

/// The contacts of a block whose geometry is known: forces, sums, histories, then `emit`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn contacts<L, F, G, const BLOCKED: bool, const DIAG: bool, const STIFF: bool>(
    loader: G,
    inputs: &Inputs<L>,
    block: &Geometry,
    history: &mut [Vector3<f64>],
    out: &mut [PairOut],
    sums: &mut Sums,
    emit: &mut F,
) where
    L: ContactLaw,
    F: FnMut(usize, Option<PairContact>),
    G: Loader,
{
    let (start, count) = (block.start, block.count);
    let (geo, touching, dist, inv_len) = (&block.geo, &block.touching, &block.dist, &block.inv_len);
    let (branch, [ri, rj]) = (&block.branch, &block.radii);
    let mut h = block.history;
    let f = if G::WIDE {
        resolve_lanes::<L, W, true>(inputs.law, geo, &mut h, inputs.dt)
    } else {
        resolve_lanes::<L, W, false>(inputs.law, geo, &mut h, inputs.dt)
    };
    // A frictionless contact never holds a tangential spring: none in the tangent either.
    let frictional = if inputs.law.friction() > 0.0 { 1.0 } else { 0.0 };
    let mut total = [[0.0; W]; 3];
    for c in 0..3 {
        for l in 0..W {
            total[c][l] = masked(
                mad(geo.normal[c][l], f.normal[l], f.tangential[c][l]),
                touching[l],
            );
        }
    }
    for l in 0..W {
        // The shear terms only with diagnostics: the servo reads the diagonal.
        for a in 0..3 {
            for b in 0..3 {
                if a == b || DIAG {
                    sums.virial[3 * a + b][l] = mad(total[a][l], branch[b][l], sums.virial[3 * a + b][l]);
                }
            }
        }
        if STIFF {
            // −Σ l² ((k_n − k_t) n_a² n_b² + k_t δ_ab n_a²), as l n_a² per component.
            let n2 = [
                geo.normal[0][l] * geo.normal[0][l] * dist[l],
                geo.normal[1][l] * geo.normal[1][l] * dist[l],
                geo.normal[2][l] * geo.normal[2][l] * dist[l],
            ];
            // The normal force turning and stretching with the contact: f_n/l on the cross term.
            let (kn, kt) = (
                masked(f.normal_stiffness[l] + f.normal[l] * inv_len[l], touching[l]),
                masked(f.tangential_stiffness[l] * frictional, touching[l]),
            );
            affine_sum(&mut sums.stiffness, l, &n2, dist[l], kn, kt);
        }
    }
    if STIFF && inputs.count_sliding {
        // Apart from the lanes' floating-point sums, and only where asked (a run counts every
        // few stiffness evaluations).
        let mut count = 0u64;
        for l in 0..W {
            count += u64::from(f.sliding[l] && touching[l] != 0);
        }
        sums.sliding += count;
    }
    if STIFF && inputs.law.viscous() {
        // The dashpots' stress at a strain rate has the springs' form. Their coefficients again,
        // in a loop of their own at the servo's steps: carried out of the contact loop, or
        // branched on inside the loop above, they slowed every step by 4-8 %.
        for l in 0..W {
            let n2 = [0, 1, 2].map(|c| geo.normal[c][l] * geo.normal[c][l] * dist[l]);
            let c = inputs
                .law
                .coefficients(geo.overlap[l], geo.eff_radius[l], geo.eff_mass[l]);
            let (cn, ct) = (
                masked(c.normal_damping, touching[l]),
                masked(c.tangential_damping, touching[l]),
            );
            let t = [0, 1, 2].map(|k| f.tangential[k][l]);
            let magnitude = mad(t[0], t[0], mad(t[1], t[1], t[2] * t[2])).sqrt();
            if f.sliding[l] && touching[l] != 0 && magnitude > 0.0 {
                // A sliding contact's spring takes up its dashpot's force (the cap sets ξ to
                // hold all of it), so across the slip the dashpot is a spring of γ/Δt that
                // keeps what it took; along it, a dashpot only if the slip reverses and nothing
                // while it goes on (kept: the upper bound). Counted as a released dashpot on
                // every axis, the servo read the dashpots' stress as going when it stayed, and
                // the lattice's lateral axes lost their stress once all its contacts slid.
                let s = t.map(|x| x / magnitude);
                let n = [0, 1, 2].map(|k| geo.normal[k][l]);
                let w = [
                    n[1] * s[2] - n[2] * s[1],
                    n[2] * s[0] - n[0] * s[2],
                    n[0] * s[1] - n[1] * s[0],
                ];
                let along = [0, 1, 2].map(|k| s[k] * n[k] * dist[l]);
                let across = [0, 1, 2].map(|k| w[k] * n[k] * dist[l]);
                affine_sum(&mut sums.damping, l, &n2, dist[l], cn, 0.0);
                rank_one(&mut sums.damping, l, &along, ct);
                rank_one(&mut sums.stiffness, l, &across, ct / inputs.dt);
            } else {
                affine_sum(&mut sums.damping, l, &n2, dist[l], cn, ct);
            }
        }
    }
    // Pairs apart forget their history.
    loader.store_history(&h, touching, &mut history[start..start + count]);
    for l in 0..count {
        let k = start + l;
        let touches = touching[l] != 0;
        if DIAG {
            out[k] = PairOut {
                touching: touches,
                overlap: masked(geo.overlap[l], touching[l]),
                force: Vector3::new(total[0][l], total[1][l], total[2][l]),
                normal_force: masked(f.normal[l], touching[l]),
                sliding: touches && f.sliding[l],
            };
        }
        if !touches {
            emit(k, None);
            continue;
        }
        let torque = if BLOCKED {
            [Vector3::zeros(); 2]
        } else {
            let n = Vector3::new(geo.normal[0][l], geo.normal[1][l], geo.normal[2][l]);
            let t = Vector3::new(f.tangential[0][l], f.tangential[1][l], f.tangential[2][l]);
            [(n * -ri[l]).cross(&t), (n * -rj[l]).cross(&t)]
        };
        emit(
            k,
            Some(PairContact {
                force: Vector3::new(total[0][l], total[1][l], total[2][l]),
                torque,
            }),
        );
    }
}

/// `x` where `mask` is all ones, +0 where it is zero.
#[inline(always)]
fn masked(x: f64, mask: u64) -> f64 {
    f64::from_bits(x.to_bits() & mask)
}

/// `affine_sum` of a stiffness `k` acting along one direction t of the contact: the six
/// symmetric terms k g_a g_b, g_a = t_a n_a l.
fn rank_one(s: &mut [[f64; W]; 6], l: usize, g: &[f64; 3], k: f64) {
    s[0][l] = mad(k * g[0], g[0], s[0][l]);
    s[1][l] = mad(k * g[1], g[1], s[1][l]);
    s[2][l] = mad(k * g[2], g[2], s[2][l]);
    s[3][l] = mad(k * g[0], g[1], s[3][l]);
    s[4][l] = mad(k * g[0], g[2], s[4][l]);
    s[5][l] = mad(k * g[1], g[2], s[5][l]);
}

/// One contact's −l² ((k_n − k_t) n_a² n_b² + k_t δ_ab n_a²) onto lane `l` of the six symmetric
/// sums, from l n_a² per component.
#[inline(always)]
fn affine_sum(s: &mut [[f64; W]; 6], l: usize, n2: &[f64; 3], dist: f64, kn: f64, kt: f64) {
    let cross = kn - kt;
    s[0][l] += mad(cross * n2[0], n2[0], n2[0] * (kt * dist));
    s[1][l] += mad(cross * n2[1], n2[1], n2[1] * (kt * dist));
    s[2][l] += mad(cross * n2[2], n2[2], n2[2] * (kt * dist));
    s[3][l] = mad(cross * n2[0], n2[1], s[3][l]);
    s[4][l] = mad(cross * n2[0], n2[2], s[4][l]);
    s[5][l] = mad(cross * n2[1], n2[2], s[5][l]);
}

/// The first particle of the chunk's first pair whose overlap is `deepest`, computed as `block`
/// computes it (the same operations, so the same bits).
#[cold]
fn deepest_pair<L>(inputs: &Inputs<L>, pairs: &[[u32; 2]], deepest: f64) -> usize {
    let frame = &inputs.frame;
    for &[i, j] in pairs {
        let (a, b) = (&inputs.states[i as usize], &inputs.states[j as usize]);
        let branch: [f64; 3] = std::array::from_fn(|c| frame.nearest(a.position[c] - b.position[c], c));
        let reach = a.radius + b.radius;
        let d2 = mad(
            branch[0],
            branch[0],
            mad(branch[1], branch[1], branch[2] * branch[2]),
        );
        if d2 < reach * reach && reach - d2.sqrt() == deepest {
            return i as usize;
        }
    }
    pairs.first().map_or(0, |p| p[0] as usize)
}

/// How a block's lanes are filled from the particle records and the pair histories, and how the
/// histories go back: only data moves, so every loader gives the same bits.
pub trait Loader: Copy {
    /// One vector register per lane array, and 32 of them (AVX-512): the pair loop then runs
    /// one block ahead (see `chunk`) and finds turning lanes by their condition (`resolve_lanes`).
    const WIDE: bool = false;
    /// The records of the pairs' first and second particles, field by field (position, radius,
    /// velocity, mass: `PointState`'s order), lane by lane.
    ///
    /// # Safety
    /// Every index must be below `states.len()`.
    unsafe fn states(self, states: &[PointState], index: &[[usize; 2]; W]) -> [[[f64; W]; 8]; 2];
    /// The histories of up to `W` pairs, component by component; lanes past them repeat the last.
    fn history(self, history: &[Vector3<f64>]) -> [[f64; W]; 3];
    /// Stores the lanes' histories, zero for the lanes whose `kept` mask is not all ones. The
    /// choice is made here, on values in registers: a masked store into the lanes, then a whole
    /// load, cannot forward.
    fn store_history(self, lanes: &[[f64; W]; 3], kept: &[u64; W], history: &mut [Vector3<f64>]);
}

/// Lanes filled one value at a time.
#[derive(Clone, Copy)]
pub struct Scalar;

#[inline(always)]
fn fields(s: &PointState) -> [f64; 8] {
    let (p, v) = (s.position, s.velocity);
    [p.x, p.y, p.z, s.radius, v.x, v.y, v.z, s.mass]
}

impl Loader for Scalar {
    #[inline(always)]
    unsafe fn states(self, states: &[PointState], index: &[[usize; 2]; W]) -> [[[f64; W]; 8]; 2] {
        let mut out = [[[0.0; W]; 8]; 2];
        for l in 0..W {
            for side in 0..2 {
                // SAFETY: the caller keeps the indices in bounds.
                let f = fields(unsafe { states.get_unchecked(index[l][side]) });
                for c in 0..8 {
                    out[side][c][l] = f[c];
                }
            }
        }
        out
    }

    #[inline(always)]
    fn history(self, history: &[Vector3<f64>]) -> [[f64; W]; 3] {
        let mut out = [[0.0; W]; 3];
        for l in 0..W {
            let h = history[l.min(history.len() - 1)];
            for c in 0..3 {
                out[c][l] = h[c];
            }
        }
        out
    }

    #[inline(always)]
    fn store_history(self, lanes: &[[f64; W]; 3], kept: &[u64; W], history: &mut [Vector3<f64>]) {
        for (l, h) in history.iter_mut().enumerate() {
            let m = kept[l];
            *h = Vector3::new(
                masked(lanes[0][l], m),
                masked(lanes[1][l], m),
                masked(lanes[2][l], m),
            );
        }
    }
}

/// Lanes filled with whole-record loads and an in-register transpose: eight one-line loads per
/// side instead of 64 scalar ones, and no scalar stores for the vector loads to wait on.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
pub struct Avx512(());

#[cfg(target_arch = "x86_64")]
impl Avx512 {
    /// # Safety
    /// Only on a CPU with AVX-512F.
    unsafe fn new() -> Avx512 {
        Avx512(())
    }
}

/// Lanes filled as `Avx512` fills them, in four-lane groups: two 32-byte loads per record and
/// 4 × 4 transposes, instead of 64 scalar loads and inserts per side, and the histories likewise.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
pub struct Avx2(());

#[cfg(target_arch = "x86_64")]
impl Avx2 {
    /// # Safety
    /// Only on a CPU with AVX2.
    unsafe fn new() -> Avx2 {
        Avx2(())
    }
}

/// The `Loader` of a vector build: the records through `$module::transpose`, the histories of
/// whole blocks through `$module::deinterleave3` and `$module::interleave3` (partial blocks as
/// `Scalar` does).
macro_rules! vector_loader {
    ($loader:ident, $module:ident, $wide:literal) => {
        #[cfg(target_arch = "x86_64")]
        impl Loader for $loader {
            const WIDE: bool = $wide;

            #[inline(always)]
            unsafe fn states(self, states: &[PointState], index: &[[usize; 2]; W]) -> [[[f64; W]; 8]; 2] {
                let mut out = [[[0.0; W]; 8]; 2];
                for side in 0..2 {
                    // SAFETY: the caller keeps the indices in bounds.
                    let records: [&PointState; W] =
                        std::array::from_fn(|l| unsafe { states.get_unchecked(index[l][side]) });
                    // SAFETY: the loader exists only on a CPU with its instruction set; the
                    // records are whole `PointState`s of eight f64.
                    unsafe { $module::transpose(&records, &mut out[side]) };
                }
                out
            }

            #[inline(always)]
            fn history(self, history: &[Vector3<f64>]) -> [[f64; W]; 3] {
                if history.len() < W {
                    return Scalar.history(history);
                }
                let mut out = [[0.0; W]; 3];
                // SAFETY: as above; `history` holds at least W three-component vectors.
                unsafe { $module::deinterleave3(history.as_ptr().cast(), &mut out) };
                out
            }

            #[inline(always)]
            fn store_history(self, lanes: &[[f64; W]; 3], kept: &[u64; W], history: &mut [Vector3<f64>]) {
                if history.len() < W {
                    return Scalar.store_history(lanes, kept, history);
                }
                // SAFETY: as above.
                unsafe { $module::interleave3(lanes, kept, history.as_mut_ptr().cast()) };
            }
        }
    };
}

vector_loader!(Avx512, avx512, true);
vector_loader!(Avx2, avx2, false);

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{PointState, W};
    use std::arch::x86_64::*;

    /// `out[f][l]` = field f of record l.
    #[target_feature(enable = "avx2")]
    #[inline]
    pub unsafe fn transpose(records: &[&PointState; W], out: &mut [[f64; W]; 8]) {
        for group in 0..W / 4 {
            for half in 0..2 {
                let r: [__m256d; 4] = std::array::from_fn(|l| unsafe {
                    _mm256_loadu_pd(
                        (records[4 * group + l] as *const PointState)
                            .cast::<f64>()
                            .add(4 * half),
                    )
                });
                let t = [
                    _mm256_unpacklo_pd(r[0], r[1]),
                    _mm256_unpackhi_pd(r[0], r[1]),
                    _mm256_unpacklo_pd(r[2], r[3]),
                    _mm256_unpackhi_pd(r[2], r[3]),
                ];
                let field = [
                    _mm256_permute2f128_pd::<0x20>(t[0], t[2]),
                    _mm256_permute2f128_pd::<0x20>(t[1], t[3]),
                    _mm256_permute2f128_pd::<0x31>(t[0], t[2]),
                    _mm256_permute2f128_pd::<0x31>(t[1], t[3]),
                ];
                for f in 0..4 {
                    unsafe {
                        _mm256_storeu_pd(out[4 * half + f][4 * group..].as_mut_ptr(), opaque(field[f]))
                    };
                }
            }
        }
    }

    /// Eight packed 3-vectors (24 values from `from`) into three lane arrays, four at a time:
    /// a = x0 y0 z0 x1, b = y1 z1 x2 y2, c = z2 x3 y3 z3.
    #[target_feature(enable = "avx2")]
    #[inline]
    pub unsafe fn deinterleave3(from: *const f64, out: &mut [[f64; W]; 3]) {
        for group in 0..W / 4 {
            let at = unsafe { from.add(12 * group) };
            let (a, b, c) = unsafe {
                (
                    _mm256_loadu_pd(at),
                    _mm256_loadu_pd(at.add(4)),
                    _mm256_loadu_pd(at.add(8)),
                )
            };
            // x0 y0 | y3 z3 and z0 x1 | z2 x3.
            let outer = _mm256_permute2f128_pd::<0x30>(a, c);
            let inner = _mm256_permute2f128_pd::<0x21>(a, c);
            let x = _mm256_blend_pd::<0b0100>(_mm256_blend_pd::<0b1010>(outer, inner), b);
            let y = _mm256_permute_pd::<0b0101>(_mm256_blend_pd::<0b1001>(outer, b));
            let z = _mm256_blend_pd::<0b1000>(_mm256_blend_pd::<0b0010>(inner, b), outer);
            for (k, v) in [x, y, z].into_iter().enumerate() {
                unsafe { _mm256_storeu_pd(out[k][4 * group..].as_mut_ptr(), opaque(v)) };
            }
        }
    }

    /// The reverse of `deinterleave3`, with zeros in the lanes not `kept`.
    #[target_feature(enable = "avx2")]
    #[inline]
    pub unsafe fn interleave3(lanes: &[[f64; W]; 3], kept: &[u64; W], to: *mut f64) {
        for group in 0..W / 4 {
            let mask = unsafe { _mm256_loadu_pd(kept[4 * group..].as_ptr().cast()) };
            let [x, y, z] = [0, 1, 2]
                .map(|c| _mm256_and_pd(mask, unsafe { _mm256_loadu_pd(lanes[c][4 * group..].as_ptr()) }));
            // y1 y0 | y3 y2
            let swapped = _mm256_permute_pd::<0b0101>(y);
            let outer = _mm256_blend_pd::<0b1000>(_mm256_blend_pd::<0b0110>(x, swapped), z);
            let inner = _mm256_blend_pd::<0b1010>(z, x);
            let b = _mm256_blend_pd::<0b0100>(_mm256_blend_pd::<0b0010>(swapped, z), x);
            let a = _mm256_permute2f128_pd::<0x20>(outer, inner);
            let c = _mm256_permute2f128_pd::<0x31>(inner, outer);
            let at = unsafe { to.add(12 * group) };
            unsafe {
                _mm256_storeu_pd(at, a);
                _mm256_storeu_pd(at.add(4), b);
                _mm256_storeu_pd(at.add(8), c);
            }
        }
    }

    /// The value, unseen by the optimiser (see `avx512::opaque`).
    #[target_feature(enable = "avx2")]
    #[inline]
    fn opaque(mut v: __m256d) -> __m256d {
        // SAFETY: an empty instruction sequence; the register comes back unchanged.
        unsafe {
            std::arch::asm!("/* {0} */", inout(ymm_reg) v, options(pure, nomem, nostack, preserves_flags))
        };
        v
    }
}

#[cfg(target_arch = "x86_64")]
mod avx512 {
    use super::{PointState, W};
    use std::arch::x86_64::*;

    /// `out[f][l]` = field f of record l.
    #[target_feature(enable = "avx512f")]
    #[inline]
    pub unsafe fn transpose(records: &[&PointState; W], out: &mut [[f64; W]; 8]) {
        let r: [__m512d; 8] =
            std::array::from_fn(|l| unsafe { _mm512_loadu_pd((records[l] as *const PointState).cast()) });
        // Pairs of rows: even and odd fields side by side.
        let t = [
            _mm512_unpacklo_pd(r[0], r[1]),
            _mm512_unpackhi_pd(r[0], r[1]),
            _mm512_unpacklo_pd(r[2], r[3]),
            _mm512_unpackhi_pd(r[2], r[3]),
            _mm512_unpacklo_pd(r[4], r[5]),
            _mm512_unpackhi_pd(r[4], r[5]),
            _mm512_unpacklo_pd(r[6], r[7]),
            _mm512_unpackhi_pd(r[6], r[7]),
        ];
        // 128-bit lanes 0, 2 (fields 0/1 and 4/5) and 1, 3 (fields 2/3 and 6/7) of four rows.
        const EVEN: i32 = 0b10_00_10_00;
        const ODD: i32 = 0b11_01_11_01;
        let u = [
            _mm512_shuffle_f64x2::<EVEN>(t[0], t[2]),
            _mm512_shuffle_f64x2::<ODD>(t[0], t[2]),
            _mm512_shuffle_f64x2::<EVEN>(t[1], t[3]),
            _mm512_shuffle_f64x2::<ODD>(t[1], t[3]),
            _mm512_shuffle_f64x2::<EVEN>(t[4], t[6]),
            _mm512_shuffle_f64x2::<ODD>(t[4], t[6]),
            _mm512_shuffle_f64x2::<EVEN>(t[5], t[7]),
            _mm512_shuffle_f64x2::<ODD>(t[5], t[7]),
        ];
        let field = [
            _mm512_shuffle_f64x2::<EVEN>(u[0], u[4]),
            _mm512_shuffle_f64x2::<EVEN>(u[2], u[6]),
            _mm512_shuffle_f64x2::<EVEN>(u[1], u[5]),
            _mm512_shuffle_f64x2::<EVEN>(u[3], u[7]),
            _mm512_shuffle_f64x2::<ODD>(u[0], u[4]),
            _mm512_shuffle_f64x2::<ODD>(u[2], u[6]),
            _mm512_shuffle_f64x2::<ODD>(u[1], u[5]),
            _mm512_shuffle_f64x2::<ODD>(u[3], u[7]),
        ];
        for f in 0..8 {
            unsafe { _mm512_storeu_pd(out[f].as_mut_ptr(), opaque(field[f])) };
        }
    }

    /// The value, unseen by the optimiser: left to itself it merges the transpose into the
    /// arithmetic that follows and rebuilds it from scalar and 128-bit pieces (three times the
    /// instructions).
    #[target_feature(enable = "avx512f")]
    #[inline]
    fn opaque(mut v: __m512d) -> __m512d {
        // SAFETY: an empty instruction sequence; the register comes back unchanged.
        unsafe {
            std::arch::asm!("/* {0} */", inout(zmm_reg) v, options(pure, nomem, nostack, preserves_flags))
        };
        v
    }

    /// Where component c of vector l sits among 24 consecutive values: 3 l + c.
    const fn picks(c: usize) -> ([i64; 8], [i64; 8]) {
        // First from values 0..16 (two registers), then the rest from values 16..24.
        let mut first = [0i64; 8];
        let mut second = [0i64; 8];
        let mut l = 0;
        while l < 8 {
            let at = 3 * l + c;
            first[l] = if at < 16 { at as i64 } else { 0 };
            second[l] = if at < 16 { l as i64 } else { (8 + at - 16) as i64 };
            l += 1;
        }
        (first, second)
    }

    /// Eight packed 3-vectors (24 values from `from`) into three lane arrays.
    #[target_feature(enable = "avx512f")]
    #[inline]
    pub unsafe fn deinterleave3(from: *const f64, out: &mut [[f64; W]; 3]) {
        let v = unsafe {
            [
                _mm512_loadu_pd(from),
                _mm512_loadu_pd(from.add(8)),
                _mm512_loadu_pd(from.add(16)),
            ]
        };
        for c in 0..3 {
            let (first, second) = picks(c);
            let low = _mm512_permutex2var_pd(v[0], unsafe { _mm512_loadu_epi64(first.as_ptr()) }, v[1]);
            let all = _mm512_permutex2var_pd(low, unsafe { _mm512_loadu_epi64(second.as_ptr()) }, v[2]);
            unsafe { _mm512_storeu_pd(out[c].as_mut_ptr(), all) };
        }
    }

    /// The reverse of `deinterleave3`, with zeros in the lanes whose `kept` mask is zero.
    #[target_feature(enable = "avx512f")]
    #[inline]
    pub unsafe fn interleave3(lanes: &[[f64; W]; 3], kept: &[u64; W], to: *mut f64) {
        // Anded with the masks as loaded: a bit mask folded from them took some fifty scalar
        // instructions a block.
        let mask = unsafe { _mm512_loadu_si512(kept.as_ptr().cast()) };
        let c: [__m512d; 3] = std::array::from_fn(|k| {
            let lane = _mm512_castpd_si512(unsafe { _mm512_loadu_pd(lanes[k].as_ptr()) });
            _mm512_castsi512_pd(_mm512_and_si512(mask, lane))
        });
        // Value 8 g + e of the output is component (8 g + e) mod 3 of lane (8 g + e) / 3.
        for g in 0..3 {
            let mut first = [0i64; 8];
            let mut second = [0i64; 8];
            for e in 0..8 {
                let at = 8 * g + e;
                let (lane, comp) = (at / 3, at % 3);
                // Components 0 and 1 from the first two registers, component 2 from the third.
                first[e] = if comp < 2 { (comp * 8 + lane) as i64 } else { 0 };
                second[e] = if comp < 2 { e as i64 } else { (8 + lane) as i64 };
            }
            let both = _mm512_permutex2var_pd(c[0], unsafe { _mm512_loadu_epi64(first.as_ptr()) }, c[1]);
            let all = _mm512_permutex2var_pd(both, unsafe { _mm512_loadu_epi64(second.as_ptr()) }, c[2]);
            unsafe { _mm512_storeu_pd(to.add(8 * g), all) };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::HertzMindlin;

    /// A reproducible cloud of spheres of unequal radius and mass in a periodic, straining cell,
    /// with every pair closer than 1.2 (touching or not) and random histories.
    type Cloud = (Vec<PointState>, Vec<[u32; 2]>, Vec<Vector3<f64>>, Cell);

    fn cloud() -> Cloud {
        cloud_of(None)
    }

    /// The cloud, with one radius and one mass for every sphere when given.
    fn cloud_of(size: Option<(f64, f64)>) -> Cloud {
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut cell = Cell::periodic(Vector3::new(6.0, 5.0, 7.0));
        cell.strain_rate = Vector3::new(1e-3, -2e-3, 5e-4);
        let states: Vec<PointState> = (0..300)
            .map(|_| PointState {
                position: Vector3::new(6.0 * next(), 5.0 * next(), 7.0 * next()),
                radius: size.map_or(0.45 + 0.15 * next(), |s| s.0),
                velocity: Vector3::new(next() - 0.5, next() - 0.5, next() - 0.5),
                mass: size.map_or(1.0 + next(), |s| s.1),
            })
            .collect();
        let mut pairs = Vec::new();
        for i in 0..states.len() {
            for j in i + 1..states.len() {
                if cell.branch(&states[i].position, &states[j].position).norm() < 1.2 {
                    pairs.push([i as u32, j as u32]);
                }
            }
        }
        let history = pairs
            .iter()
            .map(|_| Vector3::new(next() - 0.5, next() - 0.5, next() - 0.5) * 1e-3 * next())
            .collect();
        (states, pairs, history, cell)
    }

    type Emitted = Vec<(usize, Option<[f64; 9]>)>;

    type Version = fn(
        &Inputs<HertzMindlin>,
        &[[u32; 2]],
        &mut [Vector3<f64>],
        &mut [PairOut],
        &mut Emitted,
    ) -> ChunkSums;

    fn run(version: Version) -> (ChunkSums, Vec<Vector3<f64>>, Emitted) {
        let (states, pairs, mut history, cell) = cloud();
        let spins: Vec<Vector3<f64>> = states.iter().map(|s| s.velocity * 0.3).collect();
        let law = HertzMindlin::new(3e4, 1.2e4, -0.3, 0.4);
        let inputs = Inputs {
            law: &law,
            frame: Frame::new(Some(&cell)),
            states: &states,
            spins: &spins,
            common_radius: None,
            common_effective: None,
            dt: 1e-2,
            count_sliding: true,
        };
        let mut out = vec![PairOut::default(); pairs.len()];
        let mut emitted = Vec::new();
        // An odd count, so the last block is partial.
        assert!(pairs.len() % W != 0, "{} pairs", pairs.len());
        let sums = version(&inputs, &pairs, &mut history, &mut out, &mut emitted);
        (sums, history, emitted)
    }

    fn emit_into(emitted: &mut Emitted) -> impl FnMut(usize, Option<PairContact>) + '_ {
        |k, c| {
            let flat = c.map(|c| {
                let (f, t) = (c.force, c.torque);
                [f.x, f.y, f.z, t[0].x, t[0].y, t[0].z, t[1].x, t[1].y, t[1].z]
            });
            emitted.push((k, flat));
        }
    }

    fn bits(sums: &ChunkSums, history: &[Vector3<f64>], emitted: &Emitted) -> Vec<u64> {
        let mut all: Vec<f64> = sums
            .0
            .iter()
            .chain(sums.1.iter().flat_map(|m| m.iter()))
            .copied()
            .collect();
        all.push(sums.2 .0);
        all.push(sums.2 .1 as f64);
        all.push(sums.3 as f64);
        all.extend(history.iter().flat_map(|h| h.iter().copied()));
        for (k, c) in emitted {
            all.push(*k as f64);
            all.extend(c.iter().flatten());
        }
        all.iter().map(|v| v.to_bits()).collect()
    }

    /// With one radius and one mass for all, the worst overlap is kept as a running deepest
    /// overlap and R*, m* are taken once: the same ratio, to the bit, and past the health limit
    /// the same particle, as the general path; below the limit nothing is named, and every
    /// force, sum and history has the general path's bits.
    #[test]
    fn a_common_size_gives_the_bits_of_the_general_path() {
        let (radius, mass) = (0.5, 1.3);
        let (states, pairs, history, cell) = cloud_of(Some((radius, mass)));
        let spins: Vec<Vector3<f64>> = states.iter().map(|s| s.velocity * 0.3).collect();
        let law = HertzMindlin::new(3e4, 1.2e4, -0.3, 0.4);
        let go = |common_radius: Option<f64>, pairs: &[[u32; 2]]| {
            let inputs = Inputs {
                law: &law,
                frame: Frame::new(Some(&cell)),
                states: &states,
                spins: &spins,
                common_radius,
                common_effective: common_radius.map(|r| effective(r, r, mass, mass)),
                dt: 1e-2,
                count_sliding: true,
            };
            let mut history = history[..pairs.len()].to_vec();
            let mut out = vec![PairOut::default(); pairs.len()];
            let mut emitted = Vec::new();
            let sums = run_chunk::<_, _, false, true, true>(
                &inputs,
                pairs,
                &mut history,
                &mut out,
                emit_into(&mut emitted),
            );
            (sums, history, emitted)
        };
        let (general, common) = (go(None, &pairs), go(Some(radius), &pairs));
        let ratio = general.0 .2 .0;
        assert!(
            ratio > MAX_OVERLAP_RATIO,
            "the cloud's worst overlap ratio is {ratio}"
        );
        assert_eq!(
            common.0 .2, general.0 .2,
            "past the limit: the same ratio and particle"
        );
        let mut named = general.0;
        named.2 = common.0 .2;
        assert!(bits(&named, &general.1, &general.2) == bits(&common.0, &common.1, &common.2));
        // Only pairs short of the limit: the same ratio; the particle is not sought.
        let shallow: Vec<[u32; 2]> = pairs
            .iter()
            .zip(&general.2)
            .filter(|(&[i, j], _)| {
                let d = cell
                    .branch(&states[i as usize].position, &states[j as usize].position)
                    .norm();
                2.0 * radius - d < 0.5 * MAX_OVERLAP_RATIO * radius
            })
            .map(|(p, _)| *p)
            .collect();
        let (general, common) = (go(None, &shallow), go(Some(radius), &shallow));
        assert!(general.0 .2 .0 > 0.0 && general.0 .2 .0 < MAX_OVERLAP_RATIO);
        assert_eq!(common.0 .2 .0.to_bits(), general.0 .2 .0.to_bits());
    }

    /// The lane loaders and the per-instruction-set builds only move data and round every
    /// operation the same way: the same bits from each.
    #[test]
    fn every_build_gives_the_same_bits() {
        let scalar =
            run(|i, p, h, o, e| chunk::<_, _, _, false, true, true>(Scalar, i, p, h, o, emit_into(e)));
        let reference = bits(&scalar.0, &scalar.1, &scalar.2);
        let touching = scalar.2.iter().filter(|(_, c)| c.is_some()).count();
        assert!(
            touching > 100 && touching < scalar.2.len() - 100,
            "{touching} of {}",
            scalar.2.len()
        );
        #[cfg(target_arch = "x86_64")]
        {
            let mut compared = 0;
            if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
                // SAFETY: just detected.
                let avx2 = run(|i, p, h, o, e| unsafe {
                    chunk_avx2::<_, _, false, true, true>(i, p, h, o, emit_into(e))
                });
                assert!(
                    bits(&avx2.0, &avx2.1, &avx2.2) == reference,
                    "AVX2 differs from the baseline"
                );
                compared += 1;
            }
            if std::arch::is_x86_feature_detected!("avx512f") {
                // SAFETY: just detected.
                let avx512 = run(|i, p, h, o, e| unsafe {
                    chunk_avx512::<_, _, false, true, true>(i, p, h, o, emit_into(e))
                });
                assert!(
                    bits(&avx512.0, &avx512.1, &avx512.2) == reference,
                    "AVX-512 differs from the baseline"
                );
                compared += 1;
            }
            if compared < 2 {
                eprintln!("note: this CPU lacks AVX2 or AVX-512; {compared} of 2 builds compared");
            }
        }
    }
}
