//! What a run will cost, stated from the spec before anything runs: work (particle-steps),
//! samples kept, peak memory and a time estimate; and the limits beyond which a run is refused
//! unless the user says it is meant (`--allow-long`).

use std::fmt;

/// Planned work and memory of one case.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// Particle-steps over all runs (the incline's transition search at its worst-case length).
    pub particle_steps: f64,
    /// The largest single run's particle-steps.
    pub largest_run: f64,
    /// Blocks the largest run's pair loop is cut into: the threads it can share its steps with
    /// (1 for a run of up to `ONE_BLOCK` particles, or of one body).
    pub largest_shares: usize,
    /// Runs, of which up to one per thread at a time.
    pub runs: usize,
    /// Samples kept over all runs (rows × columns).
    pub samples: f64,
    /// Peak memory (bytes) with one run per thread alive at once.
    pub peak_bytes: f64,
    /// Measured engine speed this estimate uses, particle-steps per second on one thread.
    pub rate: f64,
    /// The fields that set the work and the memory, for the message of a refusal.
    pub work_fields: &'static str,
    pub memory_fields: &'static str,
}

/// Beyond this many particle-steps a case is refused without `--allow-long`: about three hours on
/// one core of the machines the README's benchmarks were measured on.
pub const MAX_PARTICLE_STEPS: f64 = 1e11;
/// Beyond this many samples (values kept in series) a case is refused without `--allow-long`:
/// about 300 MB of CSV (1.26e8 samples were measured to write 3.5 GB).
pub const MAX_SAMPLES: f64 = 1e7;
/// Beyond this estimated time a case is refused without `--allow-long`, whatever its
/// particle-steps (large lattices run slower per sphere).
pub const MAX_SECONDS: f64 = 3.0 * 3600.0;
/// A case estimated to take longer than this gets a warning with its estimate.
pub const WARN_SECONDS: f64 = 300.0;
/// Bytes of engine state per sphere of an FCC lattice (particles, contacts, neighbour list), measured
/// as peak RSS over particles at 8,000 to 432,000 spheres (0.95 to 1.17 kB), with a margin.
pub const BYTES_PER_PARTICLE: f64 = 1200.0;
/// The process without any case: binary, thread stacks, report buffers.
pub const BASE_BYTES: f64 = 16e6;
/// Bytes per kept sample: the f64 itself and its CSV text (`{:e}` and a comma, measured 28).
pub const BYTES_PER_SAMPLE: f64 = 8.0 + 28.0;

/// One thread's speed on a single body against a wall (steps per second), measured with
/// `bench incline` (3.2e7 on the EPYC Zen 3 with the axis walls, 2.8e7 before), rounded down to
/// cover slower machines.
pub const INCLINE_RATE: f64 = 2.4e7;

/// One thread's speed on an FCC lattice of `particles` spheres (particle-steps per second): the
/// `bench fcc` figures of the README's machines for the pair loop's instruction set (1.25e7 with
/// AVX-512, 6.6e6 with AVX2; the portable build is taken at half the AVX2 one), falling past 20,000
/// spheres as the state outgrows the caches (measured 8.9e6 at 54,000 and 3.75e6 at 432,000).
pub fn fcc_rate(particles: f64) -> f64 {
    let base = match crate::engine::pairs::instruction_set() {
        "avx512" => 1.2e7,
        "avx2" => 6.6e6,
        _ => 3.3e6,
    };
    base * (2e4 / particles.max(1.0)).powf(0.32).min(1.0)
}

/// Speed of two threads sharing one run's pair loop against one thread: 1.79–1.91 measured with
/// `bench fcc` at 16,000 spheres on the README's machines, taken low.
pub const SHARED_SPEEDUP: f64 = 1.8;

impl Plan {
    /// Estimated wall-clock seconds on `threads` threads, runs side by side.
    pub fn seconds(&self, threads: usize) -> f64 {
        let threads = threads.max(1);
        let runs = self.runs.max(1);
        let run = self.particle_steps / runs as f64 / self.rate;
        if self.largest_shares > 1 && threads > 1 {
            // Runs go one per thread in whole rounds; the runs left over give their blocks to the
            // idle threads, at the measured speed-up, as does a largest run beyond the average.
            let spread = |t: usize| {
                if t > 1 {
                    t as f64 * SHARED_SPEEDUP / 2.0
                } else {
                    1.0
                }
            };
            let (rounds, left) = (runs / threads, runs % threads);
            let tail = left as f64 * run / spread(threads);
            let shares = threads.min(self.largest_shares);
            return (rounds as f64 * run + tail).max(self.largest_run / self.rate / spread(shares));
        }
        // Runs go one per thread, in rounds; the case cannot finish before its largest run.
        let rounds = runs.div_ceil(threads) as f64;
        (run * rounds).max(self.largest_run / self.rate)
    }
}

/// Seconds, minutes or hours in a few characters.
pub fn duration(seconds: f64) -> String {
    if seconds < 1.0 {
        "< 1 s".into()
    } else if seconds < 90.0 {
        format!("{seconds:.0} s")
    } else if seconds < 5400.0 {
        format!("{:.0} min", seconds / 60.0)
    } else if seconds < 3.0 * 86400.0 {
        format!("{:.1} h", seconds / 3600.0)
    } else {
        format!("{:.0} days", seconds / 86400.0)
    }
}

/// Bytes in kB, MB, GB.
pub fn bytes(b: f64) -> String {
    if b < 1e6 {
        format!("{:.0} kB", b / 1e3)
    } else if b < 1e9 {
        format!("{:.0} MB", b / 1e6)
    } else {
        format!("{:.1} GB", b / 1e9)
    }
}

impl fmt::Display for Plan {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{:.2e} particle-steps in {} run{}, {:.2e} samples kept, about {} of memory",
            self.particle_steps,
            self.runs,
            if self.runs == 1 { "" } else { "s" },
            self.samples,
            bytes(self.peak_bytes)
        )
    }
}

/// Total memory of this machine (bytes), from /proc/meminfo; None where it cannot be read.
pub fn machine_memory() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024.0)
}

/// Why a plan is refused, if it is: over the work, sample or memory bound. `machine` is the
/// machine's memory in bytes.
pub fn refusal(plan: &Plan, threads: usize, machine: Option<f64>) -> Option<String> {
    let seconds = plan.seconds(threads);
    let time = duration(seconds);
    if plan.particle_steps > MAX_PARTICLE_STEPS || seconds > MAX_SECONDS {
        return Some(format!(
            "{:.2e} particle-steps in {} run{} of up to {:.2e} (about {time} on {threads} thread{}) is beyond the bounds of {:.0e} particle-steps and {}; the work is set by {}. Check those values, or pass --allow-long if the run is meant",
            plan.particle_steps,
            plan.runs,
            if plan.runs == 1 { "" } else { "s" },
            plan.largest_run,
            if threads == 1 { "" } else { "s" },
            MAX_PARTICLE_STEPS,
            duration(MAX_SECONDS),
            plan.work_fields
        ));
    }
    if plan.samples > MAX_SAMPLES {
        return Some(format!(
            "{:.2e} samples kept ({} of series) is beyond the bound of {:.0e}; set by {}. Sample less often, or pass --allow-long if the output is meant",
            plan.samples,
            bytes(plan.samples * BYTES_PER_SAMPLE),
            MAX_SAMPLES,
            plan.memory_fields
        ));
    }
    if let Some(total) = machine {
        if plan.peak_bytes > total {
            return Some(format!(
                "needs about {} of memory and this machine has {}; set by {}. Use a smaller sample or fewer threads (--threads), or pass --allow-long to try anyway",
                bytes(plan.peak_bytes),
                bytes(total),
                plan.memory_fields
            ));
        }
    }
    None
}

/// One run's share of the progress bar: it advances by the work done, never beyond the run's
/// planned share, and is topped up to that share when the run ends (early, by an error, or after
/// fewer steps than planned), so the bar never goes back and each run moves it by its plan.
pub struct Budget<'a> {
    bar: &'a indicatif::ProgressBar,
    planned: u64,
    done: u64,
}

impl<'a> Budget<'a> {
    pub fn new(bar: &'a indicatif::ProgressBar, planned: u64) -> Budget<'a> {
        Budget {
            bar,
            planned,
            done: 0,
        }
    }

    /// Reports `work` particle-steps done.
    pub fn add(&mut self, work: u64) {
        let work = work.min(self.planned - self.done);
        self.done += work;
        self.bar.inc(work);
    }
}

impl Drop for Budget<'_> {
    fn drop(&mut self) {
        self.bar.inc(self.planned - self.done);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(steps: f64, samples: f64, bytes: f64) -> Plan {
        Plan {
            particle_steps: steps,
            largest_run: steps / 4.0,
            largest_shares: 1,
            runs: 4,
            samples,
            peak_bytes: bytes,
            rate: 1e7,
            work_fields: "incline.duration, numerics.timestep",
            memory_fields: "numerics.output_interval",
        }
    }

    #[test]
    fn limits_refuse_with_the_field_and_estimate() {
        assert!(refusal(&plan(1e9, 1e6, 1e8), 2, Some(24e9)).is_none());
        let work = refusal(&plan(1e12, 1e6, 1e8), 2, Some(24e9)).unwrap();
        assert!(
            work.contains("incline.duration") && work.contains("1.00e12") && work.contains("h"),
            "{work}"
        );
        let samples = refusal(&plan(1e9, 1e9, 1e8), 2, Some(24e9)).unwrap();
        assert!(samples.contains("numerics.output_interval"), "{samples}");
        let memory = refusal(&plan(1e9, 1e6, 3e10), 2, Some(24e9)).unwrap();
        assert!(
            memory.contains("30.0 GB") && memory.contains("24.0 GB"),
            "{memory}"
        );
    }

    #[test]
    fn the_estimate_is_bounded_below_by_the_largest_run() {
        let p = plan(4e8, 0.0, 0.0);
        assert_eq!(p.seconds(1), 40.0);
        assert_eq!(p.seconds(2), 20.0);
        assert_eq!(p.seconds(3), 20.0);
        assert_eq!(p.seconds(64), 10.0);
    }

    #[test]
    fn runs_of_several_blocks_share_the_threads() {
        // Three runs on two threads: a round, then the third run on both at 1.8 times one.
        let p = Plan {
            runs: 3,
            largest_run: 4e8 / 3.0,
            largest_shares: 4,
            ..plan(4e8, 0.0, 0.0)
        };
        let run = 40.0 / 3.0;
        assert!(
            (p.seconds(2) - (run + run / 1.8)).abs() < 1e-9,
            "{}",
            p.seconds(2)
        );
        // Four on two: whole rounds, nothing to share.
        let four = Plan {
            runs: 4,
            largest_run: 1e8,
            largest_shares: 4,
            ..plan(4e8, 0.0, 0.0)
        };
        assert!((four.seconds(2) - 20.0).abs() < 1e-9);
        assert_eq!(p.seconds(1), 40.0);
        // One run of four blocks on 64 threads: four of them.
        let one = Plan {
            runs: 1,
            largest_run: 4e8,
            largest_shares: 4,
            ..plan(4e8, 0.0, 0.0)
        };
        assert!((one.seconds(64) - 40.0 / 3.6).abs() < 1e-9, "{}", one.seconds(64));
        // A one-block run cannot share.
        let single = Plan {
            runs: 1,
            largest_run: 4e8,
            ..plan(4e8, 0.0, 0.0)
        };
        assert_eq!(single.seconds(2), 40.0);
    }

    #[test]
    fn a_budget_never_exceeds_its_share_and_ends_at_it() {
        let bar = indicatif::ProgressBar::hidden();
        bar.set_length(300);
        {
            let mut run = Budget::new(&bar, 100);
            run.add(60);
            assert_eq!(bar.position(), 60);
            run.add(60);
            assert_eq!(bar.position(), 100, "capped at the run's share");
        }
        assert_eq!(bar.position(), 100);
        {
            let mut stopped = Budget::new(&bar, 100);
            stopped.add(10);
        }
        assert_eq!(
            bar.position(),
            200,
            "a run that stops early is topped up to its share"
        );
    }
}
