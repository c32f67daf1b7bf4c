//! The build's identity, `ADCS_MC_BUILD_ID`, that `--resume` and `merge` compare: which
//! files it covers and how a Rust source enters it. `build.rs` includes this very file
//! (`#[path]`), so what the build hashes is what the tests below check.
//!
//! A Rust source enters as its sequence of tokens, not its bytes: comments (line, block,
//! nested block and doc comments) and whitespace are dropped, so a typo fixed in a comment,
//! a reworded doc line or a reformatting keeps the identity, while every token that the
//! compiler sees (an identifier, a keyword, a literal written another way, an operator)
//! changes it. Inside the arguments of `assert!`, `debug_assert!` and `stringify!`, whose
//! text can become a panic message (and a panicking run's `reason` in runs.parquet),
//! whether two tokens are separated at all is kept too. A file the lexer cannot read (not
//! UTF-8, an unterminated string or comment: the compiler rejects those anyway) enters
//! byte for byte. Other files enter byte for byte; `Cargo.toml` without its comment lines
//! and blank lines. docs/interruption.md states the rule and its limits.
//!
//! Only `std` here: build.rs compiles this file on its own.

use std::path::{Path, PathBuf};

/// The source files that cannot change a campaign's numbers, left out of the identity:
/// the report renderer (it reads finished tables) and the command line's argument
/// definitions and scenario overrides of `sim` and `scenario` (no campaign code calls
/// them). [`excluded_uses`] checks that no hashed file calls into them.
pub const EXCLUDED: [&str; 3] = ["src/report", "src/main.rs", "src/cli.rs"];

/// The data files that cannot change results: the report's font.
pub const EXCLUDED_DATA: [&str; 1] = ["data/fonts"];

/// The module paths of [`EXCLUDED`] as the library names them (`crate::report`,
/// `crate::cli`).
const EXCLUDED_MODULES: [&str; 2] = ["report", "cli"];

/// 64-bit FNV-1a over the pieces eaten, each piece followed by a terminator so that
/// two different sequences of pieces never hash alike by concatenation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Fnv(pub u64);

impl Default for Fnv {
    fn default() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv {
    /// Hashes `bytes` and a terminator.
    pub fn eat(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.byte(*b);
        }
        self.byte(0xff);
    }

    /// Hashes a Rust source as its tokens ([`rust_tokens`]), each with its length, or
    /// its bytes when it cannot be read as Rust.
    pub fn eat_rust(&mut self, source: &[u8]) {
        match std::str::from_utf8(source)
            .ok()
            .and_then(|s| rust_tokens(s).ok())
        {
            Some(tokens) => {
                self.eat(b"rust tokens");
                for t in tokens {
                    self.eat(&(t.len() as u64).to_le_bytes());
                    self.eat(t.as_bytes());
                }
            }
            None => {
                self.eat(b"bytes");
                self.eat(source);
            }
        }
    }

    fn byte(&mut self, b: u8) {
        self.0 ^= u64::from(b);
        self.0 = self.0.wrapping_mul(0x0100_0000_01b3);
    }
}

/// Why a source cannot be read as Rust tokens: a comment, string or char literal that
/// does not end, opened at this byte offset.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LexError {
    Comment(usize),
    String(usize),
    Char(usize),
}

/// What stands between two tokens inside `assert!(..)`, `debug_assert!(..)` and
/// `stringify!(..)` when they are not adjacent: one token of its own (no real token is a
/// space), whatever the amount of whitespace or comment.
pub const GAP: &str = " ";

/// The macros whose arguments' text can reach a value at run time (a panic message).
const SPACING_MACROS: [&str; 3] = ["assert", "debug_assert", "stringify"];

/// Punctuation the compiler glues into one token when adjacent, longest first.
const COMPOUND: [&str; 24] = [
    "<<=", ">>=", "...", "..=", "::", "->", "=>", "==", "!=", "<=", ">=", "&&", "||", "+=", "-=",
    "*=", "/=", "%=", "^=", "&=", "|=", "<<", ">>", "..",
];

/// The tokens of a Rust source: identifiers, keywords, lifetimes and literals whole (a
/// string's text as written, with its prefix, hashes and suffix), punctuation as the
/// compiler glues it. Comments and whitespace are dropped, except that inside the
/// arguments of the [`SPACING_MACROS`] a separation between two tokens becomes [`GAP`].
pub fn rust_tokens(src: &str) -> Result<Vec<&str>, LexError> {
    let b = src.as_bytes();
    let mut out: Vec<&str> = Vec::new();
    let mut i = 0;
    // The depth of delimiters inside a spacing macro's arguments (0: outside).
    let mut spacing_depth = 0usize;
    // A spacing macro's name and `!` were the last tokens: its opening delimiter is next.
    let mut armed = 0u8;
    let mut gap = false;
    let at = |k: usize| b.get(k).copied().unwrap_or(0);
    while i < b.len() {
        let c = b[i];
        // Whitespace and comments.
        if c.is_ascii_whitespace() {
            i += 1;
            gap = true;
            continue;
        }
        if c == b'/' && at(i + 1) == b'/' {
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
            gap = true;
            continue;
        }
        if c == b'/' && at(i + 1) == b'*' {
            let start = i;
            let mut depth = 0usize;
            loop {
                if i >= b.len() {
                    return Err(LexError::Comment(start));
                }
                if b[i] == b'/' && at(i + 1) == b'*' {
                    depth += 1;
                    i += 2;
                } else if b[i] == b'*' && at(i + 1) == b'/' {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    i += 1;
                }
            }
            gap = true;
            continue;
        }
        if c >= 0x80 {
            // Non-ASCII whitespace (the compiler accepts a few such characters as such).
            let ch = src[i..].chars().next().expect("a char boundary");
            if ch.is_whitespace() {
                i += ch.len_utf8();
                gap = true;
                continue;
            }
        }
        let start = i;
        i = token_end(src, i)?;
        let token = &src[start..i];
        if spacing_depth > 0 && gap {
            out.push(GAP);
        }
        gap = false;
        out.push(token);
        // Track the spacing macros' argument groups.
        match token {
            "(" | "[" | "{" => {
                if spacing_depth > 0 {
                    spacing_depth += 1;
                } else if armed == 2 {
                    spacing_depth = 1;
                }
                armed = 0;
            }
            ")" | "]" | "}" => {
                spacing_depth = spacing_depth.saturating_sub(1);
                armed = 0;
            }
            "!" if armed == 1 => armed = 2,
            t if spacing_depth == 0 && SPACING_MACROS.contains(&t) => armed = 1,
            _ => armed = 0,
        }
    }
    Ok(out)
}

/// Whether `c` can start an identifier.
fn ident_start(c: char) -> bool {
    c == '_' || c.is_alphabetic()
}

/// Whether `c` can continue an identifier (or a literal's suffix).
fn ident_continue(c: char) -> bool {
    c == '_' || c.is_alphanumeric()
}

/// The end of the identifier characters from `i`.
fn ident_end(src: &str, i: usize) -> usize {
    src[i..]
        .char_indices()
        .find(|(_, c)| !ident_continue(*c))
        .map_or(src.len(), |(k, _)| i + k)
}

/// The end of the token that starts at `i` (not whitespace, not a comment).
fn token_end(src: &str, i: usize) -> Result<usize, LexError> {
    let b = src.as_bytes();
    let at = |k: usize| b.get(k).copied().unwrap_or(0);
    let c = src[i..].chars().next().expect("a char boundary");
    if ident_start(c) {
        let end = ident_end(src, i);
        let word = &src[i..end];
        // Raw strings r"..", r#".."#, br, cr; raw identifiers r#name.
        if matches!(word, "r" | "br" | "cr") && (at(end) == b'"' || at(end) == b'#') {
            let mut k = end;
            while at(k) == b'#' {
                k += 1;
            }
            if at(k) == b'"' {
                return raw_string_end(src, i, end, k);
            }
            if word == "r" && k == end + 1 && src[k..].chars().next().is_some_and(ident_start) {
                return Ok(ident_end(src, k));
            }
            return Ok(end);
        }
        // Strings and chars with a prefix: b"..", c"..", b'..'.
        if matches!(word, "b" | "c") && at(end) == b'"' {
            return string_end(src, end);
        }
        if word == "b" && at(end) == b'\'' {
            return char_end(src, end);
        }
        return Ok(end);
    }
    if c.is_ascii_digit() {
        return Ok(number_end(src, i));
    }
    match c {
        '"' => string_end(src, i),
        '\'' => {
            // A char literal ('a', '\n', '\u{e9}') or a lifetime ('a, 'static).
            if at(i + 1) == b'\\' {
                return char_end(src, i);
            }
            let mut rest = src[i + 1..].chars();
            match (rest.next(), rest.next()) {
                (Some(x), Some('\'')) if x != '\'' => Ok(i + 1 + x.len_utf8() + 1),
                (Some(x), _) if ident_start(x) => Ok(ident_end(src, i + 1)),
                _ => Ok(i + 1),
            }
        }
        _ => {
            for p in COMPOUND {
                if src[i..].starts_with(p) {
                    return Ok(i + p.len());
                }
            }
            Ok(i + c.len_utf8())
        }
    }
}

/// The end of a number literal from `i` (its digits, radix prefix, fraction, exponent and
/// suffix). `1..2` and `1.max(2)` leave the dot to the next token, as the compiler does.
fn number_end(src: &str, i: usize) -> usize {
    let b = src.as_bytes();
    let at = |k: usize| b.get(k).copied().unwrap_or(0);
    let radix = at(i) == b'0' && matches!(at(i + 1), b'x' | b'o' | b'b');
    let mut k = ident_end(src, i);
    let exponent_sign = |from: usize, to: usize, k: usize| {
        !radix
            && matches!(at(to - 1), b'e' | b'E')
            && src[from..to - 1]
                .bytes()
                .all(|d| d.is_ascii_digit() || d == b'_')
            && matches!(at(k), b'+' | b'-')
            && at(k + 1).is_ascii_digit()
    };
    if exponent_sign(i, k, k) {
        k = ident_end(src, k + 1);
        return k;
    }
    if !radix && at(k) == b'.' && at(k + 1).is_ascii_digit() {
        let frac = k + 1;
        k = ident_end(src, frac);
        if exponent_sign(frac, k, k) {
            k = ident_end(src, k + 1);
        }
    }
    k
}

/// The end of a string literal whose opening quote is at `q` (escapes skipped), with its
/// suffix.
fn string_end(src: &str, q: usize) -> Result<usize, LexError> {
    let b = src.as_bytes();
    let mut k = q + 1;
    while k < b.len() {
        match b[k] {
            b'\\' => k += 2,
            b'"' => return Ok(ident_end(src, k + 1)),
            _ => k += 1,
        }
    }
    Err(LexError::String(q))
}

/// The end of a raw string that starts at `start`, whose hashes run from `hashes` to the
/// opening quote at `q`, with its suffix.
fn raw_string_end(src: &str, start: usize, hashes: usize, q: usize) -> Result<usize, LexError> {
    let close = format!("\"{}", "#".repeat(q - hashes));
    match src[q + 1..].find(&close) {
        Some(k) => Ok(ident_end(src, q + 1 + k + close.len())),
        None => Err(LexError::String(start)),
    }
}

/// The end of a char literal whose opening quote is at `q` (an escape inside), with its
/// suffix.
fn char_end(src: &str, q: usize) -> Result<usize, LexError> {
    let b = src.as_bytes();
    let mut k = q + 1;
    if b.get(k) == Some(&b'\\') {
        k += 2;
    }
    while k < b.len() && b[k] != b'\'' {
        if b[k] == b'\n' {
            return Err(LexError::Char(q));
        }
        k += 1;
    }
    if k >= b.len() {
        return Err(LexError::Char(q));
    }
    Ok(ident_end(src, k + 1))
}

/// `Cargo.toml` as it enters the identity: its lines without comment lines and blank
/// lines and without trailing whitespace (the dependencies' versions and features and the
/// `[features]` stay). A file with a multi-line string enters byte for byte, since a `#`
/// line inside one would be text.
pub fn manifest_lines(toml: &str) -> String {
    if toml.contains("\"\"\"") || toml.contains("'''") {
        return toml.to_string();
    }
    let mut out = String::new();
    for line in toml.lines() {
        let t = line.trim_end();
        if t.trim_start().is_empty() || t.trim_start().starts_with('#') {
            continue;
        }
        out.push_str(t);
        out.push('\n');
    }
    out
}

/// Every file under `dir`, sorted, without the `excluded` paths (as written from the
/// package root, `/`-separated).
pub fn files(dir: &Path, excluded: &[&str], out: &mut Vec<PathBuf>) -> std::io::Result<()> {
    let mut entries = std::fs::read_dir(dir)?
        .map(|e| e.map(|e| e.path()))
        .collect::<std::io::Result<Vec<PathBuf>>>()?;
    entries.sort();
    for p in entries {
        if excluded.iter().any(|x| p == Path::new(x)) {
            continue;
        }
        if p.is_dir() {
            files(&p, excluded, out)?;
        } else {
            out.push(p);
        }
    }
    Ok(())
}

/// The places where the hashed Rust source `src` calls into an excluded module
/// ([`EXCLUDED`]): `crate::report`, `crate::cli`, `adcs_mc::report` and the same inside
/// `crate::{..}`. The exclusion is right only while this is empty (build.rs fails the
/// build otherwise): code that computes results must be hashed.
pub fn excluded_uses(src: &str) -> Vec<String> {
    let Ok(t) = rust_tokens(src) else {
        return Vec::new();
    };
    let t: Vec<&str> = t.into_iter().filter(|x| *x != GAP).collect();
    let mut found = Vec::new();
    for k in 0..t.len() {
        if !matches!(t[k], "crate" | "adcs_mc") || t.get(k + 1) != Some(&"::") {
            continue;
        }
        match t.get(k + 2) {
            Some(m) if EXCLUDED_MODULES.contains(m) => found.push(format!("{}::{m}", t[k])),
            Some(&"{") => {
                let mut depth = 0usize;
                for x in &t[k + 2..] {
                    match *x {
                        "{" => depth += 1,
                        "}" => {
                            depth -= 1;
                            if depth == 0 {
                                break;
                            }
                        }
                        m if depth == 1 && EXCLUDED_MODULES.contains(&m) => {
                            found.push(format!("{}::{{{m}}}", t[k]));
                        }
                        _ => {}
                    }
                }
            }
            _ => {}
        }
    }
    found
}

#[cfg(test)]
mod tests {
    use super::*;

    fn digest(src: &str) -> u64 {
        let mut h = Fnv::default();
        h.eat_rust(src.as_bytes());
        h.0
    }

    const SOURCE: &str = r##"//! Module docs.
use std::f64::consts::PI;

/// The gain, N m s.
pub const GAIN: f64 = 2.0e-4;

/* a block /* nested */ comment */
pub fn step<'a>(x: &'a [f64], c: char) -> f64 {
    let s = "a // not a comment /* nor this */";
    let r = r#"raw "quoted" // text"#;
    let q = '\'';
    let l = 'x';
    assert!(x.len() > 1, "{s}{r}{q}{l}{c}");
    x[0] * GAIN + PI // trailing comment
}
"##;

    #[test]
    fn comments_docs_and_formatting_leave_the_digest() {
        let reworded = r##"//! Module docs, reworded at length.
//! A second line.
use std::f64::consts::PI;

/// The detumbling gain (N m s), see docs/physics.md.
/** and a block doc */
pub const GAIN: f64 =
    2.0e-4;

/* another /* nested /* deeper */ */ comment */
pub fn step<'a>( x : &'a [ f64 ] , c : char ) -> f64 {
    // a new comment
    let s = "a // not a comment /* nor this */";
    let r = r#"raw "quoted" // text"#;
    let q = '\'';   let l = 'x';
    assert!(x.len() > 1, "{s}{r}{q}{l}{c}");
    x[0]*GAIN+PI
}
"##;
        assert_eq!(digest(SOURCE), digest(reworded));
    }

    #[test]
    fn a_changed_literal_identifier_or_string_changes_the_digest() {
        for (from, to) in [
            ("2.0e-4", "2.0e-5"),
            ("2.0e-4", "2.0e-4_f64"),
            ("GAIN + PI", "GAIN - PI"),
            ("x[0]", "x[1]"),
            ("pub fn step", "pub fn stop"),
            ("not a comment", "not  a comment"),
            // Comment markers inside strings are text.
            ("/* nor this */", "/* nor that */"),
            ("raw \"quoted\" // text", "raw \"quoted\" // test"),
            ("'\\''", "'\\\"'"),
            ("'x'", "'y'"),
            ("<'a>", "<'b>"),
            ("&'a [f64]", "&[f64]"),
        ] {
            assert!(SOURCE.contains(from), "{from}");
            let changed = SOURCE.replacen(from, to, 1);
            assert_ne!(digest(SOURCE), digest(&changed), "{from} -> {to}");
        }
    }

    #[test]
    fn the_spacing_of_an_assert_is_kept_and_nowhere_else() {
        // `assert!(a>b)` fails with "assertion failed: a>b", `assert!(a > b)` with
        // "assertion failed: a > b": the text reaches a panicking run's reason.
        assert_ne!(digest("assert!(a>b);"), digest("assert!(a > b);"));
        assert_eq!(digest("assert!(a > b);"), digest("assert!(a  >\n  b);"));
        assert_eq!(digest("assert!(a > b);"), digest("assert!(a /* c */ > b);"));
        assert_ne!(digest("stringify!(a.b)"), digest("stringify!(a . b)"));
        assert_eq!(digest("let c = a>b;"), digest("let c = a > b;"));
        assert_eq!(
            digest("debug_assert!(ok); f(a,b)"),
            digest("debug_assert!(ok);\nf(a, b)")
        );
    }

    #[test]
    fn tokens_are_split_as_the_compiler_splits_them() {
        let t = |s| rust_tokens(s).unwrap();
        assert_eq!(t("a&&b"), ["a", "&&", "b"]);
        // `a & &b` is another expression than `a && b`.
        assert_eq!(t("a & &b"), ["a", "&", "&", "b"]);
        assert_eq!(t("x=-1"), ["x", "=", "-", "1"]);
        assert_eq!(t("1..2"), ["1", "..", "2"]);
        assert_eq!(t("1.5e-3+x"), ["1.5e-3", "+", "x"]);
        assert_eq!(t("1e-3"), ["1e-3"]);
        assert_eq!(t("1usize-1"), ["1usize", "-", "1"]);
        assert_eq!(t("0x1e-3"), ["0x1e", "-", "3"]);
        assert_eq!(t("v.0.1"), ["v", ".", "0.1"]);
        assert_eq!(t("2.max(1)"), ["2", ".", "max", "(", "1", ")"]);
        assert_eq!(t("'a'"), ["'a'"]);
        assert_eq!(t("&'a T"), ["&", "'a", "T"]);
        assert_eq!(t("'static"), ["'static"]);
        assert_eq!(t("'\\u{e9}'"), ["'\\u{e9}'"]);
        assert_eq!(t("'é'"), ["'é'"]);
        assert_eq!(t("b'x' b\"y\" c\"z\""), ["b'x'", "b\"y\"", "c\"z\""]);
        assert_eq!(t("br##\"a\"#b\"##"), ["br##\"a\"#b\"##"]);
        assert_eq!(t("r#type"), ["r#type"]);
        assert_eq!(t("r # x"), ["r", "#", "x"]);
        assert_eq!(t("\"a\\\"b\" c"), ["\"a\\\"b\"", "c"]);
        assert_eq!(
            t("a::<Vec<u8>>()"),
            ["a", "::", "<", "Vec", "<", "u8", ">>", "(", ")"]
        );
        assert_eq!(t("x /* a /* b */ c */ y"), ["x", "y"]);
    }

    #[test]
    fn what_is_not_rust_enters_byte_for_byte() {
        assert_eq!(rust_tokens("a /* open"), Err(LexError::Comment(2)));
        assert_eq!(rust_tokens("\"open"), Err(LexError::String(0)));
        // Unreadable sources still differ by every byte.
        assert_ne!(digest("\"open /* a"), digest("\"open /* b"));
        assert_ne!(digest("\"open"), digest("\"open "));
    }

    #[test]
    fn a_manifest_enters_without_its_comments() {
        let a = "[package]\nname = \"x\"\n\n# a comment\n[dependencies]\npolars = { version = \"1\", features = [\"parquet\"] }\n";
        let b = "# header\n[package]\nname = \"x\"   \n[dependencies]\n  # why polars\npolars = { version = \"1\", features = [\"parquet\"] }\n";
        assert_eq!(manifest_lines(a), manifest_lines(b));
        assert_ne!(
            manifest_lines(a),
            manifest_lines(&a.replace("[\"parquet\"]", "[\"parquet\", \"lazy\"]"))
        );
    }

    #[test]
    fn excluded_modules_are_found_where_they_are_called() {
        assert_eq!(
            excluded_uses("use crate::report::style;"),
            ["crate::report"]
        );
        assert_eq!(excluded_uses("use crate::{cli, sim};"), ["crate::{cli}"]);
        assert_eq!(
            excluded_uses("let x = adcs_mc::cli::parse_axis(s);"),
            ["adcs_mc::cli"]
        );
        assert!(excluded_uses("use crate::campaign::report_md; // crate::report").is_empty());
        assert!(excluded_uses("let s = \"crate::report\";").is_empty());
    }

    #[test]
    fn no_hashed_source_calls_into_an_excluded_one() {
        // The tree as build.rs walks it: code that computes results is hashed.
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let mut all = Vec::new();
        files(&root.join("src"), &[], &mut all).unwrap();
        let excluded: Vec<PathBuf> = EXCLUDED.iter().map(|x| root.join(x)).collect();
        let mut hashed = 0;
        for p in all {
            if excluded.iter().any(|x| p.starts_with(x)) {
                continue;
            }
            if p.extension().is_some_and(|e| e == "rs") {
                hashed += 1;
                let text = std::fs::read_to_string(&p).unwrap();
                assert!(
                    rust_tokens(&text).is_ok(),
                    "{} is not read as Rust",
                    p.display()
                );
                assert_eq!(
                    excluded_uses(&text),
                    Vec::<String>::new(),
                    "{}",
                    p.display()
                );
            }
        }
        assert!(hashed > 50, "{hashed} sources hashed");
    }
}
