//! A strict reader for the YAML that `cv::FileStorage` writes, into a [`Node`] tree.
//!
//! Read: an optional `%YAML:1.0` (or `%YAML 1.x`) directive and `---`, `#` comments, block
//! mappings by indentation (spaces only), block sequences (`- item`, also `- key: value`
//! starting a mapping), plain or quoted scalars, flow sequences `[ a, b, [c, d] ]` that may
//! run over several more-indented lines, and `!!tag` before a nested mapping
//! (`!!opencv-matrix`). Refused with the line and what to write instead: flow mappings
//! `{...}`, block scalars `|` `>`, anchors and aliases, several documents, duplicate keys,
//! tabs in indentation, nesting deeper than [`MAX_DEPTH`].

use std::path::{Path, PathBuf};

use super::{Node, Value};
use crate::engine::io::{At, ImportError};

/// Deepest nesting read; calibration files need 3, and a bound keeps hostile input from
/// exhausting the stack.
pub const MAX_DEPTH: usize = 64;

/// One non-empty line: 1-based number, indentation in spaces, text without comment.
#[derive(Clone, Copy)]
struct Line<'a> {
    no: usize,
    indent: usize,
    text: &'a str,
}

/// Parses the text into its top-level node (`path` is only used in messages).
pub fn parse(text: &str, path: &Path) -> Result<Node, ImportError> {
    let lines = content_lines(text, path)?;
    if lines.is_empty() {
        return Err(ImportError::NoCamerasIn {
            path: path.to_path_buf(),
            hint: "the file is empty; write one mapping per camera",
        });
    }
    let mut parser = Parser {
        lines,
        pos: 0,
        path: path.to_path_buf(),
    };
    let indent = parser.lines[0].indent;
    let root = parser.block(indent, 0)?;
    if let Some(line) = parser.lines.get(parser.pos) {
        return Err(parser.error(
            line.no,
            "unexpected indentation; align it with its siblings",
        ));
    }
    Ok(root)
}

/// The lines with content, after the directive and document markers.
fn content_lines<'a>(text: &'a str, path: &Path) -> Result<Vec<Line<'a>>, ImportError> {
    let syntax = |no: usize, message: &str| ImportError::Syntax {
        path: path.to_path_buf(),
        at: At(Some(no)),
        message: message.to_string(),
    };
    let mut lines = Vec::new();
    let mut started = false;
    for (i, raw) in text.lines().enumerate() {
        let no = i + 1;
        let text = strip_comment(raw).trim_end();
        let body = text.trim_start_matches(' ');
        if body.is_empty() {
            continue;
        }
        if body.starts_with('\t') {
            return Err(syntax(no, "a tab in the indentation; indent with spaces"));
        }
        let indent = text.len() - body.len();
        if indent == 0 && body.starts_with('%') {
            if started || !(body.starts_with("%YAML:") || body.starts_with("%YAML ")) {
                return Err(syntax(
                    no,
                    "only a %YAML directive is read, on the first line; remove this one",
                ));
            }
            continue;
        }
        if indent == 0 && (body == "---" || body.starts_with("--- ")) {
            if started {
                return Err(syntax(
                    no,
                    "a second YAML document; keep one document per file",
                ));
            }
            started = true;
            if body.len() > 3 {
                return Err(syntax(
                    no,
                    "content after '---'; start the mapping on the next line",
                ));
            }
            continue;
        }
        if indent == 0 && body == "..." {
            break;
        }
        started = true;
        lines.push(Line {
            no,
            indent,
            text: body,
        });
    }
    Ok(lines)
}

/// The line without a `#` comment (one at the start or after a space, outside quotes).
fn strip_comment(line: &str) -> &str {
    let mut quote: Option<char> = None;
    let mut previous = ' ';
    for (i, c) in line.char_indices() {
        match quote {
            Some(q) if c == q => quote = None,
            None if c == '"' || c == '\'' => quote = Some(c),
            None if c == '#' && previous.is_whitespace() => return &line[..i],
            _ => {}
        }
        previous = c;
    }
    line
}

struct Parser<'a> {
    lines: Vec<Line<'a>>,
    pos: usize,
    path: PathBuf,
}

fn is_item(text: &str) -> bool {
    text == "-" || text.starts_with("- ")
}

impl<'a> Parser<'a> {
    fn error(&self, no: usize, message: &str) -> ImportError {
        ImportError::Syntax {
            path: self.path.clone(),
            at: At(Some(no)),
            message: message.to_string(),
        }
    }

    /// The block (mapping or sequence) whose lines start at `indent`.
    fn block(&mut self, indent: usize, depth: usize) -> Result<Node, ImportError> {
        let line = self.lines[self.pos];
        if depth > MAX_DEPTH {
            return Err(self.error(
                line.no,
                "nested too deeply; calibration files need 3 levels",
            ));
        }
        if is_item(line.text) {
            self.sequence(indent, depth)
        } else {
            self.mapping(indent, depth)
        }
    }

    fn mapping(&mut self, indent: usize, depth: usize) -> Result<Node, ImportError> {
        let first = self.lines[self.pos].no;
        let mut entries: Vec<(String, Node)> = Vec::new();
        while let Some(&line) = self.lines.get(self.pos) {
            if line.indent < indent {
                break;
            }
            if line.indent > indent {
                return Err(self.error(
                    line.no,
                    "unexpected indentation; align it with its siblings",
                ));
            }
            if is_item(line.text) {
                return Err(self.error(
                    line.no,
                    "a '- ' item among 'key: value' lines; indent the list under its key",
                ));
            }
            let Some((key, rest)) = split_key(line.text) else {
                return Err(self.error(line.no, "expected 'key: value'"));
            };
            if entries.iter().any(|(k, _)| *k == key) {
                return Err(self.error(
                    line.no,
                    &format!("key '{key}' appears twice in this mapping; keep one"),
                ));
            }
            self.pos += 1;
            let value = self.value(rest, line, depth)?;
            entries.push((key, value));
        }
        Ok(Node {
            value: Value::Map(entries),
            tag: None,
            line: Some(first),
        })
    }

    fn sequence(&mut self, indent: usize, depth: usize) -> Result<Node, ImportError> {
        let first = self.lines[self.pos].no;
        let mut items = Vec::new();
        while let Some(&line) = self.lines.get(self.pos) {
            if line.indent != indent || !is_item(line.text) {
                break;
            }
            let rest = line.text[1..].trim_start_matches(' ');
            if split_key(rest).is_some() && !rest.starts_with('[') {
                // `- key: value`: a mapping whose keys line up with this first key.
                self.lines[self.pos] = Line {
                    no: line.no,
                    indent: indent + (line.text.len() - rest.len()),
                    text: rest,
                };
                let child_indent = self.lines[self.pos].indent;
                items.push(self.block(child_indent, depth + 1)?);
                continue;
            }
            self.pos += 1;
            items.push(self.value(rest, line, depth)?);
        }
        Ok(Node {
            value: Value::Seq(items),
            tag: None,
            line: Some(first),
        })
    }

    /// The value after `key:` or `-` on `line` (its following lines when it is a block).
    fn value(&mut self, rest: &'a str, line: Line<'a>, depth: usize) -> Result<Node, ImportError> {
        let (tag, rest) = match rest.strip_prefix("!!") {
            Some(tagged) => {
                let end = tagged.find(' ').unwrap_or(tagged.len());
                (Some(tagged[..end].to_string()), tagged[end..].trim_start())
            }
            None => (None, rest),
        };
        let at = Some(line.no);
        if rest.is_empty() {
            let nested = self.lines.get(self.pos).copied().filter(|next| {
                next.indent > line.indent
                    || (next.indent == line.indent && is_item(next.text) && !is_item(line.text))
            });
            return match nested {
                Some(next) => {
                    let mut node = self.block(next.indent, depth + 1)?;
                    node.tag = tag;
                    node.line = at;
                    Ok(node)
                }
                None if tag.is_some() => Err(self.error(line.no, "a tag with no value under it")),
                None => Ok(scalar(String::new(), at)),
            };
        }
        if tag.is_some() {
            return Err(self.error(
                line.no,
                "a tagged value on the same line; put its 'key: value' lines below the tag",
            ));
        }
        match rest.as_bytes()[0] {
            b'[' => {
                let text = self.flow_text(rest, line)?;
                let mut chars = FlowChars {
                    text: &text,
                    pos: 0,
                };
                let node = flow_seq(&mut chars, at, depth).map_err(|m| self.error(line.no, &m))?;
                if !text[chars.pos..].trim().is_empty() {
                    return Err(self.error(line.no, "text after the closing ']'"));
                }
                Ok(node)
            }
            b'{' => Err(self.error(
                line.no,
                "flow mappings {...} are not read; write one 'key: value' per line",
            )),
            b'|' | b'>' => Err(self.error(
                line.no,
                "block scalars (| or >) are not read; quote the text",
            )),
            b'&' | b'*' => Err(self.error(
                line.no,
                "anchors and aliases are not read; write the value out",
            )),
            _ => unquote(rest)
                .map(|s| scalar(s, at))
                .map_err(|m| self.error(line.no, &m)),
        }
    }

    /// A flow sequence's text, joined with its continuation lines (more indented than `line`).
    fn flow_text(&mut self, rest: &str, line: Line<'a>) -> Result<String, ImportError> {
        let mut text = rest.to_string();
        while bracket_balance(&text) > 0 {
            match self.lines.get(self.pos) {
                Some(next) if next.indent > line.indent => {
                    text.push(' ');
                    text.push_str(next.text);
                    self.pos += 1;
                }
                _ => return Err(self.error(line.no, "'[' is never closed; end the list with ']'")),
            }
        }
        Ok(text)
    }
}

fn scalar(s: String, line: Option<usize>) -> Node {
    Node {
        value: Value::Scalar(s),
        tag: None,
        line,
    }
}

/// `key: rest` or `key:` (bare or quoted key).
fn split_key(text: &str) -> Option<(String, &str)> {
    let (key, after) = if text.starts_with('"') || text.starts_with('\'') {
        let quote = text.chars().next()?;
        let end = text[1..].find(quote)? + 1;
        (unquote(&text[..=end]).ok()?, &text[end + 1..])
    } else {
        let colon = match text.find(": ") {
            Some(i) => i,
            None if text.ends_with(':') => text.len() - 1,
            None => return None,
        };
        (text[..colon].trim_end().to_string(), &text[colon..])
    };
    let rest = after.strip_prefix(':')?;
    if !(rest.is_empty() || rest.starts_with(' ')) || key.is_empty() {
        return None;
    }
    Some((key, rest.trim()))
}

/// A plain scalar as is, a quoted one without its quotes (`\"`, `\\` and `''` unescaped).
fn unquote(s: &str) -> Result<String, String> {
    let s = s.trim();
    let Some(quote) = s.chars().next().filter(|c| *c == '"' || *c == '\'') else {
        return Ok(s.to_string());
    };
    if s.len() < 2 || !s.ends_with(quote) {
        return Err("a quoted text without its closing quote".into());
    }
    let inner = &s[1..s.len() - 1];
    Ok(if quote == '"' {
        inner.replace("\\\"", "\"").replace("\\\\", "\\")
    } else {
        inner.replace("''", "'")
    })
}

/// Open minus closed brackets outside quotes.
fn bracket_balance(text: &str) -> i64 {
    let mut quote: Option<char> = None;
    let mut balance = 0;
    for c in text.chars() {
        if let Some(q) = quote {
            if c == q {
                quote = None;
            }
            continue;
        }
        match c {
            '"' | '\'' => quote = Some(c),
            '[' => balance += 1,
            ']' => balance -= 1,
            _ => {}
        }
    }
    balance
}

struct FlowChars<'t> {
    text: &'t str,
    pos: usize,
}

impl FlowChars<'_> {
    fn skip_spaces(&mut self) {
        let rest = &self.text[self.pos..];
        self.pos += rest.len() - rest.trim_start().len();
    }

    fn peek(&self) -> Option<char> {
        self.text[self.pos..].chars().next()
    }
}

/// `[ item, item, ... ]` starting at the cursor; items are scalars or nested sequences.
fn flow_seq(c: &mut FlowChars<'_>, line: Option<usize>, depth: usize) -> Result<Node, String> {
    if depth > MAX_DEPTH {
        return Err("lists nested too deeply".into());
    }
    c.pos += 1; // the '['
    let mut items = Vec::new();
    loop {
        c.skip_spaces();
        match c.peek() {
            None => return Err("'[' is never closed; end the list with ']'".into()),
            Some(']') => {
                c.pos += 1;
                break;
            }
            Some('[') => items.push(flow_seq(c, line, depth + 1)?),
            Some('{') => return Err("flow mappings {...} are not read inside lists".into()),
            Some(',') => return Err("an empty item in a list (two commas)".into()),
            Some(_) => {
                let rest = &c.text[c.pos..];
                let end = if rest.starts_with('"') || rest.starts_with('\'') {
                    let quote = rest.as_bytes()[0] as char;
                    rest[1..]
                        .find(quote)
                        .map(|i| i + 2)
                        .ok_or("a quoted text without its closing quote")?
                } else {
                    rest.find([',', ']', '[']).unwrap_or(rest.len())
                };
                items.push(scalar(unquote(&rest[..end])?, line));
                c.pos += end;
            }
        }
        c.skip_spaces();
        match c.peek() {
            Some(',') => c.pos += 1,
            Some(']') => {}
            None => return Err("'[' is never closed; end the list with ']'".into()),
            Some(other) => return Err(format!("'{other}' where a ',' or ']' belongs")),
        }
    }
    Ok(Node {
        value: Value::Seq(items),
        tag: None,
        line,
    })
}
