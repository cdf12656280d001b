//! Where a kernel's independent pieces run.
//!
//! The kernels cut their work into pieces that write disjoint outputs and fix every sum's order
//! themselves, so which thread runs a piece, and when, never changes a bit. A [`Runner`] only
//! decides where the pieces go: [`Rayon`] (the default) hands them to the current rayon pool; the
//! DEM engine passes its own, so a running simulation's gravity refresh stays on the threads that
//! take its contact passes (see `rubble_dem::pool`).

use rayon::prelude::*;

/// Runs the pieces `0..n` of one kernel pass.
pub trait Runner: Sync {
    /// Call `f(k)` exactly once for every `k < n`, in any order and on any threads; return when
    /// all calls have returned. A panic in `f` reaches the caller.
    fn for_each(&self, n: usize, f: &(dyn Fn(usize) + Sync));
}

/// The current rayon pool (the global one, or the one `ThreadPool::install` entered).
#[derive(Clone, Copy, Debug, Default)]
pub struct Rayon;

impl Runner for Rayon {
    fn for_each(&self, n: usize, f: &(dyn Fn(usize) + Sync)) {
        (0..n).into_par_iter().for_each(f);
    }
}

/// `f(k)` for every `k < n` on the runner, results in piece order.
pub(crate) fn map<R: Send>(runner: &dyn Runner, n: usize, f: impl Fn(usize) -> R + Sync) -> Vec<R> {
    use std::sync::Mutex;
    let out: Vec<Mutex<Option<R>>> = (0..n).map(|_| Mutex::new(None)).collect();
    runner.for_each(n, &|k| {
        let r = f(k);
        *out[k].lock().expect("unpoisoned") = Some(r);
    });
    out.into_iter()
        .map(|m| {
            m.into_inner()
                .expect("unpoisoned")
                .expect("every piece ran")
        })
        .collect()
}

/// `f(k, chunk_k)` for every `chunk`-long piece of `out` on the runner.
pub(crate) fn chunks_mut<T: Send>(
    runner: &dyn Runner,
    out: &mut [T],
    chunk: usize,
    f: impl Fn(usize, &mut [T]) + Sync,
) {
    use std::sync::Mutex;
    let pieces: Vec<Mutex<&mut [T]>> = out.chunks_mut(chunk).map(Mutex::new).collect();
    runner.for_each(pieces.len(), &|k| {
        // One lock per piece, taken once: never contended.
        let mut p = pieces[k].lock().expect("unpoisoned");
        f(k, &mut p);
    });
}
