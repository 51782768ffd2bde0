//! One memory budget for everything a small input can amplify into a large allocation.
//!
//! Parsers bound what a file *is* (sizes, counts, depths); what a valid file may *cost* is bounded
//! here. A 3 KB scene asks for 40 teapots at tessellation 256 (17 GiB of vertices), an 800 KB PNG
//! decodes to 16384² texels and their float mip chain (6 GiB), a 1 MB glTF instances one index
//! accessor a thousand times. Every such path asks the budget *before* it allocates, with the
//! figure it is about to need, and is refused with one line that says what it would need and
//! what the limit is — instead of the machine swapping, or the kernel killing the process.
//!
//! The budget is one per process (like the log level, set once from the command line:
//! `--memory-limit` or `TESSERA_MEMORY_LIMIT`), because what exhausts memory is the sum over all
//! the objects of a scene, not any one of them. Reservations that stay for the rest of the run
//! (a scene's meshes and textures) are [`Reservation::keep`]-ed; working copies are released when
//! their [`Reservation`] drops.
//!
//! The figures are estimates of what tessera itself allocates (element counts × element sizes),
//! not of the process's resident size: the driver, the window system and the allocator's slack
//! come on top, which is why the default leaves room below a desktop's memory.

use std::fmt;
use std::sync::atomic::{AtomicU64, Ordering};

/// The default limit: 2 GiB of CPU memory for scene data and its working copies.
pub const DEFAULT_LIMIT: u64 = 2 << 30;

/// The environment variable that sets the limit when `--memory-limit` is not given.
pub const LIMIT_VARIABLE: &str = "TESSERA_MEMORY_LIMIT";

/// A budget: a limit and the bytes reserved against it so far.
#[derive(Debug)]
pub struct Budget {
    limit: AtomicU64,
    reserved: AtomicU64,
}

/// The process's budget.
static PROCESS: Budget = Budget::new(DEFAULT_LIMIT);

/// The process's budget, which every amplifying path draws from.
pub fn process() -> &'static Budget {
    &PROCESS
}

/// Bytes held against a budget until dropped (or kept for the rest of the run).
#[must_use = "dropping a reservation releases it at once"]
#[derive(Debug)]
pub struct Reservation {
    budget: &'static Budget,
    bytes: u64,
}

impl Reservation {
    /// Leaves the bytes reserved for the rest of the process (data that lives until exit).
    pub fn keep(self) {
        std::mem::forget(self);
    }

    pub fn bytes(&self) -> u64 {
        self.bytes
    }
}

impl Drop for Reservation {
    fn drop(&mut self) {
        self.budget
            .reserved
            .fetch_sub(self.bytes, Ordering::Relaxed);
    }
}

/// The budget's state at one point: dropping it gives back everything reserved since, kept
/// reservations included — for a caller that builds one scene after another and drops each
/// before the next (`tessera bench`). Reservations still alive from before are untouched; none
/// made since may outlive it.
#[must_use = "dropping a checkpoint gives back at once what was reserved since"]
#[derive(Debug)]
pub struct Checkpoint {
    budget: &'static Budget,
    reserved: u64,
}

impl Drop for Checkpoint {
    fn drop(&mut self) {
        self.budget.reserved.store(self.reserved, Ordering::Relaxed);
    }
}

/// Why a reservation was refused: the end of a sentence about the object ("... needs 1.9 GiB of
/// vertices; the limit is 2 GiB — lower `tessellation` ...").
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OverBudget {
    pub need: u64,
    pub limit: u64,
    /// Already reserved by what was loaded before.
    pub reserved: u64,
}

impl fmt::Display for OverBudget {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "the limit is {} ({LIMIT_VARIABLE} or --memory-limit raises it)",
            human(self.limit)
        )?;
        if self.reserved > 0 {
            write!(f, ", {} of it already taken", human(self.reserved))?;
        }
        Ok(())
    }
}

impl Budget {
    pub const fn new(limit: u64) -> Self {
        Self {
            limit: AtomicU64::new(limit),
            reserved: AtomicU64::new(0),
        }
    }

    pub fn set_limit(&self, bytes: u64) {
        self.limit.store(bytes, Ordering::Relaxed);
    }

    pub fn limit(&self) -> u64 {
        self.limit.load(Ordering::Relaxed)
    }

    pub fn reserved(&self) -> u64 {
        self.reserved.load(Ordering::Relaxed)
    }

    /// See [`Checkpoint`].
    pub fn checkpoint(&'static self) -> Checkpoint {
        Checkpoint {
            budget: self,
            reserved: self.reserved(),
        }
    }

    /// Reserves `bytes` if they fit under the limit with everything reserved so far.
    pub fn reserve(&'static self, bytes: u64) -> Result<Reservation, OverBudget> {
        let limit = self.limit();
        let mut current = self.reserved();
        loop {
            let total = current.saturating_add(bytes);
            if total > limit {
                return Err(OverBudget {
                    need: bytes,
                    limit,
                    reserved: current,
                });
            }
            match self.reserved.compare_exchange_weak(
                current,
                total,
                Ordering::Relaxed,
                Ordering::Relaxed,
            ) {
                Ok(_) => {
                    return Ok(Reservation {
                        budget: self,
                        bytes,
                    })
                }
                Err(now) => current = now,
            }
        }
    }

    /// [`reserve`](Budget::reserve), refused with the line "`what` needs SIZE of `of`; the limit
    /// is LIMIT — `hint`": what every caller prints, prefixed with its file and object.
    pub fn reserve_for(
        &'static self,
        bytes: u64,
        what: &str,
        of: &'static str,
        hint: &'static str,
    ) -> Result<Reservation, Refused> {
        self.reserve(bytes).map_err(|over| Refused {
            what: what.to_string(),
            of,
            over,
            hint,
        })
    }
}

/// A reservation refused, with what it was for: "tessellation 256 of 32 patches needs 1.9 GiB
/// of vertices and indices; the limit is 2 GiB (…) — lower `tessellation`".
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{what} needs {} of {of}; {over} — {hint}", human(.over.need))]
pub struct Refused {
    /// The thing that would have been built ("tessellation 256 of 32 patches").
    pub what: String,
    /// What its bytes are ("vertices and indices").
    pub of: &'static str,
    pub over: OverBudget,
    /// What the user can change.
    pub hint: &'static str,
}

/// A limit that does not read as a size.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("'{text}' is not a size (e.g. 512M, 2G, 1.5GiB)")]
pub struct NotASize {
    pub text: String,
}

/// [`LIMIT_VARIABLE`] set to something that is not a size.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{variable}: {error}")]
pub struct BadVariable {
    pub variable: &'static str,
    pub error: NotASize,
}

/// `bytes` for a message: "1.9 GiB", "716 MiB", "12 KiB", "300 B".
pub fn human(bytes: u64) -> String {
    const KIB: f64 = 1024.0;
    let b = bytes as f64;
    let trim = |s: String| s.strip_suffix(".0").map(str::to_string).unwrap_or(s);
    if b >= KIB * KIB * KIB {
        trim(format!("{:.1}", b / (KIB * KIB * KIB))) + " GiB"
    } else if b >= KIB * KIB {
        format!("{:.0} MiB", b / (KIB * KIB))
    } else if b >= KIB {
        format!("{:.0} KiB", b / KIB)
    } else {
        format!("{bytes} B")
    }
}

/// Parses a limit: a number of bytes with an optional unit K, M, G or T (powers of 1024; `KiB`,
/// `MB`, `g` are read the same way), e.g. `512M`, `2G`, `1.5GiB`, `1000000`.
pub fn parse_bytes(text: &str) -> Result<u64, NotASize> {
    let bad = || NotASize {
        text: text.to_string(),
    };
    let trimmed = text.trim();
    let split = trimmed
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(trimmed.len());
    let (number, unit) = trimmed.split_at(split);
    let number: f64 = number.parse().map_err(|_| bad())?;
    let unit = unit.trim().to_ascii_lowercase();
    let scale = match unit.trim_end_matches("ib").trim_end_matches('b') {
        "" => 1u64,
        "k" => 1 << 10,
        "m" => 1 << 20,
        "g" => 1 << 30,
        "t" => 1 << 40,
        _ => return Err(bad()),
    };
    let bytes = number * scale as f64;
    if !bytes.is_finite() || bytes < 1.0 || bytes > u64::MAX as f64 {
        return Err(bad());
    }
    Ok(bytes as u64)
}

/// Sets the process's limit from `--memory-limit` (when given) or [`LIMIT_VARIABLE`].
pub fn configure(flag: Option<u64>) -> Result<(), BadVariable> {
    let limit = match flag {
        Some(bytes) => bytes,
        None => match std::env::var(LIMIT_VARIABLE) {
            Ok(text) => parse_bytes(&text).map_err(|error| BadVariable {
                variable: LIMIT_VARIABLE,
                error,
            })?,
            Err(_) => DEFAULT_LIMIT,
        },
    };
    process().set_limit(limit);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_in_powers_of_1024() {
        assert_eq!(parse_bytes("1000"), Ok(1000));
        assert_eq!(parse_bytes("512M"), Ok(512 << 20));
        assert_eq!(parse_bytes("2G"), Ok(2 << 30));
        assert_eq!(parse_bytes("2 GiB"), Ok(2 << 30));
        assert_eq!(parse_bytes("1.5gb"), Ok(3 << 29));
        assert_eq!(parse_bytes("64k"), Ok(64 << 10));
        for bad in ["", "G", "-1G", "2X", "0", "nan", "1e400"] {
            assert!(parse_bytes(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn sizes_print_for_people() {
        assert_eq!(human(2 << 30), "2 GiB");
        assert_eq!(human(2040 << 20), "2 GiB");
        assert_eq!(human(1_932_735_283), "1.8 GiB");
        assert_eq!(human(716 << 20), "716 MiB");
        assert_eq!(human(12 << 10), "12 KiB");
        assert_eq!(human(300), "300 B");
    }

    #[test]
    fn reservations_add_up_to_the_limit_and_release_on_drop() {
        static BUDGET: Budget = Budget::new(1000);
        let a = BUDGET.reserve(600).unwrap();
        let refused = BUDGET.reserve(401).unwrap_err();
        assert_eq!(
            refused,
            OverBudget {
                need: 401,
                limit: 1000,
                reserved: 600
            }
        );
        let b = BUDGET.reserve(400).unwrap();
        assert_eq!(BUDGET.reserved(), 1000);
        drop(a);
        assert_eq!(BUDGET.reserved(), 400);
        b.keep();
        assert_eq!(BUDGET.reserved(), 400, "kept for the rest of the run");
        let line = BUDGET
            .reserve_for(
                2 << 30,
                "tessellation 256",
                "vertices",
                "lower `tessellation`",
            )
            .unwrap_err()
            .to_string();
        assert_eq!(
            line,
            "tessellation 256 needs 2 GiB of vertices; the limit is 1000 B \
             (TESSERA_MEMORY_LIMIT or --memory-limit raises it), 400 B of it already taken \
             — lower `tessellation`"
        );
        // Nothing can overflow the count.
        assert!(BUDGET.reserve(u64::MAX).is_err());
        // A checkpoint gives back what was kept after it.
        {
            let _scene = BUDGET.checkpoint();
            BUDGET.reserve(500).unwrap().keep();
            assert_eq!(BUDGET.reserved(), 900);
        }
        assert_eq!(BUDGET.reserved(), 400);
    }
}
