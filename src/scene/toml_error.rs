//! toml's errors, rewritten for the scene file's author: one line, the key's path, the problem in
//! the file's words (keys and tables, not serde's fields and maps) and the line number.

use super::schema_keys::{keys_of, required_of};

/// Turns toml's multi-line error (source excerpt, carets) into one line: the key's path, the problem in
/// the scene file's words (keys, not serde's "fields"), and the line number computed from the span.
pub(super) fn describe_toml_error(text: &str, err: &toml::de::Error) -> String {
    // The message is in the file's words already: the schema's values say what they expect
    // themselves (`schema_values`); unknown and missing keys are found from the schema below.
    let message = one_line(err.message());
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

    // An unknown key: the key at the error's span is not one its table accepts (the schema's own
    // list, `schema_keys`), whatever words serde or toml used for it.
    if let Some((key, table)) = key_at_span(text, span.clone(), line_start, line_end, table.clone())
    {
        if let Some(keys) = keys_of(&table.schema_path()) {
            if !keys.contains(&key.as_str()) {
                let hint = match keys {
                    [] => String::new(),
                    [one] => format!("; expected {one}"),
                    many => format!("; expected one of {}", many.join(", ")),
                };
                return format!(
                    "unknown key '{key}' {} (line {line_no}){hint}",
                    table.location()
                );
            }
        }
    }
    // A key missing from a table: the error is at the table itself (its header, or an inline
    // table's brace), and the table in the file lacks the key its type requires
    // (`schema_keys::required_of`).
    if let Some((key, table)) = missing_key(
        text,
        span.clone(),
        prefix,
        line_start,
        line_end,
        table.clone(),
    ) {
        return format!("missing key '{key}' {} (line {line_no})", table.location());
    }
    if let Some(key) = key_before_value(prefix) {
        return format!("{}{key}: {message} (line {line_no})", table.path());
    }
    // A bad element of an array written over several lines: the key is on the line where the
    // value began. Only where the text is valid TOML (so the schema refused a value, rather than
    // the parser a line), and the error's line is not a table header.
    if table_header(&text[line_start..line_end]).is_none() && text.parse::<toml::Table>().is_ok() {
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

/// The key an error's span covers, with the table it is in: a `key` followed by `=` (in a table
/// or an inline table), or on a `[header]` line its table, whose last part is a key of the table
/// above it. `None` where the span is a value.
fn key_at_span(
    text: &str,
    span: std::ops::Range<usize>,
    line_start: usize,
    line_end: usize,
    table: Table,
) -> Option<(String, Table)> {
    let start = span.start.min(text.len());
    let end = span.end.clamp(start, text.len());
    let raw = text.get(start..end)?.trim();
    // A span over several lines, or an inline table, is a whole table (a key missing from it).
    if raw.contains('\n') || raw.starts_with('{') {
        return None;
    }
    let followed_by_equals = text[end..].trim_start().starts_with('=');
    let header = table_header(&text[line_start..line_end]);
    if let Some((name, _)) = header.filter(|_| !raw.contains('=') && !followed_by_equals) {
        let (parent, key) = match name.rsplit_once('.') {
            Some((parent, key)) => (Table::Named(parent.to_string()), key.to_string()),
            None => (Table::Top, name),
        };
        return Some((key, parent));
    }
    let key = match raw.split_once('=') {
        Some((key, _)) => key,
        None if followed_by_equals => raw,
        None => return None,
    };
    let key = key.trim().trim_matches(|c| c == '"' || c == '\'');
    (!key.is_empty()).then(|| (key.to_string(), table))
}

/// The key required by the table an error's span is at (a `[header]`, or an inline table's
/// `{`) that the table in the file lacks, with that table.
fn missing_key(
    text: &str,
    span: std::ops::Range<usize>,
    prefix: &str,
    line_start: usize,
    line_end: usize,
    table: Table,
) -> Option<(&'static str, Table)> {
    let start = span.start.min(text.len());
    let at_brace = text[start..].starts_with('{');
    let table = match key_before_value(prefix) {
        Some(key) if at_brace => match table {
            Table::Top => Table::Named(key.to_string()),
            other => Table::Named(format!("{}{key}", other.path())),
        },
        _ if table_header(&text[line_start..line_end]).is_some() => table,
        _ => return None,
    };
    let required = required_of(&table.schema_path())?;
    let document: toml::Table = text.parse().ok()?;
    let in_file = match &table {
        Table::Top => Some(&document),
        Table::Named(name) => name
            .split('.')
            .try_fold(&document, |at, part| at.get(part)?.as_table()),
        Table::ArrayElement(name, i) => document.get(name)?.as_array()?.get(*i)?.as_table(),
    }?;
    (!in_file.contains_key(required)).then_some((required, table))
}

/// Which table an error position is in, found from the last `[header]` above it (or an inline table).
#[derive(Debug, Clone, PartialEq)]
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

    /// The table's name in the schema (`schema_keys::keys_of`): "", "camera", "object".
    fn schema_path(&self) -> String {
        match self {
            Table::Top => String::new(),
            Table::Named(name) | Table::ArrayElement(name, _) => name.clone(),
        }
    }

    /// Prefix of a key path: `""`, `"camera."`, `"object[1]."`.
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
