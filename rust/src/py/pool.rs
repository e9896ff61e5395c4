//! The thread pool the bindings' parallel work runs on, in whichever process calls them.
//!
//! A forked child (`multiprocessing` or `concurrent.futures.ProcessPoolExecutor` with the
//! "fork" start method, the default on Linux before Python 3.14) inherits rayon's global pool
//! without its worker threads: work sent to it waits forever. A fork handler counts the forks
//! this process descends from; the global pool serves the calls of the process in which the
//! first call started it, and a process forked since runs on a pool of its own, started there on
//! first use. A pool inherited through a fork has no threads either: it is left alone, never
//! dropped (dropping it would wait on locks its threads may have held at the fork).

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, Once, OnceLock};

use pyo3::Python;

/// Forks this process descends from (incremented in the child by the fork handler).
static FORKS: AtomicU64 = AtomicU64::new(0);

/// The value of [`FORKS`] in the process whose calls started rayon's global pool.
static GLOBAL_POOL_FORKS: OnceLock<u64> = OnceLock::new();

/// A forked process's own pool, with the value of [`FORKS`] it was started at.
static OWN_POOL: Mutex<Option<(u64, Arc<rayon::ThreadPool>)>> = Mutex::new(None);

static HANDLER: Once = Once::new();

#[cfg(unix)]
extern "C" fn forked_child() {
    FORKS.fetch_add(1, Ordering::SeqCst);
}

fn register_fork_handler() {
    HANDLER.call_once(|| {
        #[cfg(unix)]
        // SAFETY: the handler only increments an atomic, which is async-signal-safe, as a
        // handler run in the child of a fork must be.
        unsafe {
            libc::pthread_atfork(None, None, Some(forked_child));
        }
    });
}

/// Run `f` with the GIL released, its rayon work on this process's pool.
pub(super) fn detach<T, F>(py: Python<'_>, f: F) -> T
where
    F: FnOnce() -> T + Send,
    T: Send,
{
    py.detach(|| on_process_pool(f))
}

fn on_process_pool<T: Send>(f: impl FnOnce() -> T + Send) -> T {
    register_fork_handler();
    let forks = FORKS.load(Ordering::SeqCst);
    if *GLOBAL_POOL_FORKS.get_or_init(|| forks) == forks {
        return f();
    }
    let own = |held: &Option<(u64, Arc<rayon::ThreadPool>)>| match held {
        Some((at, pool)) if *at == forks => Some(Arc::clone(pool)),
        _ => None,
    };
    let found = own(&OWN_POOL.lock().unwrap_or_else(|e| e.into_inner()));
    let pool = match found {
        Some(pool) => pool,
        None => {
            let fresh = Arc::new(
                rayon::ThreadPoolBuilder::new()
                    .build()
                    .unwrap_or_else(|e| panic!("cannot start a thread pool in this process: {e}")),
            );
            let mut held = OWN_POOL.lock().unwrap_or_else(|e| e.into_inner());
            match own(&held) {
                Some(pool) => pool, // another thread started one meanwhile; `fresh` ends here
                None => {
                    if let Some(inherited) = held.replace((forks, Arc::clone(&fresh))) {
                        std::mem::forget(inherited); // threadless (see the module docs)
                    }
                    fresh
                }
            }
        }
    };
    pool.install(f)
}
