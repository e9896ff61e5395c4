//! The thread pool the bindings' parallel work runs on, in whichever process calls them.
//!
//! A forked child (`multiprocessing` or `concurrent.futures.ProcessPoolExecutor` with the
//! "fork" start method, the default on Linux before Python 3.14) inherits rayon's global pool
//! without its worker threads: work sent to it waits forever. The first binding call records
//! the process it runs in before anything starts the global pool; a later call from another
//! process, a child forked after that, runs on a pool of its own, started there on first use.

use std::sync::{Arc, Mutex, OnceLock};

use pyo3::Python;

/// The process whose calls use rayon's global pool (the first one to call a binding).
static GLOBAL_POOL_PROCESS: OnceLock<u32> = OnceLock::new();

/// A forked child's own pool, with the process it was started in.
static CHILD_POOL: Mutex<Option<(u32, Arc<rayon::ThreadPool>)>> = Mutex::new(None);

/// Run `f` with the GIL released, its rayon work on this process's pool.
pub(super) fn detach<T, F>(py: Python<'_>, f: F) -> T
where
    F: FnOnce() -> T + Send,
    T: Send,
{
    py.detach(|| on_process_pool(f))
}

fn on_process_pool<T: Send>(f: impl FnOnce() -> T + Send) -> T {
    let pid = std::process::id();
    if *GLOBAL_POOL_PROCESS.get_or_init(|| pid) == pid {
        return f();
    }
    let pool = {
        let mut held = CHILD_POOL.lock().unwrap_or_else(|e| e.into_inner());
        match held.as_ref() {
            Some((owner, pool)) if *owner == pid => Arc::clone(pool),
            _ => {
                let pool =
                    Arc::new(rayon::ThreadPoolBuilder::new().build().unwrap_or_else(|e| {
                        panic!("cannot start a thread pool in this process: {e}")
                    }));
                *held = Some((pid, Arc::clone(&pool)));
                pool
            }
        }
    };
    pool.install(f)
}
