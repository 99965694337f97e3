//! The strict TOML reader that scene files and job files share: each key is taken
//! with its type, default and allowed range, and whatever is left over is an error
//! naming the key, its line and what the table takes (with a "did you mean").
//!
//! Why shared: a job file is held to the same standard as a scene file (an unknown
//! key, a wrong type or a value out of range names the key and its line), so both
//! read their entries through this one [`Reader`]. Entries carry their origin
//! (`file:line`, or `--set …` for an override) from the moment they are collected.

use std::collections::BTreeMap;

use toml_edit::{ImDocument, Item, Key, TableLike, Value};

use super::SceneError;

type Result<T> = std::result::Result<T, SceneError>;

/// Parses TOML text, keeping spans; a syntax error names `origin:line:column`.
pub(crate) fn document<'t>(text: &'t str, origin: &str) -> Result<ImDocument<&'t str>> {
    ImDocument::parse(text).map_err(|e| {
        let (line, column) = e.span().map_or((1, 1), |s| line_col(text, s.start));
        let message = e.message().trim().replace('\n', "; ");
        SceneError::Syntax { origin: origin.to_owned(), line, column, message }
    })
}

/// One key's value and where it came from.
pub(crate) struct Entry {
    pub(crate) item: Item,
    /// `file:line` or `--set key=value`.
    pub(crate) at: String,
    /// For ordering leftover-key errors: file entries by line, overrides last.
    pub(crate) line: usize,
}

impl Entry {
    /// The entry of `item` (under `key`) in `text`, at its line.
    pub(crate) fn new(key: Option<&Key>, item: &Item, text: &str, origin: &str) -> Entry {
        let line = key.and_then(Key::span).or_else(|| item.span()).map_or(0, |s| line_col(text, s.start).0);
        let at = if line == 0 { origin.to_owned() } else { format!("{origin}:{line}") };
        Entry { item: item.clone(), at, line }
    }
}

/// The entries of one table, each with its line.
pub(crate) fn entries(table: &dyn TableLike, text: &str, origin: &str) -> BTreeMap<String, Entry> {
    table
        .iter()
        .map(|(k, it)| (k.to_owned(), Entry::new(table.get_key_value(k).map(|(k, _)| k), it, text, origin)))
        .collect()
}

/// " (did you mean <prefix>X?)" for the candidate closest to a mistyped `word`, if one
/// is close (Jaro-Winkler similarity at least 0.8).
pub(crate) fn did_you_mean<'a>(word: &str, prefix: &str, candidates: impl IntoIterator<Item = &'a str>) -> String {
    let best = candidates
        .into_iter()
        .map(|c| (strsim::jaro_winkler(word, c), c))
        .filter(|(score, _)| *score >= 0.8)
        .max_by(|a, b| a.0.total_cmp(&b.0));
    best.map_or_else(String::new, |(_, c)| format!(" (did you mean {prefix}{c}?)"))
}

/// The allowed range of a number, with its wording for messages.
///
/// Every range is bounded so that the value, and what the shaders compute from it,
/// stays representable and precise in f32 (a finite f64 like `1e300` is not).
#[derive(Clone, Copy)]
pub(crate) enum Num {
    /// `|v| ≤ max`.
    Magnitude(f64),
    /// `0 < v ≤ max`.
    PositiveUpTo(f64),
    /// `lo ≤ v ≤ hi`.
    Between(f64, f64),
    /// `lo ≤ |v| ≤ hi` (so non-zero).
    MagnitudeBetween(f64, f64),
    /// `0 < v < 180`.
    Fov,
}

impl Num {
    pub(crate) const UNIT: Num = Num::Between(0.0, 1.0);

    fn ok(self, v: f64) -> bool {
        match self {
            Num::Magnitude(max) => v.abs() <= max,
            Num::PositiveUpTo(max) => v > 0.0 && v <= max,
            Num::Between(lo, hi) => (lo..=hi).contains(&v),
            Num::MagnitudeBetween(lo, hi) => (lo..=hi).contains(&v.abs()),
            Num::Fov => v > 0.0 && v < 180.0,
        }
    }

    /// Completes "must be …".
    fn rule(self) -> String {
        match self {
            Num::Magnitude(max) => format!("in [-{}, {}]", bound(max), bound(max)),
            Num::PositiveUpTo(max) => format!("in (0, {}]", bound(max)),
            Num::Between(lo, hi) => format!("in [{}, {}]", bound(lo), bound(hi)),
            Num::MagnitudeBetween(lo, hi) => format!("non-zero, with magnitude in [{}, {}]", bound(lo), bound(hi)),
            Num::Fov => "in (0, 180)".into(),
        }
    }

    /// Completes "expected …".
    fn noun(self) -> String {
        format!("a number {}", self.rule())
    }
}

/// What a table takes, for the message about a key it does not.
pub(crate) struct Takes {
    /// Every key of the table, in all its variants.
    pub(crate) keys: &'static [&'static str],
    /// Further names a typo may be close to (the sub-tables of the top level).
    pub(crate) also: &'static [&'static str],
    /// Ends "unknown key X; …", e.g. "[mesh] takes shape, min, …".
    pub(crate) says: String,
}

/// Takes typed keys out of one table's entries, then rejects whatever is left.
pub(crate) struct Reader<'o> {
    /// Table name, "" for the top level.
    table: &'static str,
    entries: BTreeMap<String, Entry>,
    /// The file name, for keys that were not given.
    origin: &'o str,
    takes: Takes,
    /// Keys asked for so far: what this table, in its chosen variant, takes.
    asked: Vec<&'static str>,
    /// The variant chosen, e.g. `shape = "plane"`, for misplaced-key messages.
    variant: Option<String>,
    /// Where each key taken so far was set.
    seen: BTreeMap<&'static str, String>,
}

impl<'o> Reader<'o> {
    pub(crate) fn new(table: &'static str, entries: BTreeMap<String, Entry>, origin: &'o str, takes: Takes) -> Self {
        Reader { table, entries, origin, takes, asked: Vec::new(), variant: None, seen: BTreeMap::new() }
    }

    fn path(&self, key: &str) -> String {
        dotted(self.table, key)
    }

    /// `<at>: <table.key> = <shown>[ (the default)]<rest>`.
    pub(crate) fn fail(&self, key: &str, shown: &str, rest: &str) -> SceneError {
        let (at, default) = match self.seen.get(key) {
            Some(at) => (at.clone(), ""),
            None => (self.origin.to_owned(), " (the default)"),
        };
        SceneError::Key { at, key: self.path(key), message: format!("{} = {shown}{default}{rest}", self.path(key)) }
    }

    /// Removes `key` from the entries, recording that the table takes it.
    pub(crate) fn get(&mut self, key: &'static str) -> Option<Item> {
        self.asked.push(key);
        let entry = self.entries.remove(key)?;
        self.seen.insert(key, entry.at);
        Some(entry.item)
    }

    pub(crate) fn num(&mut self, key: &'static str, default: f64, n: Num) -> Result<f64> {
        let Some(item) = self.get(key) else { return Ok(default) };
        let shown = show(&item);
        match number(&item) {
            None => Err(self.fail(key, &shown, &format!(": expected {}", n.noun()))),
            Some(v) if !v.is_finite() => {
                Err(self.fail(key, &shown, &format!(" is not a finite number: expected {}", n.noun())))
            }
            Some(v) if !n.ok(v) => Err(self.fail(key, &shown, &format!(" is out of range: must be {}", n.rule()))),
            Some(v) => Ok(v),
        }
    }

    pub(crate) fn nums<const N: usize>(&mut self, key: &'static str, default: [f64; N], n: Num) -> Result<[f64; N]> {
        let Some(item) = self.get(key) else { return Ok(default) };
        let shown = show(&item);
        let expected = format!(": expected an array of {N} numbers, each {}", n.rule());
        let array = item.as_array().ok_or_else(|| self.fail(key, &shown, &expected))?;
        if array.len() != N {
            return Err(self.fail(key, &shown, &format!("{expected}; it has {}", array.len())));
        }
        let mut out = [0.0; N];
        for (o, v) in out.iter_mut().zip(array.iter()) {
            *o = v
                .as_float()
                .or_else(|| v.as_integer().map(|i| i as f64))
                .ok_or_else(|| self.fail(key, &shown, &expected))?;
        }
        if out.iter().any(|v| !v.is_finite()) {
            return Err(self.fail(key, &shown, &format!(" has a non-finite component{expected}")));
        }
        if !out.iter().all(|&v| n.ok(v)) {
            return Err(self.fail(key, &shown, &format!(" is out of range: each component must be {}", n.rule())));
        }
        Ok(out)
    }

    /// An array of `N` numbers, or one number for all `N` (`scale = 2`).
    pub(crate) fn nums_or_one<const N: usize>(
        &mut self,
        key: &'static str,
        default: [f64; N],
        n: Num,
    ) -> Result<[f64; N]> {
        let Some(entry) = self.entries.get(key) else { return self.nums(key, default, n) };
        if number(&entry.item).is_none() {
            return self.nums(key, default, n);
        }
        Ok([self.num(key, default[0], n)?; N])
    }

    pub(crate) fn int(&mut self, key: &'static str, default: u32, lo: u32, hi: u32) -> Result<u32> {
        let Some(item) = self.get(key) else { return Ok(default) };
        let shown = show(&item);
        let v = item
            .as_integer()
            .ok_or_else(|| self.fail(key, &shown, &format!(": expected an integer in {lo}..={hi}")))?;
        match u32::try_from(v) {
            Ok(v) if (lo..=hi).contains(&v) => Ok(v),
            _ => Err(self.fail(key, &shown, &format!(" is out of range: must be in {lo}..={hi}"))),
        }
    }

    /// An array of integers, each element with its name and range.
    pub(crate) fn ints<const N: usize>(
        &mut self,
        key: &'static str,
        default: [u32; N],
        ranges: [(&str, u32, u32); N],
    ) -> Result<[u32; N]> {
        let Some(item) = self.get(key) else { return Ok(default) };
        let shown = show(&item);
        let parts: Vec<String> = ranges.iter().map(|(name, lo, hi)| format!("{name} in {lo}..={hi}")).collect();
        let expected = format!(": expected an array of {N} integers [{}]", parts.join(", "));
        let array = item.as_array().filter(|a| a.len() == N).ok_or_else(|| self.fail(key, &shown, &expected))?;
        let mut out = default;
        for ((o, v), (name, lo, hi)) in out.iter_mut().zip(array.iter()).zip(ranges) {
            let v = v.as_integer().ok_or_else(|| self.fail(key, &shown, &expected))?;
            *o = u32::try_from(v)
                .ok()
                .filter(|v| (lo..=hi).contains(v))
                .ok_or_else(|| self.fail(key, &shown, &format!(" is out of range: {name} must be in {lo}..={hi}")))?;
        }
        Ok(out)
    }

    /// One of `names`; `default: None` makes the key required. Also records the
    /// variant chosen, for messages about keys of another variant.
    pub(crate) fn choice(
        &mut self,
        key: &'static str,
        default: Option<&'static str>,
        names: &[&'static str],
    ) -> Result<&'static str> {
        let list = names.iter().map(|n| format!("{n:?}")).collect::<Vec<_>>().join(", ");
        let Some(item) = self.get(key) else {
            let name = default.ok_or_else(|| SceneError::Missing {
                origin: self.origin.to_owned(),
                key: self.path(key),
                message: format!("one of {list}"),
            })?;
            self.variant = Some(format!("{key} = {name:?} (the default)"));
            return Ok(name);
        };
        let name = item.as_str().and_then(|s| names.iter().copied().find(|n| *n == s));
        let name = name.ok_or_else(|| self.fail(key, &show(&item), &format!(": expected one of {list}")))?;
        self.variant = Some(format!("{key} = {name:?}"));
        Ok(name)
    }

    /// An array of strings, each with its own `file:line` in `text`; empty when absent.
    pub(crate) fn strings(&mut self, key: &'static str, text: &str, example: &str) -> Result<Vec<(String, String)>> {
        let Some(item) = self.get(key) else { return Ok(Vec::new()) };
        let shown = show(&item);
        let expected = format!(": expected an array of strings, e.g. {key} = [{example}]");
        let array = item.as_array().ok_or_else(|| self.fail(key, &shown, &expected))?;
        let at = self.seen.get(key).cloned().unwrap_or_else(|| self.origin.to_owned());
        array
            .iter()
            .map(|v| {
                let s = v.as_str().ok_or_else(|| self.fail(key, &shown, &expected))?;
                let at = v
                    .span()
                    .map_or_else(|| at.clone(), |span| format!("{}:{}", self.origin, line_col(text, span.start).0));
                Ok((s.to_owned(), at))
            })
            .collect()
    }

    /// Where `key` was set, once it was taken.
    pub(crate) fn at(&self, key: &str) -> Option<&str> {
        self.seen.get(key).map(String::as_str)
    }

    pub(crate) fn flag(&mut self, key: &'static str, default: bool) -> Result<bool> {
        let Some(item) = self.get(key) else { return Ok(default) };
        item.as_bool().ok_or_else(|| self.fail(key, &show(&item), ": expected true or false"))
    }

    /// Requires `lo < hi` (shown as given); blames `hi` unless only `lo` was set.
    pub(crate) fn less(&self, lo_key: &str, lo: &str, hi_key: &str, hi: &str, ok: bool) -> Result<()> {
        if ok {
            return Ok(());
        }
        let default = |k: &str| if self.seen.contains_key(k) { "" } else { " (the default)" };
        let each = if lo.starts_with('[') { " in each component" } else { "" };
        // Blame an override before a line of the file: that is what the user just typed.
        let overridden = |k: &str| self.seen.get(k).is_some_and(|at| at.starts_with("--set "));
        let blame_hi = if overridden(hi_key) != overridden(lo_key) {
            overridden(hi_key)
        } else {
            self.seen.contains_key(hi_key) || !self.seen.contains_key(lo_key)
        };
        Err(if blame_hi {
            let rest =
                format!(" is out of range: must be greater than {} = {lo}{}{each}", self.path(lo_key), default(lo_key));
            self.fail(hi_key, hi, &rest)
        } else {
            let rest =
                format!(" is out of range: must be less than {} = {hi}{}{each}", self.path(hi_key), default(hi_key));
            self.fail(lo_key, lo, &rest)
        })
    }

    /// Errors on the first key (in file order, then overrides) that was not taken.
    pub(crate) fn finish(self) -> Result<()> {
        let Some((key, entry)) = self.entries.iter().min_by_key(|(_, e)| e.line) else {
            return Ok(());
        };
        let path = self.path(key);
        let message = match &self.variant {
            Some(variant) if self.takes.keys.contains(&key.as_str()) => {
                format!("{path} does not apply when {variant}; [{}] then takes {}", self.table, self.asked.join(", "))
            }
            _ => {
                let prefix = if self.table.is_empty() { String::new() } else { format!("{}.", self.table) };
                let hint = did_you_mean(key, &prefix, self.takes.keys.iter().chain(self.takes.also).copied());
                format!("unknown key {path}{hint}; {}", self.takes.says)
            }
        };
        Err(SceneError::Key { at: entry.at.clone(), key: path, message })
    }
}

pub(crate) fn dotted(table: &str, key: &str) -> String {
    if table.is_empty() {
        key.to_owned()
    } else {
        format!("{table}.{key}")
    }
}

pub(crate) fn number(item: &Item) -> Option<f64> {
    item.as_float().or_else(|| item.as_integer().map(|i| i as f64))
}

/// 1-based line and column (in characters) of a byte offset.
pub(crate) fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text.as_bytes()[..offset.min(text.len())];
    let line_start = before.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
    let column = before[line_start..].iter().filter(|&&b| b & 0xC0 != 0x80).count() + 1;
    (line, column)
}

/// A value as TOML would write it (without the source's formatting).
pub(crate) fn show(item: &Item) -> String {
    match item {
        Item::Value(v) => show_value(v),
        Item::Table(_) => "a table".into(),
        Item::ArrayOfTables(_) => "an array of tables".into(),
        Item::None => "nothing".into(),
    }
}

fn show_value(v: &Value) -> String {
    match v {
        Value::String(s) => format!("{:?}", s.value()),
        Value::Integer(i) => i.value().to_string(),
        // As written (`512.0` stays a float in "expected an integer" messages).
        Value::Float(f) if f.value().is_finite() => format!("{:?}", f.value()),
        Value::Float(f) => fmt_f64(*f.value()),
        Value::Boolean(b) => b.value().to_string(),
        Value::Datetime(d) => d.value().to_string(),
        Value::Array(a) => format!("[{}]", a.iter().map(show_value).collect::<Vec<_>>().join(", ")),
        Value::InlineTable(_) => "an inline table".into(),
    }
}

/// A range bound as people write it: `1e6`, `1e-4`, `0.5`, `100`.
fn bound(v: f64) -> String {
    if v != 0.0 && !(1e-3..1e5).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        fmt_f64(v)
    }
}

pub(crate) fn fmt_f64(v: f64) -> String {
    match v {
        v if v.is_nan() => "nan".into(),
        v if v.is_infinite() => if v > 0.0 { "inf" } else { "-inf" }.into(),
        v => v.to_string(),
    }
}

pub(crate) fn fmt_arr(v: &[f64]) -> String {
    format!("[{}]", v.iter().map(|&x| fmt_f64(x)).collect::<Vec<_>>().join(", "))
}
