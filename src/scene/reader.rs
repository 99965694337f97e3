//! The strict TOML reader that scene files, job files and the tolerances of
//! `bumpmap regress` share: each key is taken with its type, default and allowed
//! range (from its definition in [`super::schema`]), and whatever is left over is an
//! error naming the key, its line and what the table takes (with a "did you mean").
//!
//! Why shared: every file a user writes is held to the same standard (an unknown
//! key, a wrong type or a value out of range names the key and its line, as one
//! [`SceneError`]), so all of them read their entries through this one [`Reader`].
//! Entries carry their origin (`file:line`, or `--set …` for an override) from the
//! moment they are collected.

use std::collections::BTreeMap;

use toml_edit::{ImDocument, Item, Key, TableLike, Value};

use super::schema::{Choice, Flag, Integer, Integers, NumRange, Number, Numbers, Other, Table};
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

/// Takes typed keys out of one table's entries, then rejects whatever is left.
///
/// Every key is taken through its definition in the table's [`Table`], and in debug
/// builds [`Reader::finish`] checks that the keys taken are exactly those the
/// definition lists for the chosen variant: the definition and the reading code
/// cannot drift apart unnoticed.
pub(crate) struct Reader<'o> {
    /// The table's dotted path in messages, "" for the top level.
    path: String,
    table: &'static Table,
    entries: BTreeMap<String, Entry>,
    /// The file name, for keys that were not given.
    origin: &'o str,
    /// Ends "unknown key X; …", e.g. "[mesh] takes shape, min, …".
    says: String,
    /// Further names a typo may be close to (the sub-tables of a top level).
    also: Vec<&'static str>,
    /// The variant chosen, e.g. `"plane"`, and its wording for misplaced-key
    /// messages: `shape = "plane"`.
    variant: Option<(&'static str, String)>,
    /// Keys asked for so far.
    asked: Vec<&'static str>,
    /// Where each key taken so far was set.
    seen: BTreeMap<&'static str, String>,
    /// The number keys read so far (given or defaulted), with whether each is an
    /// array, for the table's ordered pairs.
    numbers: BTreeMap<&'static str, (Vec<f64>, bool)>,
}

impl<'o> Reader<'o> {
    /// Reads `entries` as `table`, called `path` in messages (a table of tolerances
    /// is `scenes.torus`); an unknown key is said to be unknown to `[path]`.
    pub(crate) fn new(
        path: impl Into<String>,
        table: &'static Table,
        entries: BTreeMap<String, Entry>,
        origin: &'o str,
    ) -> Self {
        let path = path.into();
        let says = format!("[{path}] takes {}", table.names().join(", "));
        Reader {
            path,
            table,
            entries,
            origin,
            says,
            also: Vec::new(),
            variant: None,
            asked: Vec::new(),
            seen: BTreeMap::new(),
            numbers: BTreeMap::new(),
        }
    }

    /// Replaces what an unknown-key message says the table takes, and adds names a
    /// typo may be close to.
    pub(crate) fn says(mut self, says: String, also: Vec<&'static str>) -> Self {
        self.says = says;
        self.also = also;
        self
    }

    fn path(&self, key: &str) -> String {
        dotted(&self.path, key)
    }

    /// `<at>: <table.key> = <shown>[ (the default)]<rest>`.
    pub(crate) fn fail(&self, key: &str, shown: &str, rest: &str) -> SceneError {
        let default = if self.seen.contains_key(key) { "" } else { " (the default)" };
        self.error(key, format!("{} = {shown}{default}{rest}", self.path(key)))
    }

    /// `<at>: <message>`, `at` being where `key` was set (the file, if it was not).
    pub(crate) fn error(&self, key: &str, message: String) -> SceneError {
        let at = self.seen.get(key).cloned().unwrap_or_else(|| self.origin.to_owned());
        SceneError::Key { at, key: self.path(key), message }
    }

    /// Removes `key` from the entries, recording that the table takes it.
    pub(crate) fn get(&mut self, key: &'static str) -> Option<Item> {
        debug_assert!(self.table.names().contains(&key), "[{}] reads {key}, which its definition lacks", self.path);
        self.asked.push(key);
        let entry = self.entries.remove(key)?;
        self.seen.insert(key, entry.at);
        Some(entry.item)
    }

    /// The value of a key of its own type, if given.
    pub(crate) fn item(&mut self, key: &'static Other) -> Option<Item> {
        self.get(key.name)
    }

    /// The value of a required key of its own type.
    pub(crate) fn require(&mut self, key: &'static Other) -> Result<Item> {
        self.item(key).ok_or_else(|| self.missing(key.name, key.expects))
    }

    /// `<key> = <item>: expected <what the key expects>`.
    pub(crate) fn expected(&self, key: &'static Other, item: &Item) -> SceneError {
        self.fail(key.name, &show(item), &format!(": expected {}", key.expects))
    }

    fn missing(&self, key: &str, what: &str) -> SceneError {
        SceneError::Missing { origin: self.origin.to_owned(), key: self.path(key), message: what.to_owned() }
    }

    pub(crate) fn number(&mut self, key: &'static Number) -> Result<f64> {
        let v = match (self.optional_number(key)?, key.default) {
            (Some(v), _) | (None, Some(v)) => v,
            (None, None) => return Err(self.missing(key.name, &number_noun(key))),
        };
        self.record(key.name, vec![v], false)?;
        Ok(v)
    }

    /// The number, if given; the default is the caller's.
    pub(crate) fn optional_number(&mut self, key: &'static Number) -> Result<Option<f64>> {
        let Some(item) = self.get(key.name) else { return Ok(None) };
        self.check_number(key.name, &item, key.range, key.note).map(Some)
    }

    fn check_number(&self, key: &str, item: &Item, range: NumRange, note: Option<&str>) -> Result<f64> {
        let shown = show(item);
        let rule = with_note(range.rule(), note);
        match number(item) {
            None => Err(self.fail(key, &shown, &format!(": expected a number {rule}"))),
            Some(v) if !v.is_finite() => {
                Err(self.fail(key, &shown, &format!(" is not a finite number: expected a number {rule}")))
            }
            Some(v) if !range.contains(v) => Err(self.fail(key, &shown, &format!(" is out of range: must be {rule}"))),
            Some(v) => Ok(v),
        }
    }

    /// An array of `N` numbers (`N` being the length of the key's default), or, for
    /// a key that allows it, one number for all `N` (`scale = 2`).
    pub(crate) fn numbers<const N: usize>(&mut self, key: &'static Numbers) -> Result<[f64; N]> {
        let default = <[f64; N]>::try_from(key.default).expect("the default has the key's length");
        let out = match self.get(key.name) {
            None => default,
            Some(item) if key.one_for_all && number(&item).is_some() => {
                [self.check_number(key.name, &item, key.range, None)?; N]
            }
            Some(item) => self.check_numbers(key.name, &item, key.range)?,
        };
        self.record(key.name, out.to_vec(), true)?;
        Ok(out)
    }

    fn check_numbers<const N: usize>(&self, key: &str, item: &Item, range: NumRange) -> Result<[f64; N]> {
        let shown = show(item);
        let expected = format!(": expected an array of {N} numbers, each {}", range.rule());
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
        if !out.iter().all(|&v| range.contains(v)) {
            return Err(self.fail(key, &shown, &format!(" is out of range: each component must be {}", range.rule())));
        }
        Ok(out)
    }

    pub(crate) fn integer(&mut self, key: &'static Integer) -> Result<u32> {
        match (self.optional_integer(key)?, key.default) {
            (Some(v), _) | (None, Some(v)) => Ok(v),
            (None, None) => Err(self.missing(key.name, &format!("an integer {}", integer_rule(key)))),
        }
    }

    /// The integer, if given; the default is the caller's.
    pub(crate) fn optional_integer(&mut self, key: &'static Integer) -> Result<Option<u32>> {
        let Some(item) = self.get(key.name) else { return Ok(None) };
        let (shown, rule) = (show(&item), integer_rule(key));
        let v =
            item.as_integer().ok_or_else(|| self.fail(key.name, &shown, &format!(": expected an integer {rule}")))?;
        match u32::try_from(v) {
            Ok(v) if (key.min..=key.max).contains(&v) => Ok(Some(v)),
            _ => Err(self.fail(key.name, &shown, &format!(" is out of range: must be {rule}"))),
        }
    }

    /// An array of `N` integers, each element with its name and range.
    pub(crate) fn integers<const N: usize>(&mut self, key: &'static Integers) -> Result<[u32; N]> {
        let default = <[u32; N]>::try_from(key.default).expect("the default has the key's length");
        let Some(item) = self.get(key.name) else { return Ok(default) };
        let shown = show(&item);
        let parts: Vec<String> = key.parts.iter().map(|(name, lo, hi)| format!("{name} in {lo}..={hi}")).collect();
        let expected = format!(": expected an array of {N} integers [{}]", parts.join(", "));
        let array = item.as_array().filter(|a| a.len() == N).ok_or_else(|| self.fail(key.name, &shown, &expected))?;
        let mut out = default;
        for ((o, v), &(name, lo, hi)) in out.iter_mut().zip(array.iter()).zip(key.parts) {
            let v = v.as_integer().ok_or_else(|| self.fail(key.name, &shown, &expected))?;
            *o = u32::try_from(v).ok().filter(|v| (lo..=hi).contains(v)).ok_or_else(|| {
                self.fail(key.name, &shown, &format!(" is out of range: {name} must be in {lo}..={hi}"))
            })?;
        }
        Ok(out)
    }

    /// One of the key's names; without a default the key is required. The table's
    /// variant key also records the variant chosen, for messages about keys of
    /// another variant.
    pub(crate) fn choice(&mut self, key: &'static Choice) -> Result<&'static str> {
        let list = key.names.iter().map(|n| format!("{n:?}")).collect::<Vec<_>>().join(", ");
        let (name, wording) = match self.get(key.name) {
            None => {
                let name = key.default.ok_or_else(|| self.missing(key.name, &format!("one of {list}")))?;
                (name, format!("{} = {name:?} (the default)", key.name))
            }
            Some(item) => {
                let name = item.as_str().and_then(|s| key.names.iter().copied().find(|n| *n == s));
                let name =
                    name.ok_or_else(|| self.fail(key.name, &show(&item), &format!(": expected one of {list}")))?;
                (name, format!("{} = {name:?}", key.name))
            }
        };
        if self.table.is_variant_key(key.name) {
            self.variant = Some((name, wording));
        }
        Ok(name)
    }

    pub(crate) fn flag(&mut self, key: &'static Flag) -> Result<bool> {
        let Some(item) = self.get(key.name) else { return Ok(key.default) };
        item.as_bool().ok_or_else(|| self.fail(key.name, &show(&item), ": expected true or false"))
    }

    /// An array of strings, each with its own `file:line` in `text`; empty when absent.
    pub(crate) fn strings(&mut self, key: &'static Other, text: &str) -> Result<Vec<(String, String)>> {
        let Some(item) = self.item(key) else { return Ok(Vec::new()) };
        let array = item.as_array().ok_or_else(|| self.expected(key, &item))?;
        let at = self.seen.get(key.name).cloned().unwrap_or_else(|| self.origin.to_owned());
        array
            .iter()
            .map(|v| {
                let s = v.as_str().ok_or_else(|| self.expected(key, &item))?;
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

    /// Records a number key's value and checks the table's ordered pairs that it
    /// completes.
    fn record(&mut self, key: &'static str, value: Vec<f64>, array: bool) -> Result<()> {
        self.numbers.insert(key, (value, array));
        for &(lo, hi) in self.table.ordered.iter().filter(|(lo, hi)| *lo == key || *hi == key) {
            if let (Some(l), Some(h)) = (self.numbers.get(lo), self.numbers.get(hi)) {
                let ok = l.0.iter().zip(&h.0).all(|(l, h)| l < h);
                let shown = |(v, array): &(Vec<f64>, bool)| if *array { fmt_arr(v) } else { fmt_f64(v[0]) };
                self.less(lo, &shown(l), hi, &shown(h), ok)?;
            }
        }
        Ok(())
    }

    /// Requires `lo < hi` (shown as given); blames `hi` unless only `lo` was set.
    fn less(&self, lo_key: &str, lo: &str, hi_key: &str, hi: &str, ok: bool) -> Result<()> {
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
        let variant = self.variant.as_ref().map(|(name, _)| *name);
        debug_assert_eq!(
            sorted(self.asked.clone()),
            sorted(self.table.names_of(variant)),
            "[{}] took other keys than its definition lists for {variant:?}",
            self.path
        );
        let Some((key, entry)) = self.entries.iter().min_by_key(|(_, e)| e.line) else {
            return Ok(());
        };
        let path = self.path(key);
        let names = self.table.names();
        let message = match &self.variant {
            Some((name, wording)) if names.contains(&key.as_str()) => format!(
                "{path} does not apply when {wording}; [{}] then takes {}",
                self.path,
                self.table.names_of(Some(name)).join(", ")
            ),
            _ => {
                let prefix = if self.path.is_empty() { String::new() } else { format!("{}.", self.path) };
                let hint = did_you_mean(key, &prefix, names.iter().chain(&self.also).copied());
                format!("unknown key {path}{hint}; {}", self.says)
            }
        };
        Err(SceneError::Key { at: entry.at.clone(), key: path, message })
    }
}

fn sorted(mut names: Vec<&'static str>) -> Vec<&'static str> {
    names.sort_unstable();
    names.dedup();
    names
}

/// `rule (note)`, or `rule` without a note.
fn with_note(rule: String, note: Option<&str>) -> String {
    match note {
        Some(note) => format!("{rule} ({note})"),
        None => rule,
    }
}

fn number_noun(key: &Number) -> String {
    format!("a number {}", with_note(key.range.rule(), key.note))
}

fn integer_rule(key: &Integer) -> String {
    with_note(format!("in {}..={}", key.min, key.max), key.note)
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
