//! A grid of `--set`-style overrides: what `sweep --vary` and a render job's sweep
//! vary. Each axis is a scene key with a list of values; the grid is their
//! cartesian product, in row-major order (the last axis varies fastest).
//!
//! Values are TOML, written as for `--set` (a bare word is a string), separated by
//! commas outside brackets, so arrays stay whole:
//! `light.position=[0,0,1],[0,0,2]` is two values.

use super::{Scene, SceneError};
use std::path::Path;

/// The most points a grid may have.
pub const MAX_GRID_POINTS: usize = 10_000;

/// One varied key and its values.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Axis {
    /// Dotted scene key, e.g. `mesh.subdivisions`.
    pub key: String,
    /// The values as given (TOML text).
    pub values: Vec<String>,
    /// The argument it came from, for messages (`--vary mesh.subdivisions=2,4`).
    pub origin: String,
}

/// The cartesian product of its axes.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Grid {
    /// The axes; the last varies fastest.
    pub axes: Vec<Axis>,
}

/// Why a grid could not be built; each message names the argument.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum GridError {
    /// Not `KEY=V1,V2,…`.
    #[error("{origin}: {message}")]
    Syntax {
        /// The argument (`--vary …`) or job file line it came from.
        origin: String,
        /// What is wrong with it.
        message: String,
    },
    /// One key on two axes.
    #[error("{origin}: {key} is varied twice")]
    Duplicate {
        /// The second argument that varies it.
        origin: String,
        /// The dotted scene key.
        key: String,
    },
    /// More points than [`MAX_GRID_POINTS`].
    #[error("the grid has {points} points, more than the {MAX_GRID_POINTS} allowed; vary fewer values")]
    TooLarge {
        /// The product of the axes' lengths.
        points: usize,
    },
    /// A value the scene rejects (unknown key, wrong type, out of range). Its message
    /// holds the scene's (and it is not a `source`, so that a chain of causes
    /// printed whole says it once).
    #[error("{origin}: {cause}")]
    Value {
        /// The argument or job file line the axis came from.
        origin: String,
        /// Why the scene rejects the value.
        cause: SceneError,
    },
}

impl Axis {
    /// Parses `KEY=V1,V2,…`; `origin` names the argument in errors.
    pub fn parse(text: &str, origin: &str) -> Result<Axis, GridError> {
        let syntax = |message: String| GridError::Syntax { origin: origin.to_string(), message };
        let (key, values) =
            text.split_once('=').ok_or_else(|| syntax("expected KEY=V1,V2,…, e.g. mesh.subdivisions=2,4,8".into()))?;
        let key = key.trim();
        if key.is_empty() || key.split('.').any(|p| p.trim().is_empty()) {
            return Err(syntax(format!("empty key in {key:?}; expected KEY=V1,V2,…")));
        }
        let values = split_values(values).map_err(syntax)?;
        if values.is_empty() {
            return Err(syntax(format!("no values for {key}; expected {key}=V1,V2,…")));
        }
        if let Some(i) = values.iter().position(|v| v.is_empty()) {
            return Err(syntax(format!("value {} of {key} is empty", i + 1)));
        }
        for (i, v) in values.iter().enumerate() {
            if let Some(first) = values[..i].iter().position(|w| w == v) {
                return Err(syntax(format!(
                    "{key}={v} is given twice (values {} and {}); give each value once",
                    first + 1,
                    i + 1
                )));
            }
        }
        Ok(Axis { key: key.to_string(), values, origin: origin.to_string() })
    }

    /// `key=value` of value `i`, as `--set` takes it.
    pub fn assignment(&self, i: usize) -> String {
        format!("{}={}", self.key, self.values[i])
    }
}

/// Splits on commas outside `[…]`, `{…}` and quotes; trims each value.
fn split_values(text: &str) -> Result<Vec<String>, String> {
    let (mut out, mut current, mut depth, mut quote) = (Vec::new(), String::new(), 0i32, None::<char>);
    for c in text.chars() {
        match (quote, c) {
            (Some(q), c) if c == q => quote = None,
            (Some(_), _) => {}
            (None, '"' | '\'') => quote = Some(c),
            (None, '[' | '{') => depth += 1,
            (None, ']' | '}') => depth -= 1,
            (None, ',') if depth == 0 => {
                out.push(current.trim().to_string());
                current.clear();
                continue;
            }
            _ => {}
        }
        if depth < 0 {
            return Err(format!("unbalanced brackets in {text:?}"));
        }
        current.push(c);
    }
    if depth != 0 || quote.is_some() {
        return Err(format!("unbalanced brackets or quotes in {text:?}"));
    }
    if !current.trim().is_empty() || !out.is_empty() {
        out.push(current.trim().to_string());
    }
    Ok(out)
}

impl Grid {
    /// A grid of `axes`, at most [`MAX_GRID_POINTS`] points, no key twice.
    pub fn new(axes: Vec<Axis>) -> Result<Grid, GridError> {
        for (i, a) in axes.iter().enumerate() {
            if axes[..i].iter().any(|b| b.key == a.key) {
                return Err(GridError::Duplicate { origin: a.origin.clone(), key: a.key.clone() });
            }
        }
        let grid = Grid { axes };
        let points = grid.axes.iter().try_fold(1usize, |n, a| n.checked_mul(a.values.len())).unwrap_or(usize::MAX);
        if points > MAX_GRID_POINTS {
            return Err(GridError::TooLarge { points });
        }
        Ok(grid)
    }

    /// How many points (1 for a grid without axes).
    pub fn len(&self) -> usize {
        self.axes.iter().map(|a| a.values.len()).product()
    }

    /// Whether the grid has no axes (one point, the base scene).
    pub fn is_empty(&self) -> bool {
        self.axes.is_empty()
    }

    /// The value index on each axis of point `n` (row-major, last axis fastest).
    pub fn coordinates(&self, mut n: usize) -> Vec<usize> {
        let mut out = vec![0; self.axes.len()];
        for (i, a) in self.axes.iter().enumerate().rev() {
            out[i] = n % a.values.len();
            n /= a.values.len();
        }
        out
    }

    /// The overrides of point `n`, as `--set` takes them.
    pub fn overrides(&self, n: usize) -> Vec<String> {
        self.coordinates(n).into_iter().zip(&self.axes).map(|(i, a)| a.assignment(i)).collect()
    }

    /// The scene of point `n`: `base_overrides` first, then the point's. Its file
    /// paths are relative to `base`, or without one to the folder of the file
    /// `origin` names (see [`Scene::parse_relative`]).
    pub fn scene(
        &self,
        text: &str,
        origin: &str,
        base: Option<&Path>,
        base_overrides: &[String],
        n: usize,
    ) -> Result<Scene, SceneError> {
        let mut overrides = base_overrides.to_vec();
        overrides.extend(self.overrides(n));
        parse(text, origin, base, &overrides)
    }

    /// Checks every value of every axis against the base scene, so a bad value is
    /// reported before anything renders, naming its `--vary` argument.
    pub fn validate(
        &self,
        text: &str,
        origin: &str,
        base: Option<&Path>,
        base_overrides: &[String],
    ) -> Result<(), GridError> {
        for a in &self.axes {
            for i in 0..a.values.len() {
                let mut overrides = base_overrides.to_vec();
                overrides.push(a.assignment(i));
                parse(text, origin, base, &overrides)
                    .map_err(|cause| GridError::Value { origin: a.origin.clone(), cause })?;
            }
        }
        Ok(())
    }
}

fn parse(text: &str, origin: &str, base: Option<&Path>, overrides: &[String]) -> Result<Scene, SceneError> {
    match base {
        Some(base) => Scene::parse_relative(text, origin, base, overrides),
        None => Scene::parse(text, origin, overrides),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::DEFAULT_SCENE_TOML;

    fn axis(text: &str) -> Axis {
        Axis::parse(text, &format!("--vary {text}")).unwrap()
    }

    #[test]
    fn values_split_on_commas_outside_brackets() {
        assert_eq!(axis("mesh.subdivisions=2, 4,8").values, ["2", "4", "8"]);
        assert_eq!(axis("light.position=[0,0,1],[0, 0, 2]").values, ["[0,0,1]", "[0, 0, 2]"]);
        assert_eq!(axis("convention=eye").values, ["eye"]);
        assert_eq!(axis("bump.pattern=\"a,b\",none").values, ["\"a,b\"", "none"]);
    }

    #[test]
    fn bad_axes_name_the_argument() {
        let e = |t: &str| Axis::parse(t, "--vary X").unwrap_err().to_string();
        assert_eq!(e("mesh.subdivisions"), "--vary X: expected KEY=V1,V2,…, e.g. mesh.subdivisions=2,4,8");
        assert_eq!(
            e("mesh.subdivisions="),
            "--vary X: no values for mesh.subdivisions; expected mesh.subdivisions=V1,V2,…"
        );
        assert_eq!(e("a=1,,2"), "--vary X: value 2 of a is empty");
        assert!(e("a=[1,2").contains("unbalanced"));
        assert!(e("=1").contains("empty key"));
    }

    #[test]
    fn points_are_the_row_major_product() {
        let g = Grid::new(vec![axis("mesh.subdivisions=2,4,8"), axis("bump.period=0.1,0.2")]).unwrap();
        assert_eq!(g.len(), 6);
        assert_eq!(g.coordinates(0), [0, 0]);
        assert_eq!(g.coordinates(1), [0, 1]);
        assert_eq!(g.coordinates(5), [2, 1]);
        assert_eq!(g.overrides(3), ["mesh.subdivisions=4", "bump.period=0.2"]);
        let s = g.scene(DEFAULT_SCENE_TOML, "default", None, &[], 5).unwrap();
        assert_eq!(s.mesh, crate::scene::MeshSpec::Plane { min: [-1.0; 2], max: [1.0; 2], subdivisions: 8 });
        assert_eq!(Grid::default().len(), 1);
    }

    #[test]
    fn grids_are_bounded_and_keys_unique() {
        let big = |n: usize| axis(&format!("width={}", (1..=n).map(|i| i.to_string()).collect::<Vec<_>>().join(",")));
        assert!(Grid::new(vec![big(100), big(100).clone()]).is_err());
        let e = Grid::new(vec![big(100), Axis { key: "height".into(), ..big(101) }]).unwrap_err();
        assert_eq!(e, GridError::TooLarge { points: 10_100 });
        let e = Grid::new(vec![axis("width=1,2"), axis("width=3")]).unwrap_err();
        assert_eq!(e.to_string(), "--vary width=3: width is varied twice");
    }

    #[test]
    fn every_value_is_checked_against_the_scene_naming_its_argument() {
        let g = Grid::new(vec![axis("mesh.subdivisions=2,0"), axis("bump.period=0.1")]).unwrap();
        let e = g.validate(DEFAULT_SCENE_TOML, "default", None, &[]).unwrap_err().to_string();
        assert!(
            e.starts_with(
                "--vary mesh.subdivisions=2,0: --set mesh.subdivisions=0: mesh.subdivisions = 0 is out of range"
            ),
            "{e}"
        );
        let g = Grid::new(vec![axis("mesh.subdivisons=2")]).unwrap();
        let e = g.validate(DEFAULT_SCENE_TOML, "default", None, &[]).unwrap_err().to_string();
        assert!(e.contains("unknown key mesh.subdivisons (did you mean mesh.subdivisions?)"), "{e}");
    }
}
