//! Verlet neighbour list with a skin, built from a cell list in the periodic box (or by direct
//! search without one), keeping each pair's tangential history across rebuilds.

use super::cell::Cell;
use super::integrate::PARALLEL_MIN;
use super::team::{Par, Slots};
use nalgebra::Vector3;

/// Particles per block of the pair loop, at least. The pairs inside one block add straight into
/// its particles, so blocks run in parallel without a conflict, and only the pairs between blocks
/// go through per-pair slots. The size follows the sample, never the thread count.
pub const BLOCK: usize = 4096;

/// Blocks a large sample is cut into: enough for a few threads each (the runs of cross pairs fill
/// in between), few enough that a block spans several layers of a lattice whose layers are
/// thousands of spheres wide (with 4,096-sphere blocks, 432,000 spheres of 3,600 per layer had
/// most pairs across blocks, each through two slots).
const BLOCKS: usize = 32;

/// Samples up to this size are one block: their pair loop is too short to share out.
pub const ONE_BLOCK: usize = 1024;

/// Blocks a sample below `PARALLEL_MIN` is cut into, so that its pair loop (most of its step) runs
/// on a few threads while its per-particle passes stay on one (a 3,200-sphere column as one
/// 4,096-sphere block kept a second core idle for the ten minutes of its run).
const SMALL_BLOCKS: usize = 4;

/// Particles per block for a sample of `n`. Below `PARALLEL_MIN`: the whole sample up to
/// `ONE_BLOCK`, else a quarter of it in whole cache lines of forces. From `PARALLEL_MIN`: `BLOCK`,
/// or `n / BLOCKS` rounded up to whole pieces of the per-particle passes (so that a thread's
/// blocks and its pieces are the same particles).
pub fn block_size(n: usize) -> usize {
    const PIECE: usize = PARALLEL_MIN / 4;
    if n <= ONE_BLOCK {
        ONE_BLOCK
    } else if n < PARALLEL_MIN {
        n.div_ceil(SMALL_BLOCKS).next_multiple_of(64)
    } else {
        n.div_ceil(BLOCKS).next_multiple_of(PIECE).max(BLOCK)
    }
}

/// Pairs (i < j) closer than r_i + r_j + skin when the list was built. Ordered block by block
/// (pairs with both particles in block b, sorted by (i, j)), then the pairs across blocks, sorted.
/// Each particle's force then sums its pairs in one order whatever the number of threads.
#[derive(Clone, Debug, Default)]
pub struct NeighborList {
    pub skin: f64,
    pub pairs: Vec<[u32; 2]>,
    pub history: Vec<Vector3<f64>>,
    /// `pairs[interior[b]..interior[b + 1]]` lie inside block b; `pairs[cross_start()..]` across.
    pub interior: Vec<usize>,
    /// Particles per block (`block_size` of the sample when the list was built).
    pub block: usize,
    /// Particle p's cross pairs own the slots `offsets[p]..offsets[p + 1]`, one per pair in list
    /// order: the slots are in particle order, so the second pass streams them.
    pub offsets: Vec<u32>,
    /// For cross pair k (counted from `cross_start`), the slots of its i and of its j: a
    /// permutation of `0..2 × cross pairs`, so that the pair loop's writes from any thread never
    /// meet. Written by `build` alone.
    pub(super) slots: Vec<[u32; 2]>,
    reference: Vec<Vector3<f64>>,
    reference_lengths: Vector3<f64>,
    built: bool,
    pub builds: u64,
    /// Wall-clock seconds spent in `build`, summed over the builds.
    pub build_seconds: f64,
}

impl NeighborList {
    /// Particle p's cross-pair slots (see `offsets`); none before a list is built.
    #[inline(always)]
    pub fn cross_slots(&self, p: usize) -> std::ops::Range<usize> {
        if self.offsets.is_empty() {
            return 0..0;
        }
        self.offsets[p] as usize..self.offsets[p + 1] as usize
    }

    /// Index of the first pair across blocks.
    pub fn cross_start(&self) -> usize {
        self.interior.last().copied().unwrap_or(0)
    }

    pub fn new(skin: f64) -> Self {
        NeighborList {
            skin,
            ..Default::default()
        }
    }

    /// Whether some pair may have come within contact range since the last build: twice the largest
    /// non-affine displacement plus the affine change of the longest branch must stay under the skin.
    pub fn needs_rebuild(&self, positions: &[Vector3<f64>], max_radius: f64, cell: Option<&Cell>) -> bool {
        self.needs_rebuild_on(Par::Rayon, positions, max_radius, cell)
    }

    /// `needs_rebuild`, spread over the threads by `par`.
    pub(super) fn needs_rebuild_on(
        &self,
        par: Par,
        positions: &[Vector3<f64>],
        max_radius: f64,
        cell: Option<&Cell>,
    ) -> bool {
        let Some(reference) = self.reference_for(positions.len()) else {
            return true;
        };
        let (stretch, scale) = self.stretch(cell);
        let moved = |(x, x0): (&Vector3<f64>, &Vector3<f64>)| Self::moved(x, x0, &scale, cell);
        // A maximum is exact in any order, so the parallel one is the same.
        let worst = if positions.len() >= PARALLEL_MIN && par.is_parallel() {
            const PIECE: usize = PARALLEL_MIN / 4;
            let count = positions.len().div_ceil(PIECE);
            let worst = Slots::new(count);
            par.for_each(count, &|k| {
                let range = k * PIECE..((k + 1) * PIECE).min(positions.len());
                let piece = positions[range.clone()].iter().zip(&reference[range]);
                worst.set(k, piece.map(moved).fold(0.0, f64::max));
            });
            worst.into_ordered().fold(0.0, f64::max)
        } else {
            positions
                .iter()
                .zip(&self.reference)
                .map(moved)
                .fold(0.0, f64::max)
        };
        self.beyond_skin(worst, stretch, max_radius)
    }

    /// The positions at the last build, if the list was built for `n` particles.
    pub(super) fn reference_for(&self, n: usize) -> Option<&[Vector3<f64>]> {
        (self.built && self.reference.len() == n).then_some(&self.reference[..])
    }

    /// How far the cell has stretched along its most stretched axis since the build, and the
    /// scale that maps a position at the build into today's cell.
    pub(super) fn stretch(&self, cell: Option<&Cell>) -> (f64, Vector3<f64>) {
        match cell {
            Some(c) => {
                let ratio = c.lengths.component_div(&self.reference_lengths);
                let stretch = ratio.iter().map(|r| (r - 1.0).abs()).fold(0.0, f64::max);
                (stretch, ratio)
            }
            None => (0.0, Vector3::repeat(1.0)),
        }
    }

    /// The squared non-affine displacement of a particle now at `x` that was at `x0` at the build.
    #[inline(always)]
    pub(super) fn moved(
        x: &Vector3<f64>,
        x0: &Vector3<f64>,
        scale: &Vector3<f64>,
        cell: Option<&Cell>,
    ) -> f64 {
        let mapped = x0.component_mul(scale);
        let d = match cell {
            Some(c) => c.branch(x, &mapped),
            None => x - mapped,
        };
        d.norm_squared()
    }

    /// Whether the largest squared displacement `worst` and the stretch may have brought a pair
    /// within contact range.
    pub(super) fn beyond_skin(&self, worst: f64, stretch: f64, max_radius: f64) -> bool {
        2.0 * worst.sqrt() + stretch * (2.0 * max_radius + self.skin) > self.skin
    }

    /// Rebuilds the list; pairs still listed keep their history.
    pub fn build(&mut self, positions: &[Vector3<f64>], radii: &[f64], cell: Option<&Cell>) {
        let clock = std::time::Instant::now();
        let n = positions.len();
        let max_radius = radii.iter().copied().fold(0.0, f64::max);
        let reach = 2.0 * max_radius + self.skin;
        // A rebuild finds about as many pairs as the last: no doublings of a vector that large.
        let mut pairs: Vec<[u32; 2]> = Vec::with_capacity(self.pairs.len() + self.pairs.len() / 16);
        let mut consider = |i: usize, j: usize| {
            let (a, b) = if i < j { (i, j) } else { (j, i) };
            let d = match cell {
                Some(c) => c.branch(&positions[a], &positions[b]),
                None => positions[a] - positions[b],
            };
            let limit = radii[a] + radii[b] + self.skin;
            if d.norm_squared() < limit * limit {
                pairs.push([a as u32, b as u32]);
            }
        };
        match cell {
            Some(c) if n > 64 => {
                let bins = bin_counts(c, reach);
                let total = bins[0] * bins[1] * bins[2];
                let index = |x: &Vector3<f64>| -> [usize; 3] {
                    let mut b = [0usize; 3];
                    for k in 0..3 {
                        let f = (x[k] / c.lengths[k] * bins[k] as f64).floor();
                        b[k] = (f.max(0.0) as usize).min(bins[k] - 1);
                    }
                    b
                };
                let flat = |b: [usize; 3]| (b[2] * bins[1] + b[1]) * bins[0] + b[0];
                let mut heads = vec![usize::MAX; total];
                let mut next = vec![usize::MAX; n];
                for (i, x) in positions.iter().enumerate() {
                    let f = flat(index(x));
                    next[i] = heads[f];
                    heads[f] = i;
                }
                let mut around: Vec<usize> = Vec::with_capacity(27);
                for (i, x) in positions.iter().enumerate() {
                    let b = index(x);
                    around.clear();
                    for dz in -1i64..=1 {
                        for dy in -1i64..=1 {
                            for dx in -1i64..=1 {
                                let mut nb = [0usize; 3];
                                let mut inside = true;
                                for (k, off) in [dx, dy, dz].into_iter().enumerate() {
                                    let m = bins[k] as i64;
                                    let v = b[k] as i64 + off;
                                    if c.periodic[k] {
                                        nb[k] = v.rem_euclid(m) as usize;
                                    } else if (0..m).contains(&v) {
                                        nb[k] = v as usize;
                                    } else {
                                        inside = false;
                                    }
                                }
                                let f = flat(nb);
                                if inside && !around.contains(&f) {
                                    around.push(f);
                                }
                            }
                        }
                    }
                    for &f in &around {
                        let mut j = heads[f];
                        while j != usize::MAX {
                            if j > i {
                                consider(i, j);
                            }
                            j = next[j];
                        }
                    }
                }
            }
            _ => {
                for i in 0..n {
                    for j in i + 1..n {
                        consider(i, j);
                    }
                }
            }
        }
        // Block order: by block (cross pairs last), then by (i, j); sorted in place, since the list
        // is the largest thing the engine holds after the histories.
        let block = block_size(n);
        let blocks = n.div_ceil(block).max(1);
        let block_of = |p: &[u32; 2]| {
            let (a, b) = (p[0] as usize / block, p[1] as usize / block);
            if a == b {
                a
            } else {
                blocks
            }
        };
        pairs.sort_unstable_by_key(|p| (block_of(p), *p));
        pairs.shrink_to_fit();
        let ordered = pairs;
        let mut counts = vec![0usize; blocks + 2];
        for p in &ordered {
            counts[block_of(p) + 1] += 1;
        }
        for b in 0..=blocks {
            counts[b + 1] += counts[b];
        }
        // Carry the history of pairs that stay listed: the old list is in its own block order.
        let (old_block, old_blocks) = (self.block.max(1), self.interior.len().saturating_sub(1));
        let old_key = |p: &[u32; 2]| {
            let (a, b) = (p[0] as usize / old_block, p[1] as usize / old_block);
            (if a == b { a } else { old_blocks }, *p)
        };
        let history: Vec<Vector3<f64>> = ordered
            .iter()
            .map(|p| match self.pairs.binary_search_by_key(&old_key(p), old_key) {
                Ok(at) => self.history[at],
                Err(_) => Vector3::zeros(),
            })
            .collect();
        // Each particle's slots of its cross pairs, in list order.
        let cross_start = counts[blocks];
        let cross = &ordered[cross_start..];
        // Slots are counted in u32: a wrap would give two pairs one slot.
        assert!(
            2 * cross.len() <= u32::MAX as usize,
            "too many pairs across blocks"
        );
        let mut offsets = vec![0u32; n + 1];
        for p in cross {
            offsets[p[0] as usize + 1] += 1;
            offsets[p[1] as usize + 1] += 1;
        }
        for i in 0..n {
            offsets[i + 1] += offsets[i];
        }
        let mut next = offsets.clone();
        let slots: Vec<[u32; 2]> = cross
            .iter()
            .map(|p| {
                p.map(|owner| {
                    let slot = next[owner as usize];
                    next[owner as usize] += 1;
                    slot
                })
            })
            .collect();
        counts.truncate(blocks + 1);
        self.block = block;
        self.pairs = ordered;
        self.history = history;
        self.interior = counts;
        self.offsets = offsets;
        self.slots = slots;
        self.reference = positions.to_vec();
        self.reference_lengths = cell.map(|c| c.lengths).unwrap_or_else(|| Vector3::repeat(1.0));
        self.built = true;
        self.builds += 1;
        self.build_seconds += clock.elapsed().as_secs_f64();
    }
}

/// Bins per axis, each at least `reach` wide; a periodic axis with fewer than three bins is one bin
/// (the neighbour bins would alias onto each other).
fn bin_counts(cell: &Cell, reach: f64) -> [usize; 3] {
    // Capped: a cell that has run away must not ask for more bins than memory holds.
    std::array::from_fn(|k| {
        let m = ((cell.lengths[k] / reach).floor().max(0.0) as usize).min(1 << 10);
        if m >= 3 {
            m
        } else {
            1
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A jittered simple cubic arrangement in a periodic box.
    fn scatter(n: usize, spacing: f64) -> (Vec<Vector3<f64>>, Cell) {
        let mut positions = Vec::new();
        let mut seed = 12345u64;
        let mut rand = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for z in 0..n {
            for y in 0..n {
                for x in 0..n {
                    let jitter = Vector3::new(rand(), rand(), rand()) * 0.3 * spacing;
                    positions.push(Vector3::new(x as f64, y as f64, z as f64) * spacing + jitter);
                }
            }
        }
        let l = n as f64 * spacing;
        let mut cell = Cell::periodic(Vector3::repeat(l));
        for x in positions.iter_mut() {
            cell.wrap(x);
        }
        cell.lengths.z *= 1.0;
        (positions, cell)
    }

    #[test]
    fn cell_list_finds_exactly_the_direct_search_pairs() {
        let (positions, cell) = scatter(7, 1.0);
        let radii = vec![0.5; positions.len()];
        let mut fast = NeighborList::new(0.2);
        fast.build(&positions, &radii, Some(&cell));
        let mut direct = NeighborList::new(0.2);
        let mut expected = Vec::new();
        for i in 0..positions.len() {
            for j in i + 1..positions.len() {
                if cell.branch(&positions[i], &positions[j]).norm() < 1.2 {
                    expected.push([i as u32, j as u32]);
                }
            }
        }
        direct.pairs.clone_from(&expected);
        assert!(positions.len() > 64);
        assert_eq!(fast.pairs, expected);
        assert!(fast.slots.is_empty(), "one block: no pair goes across");
    }

    #[test]
    fn large_samples_are_cut_into_blocks_of_whole_pieces() {
        assert_eq!(block_size(10), ONE_BLOCK);
        assert_eq!(block_size(ONE_BLOCK), ONE_BLOCK);
        assert_eq!(block_size(3_200), 832);
        assert_eq!(block_size(PARALLEL_MIN - 1), 2_048);
        assert_eq!(block_size(PARALLEL_MIN), BLOCK);
        assert_eq!(block_size(16_000), BLOCK);
        assert_eq!(block_size(32 * BLOCK), BLOCK);
        assert_eq!(block_size(432_000), 14_336);
        for n in [131_073, 432_000, 1_000_000, 10_000_000] {
            let b = block_size(n);
            assert!(
                b.is_multiple_of(PARALLEL_MIN / 4) && n.div_ceil(b) <= BLOCKS,
                "{n}: {b}"
            );
        }
    }

    #[test]
    fn pairs_are_ordered_block_by_block_then_across() {
        let (positions, cell) = scatter(17, 1.0);
        let radii = vec![0.5; positions.len()];
        assert!(positions.len() > ONE_BLOCK);
        let mut list = NeighborList::new(0.2);
        list.build(&positions, &radii, Some(&cell));
        let block = list.block;
        assert_eq!(block, block_size(positions.len()));
        let blocks = positions.len().div_ceil(block);
        assert_eq!(list.interior.len(), blocks + 1);
        for b in 0..blocks {
            let inside = &list.pairs[list.interior[b]..list.interior[b + 1]];
            assert!(inside.windows(2).all(|w| w[0] < w[1]));
            assert!(inside
                .iter()
                .all(|p| p[0] as usize / block == b && p[1] as usize / block == b));
        }
        let cross = &list.pairs[list.cross_start()..];
        assert!(!cross.is_empty());
        assert!(cross.windows(2).all(|w| w[0] < w[1]));
        assert!(cross
            .iter()
            .all(|p| p[0] as usize / block != p[1] as usize / block));
        // Each slot once, each particle's in list order.
        assert_eq!(list.slots.len(), cross.len());
        let mut owner = vec![usize::MAX; 2 * cross.len()];
        for (k, (p, s)) in cross.iter().zip(&list.slots).enumerate() {
            for side in 0..2 {
                let at = s[side] as usize;
                assert_eq!(owner[at], usize::MAX, "slot {at} taken twice");
                owner[at] = k;
                assert!(list.cross_slots(p[side] as usize).contains(&at));
            }
        }
        assert_eq!(list.offsets[positions.len()] as usize, 2 * cross.len());
        let mut most = 0;
        for p in 0..positions.len() {
            let mine = &owner[list.cross_slots(p)];
            assert!(
                mine.iter().all(|&k| cross[k].contains(&(p as u32))),
                "particle {p}"
            );
            assert!(mine.windows(2).all(|w| w[0] < w[1]), "particle {p}: {mine:?}");
            most = most.max(mine.len());
        }
        assert!(most >= 2, "some particle has several pairs across blocks");
        let mut all = list.pairs.clone();
        all.sort_unstable();
        let mut direct = Vec::new();
        for i in 0..positions.len() {
            for j in i + 1..positions.len() {
                if cell.branch(&positions[i], &positions[j]).norm() < 1.2 {
                    direct.push([i as u32, j as u32]);
                }
            }
        }
        assert_eq!(all, direct);
    }

    #[test]
    fn history_survives_a_rebuild() {
        let (positions, cell) = scatter(5, 1.0);
        let radii = vec![0.5; positions.len()];
        let mut list = NeighborList::new(0.2);
        list.build(&positions, &radii, Some(&cell));
        list.history[3] = Vector3::new(1.0, 2.0, 3.0);
        let kept = list.pairs[3];
        list.build(&positions, &radii, Some(&cell));
        let k = list.pairs.iter().position(|p| *p == kept).unwrap();
        assert_eq!(list.history[k], Vector3::new(1.0, 2.0, 3.0));
        assert!(!list.needs_rebuild(&positions, 0.5, Some(&cell)));
    }
}
