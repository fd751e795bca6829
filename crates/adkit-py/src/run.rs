//! Running a study off the interpreter: the GIL is released, and Ctrl-C is
//! noticed while the study runs.
//!
//! The study runs on a worker thread; the calling thread waits for it with
//! the GIL released and, every 50 ms, takes the GIL to run Python's signal
//! handlers (`check_signals`). On Ctrl-C the call raises `KeyboardInterrupt`
//! at once and sets a cancel flag. Studies with a progress callback in the
//! library (the Monte Carlo, called after every run) stop at the next run's
//! end; the others cannot be stopped inside the library and finish on
//! their worker thread, their result discarded.

use std::panic::{catch_unwind, resume_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc, Mutex};
use std::time::Duration;

use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError};
use pyo3::prelude::*;

/// A study's cancel flag.
#[derive(Clone, Default)]
pub struct Cancel(Arc<AtomicBool>);

/// The unwinding payload that stops a cancelled study.
struct Cancelled;

impl Cancel {
    /// Stops the calling study (unwinding, without the panic hook: no
    /// message) when the flag is set. Called from progress callbacks.
    pub fn check(&self) {
        if self.0.load(Ordering::Relaxed) {
            resume_unwind(Box::new(Cancelled));
        }
    }
}

/// Runs `f` on a worker thread with the GIL released, checking for Ctrl-C.
pub fn detached<T, F>(py: Python<'_>, f: F) -> PyResult<T>
where
    T: Send + 'static,
    F: FnOnce(Cancel) -> T + Send + 'static,
{
    let cancel = Cancel::default();
    let flag = cancel.clone();
    let (tx, rx) = mpsc::channel();
    // Shared with the GIL-free wait below (a receiver alone is not Sync).
    let rx = Mutex::new(rx);
    std::thread::Builder::new()
        .name("adkit-study".into())
        .spawn(move || {
            let r = catch_unwind(AssertUnwindSafe(|| f(flag)));
            let _ = tx.send(r);
        })
        .map_err(|e| PyRuntimeError::new_err(format!("cannot start the study thread: {e}")))?;
    loop {
        let got = py.detach(|| match rx.lock() {
            Ok(rx) => rx.recv_timeout(Duration::from_millis(50)),
            Err(_) => Err(mpsc::RecvTimeoutError::Disconnected),
        });
        match got {
            Ok(Ok(v)) => return Ok(v),
            Ok(Err(payload)) => {
                if payload.is::<Cancelled>() {
                    return Err(PyKeyboardInterrupt::new_err("study cancelled"));
                }
                let what = payload
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_else(|| "unknown".into());
                return Err(PyRuntimeError::new_err(format!(
                    "adkit internal error (please report): {what}"
                )));
            }
            Err(mpsc::RecvTimeoutError::Timeout) => {
                if let Err(e) = py.check_signals() {
                    cancel.0.store(true, Ordering::Relaxed);
                    return Err(e);
                }
            }
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                return Err(PyRuntimeError::new_err(
                    "the study thread ended without a result",
                ))
            }
        }
    }
}
