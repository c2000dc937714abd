//! How a step's passes are spread over the threads. A rayon parallel loop per pass let the second
//! thread fall asleep between passes (its idle spin is a few dozen `sched_yield`s, shorter than a
//! pass's tail), and waking it cost 20–45 µs on a 2-vCPU Xeon guest: up to a third of a pass.
//! A `Team` lives for one step instead: its helpers are rayon workers that spin between the passes
//! and claim pieces of each pass as it is published. Any number of them may join, late or never:
//! the leader claims pieces too, so a pass never waits for a helper that is busy elsewhere (a case
//! running beside this one), and each piece's result goes to its own slot, so the sums are the same
//! on any number of threads.

use std::sync::atomic::{AtomicBool, AtomicPtr, AtomicU64, AtomicUsize, Ordering::Relaxed, Ordering::SeqCst};
use std::sync::{Mutex, OnceLock};
use std::time::Instant;

use rayon::prelude::*;

/// Where a pass's pieces run.
#[derive(Clone, Copy)]
pub(super) enum Par<'t> {
    /// In order on this thread.
    Serial,
    /// One rayon task per piece (outside a step: `prepare` and the like).
    Rayon,
    /// On this step's team.
    Team(&'t Team),
}

impl Par<'_> {
    /// Runs `piece(k)` once for each k in 0..n, in any order and on any thread.
    pub(super) fn for_each(self, n: usize, piece: &(dyn Fn(usize) + Sync)) {
        match self {
            Par::Serial => (0..n).for_each(piece),
            Par::Rayon => (0..n).into_par_iter().with_max_len(1).for_each(piece),
            Par::Team(team) => team.for_each(n, piece),
        }
    }

    /// How the team's passes so far were shared (zeros off a team).
    pub(super) fn sharing(self) -> Sharing {
        match self {
            Par::Team(team) => team.sharing(),
            _ => Sharing::default(),
        }
    }

    /// Whether the pieces may run on more than one thread.
    pub(super) fn is_parallel(self) -> bool {
        !matches!(self, Par::Serial)
    }
}

/// Hands each piece of a pass its own mutable slices: piece k takes item k, once.
pub(super) struct Handoff<T>(Vec<Mutex<Option<T>>>);

impl<T> Handoff<T> {
    pub(super) fn new(items: impl IntoIterator<Item = T>) -> Self {
        Handoff(items.into_iter().map(|t| Mutex::new(Some(t))).collect())
    }

    /// Item k; each is taken once.
    pub(super) fn take(&self, k: usize) -> T {
        self.0[k]
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .take()
            .expect("each piece runs once")
    }
}

/// One result per piece, read back in piece order.
pub(super) struct Slots<T>(Vec<OnceLock<T>>);

impl<T> Slots<T> {
    pub(super) fn new(n: usize) -> Self {
        Slots((0..n).map(|_| OnceLock::new()).collect())
    }

    pub(super) fn set(&self, k: usize, value: T) {
        assert!(self.0[k].set(value).is_ok(), "each piece runs once");
    }

    pub(super) fn into_ordered(self) -> impl Iterator<Item = T> {
        self.0
            .into_iter()
            .map(|s| s.into_inner().expect("every piece ran"))
    }
}

/// A published pass.
struct Job<'a> {
    piece: &'a (dyn Fn(usize) + Sync),
}

/// Bits of the claim word's two ends; passes have fewer pieces than this.
const END_BITS: u32 = 20;
const END: u64 = (1 << END_BITS) - 1;

/// The claim word: the pass's generation, the next piece from the front and the end of the
/// unclaimed pieces (a pass is over when they meet).
fn word(generation: u64, front: u64, back: u64) -> u64 {
    generation << (2 * END_BITS) | front << END_BITS | back
}

fn generation_of(word: u64) -> u64 {
    word >> (2 * END_BITS)
}

fn ends(word: u64) -> (u64, u64) {
    ((word >> END_BITS) & END, word & END)
}

/// How the pieces of a team's passes were shared, in seconds summed over its passes: what tells a
/// pass that does not split (the leader waiting on a helper's last piece) from a thread that runs
/// slower than the other (the helpers' share of the work).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Sharing {
    /// The leader's time waiting at the ends of passes for pieces still running on helpers.
    pub waited: f64,
    /// Time in pieces run by the leader.
    pub leader: f64,
    /// Time in pieces run by the helpers (all of them).
    pub helpers: f64,
    /// Time the passes were open (from publication to their last piece's end): each helper is
    /// idle for this less its share of `helpers`.
    pub open: f64,
    /// The helpers' time from a pass's publication to their first claim in it (all of them).
    pub late: f64,
}

impl std::ops::Sub for Sharing {
    type Output = Sharing;
    fn sub(self, before: Sharing) -> Sharing {
        Sharing {
            waited: self.waited - before.waited,
            leader: self.leader - before.leader,
            helpers: self.helpers - before.helpers,
            open: self.open - before.open,
            late: self.late - before.late,
        }
    }
}

impl std::ops::AddAssign for Sharing {
    fn add_assign(&mut self, other: Sharing) {
        self.waited += other.waited;
        self.leader += other.leader;
        self.helpers += other.helpers;
        self.open += other.open;
        self.late += other.late;
    }
}

/// Nanoseconds since `start`, for the counters of a timed team.
fn nanos(start: Instant) -> u64 {
    u64::try_from(start.elapsed().as_nanos()).unwrap_or(u64::MAX)
}

/// Sets the team's `finished` flag when dropped.
struct Finished<'a>(&'a AtomicBool);

impl Drop for Finished<'_> {
    fn drop(&mut self) {
        self.0.store(true, SeqCst);
    }
}

/// Runs a step's passes on the calling thread and whichever helpers join it.
pub(super) struct Team {
    /// See `word`. A claim is one compare-and-swap, valid only in its generation. The leader
    /// claims from the front and the helpers from the back: on two threads each keeps the same
    /// half of the particles (and of the blocks) from pass to pass, in its own cache.
    word: AtomicU64,
    /// The published pass; read only by a helper counted in `active`.
    job: AtomicPtr<Job<'static>>,
    /// Helpers inside a pass: the leader frees a pass only when none is.
    active: AtomicUsize,
    /// Pieces of the current pass finished.
    done: AtomicUsize,
    /// The step is over: helpers go back to rayon.
    finished: AtomicBool,
    /// A piece that panicked: the pass still counts it done (no one waits for it forever) and the
    /// leader raises the panic once the pass is over.
    panic: Mutex<Option<Box<dyn std::any::Any + Send>>>,
    /// Whether the pieces and waits are timed (into `clocks`, see `Sharing`).
    timed: bool,
    clocks: Clocks,
}

/// A timed team's nanosecond counters, on cache lines of their own: a piece's count does not
/// take the line the claims and the spinning threads read.
#[derive(Default)]
#[repr(align(128))]
struct Clocks {
    waited: AtomicU64,
    led: AtomicU64,
    helped: AtomicU64,
    open: AtomicU64,
    late: AtomicU64,
    /// When the current pass was published, in nanoseconds since `epoch`.
    published: AtomicU64,
    epoch: OnceLock<Instant>,
}

impl Team {
    /// Runs `body` with a team of this thread and up to `rayon::current_num_threads() − 1`
    /// helpers; the helpers leave when it returns. A `timed` team keeps its `sharing`.
    pub(super) fn with<R: Send>(timed: bool, body: impl FnOnce(&Team) -> R + Send) -> R {
        let team = Team {
            word: AtomicU64::new(0),
            job: AtomicPtr::new(std::ptr::null_mut()),
            active: AtomicUsize::new(0),
            done: AtomicUsize::new(0),
            finished: AtomicBool::new(false),
            panic: Mutex::new(None),
            timed,
            clocks: Clocks::default(),
        };
        let helpers = rayon::current_num_threads().saturating_sub(1);
        rayon::scope(|s| {
            for _ in 0..helpers {
                s.spawn(|_| team.help());
            }
            // The helpers leave even when `body` unwinds: the scope waits for them.
            let _finished = Finished(&team.finished);
            body(&team)
        })
    }

    /// How the passes so far were shared (zeros unless `timed`); complete between passes.
    pub(super) fn sharing(&self) -> Sharing {
        let seconds = |n: &AtomicU64| n.load(SeqCst) as f64 * 1e-9;
        Sharing {
            waited: seconds(&self.clocks.waited),
            leader: seconds(&self.clocks.led),
            helpers: seconds(&self.clocks.helped),
            open: seconds(&self.clocks.open),
            late: seconds(&self.clocks.late),
        }
    }

    fn for_each(&self, pieces: usize, piece: &(dyn Fn(usize) + Sync)) {
        if pieces <= 1 {
            let start = self.timed.then(Instant::now);
            (0..pieces).for_each(piece);
            if let Some(start) = start {
                self.clocks.led.fetch_add(nanos(start), Relaxed);
            }
            return;
        }
        assert!((pieces as u64) < END, "a pass of {pieces} pieces");
        let job = Job { piece };
        let generation = generation_of(self.word.load(SeqCst)) + 1;
        self.done.store(0, SeqCst);
        // The pointer is published before the generation that makes it claimable, and withdrawn
        // (with the generation closed, and no helper inside) before `job` goes out of scope.
        let erased = &job as *const Job<'_> as *mut Job<'static>;
        self.job.store(erased, SeqCst);
        let published = self.timed.then(|| {
            let epoch = *self.clocks.epoch.get_or_init(Instant::now);
            self.clocks.published.store(nanos(epoch), SeqCst);
            epoch
        });
        self.word.store(word(generation, 0, pieces as u64), SeqCst);
        self.work(generation, &job, true);
        let idle = self.timed.then(Instant::now);
        while self.done.load(SeqCst) < pieces {
            std::hint::spin_loop();
        }
        if let Some(epoch) = published {
            let open = nanos(epoch).saturating_sub(self.clocks.published.load(SeqCst));
            self.clocks.open.fetch_add(open, Relaxed);
        }
        self.word.store(word(generation, 0, 0), SeqCst);
        self.job.store(std::ptr::null_mut(), SeqCst);
        while self.active.load(SeqCst) > 0 {
            std::hint::spin_loop();
        }
        if let Some(idle) = idle {
            self.clocks.waited.fetch_add(nanos(idle), Relaxed);
        }
        let panic = self.panic.lock().unwrap_or_else(|e| e.into_inner()).take();
        if let Some(payload) = panic {
            std::panic::resume_unwind(payload);
        }
    }

    /// Claims and runs pieces of pass `generation`, from the front or the back, until none is left.
    fn work(&self, generation: u64, job: &Job<'_>, front: bool) {
        let mut now = self.word.load(SeqCst);
        let mut first = !front;
        loop {
            let (f, b) = ends(now);
            if generation_of(now) != generation || f >= b {
                return;
            }
            let (claimed, next) = if front {
                (f, word(generation, f + 1, b))
            } else {
                (b - 1, word(generation, f, b - 1))
            };
            match self.word.compare_exchange_weak(now, next, SeqCst, SeqCst) {
                Ok(_) => {
                    let start = self.timed.then(Instant::now);
                    if let (true, Some(epoch)) = (first, self.clocks.epoch.get().filter(|_| self.timed)) {
                        let late = nanos(*epoch).saturating_sub(self.clocks.published.load(SeqCst));
                        self.clocks.late.fetch_add(late, Relaxed);
                        first = false;
                    }
                    let run = std::panic::AssertUnwindSafe(|| (job.piece)(claimed as usize));
                    if let Err(payload) = std::panic::catch_unwind(run) {
                        self.panic
                            .lock()
                            .unwrap_or_else(|e| e.into_inner())
                            .get_or_insert(payload);
                    }
                    if let Some(start) = start {
                        // Added before the piece counts as done: the leader reads them after all are.
                        let by = if front {
                            &self.clocks.led
                        } else {
                            &self.clocks.helped
                        };
                        by.fetch_add(nanos(start), Relaxed);
                    }
                    self.done.fetch_add(1, SeqCst);
                    now = self.word.load(SeqCst);
                }
                Err(actual) => now = actual,
            }
        }
    }

    /// A helper: spins until the leader publishes a pass, joins it, and leaves when the step ends.
    fn help(&self) {
        let mut seen = 0;
        while !self.finished.load(SeqCst) {
            let now = self.word.load(SeqCst);
            let generation = generation_of(now);
            let (f, b) = ends(now);
            if generation == seen || f >= b {
                std::hint::spin_loop();
                continue;
            }
            self.active.fetch_add(1, SeqCst);
            // Counted as active, the helper re-reads the pass: a pointer read now belongs to an
            // open pass whose leader waits for it (a claim checks the generation again).
            let job = self.job.load(SeqCst);
            if !job.is_null() {
                // SAFETY: `for_each` withdraws the pointer and then waits for `active` to fall to
                // zero before the job is dropped, and this helper is counted in `active`.
                let job = unsafe { &*job };
                self.work(generation, job, false);
            }
            self.active.fetch_sub(1, SeqCst);
            seen = generation;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicU32;

    #[test]
    fn every_piece_of_every_pass_runs_once_on_a_team() {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(3).build().unwrap();
        let counts: Vec<AtomicU32> = (0..257).map(|_| AtomicU32::new(0)).collect();
        pool.install(|| {
            Team::with(false, |team| {
                for pass in 0..2000 {
                    let n = 1 + pass % 257;
                    Par::Team(team).for_each(n, &|k| {
                        counts[k].fetch_add(1, SeqCst);
                    });
                }
            })
        });
        let expected = |k: usize| (0..2000).filter(|p| 1 + p % 257 > k).count() as u32;
        for (k, c) in counts.iter().enumerate() {
            assert_eq!(c.load(SeqCst), expected(k), "piece {k}");
        }
    }

    #[test]
    fn a_piece_that_panics_on_any_thread_reaches_the_caller() {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
        for bad in [0, 63] {
            let caught = pool.install(|| {
                std::panic::catch_unwind(|| {
                    Team::with(false, |team| {
                        Par::Team(team).for_each(64, &|k| assert!(k != bad, "piece {k}"));
                    })
                })
            });
            let message = caught.expect_err("the panic comes through");
            let text = message.downcast_ref::<String>().cloned().unwrap_or_default();
            assert_eq!(text, format!("piece {bad}"));
        }
    }

    #[test]
    fn a_timed_team_accounts_for_the_time_of_its_pieces() {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
        let nap = std::time::Duration::from_millis(2);
        let naps = |n: f64| n * nap.as_secs_f64();
        for timed in [true, false] {
            let start = Instant::now();
            let (shared, single) = pool.install(|| {
                Team::with(timed, |team| {
                    Par::Team(team).for_each(24, &|_| std::thread::sleep(nap));
                    let shared = team.sharing();
                    // A pass of one piece runs on the leader, with nothing to wait for.
                    Par::Team(team).for_each(1, &|_| std::thread::sleep(nap));
                    (shared, team.sharing() - shared)
                })
            });
            let wall = start.elapsed().as_secs_f64();
            if !timed {
                assert_eq!((shared, single), (Sharing::default(), Sharing::default()));
                continue;
            }
            // Every piece's nap is counted once, on the thread that ran it; none beyond the wall
            // time of the two threads.
            let pieces = shared.leader + shared.helpers;
            assert!(
                pieces >= naps(24.0) && pieces < naps(24.0) + wall,
                "{shared:?} in {wall} s"
            );
            assert!(pieces + shared.waited <= 2.0 * wall, "{shared:?} in {wall} s");
            assert!(single.leader >= naps(1.0), "{single:?}");
            assert_eq!((single.helpers, single.waited), (0.0, 0.0), "{single:?}");
        }
    }

    #[test]
    fn a_team_whose_helpers_are_busy_elsewhere_still_finishes() {
        // Both workers of the pool are taken by steps of their own: neither helps the other.
        let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
        let sums: Vec<u64> = pool.install(|| {
            (0..2u64)
                .into_par_iter()
                .map(|r| {
                    Team::with(false, |team| {
                        let slots = Slots::new(64);
                        Par::Team(team).for_each(64, &|k| slots.set(k, k as u64 * (r + 1)));
                        slots.into_ordered().sum()
                    })
                })
                .collect()
        });
        assert_eq!(sums, vec![2016, 4032]);
    }
}
