//! The pure parts of `warpgraph batch`'s command line: file-name templates (`{stem}`,
//! `%04d`), numbered-sequence patterns, `--frames` ranges, `--shard K/N`, and the order in
//! which collected files are processed. Like [`crate::parse`], every function takes text as
//! typed, says what is wrong in words, and neither panics nor allocates beyond the text's
//! size.

use std::cmp::Ordering;
use std::ops::Range;

/// What an item of a batch fills into a template.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Fields {
    /// The primary input's file name without its extension.
    pub stem: String,
    /// Its file name with the extension.
    pub name: String,
    /// Its extension, without the dot.
    pub ext: String,
    /// The name of the folder it is in.
    pub parent: String,
    /// Its place in the whole sorted collection, from 0 (the same whatever the shard).
    pub index: usize,
    /// Its frame number: the number in a sequence's file name, the frame of a video (from
    /// 1), or the index for other collections.
    pub frame: i64,
}

/// The placeholders a template may hold.
pub const PLACEHOLDERS: [&str; 6] = ["stem", "name", "ext", "parent", "index", "frame"];

#[derive(Clone, Debug, PartialEq, Eq)]
enum Piece {
    Text(String),
    Field(&'static str),
    /// `%d` or `%0Nd`: the frame number, zero-padded to `width`.
    Number {
        width: usize,
    },
}

/// A file name with placeholders: `out/{stem}_sharp.png`, `out/%04d.png`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Template {
    pieces: Vec<Piece>,
}

impl Template {
    /// Parses a template; `{{` and `}}` stand for braces, `%%` for a percent sign.
    pub fn parse(text: &str) -> Result<Template, String> {
        let mut pieces = Vec::new();
        let mut literal = String::new();
        let mut chars = text.char_indices().peekable();
        while let Some((at, c)) = chars.next() {
            match c {
                '{' if chars.peek().map(|(_, c)| *c) == Some('{') => {
                    chars.next();
                    literal.push('{');
                }
                '}' if chars.peek().map(|(_, c)| *c) == Some('}') => {
                    chars.next();
                    literal.push('}');
                }
                '{' => {
                    let rest = &text[at + 1..];
                    let end = rest
                        .find('}')
                        .ok_or_else(|| format!("`{text}`: a `{{` at byte {at} is not closed"))?;
                    let name = &rest[..end];
                    let field = PLACEHOLDERS.iter().find(|p| **p == name).ok_or_else(|| {
                        format!(
                            "`{text}`: unknown placeholder `{{{}}}` (the placeholders are {})",
                            name.escape_debug(),
                            PLACEHOLDERS.map(|p| format!("{{{p}}}")).join(", ")
                        )
                    })?;
                    for _ in 0..name.chars().count() + 1 {
                        chars.next();
                    }
                    pieces.push(Piece::Text(std::mem::take(&mut literal)));
                    pieces.push(Piece::Field(field));
                }
                '}' => return Err(format!("`{text}`: a `}}` at byte {at} closes nothing")),
                '%' if chars.peek().map(|(_, c)| *c) == Some('%') => {
                    chars.next();
                    literal.push('%');
                }
                '%' => {
                    let (width, used) = number_spec(&text[at + 1..]).ok_or_else(|| {
                        format!("`{text}`: `%` must start `%d` or `%0Nd` (or be doubled)")
                    })?;
                    for _ in 0..used {
                        chars.next();
                    }
                    pieces.push(Piece::Text(std::mem::take(&mut literal)));
                    pieces.push(Piece::Number { width });
                }
                c => literal.push(c),
            }
        }
        pieces.push(Piece::Text(literal));
        pieces.retain(|p| !matches!(p, Piece::Text(t) if t.is_empty()));
        Ok(Template { pieces })
    }

    /// Whether it names a different file for different items (it has a placeholder).
    pub fn varies(&self) -> bool {
        self.pieces.iter().any(|p| !matches!(p, Piece::Text(_)))
    }

    /// Whether it holds a frame number (`%04d` or `{frame}`).
    pub fn has_number(&self) -> bool {
        self.pieces
            .iter()
            .any(|p| matches!(p, Piece::Number { .. } | Piece::Field("frame")))
    }

    /// The file name for one item.
    pub fn render(&self, fields: &Fields) -> String {
        let mut out = String::new();
        for piece in &self.pieces {
            match piece {
                Piece::Text(t) => out.push_str(t),
                Piece::Number { width } => out.push_str(&padded(fields.frame, *width)),
                Piece::Field(name) => match *name {
                    "stem" => out.push_str(&fields.stem),
                    "name" => out.push_str(&fields.name),
                    "ext" => out.push_str(&fields.ext),
                    "parent" => out.push_str(&fields.parent),
                    "index" => out.push_str(&fields.index.to_string()),
                    _ => out.push_str(&fields.frame.to_string()),
                },
            }
        }
        out
    }
}

/// `d` or `0Nd` after a `%`: the width and the characters it used.
fn number_spec(rest: &str) -> Option<(usize, usize)> {
    if rest.starts_with('d') {
        return Some((0, 1));
    }
    let digits: String = rest
        .strip_prefix('0')?
        .chars()
        .take_while(char::is_ascii_digit)
        .collect();
    let width: usize = digits.parse().ok().filter(|w| (1..=18).contains(w))?;
    rest[1 + digits.len()..]
        .starts_with('d')
        .then_some((width, digits.len() + 2))
}

fn padded(number: i64, width: usize) -> String {
    if number < 0 {
        format!("-{:0width$}", number.unsigned_abs())
    } else {
        format!("{number:0width$}")
    }
}

/// A numbered sequence's file-name pattern: `shot_%04d.exr` is `shot_`, 4 digits, `.exr`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SequencePattern {
    pub prefix: String,
    pub width: usize,
    pub suffix: String,
}

impl SequencePattern {
    /// The pattern in a file name, if it has exactly one `%d` or `%0Nd`.
    pub fn parse(file_name: &str) -> Result<Option<SequencePattern>, String> {
        let template = Template::parse(file_name)?;
        let numbers = template
            .pieces
            .iter()
            .filter(|p| matches!(p, Piece::Number { .. }))
            .count();
        if numbers == 0 {
            return Ok(None);
        }
        if numbers > 1 || template.pieces.iter().any(|p| matches!(p, Piece::Field(_))) {
            return Err(format!(
                "`{file_name}`: a sequence's file name holds one `%0Nd` and no placeholders"
            ));
        }
        let mut prefix = String::new();
        let mut suffix = String::new();
        let mut width = 0;
        let mut seen = false;
        for piece in &template.pieces {
            match piece {
                Piece::Text(t) if seen => suffix.push_str(t),
                Piece::Text(t) => prefix.push_str(t),
                Piece::Number { width: w } => {
                    width = *w;
                    seen = true;
                }
                Piece::Field(_) => {}
            }
        }
        Ok(Some(SequencePattern {
            prefix,
            width,
            suffix,
        }))
    }

    /// The frame number of a file name of this sequence. A padded pattern takes numbers of
    /// at least its width (frame 10000 of `%04d` has five digits), as printf writes them.
    pub fn frame_of(&self, file_name: &str) -> Option<i64> {
        let digits = file_name
            .strip_prefix(&self.prefix)?
            .strip_suffix(&self.suffix)?;
        let ok = !digits.is_empty()
            && digits.len() <= 18
            && digits.bytes().all(|b| b.is_ascii_digit())
            && digits.len() >= self.width
            && (digits.len() == self.width || self.width == 0 || !digits.starts_with('0'));
        ok.then(|| digits.parse().ok()).flatten()
    }
}

/// `--frames`: `10-200`, `10-` (from 10 on), `-200`, or one frame `42`; inclusive.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FrameRange {
    pub first: Option<i64>,
    pub last: Option<i64>,
}

impl FrameRange {
    pub fn contains(&self, frame: i64) -> bool {
        self.first.is_none_or(|f| frame >= f) && self.last.is_none_or(|l| frame <= l)
    }
}

pub fn parse_frames(text: &str) -> Result<FrameRange, String> {
    let bad = || {
        format!("--frames {text}: expected FIRST-LAST (e.g. 10-200), FIRST-, -LAST or one frame")
    };
    let number = |t: &str| -> Result<Option<i64>, String> {
        let t = t.trim();
        if t.is_empty() {
            Ok(None)
        } else {
            t.parse::<i64>().map(Some).map_err(|_| bad())
        }
    };
    let range = match text.trim().split_once('-') {
        Some((a, b)) => FrameRange {
            first: number(a)?,
            last: number(b)?,
        },
        None => {
            let n = number(text)?.ok_or_else(bad)?;
            FrameRange {
                first: Some(n),
                last: Some(n),
            }
        }
    };
    if range.first.is_none() && range.last.is_none() {
        return Err(bad());
    }
    if let (Some(a), Some(b)) = (range.first, range.last)
        && a > b
    {
        return Err(format!(
            "--frames {text}: the first frame comes after the last"
        ));
    }
    Ok(range)
}

/// `--shard K/N`: the K-th of N slices, K from 1 to N.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub k: usize,
    pub n: usize,
}

impl Shard {
    /// The items of this shard among `len`: a contiguous slice, so that a shard of a frame
    /// sequence keeps consecutive frames together. Slices differ in length by one at most,
    /// and the N slices cover `0..len` exactly once.
    pub fn slice(&self, len: usize) -> Range<usize> {
        let start = (self.k - 1) * len / self.n;
        let end = self.k * len / self.n;
        start..end
    }
}

pub fn parse_shard(text: &str) -> Result<Shard, String> {
    let bad = || {
        format!(
            "--shard {text}: expected K/N with 1 <= K <= N (e.g. 3/8; a zero-based task index i \
             is shard i+1)"
        )
    };
    let (k, n) = text.split_once('/').ok_or_else(bad)?;
    let k: usize = k.trim().parse().map_err(|_| bad())?;
    let n: usize = n.trim().parse().map_err(|_| bad())?;
    if k == 0 || n == 0 || k > n || n > 1_000_000 {
        return Err(bad());
    }
    Ok(Shard { k, n })
}

/// The order people expect of file names: runs of digits compare as numbers (`img2` before
/// `img10`), the rest as text; ties broken by the plain text so that the order is total.
pub fn natural_cmp(a: &str, b: &str) -> Ordering {
    let (mut x, mut y) = (a.as_bytes(), b.as_bytes());
    while let (Some(&p), Some(&q)) = (x.first(), y.first()) {
        if p.is_ascii_digit() && q.is_ascii_digit() {
            let run = |s: &[u8]| s.iter().take_while(|c| c.is_ascii_digit()).count();
            let (m, n) = (run(x), run(y));
            let (dx, dy) = (&x[..m], &y[..n]);
            let trim = |d: &[u8]| {
                let zeros = d.iter().take_while(|c| **c == b'0').count();
                d[zeros..].to_vec()
            };
            let (tx, ty) = (trim(dx), trim(dy));
            let by_value = tx.len().cmp(&ty.len()).then_with(|| tx.cmp(&ty));
            if by_value != Ordering::Equal {
                return by_value;
            }
            x = &x[m..];
            y = &y[n..];
        } else {
            if p != q {
                return p.cmp(&q);
            }
            x = &x[1..];
            y = &y[1..];
        }
    }
    x.len().cmp(&y.len()).then_with(|| a.cmp(b))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fields() -> Fields {
        Fields {
            stem: "IMG_7".into(),
            name: "IMG_7.jpg".into(),
            ext: "jpg".into(),
            parent: "day1".into(),
            index: 3,
            frame: 42,
        }
    }

    #[test]
    fn templates_fill_every_placeholder_and_refuse_unknown_ones() {
        let t = Template::parse("out/{parent}/{stem}_{index}.{ext}").unwrap();
        assert_eq!(t.render(&fields()), "out/day1/IMG_7_3.jpg");
        assert_eq!(
            Template::parse("f_%04d_{frame}.png")
                .unwrap()
                .render(&fields()),
            "f_0042_42.png"
        );
        assert_eq!(
            Template::parse("{{x}}%%{name}").unwrap().render(&fields()),
            "{x}%IMG_7.jpg"
        );
        assert!(!Template::parse("plain.png").unwrap().varies());
        let e = Template::parse("{stme}.png").unwrap_err();
        assert!(
            e.contains("unknown placeholder `{stme}`") && e.contains("{stem}"),
            "{e}"
        );
        assert!(Template::parse("{stem").is_err());
        assert!(Template::parse("a}b").is_err());
        assert!(Template::parse("%s.png").is_err());
        assert!(Template::parse("%0999d").is_err());
    }

    #[test]
    fn sequence_patterns_read_the_numbers_printf_would_write() {
        let p = SequencePattern::parse("shot_%04d.exr").unwrap().unwrap();
        assert_eq!(p.frame_of("shot_0012.exr"), Some(12));
        assert_eq!(p.frame_of("shot_12345.exr"), Some(12345));
        assert_eq!(p.frame_of("shot_012.exr"), None);
        assert_eq!(p.frame_of("shot_00123.exr"), None);
        assert_eq!(p.frame_of("shot_0012.png"), None);
        let any = SequencePattern::parse("%d.png").unwrap().unwrap();
        assert_eq!(any.frame_of("7.png"), Some(7));
        assert_eq!(SequencePattern::parse("plain.png").unwrap(), None);
        assert!(SequencePattern::parse("%d_%d.png").is_err());
    }

    #[test]
    fn frame_ranges_are_inclusive_and_checked() {
        let r = parse_frames("10-200").unwrap();
        assert!(r.contains(10) && r.contains(200) && !r.contains(9) && !r.contains(201));
        assert!(parse_frames("10-").unwrap().contains(1_000_000));
        assert!(parse_frames("42").unwrap().contains(42));
        assert!(!parse_frames("42").unwrap().contains(43));
        for bad in ["", "-", "a-b", "20-10", "1-2-3"] {
            assert!(parse_frames(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn shards_cover_every_item_exactly_once() {
        for len in [0, 1, 7, 100, 1001] {
            for n in 1..=12 {
                let mut seen = vec![0u32; len];
                for k in 1..=n {
                    for i in (Shard { k, n }).slice(len) {
                        seen[i] += 1;
                    }
                }
                assert!(seen.iter().all(|&c| c == 1), "len {len}, n {n}");
            }
        }
        assert_eq!(parse_shard("3/8"), Ok(Shard { k: 3, n: 8 }));
        for bad in ["0/4", "5/4", "1/0", "a/b", "3"] {
            assert!(parse_shard(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn natural_order_compares_numbers_as_numbers() {
        let mut names = vec!["img10.png", "img2.png", "img1.png", "img02.png", "a.png"];
        names.sort_by(|a, b| natural_cmp(a, b));
        assert_eq!(
            names,
            ["a.png", "img1.png", "img02.png", "img2.png", "img10.png"]
        );
    }
}
