//! The pair loop: the forces of every listed pair, `W` pairs at a time. Each step of the contact
//! computation is a loop over the lanes without branches, which the compiler turns into vector
//! instructions; on x86-64 the loop is compiled again for AVX2 and for AVX-512 and the widest the
//! CPU has is picked at run time (AVX-512 measured 12–20 % faster than AVX2 on Zen 4). Lanes never
//! mix and the compiler never contracts or reorders floating-point operations, so every version
//! gives the same bits, and so does the
//! one-contact `resolve` the walls use.

// Lane loops index several arrays by the lane: that is what turns them into vector instructions.
#![allow(clippy::needless_range_loop)]

use nalgebra::{Matrix3, Vector3};

use super::cell::Cell;
use super::contact::{resolve_lanes, ContactLaw, Lanes};
use super::world::{PairOut, PointState};

/// Pairs per block.
pub const W: usize = 8;

/// What one chunk of pairs adds up: virial, affine stiffness, worst overlap (ratio, particle).
pub type ChunkSums = (Matrix3<f64>, Matrix3<f64>, (f64, usize));

/// The periodic frame as the pair loop reads it: a non-periodic axis (or no cell) has infinite
/// length and no strain rate, so the minimum-image test never fires on it.
#[derive(Clone, Copy, Debug)]
pub struct Frame {
    length: [f64; 3],
    half: [f64; 3],
    rate: [f64; 3],
}

impl Frame {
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
    pub dt: f64,
}

/// What one touching pair gives its particles: the force on i (j gets the opposite) and the
/// torques on i and on j (zero when rotations are blocked).
#[derive(Clone, Copy, Debug)]
pub struct PairContact {
    pub force: Vector3<f64>,
    pub torque: [Vector3<f64>; 2],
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
    chunk::<L, F, BLOCKED, DIAG, STIFF>(inputs, pairs, history, out, emit)
}

/// `chunk` compiled for one instruction set: the same code, so the same bits.
macro_rules! chunk_for {
    ($name:ident, $feature:literal) => {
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
            chunk::<L, F, BLOCKED, DIAG, STIFF>(inputs, pairs, history, out, emit)
        }
    };
}

chunk_for!(chunk_avx512, "avx512f");
chunk_for!(chunk_avx2, "avx2");

/// Lane-wise sums of a chunk, reduced lane by lane at its end.
struct Sums {
    virial: [[f64; W]; 9],
    stiffness: [[f64; W]; 6],
    worst: [f64; W],
    worst_particle: [usize; W],
}

#[inline(always)]
fn chunk<L, F, const BLOCKED: bool, const DIAG: bool, const STIFF: bool>(
    inputs: &Inputs<L>,
    pairs: &[[u32; 2]],
    history: &mut [Vector3<f64>],
    out: &mut [PairOut],
    mut emit: F,
) -> ChunkSums
where
    L: ContactLaw,
    F: FnMut(usize, Option<PairContact>),
{
    let mut sums = Sums {
        virial: [[0.0; W]; 9],
        stiffness: [[0.0; W]; 6],
        worst: [0.0; W],
        worst_particle: [0; W],
    };
    let mut start = 0;
    while start < pairs.len() {
        let count = (pairs.len() - start).min(W);
        block::<L, F, BLOCKED, DIAG, STIFF>(inputs, pairs, history, out, start, count, &mut sums, &mut emit);
        start += count;
    }
    let mut virial = Matrix3::zeros();
    let mut stiffness = Matrix3::zeros();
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
            }
        }
        if sums.worst[l] > worst.0 {
            worst = (sums.worst[l], sums.worst_particle[l]);
        }
    }
    if STIFF {
        for &(a, b) in &SYMMETRIC[3..] {
            stiffness[(b, a)] = stiffness[(a, b)];
        }
    }
    (virial, stiffness, worst)
}

/// Pairs `start..start + count` (count ≤ W). Lanes past `count` repeat the last pair and are
/// dropped.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn block<L, F, const BLOCKED: bool, const DIAG: bool, const STIFF: bool>(
    inputs: &Inputs<L>,
    pairs: &[[u32; 2]],
    history: &mut [Vector3<f64>],
    out: &mut [PairOut],
    start: usize,
    count: usize,
    sums: &mut Sums,
    emit: &mut F,
) where
    L: ContactLaw,
    F: FnMut(usize, Option<PairContact>),
{
    let frame = &inputs.frame;
    let mut index = [[0usize; 2]; W];
    let mut branch = [[0.0; W]; 3];
    let mut rel = [[0.0; W]; 3];
    let mut ri = [0.0; W];
    let mut rj = [0.0; W];
    let mut mi = [0.0; W];
    let mut mj = [0.0; W];
    let mut h = [[0.0; W]; 3];
    for l in 0..W {
        let k = start + l.min(count - 1);
        let (i, j) = (pairs[k][0] as usize, pairs[k][1] as usize);
        index[l] = [i, j];
        let (a, b) = (&inputs.states[i], &inputs.states[j]);
        for c in 0..3 {
            branch[c][l] = a.position[c] - b.position[c];
            rel[c][l] = a.velocity[c] - b.velocity[c];
            h[c][l] = history[k][c];
        }
        ri[l] = a.radius;
        rj[l] = b.radius;
        mi[l] = a.mass;
        mj[l] = b.mass;
    }
    let mut touching = [false; W];
    let mut dist = [0.0; W];
    let mut geo = Lanes::<W> {
        overlap: [0.0; W],
        normal: [[0.0; W]; 3],
        rel_velocity: [[0.0; W]; 3],
        eff_radius: [0.0; W],
        eff_mass: [0.0; W],
    };
    for l in 0..W {
        // Minimum image (positions are wrapped into the cell, so one shift suffices).
        for c in 0..3 {
            let d = branch[c][l];
            branch[c][l] = if d > frame.half[c] {
                d - frame.length[c]
            } else if d < -frame.half[c] {
                d + frame.length[c]
            } else {
                d
            };
        }
        let reach = ri[l] + rj[l];
        let d2 = branch[0][l] * branch[0][l] + branch[1][l] * branch[1][l] + branch[2][l] * branch[2][l];
        touching[l] = d2 < reach * reach && l < count;
        dist[l] = d2.sqrt();
        // 1/|l|, R* = ri rj / (ri + rj) and m* = mi mj / (mi + mj) from one division (the divider
        // is the contact's bottleneck).
        let mass_sum = mi[l] + mj[l];
        let sums = reach * mass_sum;
        let inv = 1.0 / (dist[l] * sums);
        let inv_dist = sums * inv;
        let inv_sums = dist[l] * inv;
        for c in 0..3 {
            geo.normal[c][l] = branch[c][l] * inv_dist;
            geo.rel_velocity[c][l] = rel[c][l] + frame.rate[c] * branch[c][l];
        }
        geo.overlap[l] = reach - dist[l];
        geo.eff_radius[l] = ri[l] * rj[l] * mass_sum * inv_sums;
        geo.eff_mass[l] = mi[l] * mj[l] * reach * inv_sums;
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
    let f = resolve_lanes(inputs.law, &geo, &mut h, inputs.dt);
    let total: [[f64; W]; 3] = std::array::from_fn(|c| {
        std::array::from_fn(|l| {
            if touching[l] {
                geo.normal[c][l] * f.normal[l] + f.tangential[c][l]
            } else {
                0.0
            }
        })
    });
    for l in 0..W {
        for c in 0..3 {
            h[c][l] = if touching[l] { h[c][l] } else { 0.0 };
        }
        for a in 0..3 {
            for b in 0..3 {
                sums.virial[3 * a + b][l] += total[a][l] * branch[b][l];
            }
        }
        if STIFF {
            // −Σ l² ((k_n − k_t) n_a² n_b² + k_t δ_ab n_a²), as l n_a² per component.
            let n2 = [
                geo.normal[0][l] * geo.normal[0][l] * dist[l],
                geo.normal[1][l] * geo.normal[1][l] * dist[l],
                geo.normal[2][l] * geo.normal[2][l] * dist[l],
            ];
            let (kn, kt) = if touching[l] {
                (f.normal_stiffness[l], f.tangential_stiffness[l])
            } else {
                (0.0, 0.0)
            };
            let cross = kn - kt;
            let s = &mut sums.stiffness;
            s[0][l] += cross * n2[0] * n2[0] + n2[0] * (kt * dist[l]);
            s[1][l] += cross * n2[1] * n2[1] + n2[1] * (kt * dist[l]);
            s[2][l] += cross * n2[2] * n2[2] + n2[2] * (kt * dist[l]);
            s[3][l] += cross * n2[0] * n2[1];
            s[4][l] += cross * n2[0] * n2[2];
            s[5][l] += cross * n2[1] * n2[2];
        }
        let ratio = if touching[l] {
            geo.overlap[l] / ri[l].min(rj[l])
        } else {
            0.0
        };
        let worse = ratio > sums.worst[l];
        sums.worst[l] = if worse { ratio } else { sums.worst[l] };
        sums.worst_particle[l] = if worse {
            index[l][0]
        } else {
            sums.worst_particle[l]
        };
    }
    for l in 0..count {
        let k = start + l;
        history[k] = Vector3::new(h[0][l], h[1][l], h[2][l]);
        if DIAG {
            out[k] = PairOut {
                touching: touching[l],
                overlap: if touching[l] { geo.overlap[l] } else { 0.0 },
                force: Vector3::new(total[0][l], total[1][l], total[2][l]),
                normal_force: if touching[l] { f.normal[l] } else { 0.0 },
                sliding: touching[l] && f.sliding[l],
            };
        }
        if !touching[l] {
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
