//! Minimal CSV writing and reading (RFC 4180 quoting, one header row).

use std::fmt;
use std::io;
use std::path::Path;

/// Renders a header and rows as CSV text (fields with commas, quotes or line breaks are quoted).
pub fn to_string<S: AsRef<str>>(header: &[&str], rows: &[Vec<S>]) -> String {
    let mut out = String::new();
    push_row(&mut out, header.iter().copied());
    for r in rows {
        push_row(&mut out, r.iter().map(|s| s.as_ref()));
    }
    out
}

fn push_row<'a>(out: &mut String, fields: impl Iterator<Item = &'a str>) {
    for (k, f) in fields.enumerate() {
        if k > 0 {
            out.push(',');
        }
        if f.contains([',', '"', '\n', '\r']) {
            out.push('"');
            out.push_str(&f.replace('"', "\"\""));
            out.push('"');
        } else {
            out.push_str(f);
        }
    }
    out.push('\n');
}

/// Writes a CSV file atomically (see [`write_atomic`](super::write_atomic)).
pub fn write<S: AsRef<str>>(path: &Path, header: &[&str], rows: &[Vec<S>]) -> io::Result<()> {
    super::write_atomic(path, to_string(header, rows).as_bytes())
}

/// A CSV table as read: the header and the rows, all as strings.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Table {
    /// The header's column names (trimmed).
    pub header: Vec<String>,
    /// The data rows (fields trimmed); blank lines are skipped.
    pub rows: Vec<Vec<String>>,
    /// The 1-based line number of each row in the file, for error messages.
    pub lines: Vec<usize>,
}

/// Why a CSV file could not be read.
#[derive(Debug)]
pub enum ReadError {
    /// The file could not be opened or read.
    Io(io::Error),
    /// The file has no header row.
    Empty,
    /// A row's field count differs from the header's.
    Ragged {
        /// 1-based line number.
        line: usize,
        /// Fields found.
        found: usize,
        /// Fields expected.
        expected: usize,
    },
    /// A quoted field is not closed.
    UnclosedQuote {
        /// 1-based line number where the field starts.
        line: usize,
    },
}

impl fmt::Display for ReadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ReadError::Io(e) => write!(f, "{e}"),
            ReadError::Empty => write!(f, "the file is empty; it needs a header row"),
            ReadError::Ragged {
                line,
                found,
                expected,
            } => write!(
                f,
                "line {line} has {found} field(s) but the header has {expected}"
            ),
            ReadError::UnclosedQuote { line } => {
                write!(f, "the quoted field starting on line {line} is not closed")
            }
        }
    }
}

impl std::error::Error for ReadError {}

/// Parses CSV text: the first non-blank line is the header; every row must have as many fields.
pub fn parse(text: &str) -> Result<Table, ReadError> {
    let records = split_records(text)?;
    let mut it = records.into_iter();
    let (_, header) = it.next().ok_or(ReadError::Empty)?;
    let mut t = Table {
        header,
        ..Table::default()
    };
    for (line, r) in it {
        if r.len() != t.header.len() {
            return Err(ReadError::Ragged {
                line,
                found: r.len(),
                expected: t.header.len(),
            });
        }
        t.rows.push(r);
        t.lines.push(line);
    }
    Ok(t)
}

/// Reads and parses a CSV file.
pub fn read(path: &Path) -> Result<Table, ReadError> {
    let text = std::fs::read_to_string(path).map_err(ReadError::Io)?;
    parse(&text)
}

/// Splits text into records of trimmed fields, skipping blank lines; each with its line number.
fn split_records(text: &str) -> Result<Vec<(usize, Vec<String>)>, ReadError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut out = Vec::new();
    let mut fields = Vec::new();
    let mut field = String::new();
    let mut line = 1;
    let mut start_line = 1;
    let mut quoted = false;
    let mut quote_line = 0;
    let mut chars = text.chars().peekable();
    let mut any = false;
    while let Some(c) = chars.next() {
        if quoted {
            match c {
                '"' if chars.peek() == Some(&'"') => {
                    chars.next();
                    field.push('"');
                }
                '"' => quoted = false,
                '\n' => {
                    line += 1;
                    field.push(c);
                }
                _ => field.push(c),
            }
            continue;
        }
        match c {
            '"' => {
                quoted = true;
                quote_line = line;
                any = true;
            }
            ',' => {
                fields.push(field.trim().to_string());
                field.clear();
                any = true;
            }
            '\n' | '\r' => {
                if c == '\r' && chars.peek() == Some(&'\n') {
                    chars.next();
                }
                if any || !field.trim().is_empty() {
                    fields.push(field.trim().to_string());
                    out.push((start_line, std::mem::take(&mut fields)));
                }
                field.clear();
                any = false;
                line += 1;
                start_line = line;
            }
            _ => field.push(c),
        }
    }
    if quoted {
        return Err(ReadError::UnclosedQuote { line: quote_line });
    }
    if any || !field.trim().is_empty() {
        fields.push(field.trim().to_string());
        out.push((start_line, fields));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip() {
        let rows = vec![
            vec!["1".to_string(), "a,b".to_string()],
            vec!["2".to_string(), "say \"hi\"".to_string()],
        ];
        let s = to_string(&["n", "text"], &rows);
        assert_eq!(s, "n,text\n1,\"a,b\"\n2,\"say \"\"hi\"\"\"\n");
        let t = parse(&s).unwrap();
        assert_eq!(t.header, vec!["n", "text"]);
        assert_eq!(t.rows, rows);
        assert_eq!(t.lines, vec![2, 3]);
    }

    #[test]
    fn blank_lines_crlf_and_errors() {
        let t = parse("x, y\r\n\r\n0.5, 1\r\n2,3").unwrap();
        assert_eq!(t.header, vec!["x", "y"]);
        assert_eq!(t.rows.len(), 2);
        assert_eq!(t.lines, vec![3, 4]);
        assert!(matches!(parse(""), Err(ReadError::Empty)));
        assert!(matches!(
            parse("x,y\n1\n"),
            Err(ReadError::Ragged { line: 2, .. })
        ));
        assert!(matches!(
            parse("x\n\"1\n"),
            Err(ReadError::UnclosedQuote { line: 2 })
        ));
    }
}
