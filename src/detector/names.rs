//! Class names from a model's ONNX metadata.
//!
//! Ultralytics writes the `names` metadata entry as the Python `repr` of a dict,
//! `{0: 'forklift', 1: 'pallet', ...}`; other exporters write JSON (`{"0": "forklift"}`) or a list
//! (`['forklift', 'pallet']`). [`parse_names`] accepts all three and returns the names indexed by
//! class id; the ids must be exactly `0..n`.

/// Why a `names` string could not be parsed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("metadata `names` {text:?}: {reason}")]
pub struct NamesError {
    /// The text that was parsed (shortened when long).
    pub text: String,
    pub reason: String,
}

/// Parses a `names` metadata string into names indexed by class id.
pub fn parse_names(text: &str) -> Result<Vec<String>, NamesError> {
    let fail = |reason: String| NamesError {
        text: text.chars().take(120).collect(),
        reason,
    };
    let mut p = Parser {
        s: text.as_bytes(),
        i: 0,
    };
    p.skip_ws();
    let names = match p.peek() {
        Some(b'{') => {
            p.i += 1;
            let mut entries: Vec<(usize, String)> = Vec::new();
            loop {
                p.skip_ws();
                if p.eat(b'}') {
                    break;
                }
                let id = p.key().map_err(&fail)?;
                p.skip_ws();
                if !p.eat(b':') {
                    return Err(fail(format!("expected ':' after key {id} at byte {}", p.i)));
                }
                p.skip_ws();
                let name = p.string().map_err(&fail)?;
                entries.push((id, name));
                p.skip_ws();
                if p.eat(b',') {
                    continue;
                }
                p.skip_ws();
                if p.eat(b'}') {
                    break;
                }
                return Err(fail(format!("expected ',' or '}}' at byte {}", p.i)));
            }
            entries.sort_by_key(|(id, _)| *id);
            for (expected, (id, _)) in entries.iter().enumerate() {
                if *id != expected {
                    return Err(fail(format!(
                        "class ids must be 0..{} without gaps or repeats; found {id} where {expected} was expected",
                        entries.len()
                    )));
                }
            }
            entries.into_iter().map(|(_, n)| n).collect::<Vec<_>>()
        }
        Some(b'[') => {
            p.i += 1;
            let mut names = Vec::new();
            loop {
                p.skip_ws();
                if p.eat(b']') {
                    break;
                }
                names.push(p.string().map_err(&fail)?);
                p.skip_ws();
                if p.eat(b',') {
                    continue;
                }
                p.skip_ws();
                if p.eat(b']') {
                    break;
                }
                return Err(fail(format!("expected ',' or ']' at byte {}", p.i)));
            }
            names
        }
        _ => return Err(fail("expected a dict '{...}' or a list '[...]'".into())),
    };
    p.skip_ws();
    if p.i != p.s.len() {
        return Err(fail(format!("trailing text at byte {}", p.i)));
    }
    if names.is_empty() {
        return Err(fail("no class names".into()));
    }
    Ok(names)
}

struct Parser<'a> {
    s: &'a [u8],
    i: usize,
}

impl Parser<'_> {
    fn peek(&self) -> Option<u8> {
        self.s.get(self.i).copied()
    }

    fn eat(&mut self, c: u8) -> bool {
        if self.peek() == Some(c) {
            self.i += 1;
            true
        } else {
            false
        }
    }

    fn skip_ws(&mut self) {
        while self.peek().is_some_and(|c| c.is_ascii_whitespace()) {
            self.i += 1;
        }
    }

    /// A class id: a bare integer or a quoted one (JSON keys are strings).
    fn key(&mut self) -> Result<usize, String> {
        let text = match self.peek() {
            Some(b'\'' | b'"') => self.string()?,
            _ => {
                let start = self.i;
                while self.peek().is_some_and(|c| c.is_ascii_digit()) {
                    self.i += 1;
                }
                String::from_utf8_lossy(&self.s[start..self.i]).into_owned()
            }
        };
        text.trim()
            .parse::<usize>()
            .map_err(|_| format!("class id {text:?} is not a non-negative integer"))
    }

    /// A single- or double-quoted string with backslash escapes.
    fn string(&mut self) -> Result<String, String> {
        let quote = match self.peek() {
            Some(q @ (b'\'' | b'"')) => q,
            _ => return Err(format!("expected a quoted name at byte {}", self.i)),
        };
        self.i += 1;
        let mut out = Vec::new();
        loop {
            match self.peek() {
                None => return Err("unterminated string".into()),
                Some(c) if c == quote => {
                    self.i += 1;
                    break;
                }
                Some(b'\\') => {
                    self.i += 1;
                    match self.peek() {
                        None => return Err("unterminated escape".into()),
                        Some(b'n') => out.push(b'\n'),
                        Some(b't') => out.push(b'\t'),
                        Some(c) => out.push(c),
                    }
                    self.i += 1;
                }
                Some(c) => {
                    out.push(c);
                    self.i += 1;
                }
            }
        }
        String::from_utf8(out).map_err(|_| "name is not valid UTF-8".into())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ultralytics_dict() {
        let names = parse_names(
            "{0: 'forklift', 1: 'pallet', 2: 'pallet_truck', 3: 'small_load_carrier', 4: 'stillage'}",
        )
        .unwrap();
        assert_eq!(names, crate::detector::LOCO_CLASSES);
    }

    #[test]
    fn out_of_order_json_and_list_forms() {
        assert_eq!(
            parse_names(r#"{"1": "b", "0": "a"}"#).unwrap(),
            vec!["a", "b"]
        );
        assert_eq!(parse_names(" ['a', \"b\",] ").unwrap(), vec!["a", "b"]);
        assert_eq!(
            parse_names(r#"{0: 'it\'s', 1: "two words"}"#).unwrap(),
            vec!["it's", "two words"]
        );
    }

    #[test]
    fn malformed_names_are_errors() {
        for bad in [
            "",
            "forklift",
            "{0: 'a', 2: 'b'}",
            "{0: 'a', 0: 'b'}",
            "{0 'a'}",
            "{0: 'a'",
            "{-1: 'a'}",
            "{}",
            "{0: 'a'} extra",
            "{0: a}",
        ] {
            assert!(parse_names(bad).is_err(), "{bad:?} parsed");
        }
    }
}
