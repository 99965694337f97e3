//! `GET /api/schema`: [`crate::scene::schema::SCENE`] as JSON, so the page makes a
//! control for every key the parser reads, from the parser's own definitions (see
//! `docs/serve.md` for the format).

use crate::scene::schema::{Key, NumRange, Slot, Table, SCENE};
use serde_json::{json, Value};

/// Every table of a scene file and its keys.
pub fn json() -> Value {
    json!({ "tables": SCENE.iter().map(|t| table(t)).collect::<Vec<_>>() })
}

fn table(t: &Table) -> Value {
    json!({
        "name": t.name,
        "variant": t.variant.map(|v| v.name),
        "keys": t.keys.iter().map(|s| slot(t, s)).collect::<Vec<_>>(),
        "ordered": t.ordered.iter().map(|(lo, hi)| [lo, hi]).collect::<Vec<_>>(),
    })
}

fn range(r: NumRange) -> Value {
    let (kind, min, max, exclusive_min) = match r {
        NumRange::Magnitude(max) => ("magnitude", -max, max, false),
        NumRange::PositiveUpTo(max) => ("positive", 0.0, max, true),
        NumRange::Between(lo, hi) => ("between", lo, hi, false),
        NumRange::MagnitudeBetween(lo, hi) => ("magnitude_between", lo, hi, false),
        NumRange::Fov => ("fov", 0.0, 180.0, true),
    };
    json!({ "kind": kind, "min": min, "max": max, "exclusive_min": exclusive_min, "rule": r.rule() })
}

fn slot(t: &Table, s: &Slot) -> Value {
    let name = s.key.name();
    let key = if t.name.is_empty() { name.to_string() } else { format!("{}.{name}", t.name) };
    let mut v = match s.key {
        Key::Number(k) => json!({ "type": "number", "default": k.default, "range": range(k.range), "note": k.note }),
        Key::Numbers(k) => json!({
            "type": "numbers", "default": k.default, "range": range(k.range), "one_for_all": k.one_for_all,
        }),
        Key::Integer(k) => {
            json!({ "type": "integer", "default": k.default, "min": k.min, "max": k.max, "note": k.note })
        }
        Key::Integers(k) => json!({
            "type": "integers",
            "default": k.default,
            "parts": k.parts.iter().map(|(n, lo, hi)| json!({ "name": n, "min": lo, "max": hi })).collect::<Vec<_>>(),
        }),
        Key::Choice(k) => json!({ "type": "choice", "default": k.default, "choices": k.names }),
        Key::Flag(k) => json!({ "type": "flag", "default": k.default }),
        Key::Other(k) => json!({ "type": "other", "expects": k.expects }),
    };
    let obj = v.as_object_mut().expect("an object");
    obj.insert("key".into(), json!(key));
    obj.insert("name".into(), json!(name));
    obj.insert("only".into(), json!(s.only));
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    fn find<'a>(schema: &'a Value, key: &str, variant: Option<&str>) -> &'a Value {
        let keys = schema["tables"].as_array().unwrap().iter().flat_map(|t| t["keys"].as_array().unwrap());
        keys.filter(|k| k["key"] == key)
            .find(|k| match variant {
                None => true,
                Some(v) => k["only"].is_null() || k["only"].as_array().unwrap().iter().any(|o| o == v),
            })
            .unwrap_or_else(|| panic!("{key} under {variant:?}"))
    }

    #[test]
    fn every_key_of_the_parser_is_listed_once_per_definition_with_its_type_default_and_range() {
        let schema = json();
        let tables = schema["tables"].as_array().unwrap();
        assert_eq!(tables.len(), 7);
        assert_eq!(tables[0]["name"], "");
        let listed: usize = tables.iter().map(|t| t["keys"].as_array().unwrap().len()).sum();
        let defined: usize = SCENE.iter().map(|t| t.keys.len()).sum();
        assert_eq!(listed, defined);
        // The mesh files' 5 keys, the maps' 8 and shading.color_image are listed too.
        assert_eq!(
            listed,
            4 + 9 + 3 + 14 + 2 + 16 + 11,
            "camera.near, mesh.segments and bump.amplitude have two definitions each"
        );
        assert_eq!(find(&schema, "bump.green", None)["choices"], serde_json::json!(["up", "down"]));
        assert_eq!(find(&schema, "mesh.path", None)["only"], serde_json::json!(["obj", "gltf"]));

        assert_eq!(
            find(&schema, "bump.period", None),
            &serde_json::json!({
                "key": "bump.period", "name": "period", "type": "number", "default": 0.1, "note": null,
                "range": { "kind": "between", "min": 1e-4, "max": 1e4, "exclusive_min": false,
                           "rule": "in [1e-4, 10000]" },
                "only": ["ripple-planar", "ripple-radial"],
            })
        );
        assert_eq!(find(&schema, "width", None)["max"], 16384);
        assert_eq!(find(&schema, "mesh.shape", None)["default"], Value::Null, "required");
        assert_eq!(find(&schema, "bump.pattern", None)["choices"][3], "orange-book");
        assert_eq!(find(&schema, "camera.near", Some("perspective"))["range"]["min"], 1e-6);
        assert_eq!(find(&schema, "camera.near", Some("orthographic"))["range"]["min"], 0.0);
        assert_eq!(find(&schema, "camera.fov_y_deg", None)["range"]["exclusive_min"], true);
        assert_eq!(find(&schema, "bump.amplitude", None)["range"]["min"], -100.0);
        assert_eq!(find(&schema, "model.scale", None)["one_for_all"], true);
        assert_eq!(find(&schema, "mesh.segments", Some("torus"))["parts"][1]["name"], "around_tube");
        assert_eq!(find(&schema, "shading.renormalize", None)["default"], false);
        assert_eq!((tables[3]["name"].as_str(), tables[3]["variant"].as_str()), (Some("mesh"), Some("shape")));
        assert_eq!(tables[3]["ordered"][1], serde_json::json!(["minor_radius", "major_radius"]));
    }
}
