//! Ctrl-C during a long run of frames: the first SIGINT asks the frame loop to stop after the
//! frame it is drawing, so what it staged is removed by its owners' `Drop` (a killed process
//! would leave a hidden staging directory or temporary file behind); a second SIGINT ends the
//! process at once, as usual (the handler is installed with `SA_RESETHAND`).

use std::sync::atomic::{AtomicBool, Ordering};

static INTERRUPTED: AtomicBool = AtomicBool::new(false);

#[cfg(unix)]
extern "C" fn on_sigint(_signal: libc::c_int) {
    // Only an atomic store: nothing else is async-signal-safe here.
    INTERRUPTED.store(true, Ordering::SeqCst);
}

/// Catches the next SIGINT (see the module's comment). Frames already being drawn finish;
/// the caller polls [`interrupted`] between frames.
pub fn catch_next_sigint() {
    #[cfg(unix)]
    // SAFETY: `sigaction` is given a zeroed, then filled, struct that lives for the call; the
    // handler only stores to an atomic, which is async-signal-safe. SA_RESTART keeps the
    // driver's blocking waits from failing with EINTR.
    unsafe {
        let mut action: libc::sigaction = std::mem::zeroed();
        action.sa_sigaction = on_sigint as extern "C" fn(libc::c_int) as libc::sighandler_t;
        action.sa_flags = libc::SA_RESETHAND | libc::SA_RESTART;
        libc::sigemptyset(&mut action.sa_mask);
        if libc::sigaction(libc::SIGINT, &action, std::ptr::null_mut()) != 0 {
            log::warn!("cannot catch Ctrl-C: {}", std::io::Error::last_os_error());
        }
    }
}

/// Whether a SIGINT arrived since [`catch_next_sigint`].
pub fn interrupted() -> bool {
    INTERRUPTED.load(Ordering::SeqCst)
}
