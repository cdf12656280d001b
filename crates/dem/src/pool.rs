//! Running a simulation loop on a rayon worker thread.
//!
//! Every parallel pass of a step (`par_iter`, `join`) called from a thread outside the rayon
//! pool is injected into the pool and the caller sleeps until a worker finishes it: two context
//! switches per pass, several passes per step. For small systems (the quick bridges: 62 bodies)
//! that cost 96 µs per step on one thread, > 90 % of it in the scheduler (perf). Called from a
//! worker, a pass too small to split runs inline and a large one is shared by work stealing.
//! Results are unchanged: the engine's chunking never depends on the thread count.

/// Run `f` on a worker of the global rayon pool (directly if already on one).
pub fn on_pool_worker<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    if rayon::current_thread_index().is_some() {
        f()
    } else {
        rayon::scope(|_| f())
    }
}

/// Run `f(work[t])` for every item at the same time, item `t` on thread `t` of the running
/// simulation's [`Team`] where one is active on this thread (see [`Team::enter`]), else on the
/// current rayon pool (the caller takes the first half, `rayon::join` offers the rest). Returns
/// the results in item order. Which thread runs an item never changes a result.
pub(crate) fn on_threads<W: Send, R: Send>(work: Vec<W>, f: impl Fn(W) -> R + Sync) -> Vec<R> {
    if work.len() > 1 {
        if let Some(team) = Team::current() {
            if work.len() <= team.size() {
                return team.map(work, &f);
            }
        }
    }
    fn go<W: Send, R: Send>(mut work: Vec<W>, f: &(impl Fn(W) -> R + Sync)) -> Vec<R> {
        if work.len() <= 1 {
            return work.into_iter().map(f).collect();
        }
        let back = work.split_off(work.len() / 2);
        let (mut a, b) = rayon::join(|| go(work, f), || go(back, f));
        a.extend(b);
        a
    }
    go(work, &f)
}

/// `[f(0), …, f(n − 1)]`, computed on the running simulation's [`Team`] where one is active on
/// this thread (thread t takes the t-th contiguous run of items), else on the current rayon
/// pool. For a step's passes that rayon ran inside a team (the neighbour-list build): there a
/// rayon worker woke to compete with the team's spinning worker for the second core. Each
/// result is its own item's, so the placement changes no bit.
pub(crate) fn par_map<R: Send>(n: usize, f: impl Fn(usize) -> R + Sync) -> Vec<R> {
    if n > 1 {
        if let Some(team) = Team::current() {
            let s = team.size();
            let runs = team.map((0..s).collect(), &|t: usize| {
                (t * n / s..(t + 1) * n / s).map(&f).collect::<Vec<R>>()
            });
            return runs.into_iter().flatten().collect();
        }
    }
    use rayon::prelude::*;
    (0..n).into_par_iter().map(&f).collect()
}

/// Run `f` with a [`Team`] of the current rayon pool's size active on this thread (none on one
/// thread), as [`crate::Simulation::run`] has one: a gravity sum called in `f`
/// ([`crate::GravityTerm::accelerations`]) then runs on the team's threads, as it does in a
/// running simulation. For benchmarks of the kernels alone.
pub fn with_step_team<R>(f: impl FnOnce() -> R) -> R {
    let threads = rayon::current_num_threads();
    let team = (threads > 1).then(|| Team::new(threads));
    let _guard = team.as_ref().map(Team::enter);
    f()
}

/// Where the gravity kernels put their pieces during a step: on the running simulation's
/// [`Team`] where one is active on this thread (thread t takes the t-th contiguous run of
/// pieces), else on the current rayon pool. With a team, a refresh does not wake rayon's
/// workers to compete with the team's spinning ones for the cores. The kernels fix every sum's
/// order themselves, so the placement changes no bit.
pub(crate) struct StepThreads;

impl rubble_gravity::Runner for StepThreads {
    fn for_each(&self, n: usize, f: &(dyn Fn(usize) + Sync)) {
        match Team::current() {
            Some(team) if n > 1 => {
                let s = team.size();
                team.run(&|t| (t * n / s..(t + 1) * n / s).for_each(f));
            }
            _ => rubble_gravity::Rayon.for_each(n, f),
        }
    }
}

/// A fixed set of threads that take a step's passes, each its own share, and between passes
/// wait by spinning (then yielding), never by sleeping, for as long as a run lasts.
///
/// Why: on the project's 2-vCPU VM a thread that sleeps halts its vCPU, and the hypervisor
/// then gives the core away; waking it costs more than a whole pass. With rayon's fork-join
/// (workers sleep between passes), two threads ran *slower* than one (settled pile 3.7e6
/// against 4.9e6 particle-steps/s, 30 % steal while the engine ran, 5 % while LAMMPS's
/// busy-polling MPI ranks ran). LAMMPS's ranks never sleep; neither does a team. A team
/// that has had no work for [`Team::PARK_AFTER`] parks, so an idle simulation costs nothing.
pub(crate) struct Team {
    shared: std::sync::Arc<Shared>,
    workers: Vec<std::thread::JoinHandle<()>>,
}

/// The job a team runs: `job(t)` on thread t (erased lifetime; see [`Team::run`]).
#[derive(Clone, Copy)]
struct JobPtr(*const (dyn Fn(usize) + Sync));
// SAFETY: the pointee is `Sync` and outlives every use (`Team::run` waits for all workers).
unsafe impl Send for JobPtr {}

struct Shared {
    /// Bumped once per job; workers watch it.
    generation: std::sync::atomic::AtomicU64,
    /// Workers done with the current job.
    done: std::sync::atomic::AtomicUsize,
    stop: std::sync::atomic::AtomicBool,
    panicked: std::sync::atomic::AtomicBool,
    job: std::sync::Mutex<Option<JobPtr>>,
}

thread_local! {
    static CURRENT: std::cell::Cell<*const Team> = const { std::cell::Cell::new(std::ptr::null()) };
}

impl Team {
    /// How long an idle worker spins and yields before it parks (until the next job or drop).
    pub(crate) const PARK_AFTER: std::time::Duration = std::time::Duration::from_millis(20);

    /// A team of `size` threads: the caller plus `size − 1` workers.
    pub(crate) fn new(size: usize) -> Team {
        use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize};
        let shared = std::sync::Arc::new(Shared {
            generation: AtomicU64::new(0),
            done: AtomicUsize::new(0),
            stop: AtomicBool::new(false),
            panicked: AtomicBool::new(false),
            job: std::sync::Mutex::new(None),
        });
        let workers = (1..size.max(1))
            .map(|t| {
                let sh = shared.clone();
                std::thread::Builder::new()
                    .name(format!("rubble-team-{t}"))
                    .spawn(move || worker(&sh, t))
                    .expect("spawn a team thread")
            })
            .collect();
        Team { shared, workers }
    }

    /// Threads in the team, the caller included.
    pub(crate) fn size(&self) -> usize {
        self.workers.len() + 1
    }

    /// Make this team the one [`on_threads`] uses on this thread until the guard drops.
    pub(crate) fn enter(&self) -> TeamGuard {
        let prev = CURRENT.with(|c| c.replace(self as *const Team));
        TeamGuard { prev }
    }

    /// The team [`Team::enter`] made current on this thread, if any.
    fn current<'a>() -> Option<&'a Team> {
        let p = CURRENT.with(|c| c.get());
        // SAFETY: set by `enter` from a live team, reset when its guard drops; the guard
        // outlives every pass run under it.
        (!p.is_null()).then(|| unsafe { &*p })
    }

    /// `f(work[t])` on thread t, results in order (see [`on_threads`]).
    fn map<W: Send, R: Send>(&self, work: Vec<W>, f: &(impl Fn(W) -> R + Sync)) -> Vec<R> {
        use std::sync::Mutex;
        let n = work.len();
        let slots: Vec<Mutex<Option<W>>> = work.into_iter().map(|w| Mutex::new(Some(w))).collect();
        let out: Vec<Mutex<Option<R>>> = (0..n).map(|_| Mutex::new(None)).collect();
        let job = |t: usize| {
            if t < n {
                let w = slots[t]
                    .lock()
                    .expect("unpoisoned")
                    .take()
                    .expect("one take per item");
                *out[t].lock().expect("unpoisoned") = Some(f(w));
            }
        };
        self.run(&job);
        out.into_iter()
            .map(|m| m.into_inner().expect("unpoisoned").expect("every item ran"))
            .collect()
    }

    /// Run `job(t)` on every team thread t (the caller is thread 0); returns when all are done.
    fn run(&self, job: &(dyn Fn(usize) + Sync)) {
        use std::sync::atomic::Ordering::{AcqRel, Acquire, Release};
        let sh = &*self.shared;
        // SAFETY: the lifetime is erased only for the workers, and this call does not return
        // before every worker has finished with the job (`done` below).
        let ptr: *const (dyn Fn(usize) + Sync + 'static) = unsafe { std::mem::transmute(job) };
        *sh.job.lock().expect("unpoisoned") = Some(JobPtr(ptr));
        sh.done.store(0, Release);
        sh.generation.fetch_add(1, AcqRel);
        for w in &self.workers {
            w.thread().unpark();
        }
        let mine = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| job(0)));
        let want = self.workers.len();
        let mut spins = 0u32;
        while sh.done.load(Acquire) < want {
            spins += 1;
            if spins < 4096 {
                std::hint::spin_loop();
            } else {
                std::thread::yield_now();
            }
        }
        *sh.job.lock().expect("unpoisoned") = None;
        if let Err(p) = mine {
            std::panic::resume_unwind(p);
        }
        assert!(!sh.panicked.swap(false, AcqRel), "a team thread panicked");
    }
}

impl Drop for Team {
    fn drop(&mut self) {
        self.shared
            .stop
            .store(true, std::sync::atomic::Ordering::Release);
        for w in self.workers.drain(..) {
            w.thread().unpark();
            let _ = w.join();
        }
    }
}

/// Restores the previously active team (if any) when dropped.
pub(crate) struct TeamGuard {
    prev: *const Team,
}

impl Drop for TeamGuard {
    fn drop(&mut self) {
        CURRENT.with(|c| c.set(self.prev));
    }
}

fn worker(sh: &Shared, t: usize) {
    use std::sync::atomic::Ordering::{Acquire, Release};
    let mut seen = 0u64;
    loop {
        let idle = std::time::Instant::now();
        let mut spins = 0u32;
        loop {
            if sh.stop.load(Acquire) {
                return;
            }
            let g = sh.generation.load(Acquire);
            if g != seen {
                seen = g;
                break;
            }
            spins += 1;
            if spins < 4096 {
                std::hint::spin_loop();
            } else if idle.elapsed() < Team::PARK_AFTER {
                std::thread::yield_now();
            } else {
                // `Team::run` unparks every worker after bumping the generation, and an unpark
                // that comes first makes this return at once: no wake-up is lost.
                std::thread::park();
            }
        }
        let job = *sh.job.lock().expect("unpoisoned");
        if let Some(JobPtr(p)) = job {
            // SAFETY: `Team::run` keeps the job alive until `done` counts this worker.
            let f = unsafe { &*p };
            if std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| f(t))).is_err() {
                sh.panicked.store(true, Release);
            }
        }
        sh.done.fetch_add(1, Release);
    }
}

/// Split `costs.len()` consecutive items into at most `parts` contiguous runs of about equal
/// total cost; returns the run boundaries (`0 = b[0] < … < b[last] = costs.len()`).
pub(crate) fn split_by_cost(costs: &[u64], parts: usize) -> Vec<usize> {
    let total: u64 = costs.iter().sum();
    let parts = parts.clamp(1, costs.len().max(1));
    let mut bounds = vec![0];
    let mut acc = 0u64;
    for (k, &c) in costs.iter().enumerate() {
        acc += c;
        let t = bounds.len() as u64; // the run being filled, 1-based
                                     // Close run t once it holds its share (t / parts of the total), leaving items for the rest.
        let left = costs.len() - (k + 1);
        if (t as usize) < parts && acc * parts as u64 >= t * total && left >= parts - t as usize {
            bounds.push(k + 1);
        }
    }
    if *bounds.last().expect("non-empty") != costs.len() {
        bounds.push(costs.len());
    }
    bounds
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_by_cost_balances_and_covers() {
        assert_eq!(split_by_cost(&[1, 1, 1, 1], 2), vec![0, 2, 4]);
        assert_eq!(split_by_cost(&[3, 1, 1, 1], 2), vec![0, 1, 4]);
        assert_eq!(split_by_cost(&[1; 5], 1), vec![0, 5]);
        assert_eq!(split_by_cost(&[5], 4), vec![0, 1]);
        assert_eq!(split_by_cost(&[0, 0, 0], 2), vec![0, 1, 3]);
        let b = split_by_cost(&[10, 0, 0, 0, 10], 3);
        assert_eq!((b[0], *b.last().unwrap()), (0, 5));
        assert!(b.len() <= 4);
        assert!(b.windows(2).all(|w| w[0] < w[1]));
    }

    #[test]
    fn a_team_runs_item_t_on_its_thread_t() {
        let team = Team::new(3);
        let _g = team.enter();
        let caller = std::thread::current().id();
        for _ in 0..50 {
            let names = on_threads(vec![0usize, 1, 2], |t| {
                let me = std::thread::current();
                (t, me.id() == caller, me.name().map(str::to_owned))
            });
            assert_eq!(names[0], (0, true, names[0].2.clone()));
            assert_eq!(names[1], (1, false, Some("rubble-team-1".to_owned())));
            assert_eq!(names[2], (2, false, Some("rubble-team-2".to_owned())));
        }
        // More items than threads: rayon takes them, in order.
        assert_eq!(on_threads(vec![1, 2, 3, 4], |x| x * 2), vec![2, 4, 6, 8]);
    }

    #[test]
    fn a_panic_on_a_team_thread_reaches_the_caller() {
        let team = Team::new(2);
        let _g = team.enter();
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            on_threads(vec![0, 1], |t| assert_eq!(t, 0, "item 1 fails"))
        }));
        assert!(r.is_err());
        // The team still works afterwards.
        assert_eq!(on_threads(vec![5, 6], |x| x + 1), vec![6, 7]);
    }

    #[test]
    fn on_threads_keeps_item_order() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let r = pool.install(|| on_threads(vec![1, 2], |x| x * 10));
        assert_eq!(r, vec![10, 20]);
        assert_eq!(on_threads(vec![3], |x| x + 1), vec![4]);
    }
}
