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
