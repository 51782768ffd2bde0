//! The `.bpt` Bézier patch text format (Newell's teapot ships in it).
//!
//! ```text
//! 32            ← number of patches
//! 3 3           ← patch 1: degree in u, degree in v
//! 1.4 0.0 2.4   ← (3+1)(3+1) control points, row by row (u along a row)
//! …
//! ```
//!
//! Blank lines, surrounding whitespace, Windows line endings and a UTF-8 byte-order mark are
//! tolerated; anything else that is not exactly the format is an error naming its line, so a user
//! can open the file at the right place. Errors at end of file name the line after the last one.

use glam::DVec3;

use super::patch::BezierPatch;

/// The largest degree accepted. The format allows any, but beyond 16 a patch is almost certainly a
/// corrupt file rather than a model, and evaluation cost grows with the square of the degree.
pub const MAX_DEGREE: usize = 16;

/// A parse failure. Displays as one line, `line N: what was wrong`, for the caller to prefix with
/// the file name.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("line {line}: {kind}")]
pub struct BptError {
    /// 1-based line number (for end-of-file errors, one past the last line).
    pub line: usize,
    pub kind: BptErrorKind,
}

/// A token for an error message: quoted when it is number-like text (a typo in a real `.bpt`),
/// else only described. A scene may name any file as its patches (`/etc/passwd`): its words must
/// not end up in an error line.
fn shown(token: &str) -> String {
    let numeric = |c: char| c.is_ascii_digit() || matches!(c, '+' | '-' | '.' | 'e' | 'E');
    if token.len() <= 32 && (token.chars().all(numeric) || token.parse::<f64>().is_ok()) {
        format!("{token:?}")
    } else {
        "text that is not a number".to_string()
    }
}

/// What went wrong, without the line number.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum BptErrorKind {
    #[error("empty file: expected the number of patches")]
    Empty,
    #[error("expected {expected} ({what}), found {found} numbers")]
    WrongCount {
        what: &'static str,
        expected: usize,
        found: usize,
    },
    #[error("expected a whole number ({what}), found {}", shown(.token))]
    NotAWholeNumber { what: &'static str, token: String },
    #[error("expected a number, found {}", shown(.token))]
    NotANumber { token: String },
    #[error("{token:?} is not a finite number")]
    NotFinite { token: String },
    #[error("the number of patches must be at least 1")]
    NoPatches,
    #[error("degree {degree} is out of range 1..={MAX_DEGREE}")]
    BadDegree { degree: usize },
    #[error("unexpected end of file: {announced} patches announced, only {found} present")]
    MissingPatches { announced: usize, found: usize },
    #[error("unexpected end of file in patch {patch}: control point {point} of {points} missing")]
    Truncated {
        patch: usize,
        point: usize,
        points: usize,
    },
    #[error("unexpected content after the last of {announced} patches")]
    TrailingContent { announced: usize },
}

/// Walks the non-blank lines, remembering line numbers.
struct Reader<'a> {
    lines: std::iter::Enumerate<std::str::Lines<'a>>,
    /// The number of the last line read (blank or not), so end of file can name the next one.
    last: usize,
}

impl<'a> Reader<'a> {
    fn new(text: &'a str) -> Self {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        Self {
            lines: text.lines().enumerate(),
            last: 0,
        }
    }

    /// The next non-blank line as `(line number, tokens)`, or `None` at end of file.
    fn next(&mut self) -> Option<(usize, Vec<&'a str>)> {
        for (index, line) in self.lines.by_ref() {
            self.last = index + 1;
            let tokens: Vec<&str> = line.split_whitespace().collect();
            if !tokens.is_empty() {
                return Some((self.last, tokens));
            }
        }
        None
    }

    /// The line number an end-of-file error should report.
    fn eof_line(&self) -> usize {
        self.last + 1
    }
}

fn error(line: usize, kind: BptErrorKind) -> BptError {
    BptError { line, kind }
}

fn expect_count(
    line: usize,
    tokens: &[&str],
    expected: usize,
    what: &'static str,
) -> Result<(), BptError> {
    if tokens.len() == expected {
        Ok(())
    } else {
        Err(error(
            line,
            BptErrorKind::WrongCount {
                what,
                expected,
                found: tokens.len(),
            },
        ))
    }
}

fn whole_number(line: usize, token: &str, what: &'static str) -> Result<usize, BptError> {
    token.parse().map_err(|_| {
        error(
            line,
            BptErrorKind::NotAWholeNumber {
                what,
                token: token.to_owned(),
            },
        )
    })
}

fn coordinate(line: usize, token: &str) -> Result<f64, BptError> {
    let x: f64 = token.parse().map_err(|_| {
        error(
            line,
            BptErrorKind::NotANumber {
                token: token.to_owned(),
            },
        )
    })?;
    if x.is_finite() {
        Ok(x)
    } else {
        // `f64::from_str` accepts "NaN" and "inf"; a control point cannot be either.
        Err(error(
            line,
            BptErrorKind::NotFinite {
                token: token.to_owned(),
            },
        ))
    }
}

/// Parses `.bpt` text into patches. See the module docs for the format.
pub fn parse_bpt(text: &str) -> Result<Vec<BezierPatch>, BptError> {
    let mut reader = Reader::new(text);
    let (line, tokens) = reader.next().ok_or_else(|| error(1, BptErrorKind::Empty))?;
    expect_count(line, &tokens, 1, "the number of patches")?;
    let announced = whole_number(line, tokens[0], "the number of patches")?;
    if announced == 0 {
        return Err(error(line, BptErrorKind::NoPatches));
    }

    // Capacity from the file only up to a sane bound: a corrupt count must not allocate gigabytes.
    let mut patches = Vec::with_capacity(announced.min(4096));
    for patch in 1..=announced {
        let missing = BptErrorKind::MissingPatches {
            announced,
            found: patch - 1,
        };
        let (line, tokens) = reader
            .next()
            .ok_or_else(|| error(reader.eof_line(), missing))?;
        expect_count(line, &tokens, 2, "the degrees in u and v")?;
        let mut degrees = [0; 2];
        for (degree, token) in degrees.iter_mut().zip(&tokens) {
            *degree = whole_number(line, token, "a degree")?;
            if !(1..=MAX_DEGREE).contains(degree) {
                return Err(error(line, BptErrorKind::BadDegree { degree: *degree }));
            }
        }
        let [degree_u, degree_v] = degrees;

        let points = (degree_u + 1) * (degree_v + 1);
        let mut net = Vec::with_capacity(points);
        for point in 1..=points {
            let truncated = BptErrorKind::Truncated {
                patch,
                point,
                points,
            };
            let (line, tokens) = reader
                .next()
                .ok_or_else(|| error(reader.eof_line(), truncated))?;
            expect_count(line, &tokens, 3, "x y z")?;
            net.push(DVec3::new(
                coordinate(line, tokens[0])?,
                coordinate(line, tokens[1])?,
                coordinate(line, tokens[2])?,
            ));
        }
        // Degrees, point count and finiteness were all checked above: exactly `BezierPatch::new`'s
        // conditions, but reported with line numbers.
        patches.push(BezierPatch {
            degree_u,
            degree_v,
            points: net,
        });
    }

    if let Some((line, _)) = reader.next() {
        return Err(error(line, BptErrorKind::TrailingContent { announced }));
    }
    Ok(patches)
}

#[cfg(test)]
mod tests {
    use super::*;

    const ONE_PATCH: &str = "1\n1 1\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n";

    #[test]
    fn parses_a_bilinear_patch() {
        let patches = parse_bpt(ONE_PATCH).expect("valid");
        assert_eq!(patches.len(), 1);
        assert_eq!((patches[0].degree_u, patches[0].degree_v), (1, 1));
        assert_eq!(patches[0].points[3], DVec3::new(1.0, 1.0, 0.0));
    }

    #[test]
    fn tolerates_crlf_blank_lines_bom_and_whitespace() {
        let messy =
            "\u{feff}\r\n  1  \r\n\r\n1\t1 \r\n0 0 0\r\n1 0 0\r\n\n0 1 0   \r\n1 1 0\r\n\r\n  \n";
        assert_eq!(parse_bpt(messy), parse_bpt(ONE_PATCH));
    }

    #[test]
    fn display_is_one_line_starting_with_the_line_number() {
        let e = parse_bpt("1\n1 1\n0 0 0\n1 0\n").expect_err("short line");
        let text = e.to_string();
        assert!(text.starts_with("line 4: "), "{text}");
        assert!(!text.contains('\n'));
    }
}
