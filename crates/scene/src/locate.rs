//! Finds where a value sits in a JSON text, so that a fault found after parsing (a body
//! outside the domain, a nozzle inside a solid) is reported at its line like a parse error.

use std::path::Path;

use crate::error::SceneError;

/// A fault at the field `path` of the JSON `text` read from `source`, at the line where
/// that field's value starts (or where the deepest part of the path that exists does).
pub fn located(text: &str, source: &Path, path: &str, message: String) -> SceneError {
    let (line, column) = locate(text, path).unwrap_or((1, 1));
    SceneError::Json {
        path: source.to_path_buf(),
        line,
        column,
        field: Some(path.to_string()),
        message,
    }
}

/// One step of a path into a JSON document.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Segment {
    /// A key of an object.
    Key(String),
    /// An index into an array.
    Index(usize),
}

/// Splits a path such as `bodies[1].shape.radius` into segments.
pub fn parse_path(path: &str) -> Vec<Segment> {
    let mut out = Vec::new();
    for part in path.split('.').filter(|p| !p.is_empty()) {
        let mut rest = part;
        if let Some(open) = rest.find('[') {
            if open > 0 {
                out.push(Segment::Key(rest[..open].to_string()));
            }
            rest = &rest[open..];
            while let Some(close) = rest.find(']') {
                if let Ok(i) = rest[1..close].parse() {
                    out.push(Segment::Index(i));
                }
                rest = &rest[close + 1..];
                if !rest.starts_with('[') {
                    break;
                }
            }
        } else {
            out.push(Segment::Key(rest.to_string()));
        }
    }
    out
}

/// The 1-based line and column where the value at `path` starts in `text`, or of the
/// deepest part of the path that exists; `None` if the text is not JSON at all.
pub fn locate(text: &str, path: &str) -> Option<(usize, usize)> {
    let segments = parse_path(path);
    let mut s = Scanner {
        bytes: text.as_bytes(),
        at: 0,
    };
    s.skip_ws();
    let mut best = s.at;
    for seg in &segments {
        match s.find(seg) {
            Some(()) => best = s.at,
            None => break,
        }
    }
    (best <= text.len()).then(|| line_column(text, best))
}

/// The 1-based line and column of byte offset `at`.
pub fn line_column(text: &str, at: usize) -> (usize, usize) {
    let before = &text.as_bytes()[..at.min(text.len())];
    let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
    let column = at - before.iter().rposition(|&b| b == b'\n').map_or(0, |p| p + 1) + 1;
    (line, column)
}

struct Scanner<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Scanner<'_> {
    fn peek(&self) -> Option<u8> {
        self.bytes.get(self.at).copied()
    }

    fn skip_ws(&mut self) {
        while matches!(self.peek(), Some(b' ' | b'\t' | b'\n' | b'\r')) {
            self.at += 1;
        }
    }

    /// Moves from the start of a container to the start of its member `seg`.
    fn find(&mut self, seg: &Segment) -> Option<()> {
        match (self.peek()?, seg) {
            (b'{', Segment::Key(key)) => {
                self.at += 1;
                loop {
                    self.skip_ws();
                    if self.peek()? == b'}' {
                        return None;
                    }
                    let name = self.string()?;
                    self.skip_ws();
                    if self.peek()? != b':' {
                        return None;
                    }
                    self.at += 1;
                    self.skip_ws();
                    if name == *key {
                        return Some(());
                    }
                    self.value()?;
                    self.skip_ws();
                    if self.peek()? == b',' {
                        self.at += 1;
                    }
                }
            }
            (b'[', Segment::Index(i)) => {
                self.at += 1;
                let mut k = 0;
                loop {
                    self.skip_ws();
                    if self.peek()? == b']' {
                        return None;
                    }
                    if k == *i {
                        return Some(());
                    }
                    self.value()?;
                    self.skip_ws();
                    if self.peek()? == b',' {
                        self.at += 1;
                    }
                    k += 1;
                }
            }
            _ => None,
        }
    }

    /// Reads a string (at its opening quote) and returns it unescaped enough to compare
    /// keys (escapes are kept as written: keys of the formats here are plain).
    fn string(&mut self) -> Option<String> {
        if self.peek()? != b'"' {
            return None;
        }
        let start = self.at + 1;
        self.at += 1;
        loop {
            match self.peek()? {
                b'\\' => self.at += 2,
                b'"' => {
                    let s = String::from_utf8_lossy(&self.bytes[start..self.at]).into_owned();
                    self.at += 1;
                    return Some(s);
                }
                _ => self.at += 1,
            }
        }
    }

    /// Skips one value of any kind.
    fn value(&mut self) -> Option<()> {
        match self.peek()? {
            b'"' => self.string().map(|_| ()),
            open @ (b'{' | b'[') => {
                let close = if open == b'{' { b'}' } else { b']' };
                self.at += 1;
                loop {
                    self.skip_ws();
                    match self.peek()? {
                        c if c == close => {
                            self.at += 1;
                            return Some(());
                        }
                        b',' | b':' => self.at += 1,
                        _ => self.value()?,
                    }
                }
            }
            _ => {
                while !matches!(
                    self.peek(),
                    None | Some(b',' | b'}' | b']' | b' ' | b'\t' | b'\n' | b'\r')
                ) {
                    self.at += 1;
                }
                Some(())
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "{\n  \"a\": 1,\n  \"bodies\": [\n    {\"x\": [1, 2]},\n    {\"name\": \"b\\\"q\",\n     \"shape\": {\"radius\": -1}}\n  ]\n}";

    #[test]
    fn paths_split_into_keys_and_indices() {
        assert_eq!(
            parse_path("bodies[1].shape.radius"),
            vec![
                Segment::Key("bodies".into()),
                Segment::Index(1),
                Segment::Key("shape".into()),
                Segment::Key("radius".into())
            ]
        );
        assert_eq!(
            parse_path("m[0][2]"),
            vec![Segment::Key("m".into()), Segment::Index(0), Segment::Index(2)]
        );
    }

    #[test]
    fn values_are_found_at_their_line() {
        assert_eq!(locate(TEXT, "a"), Some((2, 8)));
        assert_eq!(locate(TEXT, "bodies[0]"), Some((4, 5)));
        assert_eq!(locate(TEXT, "bodies[1].shape.radius"), Some((6, 26)));
        // A missing member gives the deepest part that exists.
        assert_eq!(locate(TEXT, "bodies[1].shape.center"), Some((6, 15)));
        assert_eq!(locate(TEXT, "bodies[7]"), Some((3, 13)));
        assert_eq!(locate("", "a"), Some((1, 1)));
    }
}
