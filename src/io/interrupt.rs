//! Interruption by SIGINT, SIGTERM or SIGHUP (Ctrl-C, `kill`, a closed terminal).
//!
//! A binary calls [`install`] once. With [`OnSignal::Finish`] (the dam break), the first signal
//! sets a flag that the run loop polls ([`requested`]): the run stops after its current step,
//! writes its outputs with `status: "interrupted"` and publishes them whole. A second signal,
//! or any signal with [`OnSignal::Exit`] (the convergence study, whose partial results are of
//! no use), removes this process's staging folders and locks ([`super::run_folder::abandon_all`])
//! and exits with status 130: the previous output folder is left as it was.
//!
//! Library users who want to stop a run from another thread call [`request`].

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

static REQUESTED: AtomicBool = AtomicBool::new(false);
static SIGNALS: AtomicUsize = AtomicUsize::new(0);
static FINISH: AtomicBool = AtomicBool::new(false);

/// What the first signal does.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OnSignal {
    /// Ask the run to finish its step and publish what it has (a second signal exits).
    Finish,
    /// Remove the staging folders and exit with status 130.
    Exit,
}

/// Installs the handler (once per process; a second call only changes the mode).
pub fn install(mode: OnSignal) -> Result<(), String> {
    static ONCE: std::sync::Once = std::sync::Once::new();
    FINISH.store(mode == OnSignal::Finish, Ordering::SeqCst);
    let mut result = Ok(());
    ONCE.call_once(|| {
        result = ctrlc::set_handler(|| {
            let n = SIGNALS.fetch_add(1, Ordering::SeqCst);
            if n == 0 && FINISH.load(Ordering::SeqCst) {
                REQUESTED.store(true, Ordering::SeqCst);
                eprintln!(
                    "\ninterrupted: finishing the current step and writing the outputs \
                     (interrupt again to stop at once, keeping the previous outputs)"
                );
            } else {
                super::run_folder::abandon_all();
                eprintln!("\ninterrupted: stopped; the previous outputs are left as they were");
                std::process::exit(130);
            }
        })
        .map_err(|e| format!("cannot install the signal handler: {e}"));
    });
    result
}

/// True once a stop was requested (by a signal or by [`request`]).
pub fn requested() -> bool {
    REQUESTED.load(Ordering::SeqCst)
}

/// Asks the running loop to stop after its current step, as the first signal does.
pub fn request() {
    REQUESTED.store(true, Ordering::SeqCst);
}

/// Clears a request (for a library user that runs again after an interruption).
pub fn clear() {
    REQUESTED.store(false, Ordering::SeqCst);
    SIGNALS.store(0, Ordering::SeqCst);
}
