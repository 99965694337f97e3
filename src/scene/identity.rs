//! A scene's identity: one SHA-256 that says whether two renders show the same
//! thing. Frames, goldens, the job manifest and `compare`'s `metrics.json` all record
//! it, so they can recognize each other.
//!
//! What counts is the resolved scene, [`Scene::to_toml`]: every key with its default
//! filled in, written in one order. So comments, key order, defaults written out
//! and a suite scene's `[regress]` table do not change the identity, while a changed
//! default does.
//!
//! **Files.** A scene that names files (`mesh.path`, `bump.image`,
//! `shading.color_image`) depends on their bytes as well as on its keys.
//! [`SceneIdentity::files`] holds each named file with the SHA-256 of its contents
//! (hashed when the scene was read, see [`super::assets`]; a `.gltf`'s buffers and
//! images included), in the order the scene names them, and
//! [`SceneIdentity::digest`] folds them in. A scene that names no file has an empty
//! list, and its identity is exactly the SHA-256 of the TOML, the value frames and
//! goldens made before assets record.

use super::Scene;
use sha2::{Digest as _, Sha256};
use std::fmt;

/// A SHA-256 digest; shown (`Display`) as 64 lowercase hex digits, the crate's one
/// hex encoding.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Sha256Digest(pub [u8; 32]);

impl Sha256Digest {
    /// The SHA-256 of `bytes`.
    pub fn of(bytes: &[u8]) -> Sha256Digest {
        Sha256Digest(Sha256::digest(bytes).into())
    }

    /// What `hasher` has taken in so far.
    pub fn finish(hasher: Sha256) -> Sha256Digest {
        Sha256Digest(hasher.finalize().into())
    }

    /// 64 lowercase hex digits.
    pub fn hex(&self) -> String {
        self.to_string()
    }
}

impl fmt::Display for Sha256Digest {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.0.iter().try_for_each(|b| write!(f, "{b:02x}"))
    }
}

/// A file a scene names, and the SHA-256 of its contents.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NamedFile {
    /// The path as the scene writes it.
    pub path: String,
    /// The SHA-256 of the file's bytes.
    pub sha256: Sha256Digest,
}

/// What a render of a scene depends on; see the module notes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SceneIdentity {
    /// The SHA-256 of the resolved scene's TOML.
    pub toml: Sha256Digest,
    /// The files the scene names, in its order ([`Scene::files`], each with its
    /// [`contents`](super::AssetPath::contents)).
    pub files: Vec<NamedFile>,
}

/// What the digest over a scene's TOML and named files starts with, so that it can
/// never equal the digest of some TOML alone.
const FOLDED_PREFIX: &str = "bumpmap scene identity 1\n";

impl SceneIdentity {
    /// The identity of `scene`.
    pub fn of(scene: &Scene) -> SceneIdentity {
        let files = scene.files().flat_map(|f| f.contents.iter().cloned()).collect();
        SceneIdentity { toml: Sha256Digest::of(scene.to_toml().as_bytes()), files }
    }

    /// The one digest that stands for the scene: the TOML's digest when the scene
    /// names no file; otherwise the SHA-256 of the line `bumpmap scene identity 1`,
    /// the TOML's digest in hex on a line, and a line `path<TAB>sha256` for each named
    /// file.
    pub fn digest(&self) -> Sha256Digest {
        if self.files.is_empty() {
            return self.toml;
        }
        let mut hasher = Sha256::new();
        hasher.update(FOLDED_PREFIX);
        hasher.update(format!("{}\n", self.toml));
        for file in &self.files {
            hasher.update(format!("{}\t{}\n", file.path, file.sha256));
        }
        Sha256Digest::finish(hasher)
    }

    /// [`digest`](Self::digest) in hex: what PNG records and manifests store.
    pub fn hex(&self) -> String {
        self.digest().hex()
    }
}

/// What introduces a named file's line in [`recorded`] text.
const FILE_LINE: &str = "# file ";

/// The resolved scene as bumpmap prints and records it (`bumpmap scene`, a golden's
/// `bumpmap:scene`): [`Scene::to_toml`], then a comment line
/// `# file <path> sha256 <hex>` for each file it names (see [`SceneIdentity::files`]).
/// It reads back as the same scene (the lines are comments), and it says what the
/// identity is made of, so a changed file can be named ([`recorded_files`]).
pub fn recorded(scene: &Scene) -> String {
    let mut text = scene.to_toml();
    for file in SceneIdentity::of(scene).files {
        text += &format!("{FILE_LINE}{} sha256 {}\n", file.path, file.sha256);
    }
    text
}

/// The `(path, sha256 hex)` of each file line of [`recorded`] text, in order.
pub fn recorded_files(text: &str) -> Vec<(String, String)> {
    text.lines()
        .filter_map(|l| l.strip_prefix(FILE_LINE))
        .filter_map(|l| l.rsplit_once(" sha256 "))
        .map(|(path, hex)| (path.to_owned(), hex.to_owned()))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str, set: &[&str]) -> Scene {
        let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
        Scene::parse(text, "test", &set).unwrap_or_else(|e| panic!("{e}"))
    }

    const PLAIN: &str = "[mesh]\nshape = \"plane\"\n[bump]\npattern = \"none\"\n[shading]\nmodel = \"ads\"\n";

    #[test]
    fn the_identity_changes_with_one_key_but_not_with_comments_order_or_written_defaults() {
        let plain = SceneIdentity::of(&parse(PLAIN, &[]));
        let reordered = SceneIdentity::of(&parse(
            "# a comment\n[shading]\nmodel = \"ads\"\nka = 0.1\n[bump]\npattern = \"none\"\n[mesh]\nshape = \"plane\"\n",
            &[],
        ));
        assert_eq!(plain, reordered, "comments, table order and an explicit default");
        for set in ["shading.ka=0.2", "width=511", "convention=eye", "camera.far=30.0"] {
            assert_ne!(plain.hex(), SceneIdentity::of(&parse(PLAIN, &[set])).hex(), "{set}");
        }
    }

    #[test]
    fn without_named_files_the_identity_is_the_sha256_of_the_resolved_toml() {
        let scene = Scene::default_scene();
        let id = SceneIdentity::of(&scene);
        assert!(id.files.is_empty());
        assert_eq!(id.digest(), Sha256Digest::of(scene.to_toml().as_bytes()));
        // The recorded form: 64 lowercase hex digits of those 32 bytes.
        let hex = id.hex();
        assert_eq!(hex.len(), 64);
        let bytes: Vec<u8> = (0..32).map(|i| u8::from_str_radix(&hex[2 * i..2 * i + 2], 16).unwrap()).collect();
        assert_eq!(bytes, id.toml.0);
        assert!(hex.chars().all(|c| c.is_ascii_digit() || ('a'..='f').contains(&c)), "{hex}");
    }

    #[test]
    fn a_named_file_folds_its_contents_into_the_identity() {
        let base = SceneIdentity::of(&Scene::default_scene());
        let with = |bytes: &[u8]| SceneIdentity {
            files: vec![NamedFile { path: "meshes/bunny.obj".into(), sha256: Sha256Digest::of(bytes) }],
            ..base.clone()
        };
        let (a, b) = (with(b"v 0 0 0\n"), with(b"v 0 0 1\n"));
        assert_ne!(a.digest(), base.digest(), "naming a file changes the identity");
        assert_ne!(a.digest(), b.digest(), "so does a change of the file's bytes");
        assert_eq!(a.digest(), with(b"v 0 0 0\n").digest());
        let mut expected = Sha256::new();
        expected.update(format!(
            "{FOLDED_PREFIX}{}\nmeshes/bunny.obj\t{}\n",
            base.toml,
            Sha256Digest::of(b"v 0 0 0\n")
        ));
        assert_eq!(a.digest(), Sha256Digest::finish(expected));
    }
}
