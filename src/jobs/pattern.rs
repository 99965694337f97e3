//! Where a job's images go: a folder and an output pattern that names each image.
//!
//! A pattern is a relative path ending in `.png` with placeholders: `{scene}` (the
//! scene file's stem), `{convention}`, `{frame}` or `{frame:0N}` (the frame number,
//! zero-padded to at least N digits), and `{KEY}` for each varied key of the grid
//! (`{mesh.subdivisions}`), its value as written in the grid, made safe for a file
//! name. `{{` and `}}` stand for braces. Whether two images would share a name is
//! checked over the whole job (`Plan::check_names`), not guessed from the pattern.

use std::path::{Component, Path, PathBuf};

/// One piece of a pattern.
#[derive(Clone, Debug, PartialEq, Eq)]
enum Part {
    Text(String),
    Scene,
    Convention,
    /// The frame number, zero-padded to at least `width` digits.
    Frame {
        width: usize,
    },
    /// The value of a varied scene key.
    Key(String),
}

/// A parsed output pattern.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Pattern {
    text: String,
    parts: Vec<Part>,
}

/// What one image's name is made of.
pub struct NameParts<'a> {
    /// What `{scene}` is: the scene file's stem.
    pub scene: &'a str,
    /// What `{convention}` is: `surface-local` or `eye`.
    pub convention: &'a str,
    /// What `{frame}` is: the frame number.
    pub frame: u64,
    /// `(key, value)` of each varied key, the value already safe for a file name.
    pub values: &'a [(&'a str, &'a str)],
}

/// The widest `{frame:0N}`.
const MAX_FRAME_WIDTH: usize = 20;

impl Pattern {
    /// Parses `text`; errors say what is wrong with it.
    pub fn parse(text: &str) -> Result<Pattern, String> {
        let bad = |why: String| format!("output pattern {text:?}: {why}");
        let mut parts = Vec::new();
        let mut literal = String::new();
        let mut chars = text.chars().peekable();
        while let Some(c) = chars.next() {
            match c {
                '{' if chars.peek() == Some(&'{') => {
                    chars.next();
                    literal.push('{');
                }
                '}' if chars.peek() == Some(&'}') => {
                    chars.next();
                    literal.push('}');
                }
                '}' => return Err(bad("a '}' without its '{' (write }} for a brace)".into())),
                '{' => {
                    let mut name = String::new();
                    loop {
                        match chars.next() {
                            Some('}') => break,
                            Some('{') | None => return Err(bad(format!("{{{name} is not closed by '}}'"))),
                            Some(c) => name.push(c),
                        }
                    }
                    if !literal.is_empty() {
                        parts.push(Part::Text(std::mem::take(&mut literal)));
                    }
                    parts.push(placeholder(&name).map_err(bad)?);
                }
                c => literal.push(c),
            }
        }
        if !literal.is_empty() {
            parts.push(Part::Text(literal));
        }
        let pattern = Pattern { text: text.to_string(), parts };
        let keys: Vec<(&str, &str)> = pattern.keys().map(|k| (k, "v")).collect();
        let skeleton = pattern.render(&NameParts { scene: "s", convention: "c", frame: 0, values: &keys });
        if !skeleton.to_ascii_lowercase().ends_with(".png") {
            return Err(bad("must end in .png".into()));
        }
        let path = Path::new(&skeleton);
        if path.is_absolute() || path.components().any(|c| !matches!(c, Component::Normal(_))) {
            return Err(bad("must be a relative path inside the output folder, without .. or empty parts".into()));
        }
        if skeleton.contains("//") || skeleton.starts_with('/') || skeleton.contains('\0') {
            return Err(bad("must be a relative path inside the output folder, without .. or empty parts".into()));
        }
        Ok(pattern)
    }

    /// A pattern that is just this file name (no placeholders).
    pub fn literal(name: &str) -> Pattern {
        Pattern { text: name.replace('{', "{{").replace('}', "}}"), parts: vec![Part::Text(name.to_string())] }
    }

    /// The default: `{scene}`, then `-{KEY}` for each varied key (but the
    /// convention), `-{convention}`,
    /// and `-{frame:0N}` for an animation, N being 4 or the width of `last_frame`
    /// if wider, so that the names sort in frame order.
    pub fn default_for(keys: &[&str], animated: Option<u64>) -> Pattern {
        let mut text = String::from("{scene}");
        // A varied convention is named by `{convention}` already.
        for key in keys.iter().filter(|k| **k != "convention") {
            text.push_str(&format!("-{{{key}}}"));
        }
        text.push_str("-{convention}");
        if let Some(last) = animated {
            text.push_str(&format!("-{{frame:0{}}}", frame_digits(last)));
        }
        text.push_str(".png");
        Pattern::parse(&text).expect("the default pattern parses")
    }

    /// The pattern as written.
    pub fn as_str(&self) -> &str {
        &self.text
    }

    /// The varied keys it names, in order.
    pub fn keys(&self) -> impl Iterator<Item = &str> {
        self.parts.iter().filter_map(|p| match p {
            Part::Key(k) => Some(k.as_str()),
            _ => None,
        })
    }

    /// Whether it has a `{frame}` placeholder.
    pub fn has_frame(&self) -> bool {
        self.parts.iter().any(|p| matches!(p, Part::Frame { .. }))
    }

    /// Whether it has a `{convention}` placeholder.
    pub fn has_convention(&self) -> bool {
        self.parts.contains(&Part::Convention)
    }

    /// The name (a relative path) of one image.
    pub fn render(&self, n: &NameParts) -> String {
        let mut out = String::new();
        for part in &self.parts {
            match part {
                Part::Text(t) => out.push_str(t),
                Part::Scene => out.push_str(n.scene),
                Part::Convention => out.push_str(n.convention),
                Part::Frame { width } => out.push_str(&format!("{:0width$}", n.frame)),
                Part::Key(k) => out.push_str(n.values.iter().find(|(key, _)| key == k).map_or("", |(_, v)| v)),
            }
        }
        out
    }
}

fn placeholder(name: &str) -> Result<Part, String> {
    let name = name.trim();
    match name {
        "scene" => Ok(Part::Scene),
        "convention" => Ok(Part::Convention),
        "frame" => Ok(Part::Frame { width: 1 }),
        _ => {
            if let Some(spec) = name.strip_prefix("frame:") {
                let width = spec.strip_prefix('0').and_then(|w| w.parse::<usize>().ok());
                return match width {
                    Some(width) if (1..=MAX_FRAME_WIDTH).contains(&width) => Ok(Part::Frame { width }),
                    _ => Err(format!(
                        "{{{name}}}: the frame number takes a zero-padded width, {{frame:01}} to {{frame:0{MAX_FRAME_WIDTH}}}, \
                         e.g. {{frame:04}}"
                    )),
                };
            }
            let ok = !name.is_empty()
                && name.split('.').all(|p| !p.is_empty() && p.chars().all(|c| c.is_ascii_alphanumeric() || c == '_'));
            if ok {
                Ok(Part::Key(name.to_string()))
            } else {
                Err(format!(
                    "{{{name}}} is not a placeholder: use {{scene}}, {{convention}}, {{frame:04}} or a varied key"
                ))
            }
        }
    }
}

/// A grid value (TOML text, as written in `vary`) made safe for a file name: quotes,
/// brackets and spaces dropped, anything but letters, digits and `._,+-=` as `_`.
pub fn file_safe(value: &str) -> String {
    let safe: String = value
        .chars()
        .filter(|c| !matches!(c, '"' | '\'' | '[' | ']' | ' ' | '\t'))
        .map(|c| if c.is_ascii_alphanumeric() || "._,+-=".contains(c) { c } else { '_' })
        .collect();
    match safe.as_str() {
        "" | "." | ".." => safe.replace('.', "_") + "_",
        _ => safe,
    }
}

/// The width frame numbers are padded to by default: 4 digits, or the width of the
/// last frame number when that is wider, so that the names of any animation sort in
/// order.
pub fn frame_digits(last: u64) -> usize {
    (last.checked_ilog10().unwrap_or(0) as usize + 1).max(4)
}

/// Where a job writes, as `-o` or the job file's `output` says.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Destination {
    /// A folder, and the pattern naming the images in it (`None`: the default). A
    /// resumable job keeps its manifest here.
    Folder {
        /// The folder, resolved against the job file's folder.
        folder: PathBuf,
        /// The pattern of the names in it, relative to the folder; `None`: the default.
        pattern: Option<Pattern>,
    },
    /// One `.png` file: one image, written over whatever is there.
    File(PathBuf),
}

impl Destination {
    /// `text` is a pattern (it has a `{`: the folder is its part before the first
    /// placeholder's path component), a folder (existing, or a name ending in `/`),
    /// or a file name ending in `.png`; anything else is an error that says so.
    /// Relative paths are taken from `base`. `what` names the source in messages
    /// (`-o`, `output =`).
    pub fn parse(text: &str, base: &Path, what: &str) -> Result<Destination, String> {
        let join = |p: &str| if p.is_empty() { base.to_path_buf() } else { base.join(p) };
        if let Some(brace) = text.find('{') {
            let split = text[..brace].rfind('/').map_or(0, |i| i + 1);
            let pattern = Pattern::parse(&text[split..]).map_err(|e| format!("{what} {text}: {e}"))?;
            return Ok(Destination::Folder { folder: join(&text[..split]), pattern: Some(pattern) });
        }
        if text.is_empty() {
            return Err(format!(
                "{what} is empty: give a file ending in .png, a folder name ending in / (e.g. {what} out/), or a \
                 pattern (e.g. {what} 'out/{{convention}}-{{frame:04}}.png')"
            ));
        }
        let path = join(text);
        if path.is_dir() || text.ends_with('/') || text.ends_with(std::path::MAIN_SEPARATOR) {
            return Ok(Destination::Folder { folder: path, pattern: None });
        }
        if Path::new(text).extension().is_some_and(|e| e.eq_ignore_ascii_case("png")) {
            return Ok(Destination::File(path));
        }
        if Path::new(text).extension().is_some() {
            // `a.jpg`, `frames.png.bak`: a file name, of an image the program does not write.
            crate::png_io::check_png_name(Path::new(text), what, "every image")?;
        }
        Err(format!(
            "{what} {text}: not a .png file name, a folder or a pattern; give a file ending in .png (e.g. {what} \
             {text}.png), a folder name ending in / (e.g. {what} {text}/), or a pattern (e.g. {what} \
             '{text}/{{convention}}-{{frame:04}}.png')"
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn name(p: &str, frame: u64) -> String {
        let values = [("mesh.subdivisions", "8")];
        Pattern::parse(p).unwrap().render(&NameParts { scene: "waves", convention: "eye", frame, values: &values })
    }

    #[test]
    fn placeholders_are_replaced_and_frames_padded() {
        assert_eq!(name("{scene}-{convention}-{frame:04}.png", 7), "waves-eye-0007.png");
        assert_eq!(name("{scene}/{mesh.subdivisions}/{frame}.png", 12345), "waves/8/12345.png");
        assert_eq!(name("{{x}}-{frame:02}.PNG", 3), "{x}-03.PNG");
        assert_eq!(Pattern::parse("a/{frame:06}.png").unwrap().keys().count(), 0);
        assert_eq!(
            Pattern::parse("{mesh.subdivisions}-{bump.period}.png").unwrap().keys().collect::<Vec<_>>(),
            ["mesh.subdivisions", "bump.period"]
        );
        let literal = Pattern::literal("odd{name}.png");
        assert_eq!(literal.render(&NameParts { scene: "", convention: "", frame: 0, values: &[] }), "odd{name}.png");
        assert_eq!(Pattern::parse(literal.as_str()).unwrap(), literal);
    }

    #[test]
    fn bad_patterns_say_what_is_wrong() {
        let e = |p: &str| Pattern::parse(p).unwrap_err();
        assert!(e("{frame:04}.jpg").ends_with("must end in .png"), "{}", e("{frame:04}.jpg"));
        assert!(e("{frame:4}.png").contains("zero-padded width"));
        assert!(e("{frame:099}.png").contains("zero-padded width"));
        assert!(e("{scene.png").contains("is not closed"));
        assert!(e("a}.png").contains("without its '{'"));
        assert!(e("{what ever}.png").contains("is not a placeholder"));
        for escape in ["../{frame}.png", "/abs/{frame}.png", "a//{frame}.png", "./{frame}.png"] {
            assert!(e(escape).contains("relative path inside the output folder"), "{escape}: {}", e(escape));
        }
    }

    #[test]
    fn default_pattern_names_every_coordinate_and_pads_to_the_last_frame() {
        assert_eq!(Pattern::default_for(&[], None).as_str(), "{scene}-{convention}.png");
        assert_eq!(Pattern::default_for(&[], Some(99)).as_str(), "{scene}-{convention}-{frame:04}.png");
        assert_eq!(
            Pattern::default_for(&["mesh.subdivisions"], Some(10_000)).as_str(),
            "{scene}-{mesh.subdivisions}-{convention}-{frame:05}.png"
        );
        assert_eq!([frame_digits(0), frame_digits(9_999), frame_digits(10_000), frame_digits(123_456)], [4, 4, 5, 6]);
    }

    #[test]
    fn grid_values_become_safe_file_names() {
        assert_eq!(file_safe("[0, 0, 1]"), "0,0,1");
        assert_eq!(file_safe("\"orange-book\""), "orange-book");
        assert_eq!(file_safe("1e-3"), "1e-3");
        assert_eq!(file_safe("a/b\\c:d"), "a_b_c_d");
        assert_eq!([file_safe("\"\""), file_safe(".."), file_safe("\".\"")], ["_", "___", "__"]);
    }

    #[test]
    fn dash_o_is_a_file_a_folder_or_a_pattern_and_nothing_else() {
        let dir = tempfile::tempdir().unwrap();
        let base = dir.path();
        let parse = |t: &str| Destination::parse(t, base, "-o");
        assert_eq!(parse("a/b.png"), Ok(Destination::File(base.join("a/b.png"))));
        assert_eq!(parse("A.PNG"), Ok(Destination::File(base.join("A.PNG"))));
        assert_eq!(parse("out/"), Ok(Destination::Folder { folder: base.join("out/"), pattern: None }));
        let Ok(Destination::Folder { folder, pattern: Some(p) }) = parse("out/{convention}/f-{frame:04}.png") else {
            panic!()
        };
        assert_eq!((folder, p.as_str()), (base.join("out/"), "{convention}/f-{frame:04}.png"));
        let Ok(Destination::Folder { folder, pattern: Some(p) }) = parse("run-{frame}.png") else { panic!() };
        assert_eq!((folder, p.as_str()), (base.to_path_buf(), "run-{frame}.png"));
        let e = parse("out").unwrap_err();
        assert!(e.starts_with("-o out: not a .png file name, a folder or a pattern"), "{e}");
        assert!(e.contains("-o out.png") && e.contains("-o out/") && e.contains("'out/{convention}-{frame:04}.png'"));
        for (bad, png) in [("a.jpg", "a.png"), ("frames.png.bak", "frames.png.png")] {
            let e = parse(bad).unwrap_err();
            assert_eq!(
                e,
                format!("-o {bad}: every image is written as PNG; give a file name ending in .png, e.g. -o {png}")
            );
        }
        assert!(parse("").unwrap_err().starts_with("-o is empty: "), "{}", parse("").unwrap_err());
        assert!(parse("out/{frame:04}.jpg").unwrap_err().starts_with("-o out/{frame:04}.jpg: output pattern"));
    }
}
