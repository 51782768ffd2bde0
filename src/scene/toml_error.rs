//! toml's errors, rewritten for the scene file's author: one line, the key's path, the problem in
//! the file's words (keys and tables, not serde's fields and maps) and the line number.

/// Turns toml's multi-line error (source excerpt, carets) into one line: the key's path, the problem in
/// the scene file's words (keys, not serde's "fields"), and the line number computed from the span.
pub(super) fn describe_toml_error(text: &str, err: &toml::de::Error) -> String {
    let message = one_line(err.message())
        .replace("expected f32", "expected a number")
        .replace("expected i64", "expected an integer")
        .replace("expected a sequence", "expected an array")
        .replace("invalid type: map", "invalid type: table")
        .replace("invalid type: sequence", "invalid type: array");
    let Some(span) = err.span() else {
        return message;
    };
    let start = span.start.min(text.len());
    let line_no = text[..start].matches('\n').count() + 1;
    let line_start = text[..start].rfind('\n').map_or(0, |i| i + 1);
    let line_end = text[start..].find('\n').map_or(text.len(), |i| start + i);
    let prefix = &text[line_start..start];
    // Up to the end of the error's line: a missing key's span starts at its table's header.
    let table = enclosing_table(&text[..line_end], prefix);

    if let Some(rest) = message.strip_prefix("unknown field `") {
        let (key, expected) = rest.split_once('`').unwrap_or((rest, ""));
        let expected = expected.trim_start_matches(',').trim().replace('`', "");
        let hint = if expected.is_empty() {
            String::new()
        } else {
            format!("; {expected}")
        };
        // An unknown table's span is its own header: it is unknown in the table above it.
        let table = match table_header(&text[line_start..line_end]) {
            Some((name, _)) => match name.rsplit_once('.') {
                Some((parent, _)) => Table::Named(parent.to_string()),
                None => Table::Top,
            },
            None => table,
        };
        return format!(
            "unknown key '{key}' {} (line {line_no}){hint}",
            table.location()
        );
    }
    if let Some(rest) = message.strip_prefix("missing field `") {
        let key = rest.trim_end_matches('`');
        // A missing top-level key has an empty span at 0: a line number would point nowhere useful.
        if span.is_empty() {
            return format!("missing key '{key}' at the top level");
        }
        return format!("missing key '{key}' {} (line {line_no})", table.location());
    }
    if let Some(key) = key_before_value(prefix) {
        return format!("{}{key}: {message} (line {line_no})", table.path());
    }
    // A bad element of an array written over several lines: the key is on the line where the value began.
    if message.starts_with("invalid ") && table_header(&text[line_start..line_end]).is_none() {
        let key_line = text[..line_start].lines().rev().find(|l| l.contains('='));
        if let Some(key) = key_line.and_then(key_before_value) {
            return format!("{}{key}: {message} (line {line_no})", table.path());
        }
    }
    // A table of the wrong kind (`[object]` for `[[object]]`): the span is its header.
    match table_header(&text[line_start..line_end]) {
        Some((name, _)) => format!("{name}: {message} (line {line_no})"),
        None => format!("{message} (line {line_no})"),
    }
}

/// Which table an error position is in, found from the last `[header]` above it (or an inline table).
#[derive(Debug, PartialEq)]
pub(super) enum Table {
    Top,
    Named(String),
    /// `[[name]]` number `index` (from 0) in the file.
    ArrayElement(String, usize),
}

impl Table {
    /// For "unknown key 'k' …".
    fn location(&self) -> String {
        match self {
            Table::Top => "at the top level".to_string(),
            Table::Named(name) => format!("in [{name}]"),
            Table::ArrayElement(name, i) => format!("in {name}[{i}]"),
        }
    }

    /// Prefix of a key path: "", "camera.", "object[1].".
    fn path(&self) -> String {
        match self {
            Table::Top => String::new(),
            Table::Named(name) => format!("{name}."),
            Table::ArrayElement(name, i) => format!("{name}[{i}]."),
        }
    }
}

/// The table containing the end of `before` (the text up to the error); `line_prefix` is the error's line
/// up to the error, checked for an inline table (`camera = { … }`).
pub(super) fn enclosing_table(before: &str, line_prefix: &str) -> Table {
    if let Some(brace) = line_prefix.rfind('{') {
        if let Some(key) = key_before_value(&line_prefix[..brace]) {
            return Table::Named(key.to_string());
        }
    }
    let mut table = Table::Top;
    let mut counts: Vec<(String, usize)> = Vec::new();
    for line in before.lines() {
        let Some((name, is_array)) = table_header(line) else {
            continue;
        };
        table = if is_array {
            let index = match counts.iter_mut().find(|(n, _)| *n == name) {
                Some((_, count)) => {
                    *count += 1;
                    *count - 1
                }
                None => {
                    counts.push((name.clone(), 1));
                    0
                }
            };
            Table::ArrayElement(name, index)
        } else {
            Table::Named(name)
        };
    }
    table
}

/// `[name]` → (name, false), `[[name]]` → (name, true); anything else (including an array value that
/// starts a line, like `[1, 2, 3],`) → None.
pub(super) fn table_header(line: &str) -> Option<(String, bool)> {
    let line = line.trim_start();
    let (inner, is_array) = match line.strip_prefix("[[") {
        Some(rest) => (rest, true),
        None => (line.strip_prefix('[')?, false),
    };
    let name = inner.split(']').next()?.trim();
    let first = name.chars().next()?;
    if !(first.is_alphabetic() || first == '_' || first == '"' || first == '\'') {
        return None;
    }
    Some((
        name.trim_matches(|c| c == '"' || c == '\'').to_string(),
        is_array,
    ))
}

/// The key of the `key = value` whose value starts (or is being read) at the end of `prefix`.
pub(super) fn key_before_value(prefix: &str) -> Option<&str> {
    let eq = prefix.rfind('=')?;
    let before = prefix[..eq].trim_end();
    // Just past the last character that cannot be in a bare key (which may be several bytes long).
    let start = before
        .char_indices()
        .rev()
        .find(|&(_, c)| !(c.is_alphanumeric() || c == '_' || c == '-'))
        .map_or(0, |(i, c)| i + c.len_utf8());
    let key = &before[start..];
    (!key.is_empty()).then_some(key)
}

/// Joins a multi-line message into one line.
pub(super) fn one_line(message: &str) -> String {
    message
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join(": ")
}
