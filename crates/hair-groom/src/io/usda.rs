//! USD text layers (`.usda`) with `BasisCurves` prims.
//!
//! Written layout (one `BasisCurves` under a root `Xform`):
//! ```text
//! #usda 1.0
//! ( defaultPrim = "hair"  metersPerUnit = 1  upAxis = "Y" )
//! def Xform "hair" { def BasisCurves "strands" {
//!     uniform token type = "linear"
//!     uniform token wrap = "nonperiodic"
//!     int[] curveVertexCounts = [n0, n1, …]
//!     point3f[] points = [(x, y, z), …]
//!     float[] widths = […] (interpolation = "constant" | "vertex")
//!     float3[] extent = [(min − w/2), (max + w/2)]   # w: widest width
//!     texCoord2f[] primvars:rootUV = […] (interpolation = "uniform")      # when the groom has UVs
//!     int[] primvars:guide = […] (interpolation = "uniform")              # 0/1
//!     int[] primvars:origin = […] (interpolation = "uniform")             # StrandOrigin::code
//!     float[] primvars:strandWidth = […] (interpolation = "uniform")      # with per-point widths
//!     color3f[] primvars:displayColor = […] (interpolation = "vertex")    # with colours
//! } }
//! ```
//! Numbers are written with Rust's shortest round-trip formatting and parsed at the attribute's
//! precision, so every value round-trips exactly.
//!
//! The reader accepts any layer made of `def`/`over`/`class` prims with attributes and metadata:
//! every `BasisCurves` prim found (depth first) is read and they are concatenated; a layer without
//! one is an error. It honours
//! `metersPerUnit` (points and widths scaled to metres) and `upAxis = "Z"` (rotated to +Y up:
//! `(x, y, z) ↦ (x, z, −y)`). It refuses, with [`FormatError::Unsupported`], what it cannot map
//! faithfully: non-linear curve types (USD's default `type` is cubic), periodic curves, indexed
//! primvars, and prims under a non-empty `xformOpOrder`. Time samples are skipped; a curves prim
//! whose points are only time-sampled is refused.

use std::io::Write;

use glam::{Vec2, Vec3};

use super::bytes::ChunkWriter;
use super::{FormatError, RawStrands, ReadOptions, ReadOutcome, constant_width};
use crate::groom::{Groom, StrandOrigin};

const FORMAT: &str = "USDA";

// ---------------------------------------------------------------------------------------------
// Writer

fn write_vec3s<W: Write>(
    w: &mut ChunkWriter<W>,
    values: impl Iterator<Item = Vec3>,
) -> std::io::Result<()> {
    write_list(w, values.map(|v| format!("({}, {}, {})", v.x, v.y, v.z)))
}

fn write_list<W: Write, T: std::fmt::Display>(
    w: &mut ChunkWriter<W>,
    values: impl Iterator<Item = T>,
) -> std::io::Result<()> {
    let mut s = String::with_capacity(32);
    let mut first = true;
    for v in values {
        s.clear();
        if !first {
            s.push_str(", ");
        }
        first = false;
        s.push_str(&v.to_string());
        w.bytes(s.as_bytes())?;
    }
    Ok(())
}

const INDENT: &str = "        ";

fn open_attr<W: Write>(w: &mut ChunkWriter<W>, decl: &str) -> std::io::Result<()> {
    w.bytes(format!("{INDENT}{decl} = [").as_bytes())
}

fn close_attr<W: Write>(
    w: &mut ChunkWriter<W>,
    interpolation: Option<&str>,
) -> std::io::Result<()> {
    match interpolation {
        Some(i) => {
            w.bytes(format!("] (\n{INDENT}    interpolation = \"{i}\"\n{INDENT})\n").as_bytes())
        }
        None => w.bytes(b"]\n"),
    }
}

/// Writes a `.usda` layer (see the module docs).
pub fn write<W: Write>(groom: &Groom, writer: W) -> Result<(), FormatError> {
    let mut w = ChunkWriter::new(writer);
    w.bytes(
        b"#usda 1.0\n(\n    defaultPrim = \"hair\"\n    doc = \"hairgen hair-groom strands\"\n    metersPerUnit = 1\n    upAxis = \"Y\"\n)\n\ndef Xform \"hair\"\n{\n    def BasisCurves \"strands\"\n    {\n",
    )?;
    w.bytes(format!("{INDENT}uniform token type = \"linear\"\n").as_bytes())?;
    w.bytes(format!("{INDENT}uniform token wrap = \"nonperiodic\"\n").as_bytes())?;
    open_attr(&mut w, "int[] curveVertexCounts")?;
    write_list(&mut w, groom.strands().map(|s| s.len()))?;
    close_attr(&mut w, None)?;
    open_attr(&mut w, "point3f[] points")?;
    write_vec3s(&mut w, groom.points().iter().copied())?;
    close_attr(&mut w, None)?;
    open_attr(&mut w, "float[] widths")?;
    match constant_width(groom) {
        Some(c) => {
            write_list(&mut w, std::iter::once(c))?;
            close_attr(&mut w, Some("constant"))?;
        }
        None => {
            match groom.point_widths() {
                Some(pw) => write_list(&mut w, pw.iter())?,
                None => write_list(
                    &mut w,
                    groom
                        .strands()
                        .flat_map(|s| std::iter::repeat_n(s.attributes.width, s.len())),
                )?,
            }
            close_attr(&mut w, Some("vertex"))?;
        }
    }
    if let Some(bb) = groom.bounding_box() {
        // USD's curve extent includes half the widest width around the points.
        let half = 0.5
            * groom
                .point_widths()
                .unwrap_or(groom.widths())
                .iter()
                .fold(0.0f32, |a, &b| a.max(b));
        open_attr(&mut w, "float3[] extent")?;
        write_vec3s(&mut w, [bb.min - half, bb.max + half].into_iter())?;
        close_attr(&mut w, None)?;
    }
    if let Some(uv) = groom.root_uvs() {
        open_attr(&mut w, "texCoord2f[] primvars:rootUV")?;
        let mut s = String::new();
        for (i, v) in uv.iter().enumerate() {
            s.clear();
            if i > 0 {
                s.push_str(", ");
            }
            s.push_str(&format!("({}, {})", v.x, v.y));
            w.bytes(s.as_bytes())?;
        }
        close_attr(&mut w, Some("uniform"))?;
    }
    open_attr(&mut w, "int[] primvars:guide")?;
    write_list(&mut w, groom.guides().iter().map(|&g| u8::from(g)))?;
    close_attr(&mut w, Some("uniform"))?;
    open_attr(&mut w, "int[] primvars:origin")?;
    write_list(&mut w, groom.origins().iter().map(|o| o.code()))?;
    close_attr(&mut w, Some("uniform"))?;
    if groom.point_widths().is_some() {
        open_attr(&mut w, "float[] primvars:strandWidth")?;
        write_list(&mut w, groom.widths().iter())?;
        close_attr(&mut w, Some("uniform"))?;
    }
    if let Some(c) = groom.point_colors() {
        open_attr(&mut w, "color3f[] primvars:displayColor")?;
        write_vec3s(&mut w, c.iter().copied())?;
        close_attr(&mut w, Some("vertex"))?;
    }
    w.bytes(b"    }\n}\n")?;
    w.finish()?;
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Lexer

#[derive(Clone, Copy, Debug, PartialEq)]
enum Tok<'a> {
    Punct(u8),
    Ident(&'a str),
    Num(&'a str),
    Str(&'a str),
    Path,
    Asset,
    Eof,
}

struct Lexer<'a> {
    src: &'a str,
    pos: usize,
    line: usize,
    peeked: Option<(Tok<'a>, usize)>,
}

fn perr(line: usize, message: impl Into<String>) -> FormatError {
    FormatError::Parse {
        format: FORMAT,
        line,
        message: message.into(),
    }
}

impl<'a> Lexer<'a> {
    fn new(src: &'a str) -> Self {
        Self {
            src,
            pos: 0,
            line: 1,
            peeked: None,
        }
    }

    fn lex(&mut self) -> Result<(Tok<'a>, usize), FormatError> {
        let b = self.src.as_bytes();
        loop {
            match b.get(self.pos) {
                None => return Ok((Tok::Eof, self.line)),
                Some(b'\n') => {
                    self.line += 1;
                    self.pos += 1;
                }
                Some(c) if c.is_ascii_whitespace() => self.pos += 1,
                Some(b'#') => {
                    while self.pos < b.len() && b[self.pos] != b'\n' {
                        self.pos += 1;
                    }
                }
                Some(_) => break,
            }
        }
        let line = self.line;
        let start = self.pos;
        let c = b[start];
        let tok = match c {
            b'(' | b')' | b'[' | b']' | b'{' | b'}' | b'=' | b',' | b';' | b':' => {
                self.pos += 1;
                Tok::Punct(c)
            }
            b'"' | b'\'' => {
                let triple = b.len() >= start + 3 && b[start + 1] == c && b[start + 2] == c;
                if triple {
                    let delim = [c, c, c];
                    let body = start + 3;
                    let end = b[body..]
                        .windows(3)
                        .position(|w| w == delim)
                        .ok_or_else(|| perr(line, "unterminated triple-quoted string"))?;
                    self.line += b[body..body + end].iter().filter(|&&x| x == b'\n').count();
                    self.pos = body + end + 3;
                    Tok::Str(&self.src[body..body + end])
                } else {
                    let mut i = start + 1;
                    loop {
                        match b.get(i) {
                            None | Some(b'\n') => return Err(perr(line, "unterminated string")),
                            Some(b'\\') => i += 2,
                            Some(&x) if x == c => break,
                            Some(_) => i += 1,
                        }
                    }
                    self.pos = i + 1;
                    Tok::Str(self.src.get(start + 1..i).unwrap_or(""))
                }
            }
            b'<' => {
                let end = b[start..]
                    .iter()
                    .position(|&x| x == b'>')
                    .ok_or_else(|| perr(line, "unterminated path"))?;
                self.pos = start + end + 1;
                Tok::Path
            }
            b'@' => {
                let end = b[start + 1..]
                    .iter()
                    .position(|&x| x == b'@')
                    .ok_or_else(|| perr(line, "unterminated asset path"))?;
                self.pos = start + 1 + end + 1;
                Tok::Asset
            }
            c if c.is_ascii_digit() || c == b'-' || c == b'+' || c == b'.' => {
                let mut i = start + 1;
                while i < b.len()
                    && (b[i].is_ascii_alphanumeric() || matches!(b[i], b'.' | b'-' | b'+'))
                {
                    i += 1;
                }
                self.pos = i;
                Tok::Num(&self.src[start..i])
            }
            c if c.is_ascii_alphabetic() || c == b'_' => {
                let mut i = start + 1;
                while i < b.len()
                    && (b[i].is_ascii_alphanumeric() || matches!(b[i], b'_' | b':' | b'.'))
                {
                    i += 1;
                }
                // A trailing ':' belongs to dictionary syntax, not to the name.
                while i > start + 1 && b[i - 1] == b':' {
                    i -= 1;
                }
                self.pos = i;
                Tok::Ident(&self.src[start..i])
            }
            other => {
                let ch = self.src[start..].chars().next().unwrap_or('?');
                let _ = other;
                return Err(perr(line, format!("unexpected character {ch:?}")));
            }
        };
        Ok((tok, line))
    }

    fn peek(&mut self) -> Result<Tok<'a>, FormatError> {
        if self.peeked.is_none() {
            self.peeked = Some(self.lex()?);
        }
        Ok(self.peeked.expect("just set").0)
    }

    fn next(&mut self) -> Result<Tok<'a>, FormatError> {
        match self.peeked.take() {
            Some((t, _)) => Ok(t),
            None => Ok(self.lex()?.0),
        }
    }

    fn line(&self) -> usize {
        self.peeked.map_or(self.line, |(_, l)| l)
    }

    fn expect(&mut self, p: u8) -> Result<(), FormatError> {
        let line = self.line();
        match self.next()? {
            Tok::Punct(c) if c == p => Ok(()),
            t => Err(perr(line, format!("expected {:?}, found {t:?}", p as char))),
        }
    }

    fn eat(&mut self, p: u8) -> Result<bool, FormatError> {
        if self.peek()? == Tok::Punct(p) {
            self.next()?;
            Ok(true)
        } else {
            Ok(false)
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Values

#[derive(Debug)]
enum Value<'a> {
    Num(f64),
    Str(&'a str),
    /// A bare identifier (`None`, a token).
    Ident,
    /// Numbers or tuples of numbers, flattened; `arity` numbers per element.
    Numbers {
        data: Vec<f64>,
        arity: usize,
    },
    /// Anything else (dictionaries, paths, lists of strings, …): parsed and ignored.
    Other,
}

#[derive(Clone, Copy)]
enum Precision {
    Single,
    Double,
}

fn number(tok: &str, precision: Precision, line: usize) -> Result<f64, FormatError> {
    let v = match precision {
        Precision::Single => tok.parse::<f32>().map(f64::from).ok(),
        Precision::Double => tok.parse::<f64>().ok(),
    };
    v.ok_or_else(|| perr(line, format!("bad number {tok:?}")))
}

/// Skips a balanced bracketed group whose opening token has been consumed.
fn skip_group(lx: &mut Lexer<'_>, open: u8) -> Result<(), FormatError> {
    let close = match open {
        b'(' => b')',
        b'[' => b']',
        _ => b'}',
    };
    let line = lx.line();
    let mut stack = vec![close];
    while let Some(&want) = stack.last() {
        match lx.next()? {
            Tok::Eof => return Err(perr(line, "unbalanced brackets")),
            Tok::Punct(c @ (b'(' | b'[' | b'{')) => stack.push(match c {
                b'(' => b')',
                b'[' => b']',
                _ => b'}',
            }),
            Tok::Punct(c @ (b')' | b']' | b'}')) => {
                if c != want {
                    return Err(perr(lx.line(), "mismatched brackets"));
                }
                stack.pop();
            }
            _ => {}
        }
    }
    Ok(())
}

fn parse_tuple(
    lx: &mut Lexer<'_>,
    precision: Precision,
    out: &mut Vec<f64>,
) -> Result<Option<usize>, FormatError> {
    // '(' consumed. Returns the arity if every entry is a number, else skips and returns None.
    let mut n = 0;
    loop {
        let line = lx.line();
        match lx.next()? {
            Tok::Num(t) => {
                out.push(number(t, precision, line)?);
                n += 1;
            }
            Tok::Ident(t @ ("inf" | "nan")) => {
                out.push(number(t, precision, line)?);
                n += 1;
            }
            Tok::Punct(b')') => return Ok(Some(n)),
            Tok::Punct(c @ (b'(' | b'[' | b'{')) => {
                skip_group(lx, c)?;
                skip_group(lx, b'(')?;
                return Ok(None);
            }
            Tok::Eof => return Err(perr(line, "unterminated tuple")),
            _ => {
                skip_group(lx, b'(')?;
                return Ok(None);
            }
        }
        if !lx.eat(b',')? {
            let line = lx.line();
            lx.expect(b')')
                .map_err(|_| perr(line, "expected ',' or ')' in a tuple"))?;
            return Ok(Some(n));
        }
    }
}

fn parse_value<'a>(lx: &mut Lexer<'a>, precision: Precision) -> Result<Value<'a>, FormatError> {
    let line = lx.line();
    match lx.next()? {
        Tok::Num(t) => Ok(Value::Num(number(t, precision, line)?)),
        Tok::Str(s) => Ok(Value::Str(s)),
        Tok::Ident(_) => Ok(Value::Ident),
        Tok::Path | Tok::Asset => Ok(Value::Other),
        Tok::Punct(b'(') => {
            let mut data = Vec::new();
            Ok(match parse_tuple(lx, precision, &mut data)? {
                Some(arity) => Value::Numbers { data, arity },
                None => Value::Other,
            })
        }
        Tok::Punct(b'{') => {
            skip_group(lx, b'{')?;
            Ok(Value::Other)
        }
        Tok::Punct(b'[') => {
            let mut data = Vec::new();
            let mut arity: Option<usize> = None;
            loop {
                if lx.eat(b']')? {
                    break;
                }
                let line = lx.line();
                let this = match lx.next()? {
                    Tok::Num(t) => {
                        data.push(number(t, precision, line)?);
                        1
                    }
                    Tok::Ident(t @ ("inf" | "nan")) => {
                        data.push(number(t, precision, line)?);
                        1
                    }
                    Tok::Punct(b'(') => match parse_tuple(lx, precision, &mut data)? {
                        Some(a) => a,
                        None => {
                            skip_group(lx, b'[')?;
                            return Ok(Value::Other);
                        }
                    },
                    Tok::Eof => return Err(perr(line, "unterminated array")),
                    Tok::Punct(c @ (b'[' | b'{')) => {
                        skip_group(lx, c)?;
                        skip_group(lx, b'[')?;
                        return Ok(Value::Other);
                    }
                    Tok::Punct(b']') => break,
                    _ => {
                        skip_group(lx, b'[')?;
                        return Ok(Value::Other);
                    }
                };
                match arity {
                    None => arity = Some(this),
                    Some(a) if a != this => {
                        return Err(perr(line, "array elements of different sizes"));
                    }
                    _ => {}
                }
                if !lx.eat(b',')? {
                    lx.expect(b']')?;
                    break;
                }
            }
            Ok(Value::Numbers {
                data,
                arity: arity.unwrap_or(1),
            })
        }
        t => Err(perr(line, format!("expected a value, found {t:?}"))),
    }
}

/// Parses a metadata block `( … )` whose '(' has been consumed; calls `f(key, value)` for each
/// `key = value` entry.
fn parse_metadata<'a>(
    lx: &mut Lexer<'a>,
    mut f: impl FnMut(&'a str, Value<'a>),
) -> Result<(), FormatError> {
    loop {
        let line = lx.line();
        match lx.next()? {
            Tok::Punct(b')') => return Ok(()),
            Tok::Eof => return Err(perr(line, "unterminated metadata")),
            // Without '=': a list-op keyword (prepend, append, …) or a type; keep scanning.
            Tok::Ident(key) if lx.eat(b'=')? => {
                let v = parse_value(lx, Precision::Double)?;
                f(key, v);
            }
            Tok::Punct(c @ (b'(' | b'[' | b'{')) => skip_group(lx, c)?,
            _ => {}
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Prims

#[derive(Default)]
struct Attr<'a> {
    value: Option<Value<'a>>,
    interpolation: Option<String>,
    line: usize,
}

#[derive(Default)]
struct Curves<'a> {
    attrs: Vec<(&'a str, Attr<'a>)>,
    line: usize,
    under_xform: bool,
    time_sampled_points: bool,
}

impl<'a> Curves<'a> {
    fn get(&self, name: &str) -> Option<&Attr<'a>> {
        self.attrs
            .iter()
            .rev()
            .find(|(n, _)| *n == name)
            .map(|(_, a)| a)
    }
}

const QUALIFIERS: [&str; 9] = [
    "custom", "uniform", "varying", "config", "prepend", "append", "delete", "add", "reorder",
];

fn precision_of(ty: &str) -> Precision {
    let single = ty.starts_with("float")
        || ty.starts_with("half")
        || (ty.ends_with('f') && !ty.starts_with("double"))
        || ty.ends_with('h');
    if single {
        Precision::Single
    } else {
        Precision::Double
    }
}

/// Parses prims until '}' (or Eof at the top level).
fn parse_prims<'a>(
    lx: &mut Lexer<'a>,
    top: bool,
    under_xform: bool,
    out: &mut Vec<Curves<'a>>,
) -> Result<(), FormatError> {
    loop {
        let line = lx.line();
        match lx.peek()? {
            Tok::Eof if top => return Ok(()),
            Tok::Eof => return Err(perr(line, "missing '}'")),
            Tok::Punct(b'}') if !top => {
                lx.next()?;
                return Ok(());
            }
            Tok::Ident("def" | "over" | "class") => {
                lx.next()?;
                parse_prim(lx, under_xform, 0, out)?;
            }
            _ if top => return Err(perr(line, "expected a prim (def, over or class)")),
            _ => return Err(perr(line, "unexpected token in a prim body")),
        }
    }
}

/// Deepest prim nesting accepted (guards the recursion against hostile files).
const MAX_PRIM_DEPTH: usize = 128;

fn parse_prim<'a>(
    lx: &mut Lexer<'a>,
    under_xform: bool,
    depth: usize,
    out: &mut Vec<Curves<'a>>,
) -> Result<(), FormatError> {
    // Specifier consumed.
    let line = lx.line();
    if depth >= MAX_PRIM_DEPTH {
        return Err(perr(
            line,
            format!("prims nested deeper than {MAX_PRIM_DEPTH}"),
        ));
    }
    let mut type_name = None;
    if let Tok::Ident(t) = lx.peek()? {
        lx.next()?;
        type_name = Some(t);
    }
    match lx.next()? {
        Tok::Str(_) => {}
        t => {
            return Err(perr(
                line,
                format!("expected a prim name string, found {t:?}"),
            ));
        }
    }
    if lx.eat(b'(')? {
        parse_metadata(lx, |_, _| {})?;
    }
    lx.expect(b'{')?;
    let is_curves = type_name == Some("BasisCurves");
    let mut curves = Curves {
        line,
        under_xform,
        ..Curves::default()
    };
    let mut children = Vec::new();
    let mut xform_here = false;
    loop {
        let line = lx.line();
        match lx.peek()? {
            Tok::Punct(b'}') => {
                lx.next()?;
                break;
            }
            Tok::Eof => return Err(perr(line, "missing '}' at the end of a prim")),
            Tok::Ident("def" | "over" | "class") => {
                lx.next()?;
                // Children are parsed after this prim's own attributes are known.
                let mut sub = Vec::new();
                parse_prim(lx, under_xform, depth + 1, &mut sub)?;
                children.push(sub);
            }
            Tok::Ident("variantSet") => {
                lx.next()?;
                lx.next()?; // name
                lx.expect(b'=')?;
                lx.expect(b'{')?;
                skip_group(lx, b'{')?;
            }
            Tok::Ident("rel") => {
                lx.next()?;
                lx.next()?; // name
                if lx.eat(b'=')? {
                    parse_value(lx, Precision::Double)?;
                }
                if lx.eat(b'(')? {
                    parse_metadata(lx, |_, _| {})?;
                }
            }
            Tok::Ident(_) => {
                let mut words = Vec::new();
                while let Tok::Ident(w) = lx.peek()? {
                    if !QUALIFIERS.contains(&w) {
                        break;
                    }
                    words.push(w);
                    lx.next()?;
                }
                let first = match lx.next()? {
                    Tok::Ident(w) => w,
                    t => return Err(perr(line, format!("expected an attribute, found {t:?}"))),
                };
                // `key = value` (e.g. `reorder nameChildren = [...]`) has no type.
                let (ty, name) = if lx.peek()? == Tok::Punct(b'=') {
                    ("", first)
                } else {
                    let mut ty = first;
                    if lx.eat(b'[')? {
                        lx.expect(b']')?;
                        ty = first; // arrays share the element precision
                    }
                    match lx.next()? {
                        Tok::Ident(n) => (ty, n),
                        t => {
                            return Err(perr(
                                line,
                                format!("expected an attribute name, found {t:?}"),
                            ));
                        }
                    }
                };
                let mut attr = Attr {
                    line,
                    ..Attr::default()
                };
                if lx.eat(b'=')? {
                    attr.value = Some(parse_value(lx, precision_of(ty))?);
                }
                if lx.eat(b'(')? {
                    parse_metadata(lx, |k, v| {
                        if k == "interpolation"
                            && let Value::Str(s) = v
                        {
                            attr.interpolation = Some(s.to_string());
                        }
                    })?;
                }
                if name == "xformOpOrder"
                    && let Some(Value::Numbers { .. } | Value::Other) = &attr.value
                {
                    // Numbers{} only for an empty list `[]`: an empty order is the identity.
                    if !matches!(&attr.value, Some(Value::Numbers { data, .. }) if data.is_empty())
                    {
                        xform_here = true;
                    }
                }
                if name == "points.timeSamples" {
                    curves.time_sampled_points = true;
                }
                if is_curves {
                    curves.attrs.push((name, attr));
                }
            }
            Tok::Punct(b';') => {
                lx.next()?;
            }
            t => return Err(perr(line, format!("unexpected {t:?} in a prim body"))),
        }
    }
    let xform = under_xform || xform_here;
    curves.under_xform = xform;
    if is_curves {
        out.push(curves);
    }
    for mut sub in children {
        if xform {
            for c in &mut sub {
                c.under_xform = true;
            }
        }
        out.append(&mut sub);
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Reader

/// Reads a `.usda` layer (strict: short strands are an error).
pub fn read(bytes: &[u8]) -> Result<Groom, FormatError> {
    read_with(bytes, &ReadOptions::default()).map(|o| o.groom)
}

fn unsupported(feature: impl Into<String>) -> FormatError {
    FormatError::Unsupported {
        format: FORMAT,
        feature: feature.into(),
    }
}

fn inconsistent(message: impl Into<String>) -> FormatError {
    FormatError::Inconsistent {
        format: FORMAT,
        message: message.into(),
    }
}

/// Numbers of an attribute with the expected arity, or an error.
fn numbers<'b>(attr: &'b Attr<'_>, arity: usize, what: &str) -> Result<&'b [f64], FormatError> {
    match &attr.value {
        Some(Value::Numbers { data, arity: a }) if *a == arity || data.is_empty() => Ok(data),
        Some(Value::Num(_)) | Some(Value::Numbers { .. }) | Some(_) => Err(perr(
            attr.line,
            format!("{what} must be an array of {arity}-number elements"),
        )),
        None => Err(perr(attr.line, format!("{what} has no value"))),
    }
}

enum Interp {
    Constant,
    Uniform,
    Vertex,
}

fn interpolation(
    attr: &Attr<'_>,
    len: usize,
    strands: usize,
    points: usize,
    what: &str,
) -> Result<Interp, FormatError> {
    let i = match attr.interpolation.as_deref() {
        Some("constant") => Interp::Constant,
        Some("uniform") => Interp::Uniform,
        Some("vertex" | "varying") => Interp::Vertex,
        Some(other) => return Err(unsupported(format!("{what} interpolation {other:?}"))),
        None if len == points => Interp::Vertex,
        None if len == strands => Interp::Uniform,
        None if len == 1 => Interp::Constant,
        None => {
            return Err(inconsistent(format!(
                "{what} has {len} values; cannot tell its interpolation"
            )));
        }
    };
    let want = match i {
        Interp::Constant => 1,
        Interp::Uniform => strands,
        Interp::Vertex => points,
    };
    if len != want {
        return Err(inconsistent(format!(
            "{what} has {len} values but its interpolation needs {want}"
        )));
    }
    Ok(i)
}

/// Reads a `.usda` layer with options.
pub fn read_with(bytes: &[u8], options: &ReadOptions) -> Result<ReadOutcome, FormatError> {
    let text = super::utf8_text(bytes, FORMAT)?;
    if !text.starts_with("#usda ") {
        return Err(FormatError::BadSignature {
            format: FORMAT,
            found: text.chars().take(8).collect(),
            expected: "\"#usda 1.0\"",
        });
    }
    let mut lx = Lexer::new(text);
    let mut meters_per_unit = 1.0f64;
    let mut z_up = false;
    if lx.eat(b'(')? {
        let mut bad = None;
        parse_metadata(&mut lx, |k, v| match (k, v) {
            ("metersPerUnit", Value::Num(m)) => meters_per_unit = m,
            ("upAxis", Value::Str("Z")) => z_up = true,
            ("upAxis", Value::Str("Y")) => {}
            ("upAxis", _) => bad = Some("upAxis must be \"Y\" or \"Z\""),
            _ => {}
        })?;
        if let Some(b) = bad {
            return Err(unsupported(b));
        }
    }
    if !(meters_per_unit.is_finite() && meters_per_unit > 0.0) {
        return Err(inconsistent(format!(
            "metersPerUnit = {meters_per_unit} must be finite and > 0"
        )));
    }
    let mut all = Vec::new();
    parse_prims(&mut lx, true, false, &mut all)?;
    if all.is_empty() {
        return Err(unsupported(
            "the layer has no BasisCurves prim (an empty groom is written as one with no curves)",
        ));
    }
    let mut raw = RawStrands::default();
    let (mut any_uv, mut any_color) = (None, None);
    let mut any_pw = false;
    let mut prim_point_widths: Vec<Vec<f32>> = Vec::new();
    let mut widths = Vec::new();
    let mut guides = Vec::new();
    let mut origins = Vec::new();
    let mut uvs = Vec::new();
    let mut colors = Vec::new();
    let to_point = |x: f64, y: f64, z: f64| {
        let p = Vec3::new(x as f32, y as f32, z as f32);
        let p = if z_up { Vec3::new(p.x, p.z, -p.y) } else { p };
        if meters_per_unit == 1.0 {
            p
        } else {
            (p.as_dvec3() * meters_per_unit).as_vec3()
        }
    };
    let unit = |w: f32| {
        if meters_per_unit == 1.0 {
            w
        } else {
            (f64::from(w) * meters_per_unit) as f32
        }
    };
    for c in &all {
        if c.under_xform {
            return Err(unsupported(format!(
                "BasisCurves at line {} lies under a non-empty xformOpOrder; bake the transform",
                c.line
            )));
        }
        match c.get("type").and_then(|a| a.value.as_ref()) {
            Some(Value::Str("linear")) => {}
            Some(Value::Str(t)) => {
                return Err(unsupported(format!(
                    "BasisCurves type {t:?}; only \"linear\""
                )));
            }
            _ => {
                return Err(unsupported(
                    "BasisCurves without `type` (USD's default is cubic); only \"linear\"",
                ));
            }
        }
        if let Some(Value::Str(w)) = c.get("wrap").and_then(|a| a.value.as_ref())
            && *w != "nonperiodic"
        {
            return Err(unsupported(format!("BasisCurves wrap {w:?}")));
        }
        for name in [
            "primvars:rootUV:indices",
            "primvars:displayColor:indices",
            "primvars:widths:indices",
        ] {
            if c.get(name).is_some() {
                return Err(unsupported(format!("indexed primvar {name}")));
            }
        }
        let counts_attr = c.get("curveVertexCounts").ok_or_else(|| {
            inconsistent(format!(
                "BasisCurves at line {} has no curveVertexCounts",
                c.line
            ))
        })?;
        let counts = numbers(counts_attr, 1, "curveVertexCounts")?;
        let points_attr = match c.get("points") {
            Some(a) => a,
            None if c.time_sampled_points => {
                return Err(unsupported("points given only as timeSamples (animation)"));
            }
            None => {
                return Err(inconsistent(format!(
                    "BasisCurves at line {} has no points",
                    c.line
                )));
            }
        };
        let pts = numbers(points_attr, 3, "points")?;
        let base_strand = raw.counts.len();
        for &n in counts {
            if !(n >= 0.0 && n.fract() == 0.0 && n <= pts.len() as f64) {
                return Err(inconsistent(format!(
                    "curveVertexCounts entry {n} is not a valid count"
                )));
            }
            raw.counts.push(n as usize);
        }
        let strands = counts.len();
        let npts = pts.len() / 3;
        let sum: usize = raw.counts[base_strand..].iter().sum();
        if sum != npts {
            return Err(inconsistent(format!(
                "curveVertexCounts sum to {sum} but there are {npts} points"
            )));
        }
        raw.points
            .extend(pts.chunks_exact(3).map(|p| to_point(p[0], p[1], p[2])));
        let my_counts = raw.counts[base_strand..].to_vec();
        let expand = |per_strand: &[f32]| -> Vec<f32> {
            my_counts
                .iter()
                .zip(per_strand)
                .flat_map(|(&n, &w)| std::iter::repeat_n(w, n))
                .collect()
        };
        // Widths: per strand always, per point when given per vertex.
        let mut strand_w = vec![super::DEFAULT_WIDTH; strands];
        let mut point_w: Option<Vec<f32>> = None;
        if let Some(a) = c.get("widths") {
            let w = numbers(a, 1, "widths")?;
            match interpolation(a, w.len(), strands, npts, "widths")? {
                Interp::Constant => strand_w = vec![unit(w[0] as f32); strands],
                Interp::Uniform => strand_w = w.iter().map(|&x| unit(x as f32)).collect(),
                Interp::Vertex => {
                    let pw: Vec<f32> = w.iter().map(|&x| unit(x as f32)).collect();
                    let mut o = 0;
                    for (s, &n) in my_counts.iter().enumerate() {
                        if n > 0 {
                            strand_w[s] = pw[o];
                        }
                        o += n;
                    }
                    point_w = Some(pw);
                }
            }
        }
        let has_sw = if let Some(a) = c.get("primvars:strandWidth") {
            let w = numbers(a, 1, "primvars:strandWidth")?;
            interpolation(a, w.len(), strands, npts, "primvars:strandWidth")?;
            if w.len() != strands {
                return Err(inconsistent("primvars:strandWidth must be uniform"));
            }
            strand_w = w.iter().map(|&x| unit(x as f32)).collect();
            true
        } else {
            false
        };
        // Per-point widths are only kept when the curves prim needs them.
        let point_w = point_w.filter(|pw| {
            let mut o = 0;
            !my_counts.iter().enumerate().all(|(s, &n)| {
                let same = pw[o..o + n].iter().all(|&x| x == strand_w[s]);
                o += n;
                same
            })
        });
        let point_w_kept = point_w.is_some();
        let _ = has_sw;
        prim_point_widths.push(match point_w {
            Some(pw) => pw,
            None => expand(&strand_w),
        });
        any_pw |= prim_point_widths.last().is_some_and(|_| point_w_kept);
        widths.extend_from_slice(&strand_w);
        // Guides and origins.
        let flag = |name: &str| -> Result<Option<Vec<f64>>, FormatError> {
            match c.get(name) {
                Some(a) => {
                    let v = numbers(a, 1, name)?;
                    if v.len() != strands {
                        return Err(inconsistent(format!(
                            "{name} must have one value per curve"
                        )));
                    }
                    Ok(Some(v.to_vec()))
                }
                None => Ok(None),
            }
        };
        match flag("primvars:guide")? {
            Some(v) => guides.extend(v.iter().map(|&g| g != 0.0)),
            None => guides.extend(std::iter::repeat_n(false, strands)),
        }
        match flag("primvars:origin")? {
            Some(v) => {
                for &o in &v {
                    origins.push(
                        StrandOrigin::from_code(o as i64)
                            .filter(|_| o.fract() == 0.0)
                            .ok_or_else(|| {
                                inconsistent(format!("primvars:origin value {o} is not 0, 1 or 2"))
                            })?,
                    );
                }
            }
            None => origins.extend(std::iter::repeat_n(StrandOrigin::Synthetic, strands)),
        }
        // Root UVs.
        let has_uv = c.get("primvars:rootUV").is_some();
        if *any_uv.get_or_insert(has_uv) != has_uv {
            return Err(inconsistent(
                "some BasisCurves have primvars:rootUV and others not",
            ));
        }
        if let Some(a) = c.get("primvars:rootUV") {
            let v = numbers(a, 2, "primvars:rootUV")?;
            match interpolation(a, v.len() / 2, strands, npts, "primvars:rootUV")? {
                Interp::Uniform => {}
                _ if v.len() / 2 == strands => {}
                _ => {
                    return Err(unsupported(
                        "primvars:rootUV must be uniform (one per curve)",
                    ));
                }
            }
            uvs.extend(
                v.chunks_exact(2)
                    .map(|c| Vec2::new(c[0] as f32, c[1] as f32)),
            );
        }
        // Colours.
        let has_color = c.get("primvars:displayColor").is_some();
        if *any_color.get_or_insert(has_color) != has_color {
            return Err(inconsistent(
                "some BasisCurves have primvars:displayColor and others not",
            ));
        }
        if let Some(a) = c.get("primvars:displayColor") {
            let v = numbers(a, 3, "primvars:displayColor")?;
            let col: Vec<Vec3> = v
                .chunks_exact(3)
                .map(|c| Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32))
                .collect();
            match interpolation(a, col.len(), strands, npts, "primvars:displayColor")? {
                Interp::Constant => colors.extend(std::iter::repeat_n(col[0], npts)),
                Interp::Uniform => colors.extend(
                    my_counts
                        .iter()
                        .zip(&col)
                        .flat_map(|(&n, &c)| std::iter::repeat_n(c, n)),
                ),
                Interp::Vertex => colors.extend_from_slice(&col),
            }
        }
    }
    raw.width = Some(widths);
    raw.guide = Some(guides);
    raw.origin = Some(origins);
    raw.root_uv = (any_uv == Some(true)).then_some(uvs);
    raw.point_width = any_pw.then(|| prim_point_widths.concat());
    raw.point_color = (any_color == Some(true)).then_some(colors);
    raw.finish(FORMAT, options)
}
