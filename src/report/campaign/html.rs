//! The self-contained `index.html`: the subset of Markdown the index uses turned into
//! HTML, with the figures embedded as base64 PNGs.

use std::fmt::Write as _;
use std::path::Path;

/// Standard base64 (RFC 4648, with padding).
pub fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for c in bytes.chunks(3) {
        let b = [c[0], *c.get(1).unwrap_or(&0), *c.get(2).unwrap_or(&0)];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for k in 0..4 {
            if k <= c.len() {
                s.push(A[((n >> (18 - 6 * k)) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

pub(super) fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Inline Markdown (`**bold**`, `` `code` ``) as HTML.
fn inline_html(s: &str) -> String {
    let e = esc(s);
    let mut out = String::new();
    let mut bold = false;
    let mut code = false;
    let mut rest = e.as_str();
    while !rest.is_empty() {
        if !code && rest.starts_with("**") {
            out.push_str(if bold { "</strong>" } else { "<strong>" });
            bold = !bold;
            rest = &rest[2..];
        } else if rest.starts_with('`') {
            out.push_str(if code { "</code>" } else { "<code>" });
            code = !code;
            rest = &rest[1..];
        } else {
            let ch = rest.chars().next().unwrap_or(' ');
            out.push(ch);
            rest = &rest[ch.len_utf8()..];
        }
    }
    if code {
        out.push_str("</code>");
    }
    if bold {
        out.push_str("</strong>");
    }
    out
}

/// The subset of Markdown the index uses (headings, paragraphs, lists, pipe tables,
/// images, inline bold and code) as HTML, images embedded from `dir`.
pub(super) fn markdown_html(md: &str, dir: &Path) -> String {
    let mut h = String::new();
    let lines: Vec<&str> = md.lines().collect();
    let mut i = 0;
    while i < lines.len() {
        let l = lines[i].trim_end();
        if l.trim().is_empty() {
            i += 1;
        } else if let Some(rest) = l.strip_prefix('#') {
            let level = 1 + rest.chars().take_while(|c| *c == '#').count();
            let text = rest.trim_start_matches('#').trim();
            let _ = writeln!(h, "<h{level}>{}</h{level}>", inline_html(text));
            i += 1;
        } else if l.starts_with('|') {
            let mut rows: Vec<Vec<String>> = Vec::new();
            // Column alignment from the delimiter row ("---:" right, else left).
            let mut right: Vec<bool> = Vec::new();
            while i < lines.len() && lines[i].trim_start().starts_with('|') {
                let cells: Vec<String> = lines[i]
                    .trim()
                    .trim_matches('|')
                    .split('|')
                    .map(|c| c.trim().to_string())
                    .collect();
                let delimiter = cells
                    .iter()
                    .all(|c| c.contains('-') && c.chars().all(|ch| ch == '-' || ch == ':'));
                if delimiter {
                    right = cells.iter().map(|c| c.ends_with(':')).collect();
                } else {
                    rows.push(cells);
                }
                i += 1;
            }
            h.push_str("<table>\n");
            for (r, row) in rows.iter().enumerate() {
                let tag = if r == 0 { "th" } else { "td" };
                h.push_str("<tr>");
                for (k, c) in row.iter().enumerate() {
                    let align = if right.get(k).copied().unwrap_or(false) {
                        " class=\"r\""
                    } else {
                        ""
                    };
                    let _ = write!(h, "<{tag}{align}>{}</{tag}>", inline_html(c));
                }
                h.push_str("</tr>\n");
            }
            h.push_str("</table>\n");
        } else if l.starts_with("- ") {
            h.push_str("<ul>\n");
            while i < lines.len() && lines[i].starts_with("- ") {
                let _ = writeln!(h, "<li>{}</li>", inline_html(&lines[i][2..]));
                i += 1;
            }
            h.push_str("</ul>\n");
        } else if let Some(img) = l.strip_prefix("![") {
            // ![alt](file)
            let (alt, file) = img
                .split_once("](")
                .map(|(a, f)| (a, f.trim_end_matches(')')))
                .unwrap_or(("", ""));
            match std::fs::read(dir.join(file)) {
                Ok(bytes) => {
                    let _ = writeln!(
                        h,
                        "<figure><img alt=\"{}\" src=\"data:image/png;base64,{}\"></figure>",
                        esc(alt),
                        base64(&bytes)
                    );
                }
                Err(_) => {
                    let _ = writeln!(h, "<p>(missing image {})</p>", esc(file));
                }
            }
            i += 1;
        } else {
            let mut para = Vec::new();
            while i < lines.len()
                && !lines[i].trim().is_empty()
                && !lines[i].starts_with('#')
                && !lines[i].starts_with('|')
                && !lines[i].starts_with("- ")
                && !lines[i].starts_with("![")
            {
                para.push(lines[i].trim());
                i += 1;
            }
            let _ = writeln!(h, "<p>{}</p>", inline_html(&para.join(" ")));
        }
    }
    h
}

/// The page head and style sheet of `index.html` (`{TITLE}` is replaced).
pub(super) const HTML_HEAD: &str = "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n<title>{TITLE}</title>\n<style>\nbody{font-family:'DejaVu Sans',Verdana,sans-serif;max-width:1300px;margin:2em auto;padding:0 1em;color:#1e1e1e;line-height:1.45}\ntable{border-collapse:collapse;margin:1em 0;font-size:0.9em}\nth,td{border:1px solid #ccc;padding:4px 8px;text-align:left}\nth{background:#f0f0f0}\n.r{text-align:right}\nimg{max-width:100%;border:1px solid #ddd}\nfigure{margin:0.5em 0 2em 0}\ncode{font-size:0.9em;background:#f4f4f4;padding:0 3px}\n</style></head><body>\n";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc4648_vectors() {
        for (i, o) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(i.as_bytes()), o);
        }
    }

    #[test]
    fn markdown_subset_to_html() {
        let h = markdown_html(
            "# T\n\nsome **bold** `c`\n\n| a | b |\n|---|---:|\n| 1 | <2 |\n\n- i\n",
            Path::new("."),
        );
        assert!(h.contains("<h1>T</h1>"));
        assert!(h.contains("<strong>bold</strong> <code>c</code>"));
        assert!(h.contains("<th>a</th><th class=\"r\">b</th>"));
        assert!(h.contains("<td class=\"r\">&lt;2</td>"));
        // An empty header row is a row, not the delimiter.
        let e = markdown_html("| | |\n|---|---|\n| k | v |\n", Path::new("."));
        assert_eq!(e.matches("<tr>").count(), 2);
        assert!(h.contains("<li>i</li>"));
    }
}
