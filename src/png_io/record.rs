//! What a PNG written by bumpmap records about how it was made, in text chunks
//! before the image data. Frames (`render`, jobs) and goldens share it, so a frame
//! copied into a regress suite is a golden that recognizes its scene.
//!
//! | keyword | chunk | value |
//! |---|---|---|
//! | `bumpmap:scene-sha256` | iTXt | the scene's identity ([`SceneIdentity`]), hex |
//! | `bumpmap:device` | iTXt | the Vulkan device's name, e.g. `llvmpipe (LLVM 15.0.6, 256 bits)` |
//! | `bumpmap:driver` | iTXt | the driver's name and version, e.g. `llvmpipe Mesa 22.3.6 (LLVM 15.0.6)` |
//! | `bumpmap:scene` | zTXt | the resolved scene itself (goldens only) |
//! | `Software` | iTXt | `bumpmap <version>` |
//!
//! Frames leave out the resolved scene: it costs a deflate per frame, and the
//! identity already says whether a frame shows a scene. Goldens carry it so that
//! `regress` can name the keys that changed since the golden was made. There is no
//! timestamp, so the same pixels with the same record are the same file.
//!
//! Reading accepts any text chunk (tEXt, zTXt, iTXt) anywhere in the file, and the
//! spelling of earlier versions, which wrote a frame's identity as tEXt
//! `bumpmap-scene-sha256`: frames rendered by them are still recognized when a job
//! resumes.

use crate::gpu::DeviceInfo;
use crate::scene::{Scene, SceneIdentity};

/// The keyword of the scene's identity.
pub const KEY_SCENE_HASH: &str = "bumpmap:scene-sha256";
/// The keyword of the Vulkan device's name.
pub const KEY_DEVICE: &str = "bumpmap:device";
/// The keyword of the driver's name and version.
pub const KEY_DRIVER: &str = "bumpmap:driver";
/// The keyword of the resolved scene (zTXt).
pub const KEY_SCENE: &str = "bumpmap:scene";
/// PNG's registered keyword for the program that wrote the file.
pub const KEY_SOFTWARE: &str = "Software";
/// How versions before the shared record spelled a frame's scene identity (tEXt).
pub const LEGACY_KEY_SCENE_HASH: &str = "bumpmap-scene-sha256";

/// What a PNG records about how it was made; `None` for what it does not say (a
/// PNG made by another tool records nothing).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Record {
    /// The scene's identity, hex ([`SceneIdentity::hex`]).
    pub scene_sha256: Option<String>,
    /// The Vulkan device's name.
    pub device: Option<String>,
    /// The driver's name and version ([`DeviceInfo::driver`]).
    pub driver: Option<String>,
    /// The resolved scene's TOML.
    pub scene: Option<String>,
    /// `bumpmap <version>`.
    pub software: Option<String>,
}

impl Record {
    /// What every render on `device` records: the device, its driver and this
    /// bumpmap; the scene's identity is added per frame.
    pub fn of_device(device: &DeviceInfo) -> Record {
        Record {
            device: Some(device.name.clone()),
            driver: Some(device.driver()),
            software: Some(format!("bumpmap {}", env!("CARGO_PKG_VERSION"))),
            ..Record::default()
        }
    }

    /// The full record of `scene` rendered on `device`, the resolved scene included
    /// (what a golden keeps).
    pub fn of_scene(scene: &Scene, device: &DeviceInfo) -> Record {
        Record {
            scene_sha256: Some(SceneIdentity::of(scene).hex()),
            scene: Some(crate::scene::identity::recorded(scene)),
            ..Record::of_device(device)
        }
    }

    /// Adds the record's text chunks to `encoder`, in a fixed order.
    pub(crate) fn add_to<W: std::io::Write>(
        &self,
        encoder: &mut png::Encoder<'_, W>,
    ) -> Result<(), png::EncodingError> {
        let plain = [
            (KEY_SOFTWARE, &self.software),
            (KEY_SCENE_HASH, &self.scene_sha256),
            (KEY_DEVICE, &self.device),
            (KEY_DRIVER, &self.driver),
        ];
        for (key, value) in plain {
            if let Some(value) = value {
                encoder.add_itxt_chunk(key.into(), value.clone())?;
            }
        }
        if let Some(scene) = &self.scene {
            encoder.add_ztxt_chunk(KEY_SCENE.into(), scene.clone())?;
        }
        Ok(())
    }

    /// The record in a decoded PNG's text chunks. Only our keywords are decoded, so
    /// a foreign chunk that does not decompress is no concern; one of ours that does
    /// not is an error naming it.
    pub(crate) fn from_info(info: &png::Info<'_>) -> Result<Record, String> {
        let get = |key: &str| -> Result<Option<String>, String> {
            let bad = |e: png::DecodingError| format!("its {key} text chunk: {e}");
            if let Some(chunk) = info.uncompressed_latin1_text.iter().find(|c| c.keyword == key) {
                return Ok(Some(chunk.text.clone()));
            }
            if let Some(chunk) = info.compressed_latin1_text.iter().find(|c| c.keyword == key) {
                let mut chunk = chunk.clone();
                chunk.decompress_text().map_err(bad)?;
                return chunk.get_text().map(Some).map_err(bad);
            }
            if let Some(chunk) = info.utf8_text.iter().find(|c| c.keyword == key) {
                let mut chunk = chunk.clone();
                chunk.decompress_text().map_err(bad)?;
                return chunk.get_text().map(Some).map_err(bad);
            }
            Ok(None)
        };
        Ok(Record {
            scene_sha256: match get(KEY_SCENE_HASH)? {
                Some(hash) => Some(hash),
                None => get(LEGACY_KEY_SCENE_HASH)?,
            },
            device: get(KEY_DEVICE)?,
            driver: get(KEY_DRIVER)?,
            scene: get(KEY_SCENE)?,
            software: get(KEY_SOFTWARE)?,
        })
    }
}

impl Record {
    /// Whether the PNG was made by `device`'s driver, any version of it: its
    /// recorded driver is [`DeviceInfo::driver`] of a device with the same driver name. A PNG
    /// that records no driver (another tool's) counts as made by it.
    pub fn made_by_driver_of(&self, device: &DeviceInfo) -> bool {
        let Some(driver) = &self.driver else { return true };
        let name = device.driver_name.trim();
        driver == name || driver.strip_prefix(name).is_some_and(|rest| rest.starts_with(' '))
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    pub(crate) fn device() -> DeviceInfo {
        DeviceInfo {
            index: 0,
            name: "llvmpipe (LLVM 15.0.6, 256 bits)".into(),
            device_type: "cpu".into(),
            driver_name: "llvmpipe".into(),
            driver_info: "Mesa 22.3.6 (LLVM 15.0.6)".into(),
            driver_key: "llvmpipe".into(),
            api_version: "1.3.230".into(),
            max_image_dimension_2d: 16384,
        }
    }

    /// A `width`×`height` 8-bit RGB PNG (every sample 7) with `chunks` (keyword,
    /// text, `tEXt`/`zTXt`/`iTXt`) written as the png crate writes them, not through
    /// [`Record`]: files as another writer, or an earlier version, made them.
    pub(crate) fn png_with(width: u32, height: u32, chunks: &[(&str, &str, &str)]) -> Vec<u8> {
        let mut out = Vec::new();
        let mut encoder = png::Encoder::new(&mut out, width, height);
        encoder.set_color(png::ColorType::Rgb);
        for (key, text, kind) in chunks {
            let (key, text) = (key.to_string(), text.to_string());
            match *kind {
                "tEXt" => encoder.add_text_chunk(key, text),
                "zTXt" => encoder.add_ztxt_chunk(key, text),
                _ => encoder.add_itxt_chunk(key, text),
            }
            .unwrap();
        }
        let mut writer = encoder.write_header().unwrap();
        writer.write_image_data(&vec![7; 3 * width as usize * height as usize]).unwrap();
        writer.finish().unwrap();
        out
    }

    fn record_of(bytes: &[u8]) -> Record {
        super::super::decode_png(bytes).unwrap_or_else(|e| panic!("{e}")).record
    }

    #[test]
    fn a_frame_of_an_earlier_version_reads_its_text_scene_hash() {
        let hash = "3f".repeat(32);
        let record = record_of(&png_with(2, 1, &[(LEGACY_KEY_SCENE_HASH, &hash, "tEXt")]));
        assert_eq!(record, Record { scene_sha256: Some(hash), ..Record::default() });
    }

    #[test]
    fn a_golden_of_an_earlier_version_reads_its_whole_record() {
        // The layout goldens have had from the start: iTXt fields, the scene as zTXt.
        let bytes = png_with(
            2,
            1,
            &[
                ("Software", "bumpmap 0.1.0", "iTXt"),
                ("bumpmap:scene-sha256", &"0a".repeat(32), "iTXt"),
                ("bumpmap:device", "llvmpipe (LLVM 15.0.6, 256 bits)", "iTXt"),
                ("bumpmap:driver", "llvmpipe Mesa 22.3.6 (LLVM 15.0.6)", "iTXt"),
                ("bumpmap:scene", "width = 48\nheight = 32\n", "zTXt"),
            ],
        );
        let record = record_of(&bytes);
        assert_eq!(record.scene_sha256.as_deref(), Some("0a".repeat(32).as_str()));
        assert_eq!(record.device.as_deref(), Some("llvmpipe (LLVM 15.0.6, 256 bits)"));
        assert_eq!(record.driver.as_deref(), Some("llvmpipe Mesa 22.3.6 (LLVM 15.0.6)"));
        assert_eq!(record.scene.as_deref(), Some("width = 48\nheight = 32\n"));
        assert_eq!(record.software.as_deref(), Some("bumpmap 0.1.0"));
    }

    #[test]
    fn the_current_spelling_wins_over_the_legacy_one_and_foreign_chunks_are_ignored() {
        let bytes = png_with(
            2,
            1,
            &[
                (LEGACY_KEY_SCENE_HASH, "old", "tEXt"),
                (KEY_SCENE_HASH, "new", "iTXt"),
                ("Comment", "made elsewhere", "zTXt"),
            ],
        );
        assert_eq!(record_of(&bytes), Record { scene_sha256: Some("new".into()), ..Record::default() });
        assert_eq!(record_of(&png_with(2, 1, &[])), Record::default(), "a PNG of another tool records nothing");
    }

    /// A PNG with a zTXt chunk `keyword` whose text does not inflate.
    fn png_with_broken_ztxt(keyword: &str) -> Vec<u8> {
        let mut out = Vec::new();
        let mut encoder = png::Encoder::new(&mut out, 1, 1);
        encoder.set_color(png::ColorType::Rgb);
        let mut writer = encoder.write_header().unwrap();
        let data = [keyword.as_bytes(), b"\0\0not deflate data"].concat();
        writer.write_chunk(png::chunk::zTXt, &data).unwrap();
        writer.write_image_data(&[1, 2, 3]).unwrap();
        writer.finish().unwrap();
        out
    }

    #[test]
    fn a_broken_chunk_of_the_record_is_an_error_naming_it_and_a_foreign_one_is_no_concern() {
        let e = super::super::decode_png(&png_with_broken_ztxt(KEY_SCENE)).unwrap_err();
        assert!(e.starts_with("invalid PNG: its bumpmap:scene text chunk: "), "{e}");
        assert_eq!(record_of(&png_with_broken_ztxt("Comment")), Record::default());
    }

    #[test]
    fn a_record_knows_its_driver_in_any_version_and_no_other() {
        let lavapipe = device();
        let swiftshader = DeviceInfo {
            name: "SwiftShader Device (Subzero)".into(),
            driver_name: "SwiftShader driver".into(),
            driver_info: String::new(),
            driver_key: "swiftshader".into(),
            ..device()
        };
        let made = |driver: &str| Record { driver: Some(driver.into()), ..Record::default() };
        assert!(made("llvmpipe Mesa 22.3.6 (LLVM 15.0.6)").made_by_driver_of(&lavapipe));
        assert!(made("llvmpipe Mesa 24.2.8 (LLVM 19.1.4)").made_by_driver_of(&lavapipe), "another version");
        assert!(!made("llvmpipe Mesa 22.3.6 (LLVM 15.0.6)").made_by_driver_of(&swiftshader));
        assert!(made("SwiftShader driver").made_by_driver_of(&swiftshader));
        assert!(!made("SwiftShader driver").made_by_driver_of(&lavapipe));
        assert!(!made("llvmpipeX 1.0").made_by_driver_of(&lavapipe), "a longer name is another driver");
        assert!(Record::default().made_by_driver_of(&swiftshader), "a PNG that records no driver");
        assert!(made(&swiftshader.driver()).made_by_driver_of(&swiftshader));
    }

    #[test]
    fn the_record_of_a_scene_names_its_identity_device_and_driver() {
        let scene = Scene::default_scene();
        let record = Record::of_scene(&scene, &device());
        assert_eq!(record.scene_sha256, Some(SceneIdentity::of(&scene).hex()));
        assert_eq!(record.scene, Some(scene.to_toml()));
        assert_eq!(record.device.as_deref(), Some("llvmpipe (LLVM 15.0.6, 256 bits)"));
        assert_eq!(record.driver.as_deref(), Some("llvmpipe Mesa 22.3.6 (LLVM 15.0.6)"));
        assert_eq!(record.software, Some(format!("bumpmap {}", env!("CARGO_PKG_VERSION"))));
        let frame = Record::of_device(&device());
        assert_eq!((frame.scene_sha256, frame.scene), (None, None));
        assert_eq!((frame.device, frame.driver, frame.software), (record.device, record.driver, record.software));
    }
}
