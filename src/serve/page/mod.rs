//! The page `bumpmap serve` shows, embedded in the binary: plain HTML, CSS and JS
//! with no build step, loading nothing from the network. `GET /` is [`INDEX`];
//! `GET /page/NAME` is the asset of that name in [`ASSETS`].

/// A file of the page.
pub struct Asset {
    /// Its file name: `index.html`, or the `NAME` of `GET /page/NAME` (`page.js`).
    pub name: &'static str,
    /// Its `Content-Type`, e.g. `text/javascript; charset=utf-8`.
    pub content_type: &'static str,
    /// Its contents, as embedded in the binary.
    pub bytes: &'static [u8],
}

/// `GET /`.
pub const INDEX: Asset =
    Asset { name: "index.html", content_type: "text/html; charset=utf-8", bytes: include_bytes!("index.html") };

/// `GET /page/NAME`.
pub const ASSETS: &[Asset] = &[
    Asset { name: "page.js", content_type: "text/javascript; charset=utf-8", bytes: include_bytes!("page.js") },
    Asset { name: "viewer.js", content_type: "text/javascript; charset=utf-8", bytes: include_bytes!("viewer.js") },
    Asset { name: "fetch.js", content_type: "text/javascript; charset=utf-8", bytes: include_bytes!("fetch.js") },
];

/// The asset called `name`.
pub fn asset(name: &str) -> Option<&'static Asset> {
    ASSETS.iter().find(|a| a.name == name)
}
