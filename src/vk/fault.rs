//! Injected failures: the paths a real driver takes rarely (a lost device, a lost surface),
//! made to run on demand so tests can prove they end cleanly.
//!
//! `TESSERA_FAULT` lists faults as `RESULT@POINT:N`, comma-separated; each fires once, on the
//! N-th call (from 1) through that point:
//!
//! | `RESULT` | returns |
//! |---|---|
//! | `device-lost` | `VK_ERROR_DEVICE_LOST` |
//! | `surface-lost` | `VK_ERROR_SURFACE_LOST_KHR` |
//! | `out-of-date` | `VK_ERROR_OUT_OF_DATE_KHR` |
//!
//! | `POINT` | where | the real call |
//! |---|---|---|
//! | `submit` | `vkQueueSubmit2` | made first: the work is queued, then the failure reported |
//! | `wait` | `vkWaitForFences` | made first |
//! | `acquire` | `vkAcquireNextImageKHR` | not made: nothing is acquired, no semaphore signalled |
//! | `present` | `vkQueuePresentKHR` | made first (the spec says a present that fails with a lost surface is still queued) |
//!
//! Making the real call where the driver would have made it keeps the GPU's state what the
//! failure promises, so the clean-up after an injected fault is the clean-up after a real one
//! and runs under validation without messages. With no faults installed, [`inject`] is one
//! atomic load.
//!
//! **Only in builds that ask for it**: debug builds (`debug_assertions`, what `cargo test`
//! and `cargo build` make) and builds with the `fault-injection` feature. A release build
//! without the feature compiles none of it: [`inject`] is a constant `None` the optimiser
//! removes from the call sites, and a non-empty `TESSERA_FAULT` is refused with one line
//! rather than silently ignored.

use ash::vk;

/// The environment variable [`install_from_env`] reads.
pub const ENV: &str = "TESSERA_FAULT";

/// Whether this build can inject faults.
pub const ENABLED: bool = cfg!(any(debug_assertions, feature = "fault-injection"));

/// A call site that can fail on purpose.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Point {
    Submit,
    Wait,
    Acquire,
    Present,
}

#[cfg(any(debug_assertions, feature = "fault-injection"))]
const POINTS: [(&str, Point); 4] = [
    ("submit", Point::Submit),
    ("wait", Point::Wait),
    ("acquire", Point::Acquire),
    ("present", Point::Present),
];

#[cfg(any(debug_assertions, feature = "fault-injection"))]
const RESULTS: [(&str, vk::Result); 3] = [
    ("device-lost", vk::Result::ERROR_DEVICE_LOST),
    ("surface-lost", vk::Result::ERROR_SURFACE_LOST_KHR),
    ("out-of-date", vk::Result::ERROR_OUT_OF_DATE_KHR),
];

#[cfg(any(debug_assertions, feature = "fault-injection"))]
#[derive(Debug, PartialEq)]
struct Fault {
    point: Point,
    /// The call (1-based) that fails.
    nth: u64,
    result: vk::Result,
}

#[cfg(any(debug_assertions, feature = "fault-injection"))]
static FAULTS: std::sync::OnceLock<Vec<Fault>> = std::sync::OnceLock::new();
/// Calls seen per point, counted only once faults are installed.
#[cfg(any(debug_assertions, feature = "fault-injection"))]
static CALLS: [std::sync::atomic::AtomicU64; 4] =
    [const { std::sync::atomic::AtomicU64::new(0) }; 4];

/// Installs the faults `TESSERA_FAULT` names, if it is set. The error is one line.
pub fn install_from_env() -> Result<(), String> {
    match std::env::var(ENV) {
        Ok(spec) if !spec.trim().is_empty() => install(&spec),
        _ => Ok(()),
    }
}

/// Installs faults from a spec like `device-lost@submit:3,surface-lost@acquire:2`. Once per
/// process; a second call is an error.
#[cfg(any(debug_assertions, feature = "fault-injection"))]
pub fn install(spec: &str) -> Result<(), String> {
    let faults = parse(spec).map_err(|e| format!("{ENV}={spec}: {e}"))?;
    log::info!("{ENV}: injecting {} fault(s): {spec}", faults.len());
    FAULTS
        .set(faults)
        .map_err(|_| format!("{ENV}: faults are already installed"))
}

/// A release build without `fault-injection`: there is nothing to install.
#[cfg(not(any(debug_assertions, feature = "fault-injection")))]
pub fn install(spec: &str) -> Result<(), String> {
    Err(format!(
        "{ENV}={spec}: this build has no fault injection (build with --features fault-injection)"
    ))
}

#[cfg(any(debug_assertions, feature = "fault-injection"))]
fn parse(spec: &str) -> Result<Vec<Fault>, String> {
    let expected = || {
        let results: Vec<_> = RESULTS.iter().map(|(name, _)| *name).collect();
        let points: Vec<_> = POINTS.iter().map(|(name, _)| *name).collect();
        format!(
            "expected RESULT@POINT:N with RESULT one of {} and POINT one of {}",
            results.join("|"),
            points.join("|")
        )
    };
    spec.split(',')
        .map(|item| {
            let (result, rest) = item.trim().split_once('@').ok_or_else(expected)?;
            let (point, nth) = rest.split_once(':').ok_or_else(expected)?;
            let result = RESULTS
                .iter()
                .find(|(name, _)| *name == result)
                .ok_or_else(expected)?
                .1;
            let point = POINTS
                .iter()
                .find(|(name, _)| *name == point)
                .ok_or_else(expected)?
                .1;
            let nth = nth
                .parse::<u64>()
                .ok()
                .filter(|&n| n >= 1)
                .ok_or_else(|| format!("'{nth}' is not a call number (1, 2, ...)"))?;
            Ok(Fault { point, nth, result })
        })
        .collect()
}

/// Counts one call through `point`; returns the failure to report if a fault fires on it.
#[cfg(any(debug_assertions, feature = "fault-injection"))]
pub fn inject(point: Point) -> Option<vk::Result> {
    let faults = FAULTS.get()?;
    let index = POINTS.iter().position(|(_, p)| *p == point)?;
    let call = CALLS[index].fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
    let fault = faults.iter().find(|f| f.point == point && f.nth == call)?;
    log::info!(
        "{ENV}: {:?} injected at {point:?} call {call}",
        fault.result
    );
    Some(fault.result)
}

/// Never a fault: this build has no fault injection.
#[cfg(not(any(debug_assertions, feature = "fault-injection")))]
#[inline(always)]
pub fn inject(_point: Point) -> Option<vk::Result> {
    None
}

/// `real` unless a fault fires at `point`, in which case the fault's error.
#[inline]
pub fn after<T>(point: Point, real: Result<T, vk::Result>) -> Result<T, vk::Result> {
    match inject(point) {
        Some(result) => Err(result),
        None => real,
    }
}

#[cfg(all(test, any(debug_assertions, feature = "fault-injection")))]
mod tests {
    use super::*;

    #[test]
    fn specs_parse_or_say_what_is_expected() {
        assert_eq!(
            parse("device-lost@submit:3, surface-lost@acquire:1").unwrap(),
            vec![
                Fault {
                    point: Point::Submit,
                    nth: 3,
                    result: vk::Result::ERROR_DEVICE_LOST
                },
                Fault {
                    point: Point::Acquire,
                    nth: 1,
                    result: vk::Result::ERROR_SURFACE_LOST_KHR
                },
            ]
        );
        for bad in ["device-lost", "lost@submit:1", "device-lost@draw:1"] {
            assert!(parse(bad).unwrap_err().contains("RESULT@POINT:N"), "{bad}");
        }
        assert!(parse("device-lost@submit:0")
            .unwrap_err()
            .contains("call number"));
    }
}
