//! Verlet neighbour list with a skin, built from a cell list in the periodic box (or by direct
//! search without one), keeping each pair's tangential history across rebuilds.

use nalgebra::Vector3;

use super::cell::Cell;

/// Pairs (i < j) closer than r_i + r_j + skin when the list was built, sorted by (i, j).
#[derive(Clone, Debug, Default)]
pub struct NeighborList {
    pub skin: f64,
    pub pairs: Vec<[u32; 2]>,
    pub history: Vec<Vector3<f64>>,
    /// For particle p, `entries[offsets[p]..offsets[p+1]]` lists 2 × pair + (0 if p is the pair's i,
    /// 1 if its j), in pair order: force sums run in a fixed order, whatever the thread count.
    pub offsets: Vec<u32>,
    pub entries: Vec<u32>,
    reference: Vec<Vector3<f64>>,
    reference_lengths: Vector3<f64>,
    built: bool,
    pub builds: u64,
}

impl NeighborList {
    pub fn new(skin: f64) -> Self {
        NeighborList {
            skin,
            ..Default::default()
        }
    }

    /// Whether some pair may have come within contact range since the last build: twice the largest
    /// non-affine displacement plus the affine change of the longest branch must stay under the skin.
    pub fn needs_rebuild(&self, positions: &[Vector3<f64>], max_radius: f64, cell: Option<&Cell>) -> bool {
        if !self.built || positions.len() != self.reference.len() {
            return true;
        }
        let (stretch, scale) = match cell {
            Some(c) => {
                let ratio = c.lengths.component_div(&self.reference_lengths);
                let stretch = ratio.iter().map(|r| (r - 1.0).abs()).fold(0.0, f64::max);
                (stretch, ratio)
            }
            None => (0.0, Vector3::repeat(1.0)),
        };
        let mut worst = 0.0f64;
        for (x, x0) in positions.iter().zip(&self.reference) {
            let mapped = x0.component_mul(&scale);
            let d = match cell {
                Some(c) => c.branch(x, &mapped),
                None => x - mapped,
            };
            worst = worst.max(d.norm_squared());
        }
        2.0 * worst.sqrt() + stretch * (2.0 * max_radius + self.skin) > self.skin
    }

    /// Rebuilds the list; pairs still listed keep their history.
    pub fn build(&mut self, positions: &[Vector3<f64>], radii: &[f64], cell: Option<&Cell>) {
        let n = positions.len();
        let max_radius = radii.iter().copied().fold(0.0, f64::max);
        let reach = 2.0 * max_radius + self.skin;
        let mut pairs: Vec<[u32; 2]> = Vec::new();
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
        pairs.sort_unstable();
        // Carry the history of pairs that stay listed (both lists are sorted).
        let mut history = vec![Vector3::zeros(); pairs.len()];
        let mut k = 0;
        for (p, h) in pairs.iter().zip(history.iter_mut()) {
            while k < self.pairs.len() && self.pairs[k] < *p {
                k += 1;
            }
            if k < self.pairs.len() && self.pairs[k] == *p {
                *h = self.history[k];
            }
        }
        // Per-particle entry lists, in pair order.
        let mut counts = vec![0u32; n + 1];
        for p in &pairs {
            counts[p[0] as usize + 1] += 1;
            counts[p[1] as usize + 1] += 1;
        }
        for i in 0..n {
            counts[i + 1] += counts[i];
        }
        let mut fill = counts.clone();
        let mut entries = vec![0u32; 2 * pairs.len()];
        for (k, p) in pairs.iter().enumerate() {
            for (side, &owner) in p.iter().enumerate() {
                let owner = owner as usize;
                entries[fill[owner] as usize] = 2 * k as u32 + side as u32;
                fill[owner] += 1;
            }
        }
        self.pairs = pairs;
        self.history = history;
        self.offsets = counts;
        self.entries = entries;
        self.reference = positions.to_vec();
        self.reference_lengths = cell.map(|c| c.lengths).unwrap_or_else(|| Vector3::repeat(1.0));
        self.built = true;
        self.builds += 1;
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
        assert_eq!(fast.entries.len(), 2 * expected.len());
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
