//! What `--update` writes: one pure decision, [`decide`], from the mode, what the
//! run found out about the golden ([`GoldenState`]) and whose golden it is
//! ([`GoldenSource`]), so that the whole rule (each mode against each state, for
//! each source) is one table, tested as one.
//!
//! Goldens per driver, as Playwright keeps snapshots per platform: `NAME.png` is
//! shared by every driver, and `NAME.<driver>.png` (the driver's identity, e.g.
//! `NAME.swiftshader.png`) takes precedence for its driver. The shared golden
//! belongs to the driver that made it (its record says which): there `--update`
//! rewrites it as usual. On another driver it is never rewritten; where it fails,
//! `--update changed` (or `all`) writes that driver's own golden instead, so a
//! driver-specific golden exists only where the shared one does not hold.

/// What `--update` may write. The modes are cumulative, as Playwright's
/// `--update-snapshots`: each writes what the one before it does, and more.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UpdateMode {
    /// Goldens that do not exist yet.
    Missing,
    /// Also goldens that fail their tolerance, and goldens whose recorded scene hash
    /// is not the scene's now (a golden with no record counts as changed). A
    /// golden that passes and was made from the same scene is left alone, whatever
    /// device made it.
    Changed,
    /// Every golden whose pixels or record would change, and one that cannot be
    /// read. One that would be written identical is left alone.
    All,
}

impl UpdateMode {
    /// The command-line spelling: `missing`, `changed`, `all`.
    pub fn name(self) -> &'static str {
        match self {
            UpdateMode::Missing => "missing",
            UpdateMode::Changed => "changed",
            UpdateMode::All => "all",
        }
    }
}

/// Why `--update` wrote a golden.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WriteReason {
    /// No golden existed (`--update missing` and up).
    Missing,
    /// The render was beyond the golden's tolerance (`--update changed` and up).
    Failed,
    /// The shared golden, made on another driver, fails on this one: this
    /// driver's own golden was written.
    FailsOnThisDriver,
    /// The golden passed but recorded another scene (`--update changed` and up).
    SceneChanged,
    /// The golden passed but recorded no scene (`--update changed` and up).
    NoRecord,
    /// The golden could not be read (`--update all`).
    Unreadable,
    /// The golden passed, of the same scene, but its pixels or record differ from the
    /// render's (`--update all`).
    All,
}

impl WriteReason {
    /// The reason in words: "wrote NAME.png (its scene changed)".
    pub fn says(self) -> &'static str {
        match self {
            WriteReason::Missing => "there was none",
            WriteReason::Failed => "it failed",
            WriteReason::FailsOnThisDriver => "the shared golden, made on another driver, fails on this one",
            WriteReason::SceneChanged => "its scene changed",
            WriteReason::NoRecord => "it recorded no scene",
            WriteReason::Unreadable => "it was unreadable",
            WriteReason::All => "--update all",
        }
    }
}

/// What a golden's record says about the scene it was made from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SceneRecord {
    /// The scene it records is the scene now.
    SameScene,
    /// It records another scene (the scene file changed since).
    SceneChanged,
    /// It records no scene (a PNG that bumpmap did not write).
    NoScene,
}

/// A golden before the run, held against this run's render.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GoldenState {
    /// There is no golden file.
    Missing,
    /// The file is not a readable PNG (a run only gets this far with `--update all`).
    Unreadable,
    /// A golden was compared with the render.
    Present {
        /// Within its tolerance (false too for a golden of another size).
        passed: bool,
        /// What its record says about its scene.
        record: SceneRecord,
        /// Writing the render would write the golden's very pixels and record.
        identical: bool,
    },
}

/// Whose golden a scene is held to, on this run's driver.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GoldenSource {
    /// `NAME.<driver>.png`: this driver's own.
    Driver,
    /// `NAME.png`, made on this driver, or recording no driver (or there is none yet).
    SharedMadeHere,
    /// `NAME.png`, made on another driver.
    SharedMadeElsewhere,
}

impl GoldenSource {
    /// In words, after the golden's path: "NAME.png (shared)".
    pub fn says(self) -> &'static str {
        match self {
            GoldenSource::Driver => "this driver's own",
            GoldenSource::SharedMadeHere => "shared",
            GoldenSource::SharedMadeElsewhere => "shared, made on another driver",
        }
    }
}

/// Which file `--update` writes: the shared `NAME.png` or this driver's `NAME.<driver>.png`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    /// `NAME.png`, the golden every driver shares.
    Shared,
    /// `NAME.<driver>.png`, this driver's own.
    Driver,
}

/// Whether `--update mode` writes a golden for a scene whose golden, from
/// `source`, is in `state`, which one, and why; `None` for a run without
/// `--update`. See the module notes.
pub fn decide(mode: Option<UpdateMode>, state: GoldenState, source: GoldenSource) -> Option<(WriteReason, Target)> {
    match source {
        GoldenSource::Driver => decide_own(mode, state).map(|reason| (reason, Target::Driver)),
        GoldenSource::SharedMadeHere => decide_own(mode, state).map(|reason| (reason, Target::Shared)),
        GoldenSource::SharedMadeElsewhere => match (mode?, state) {
            (UpdateMode::Missing, _) => None,
            (_, GoldenState::Present { passed: false, .. }) => Some((WriteReason::FailsOnThisDriver, Target::Driver)),
            _ => None,
        },
    }
}

/// The rule for a golden this driver owns.
fn decide_own(mode: Option<UpdateMode>, state: GoldenState) -> Option<WriteReason> {
    use UpdateMode::{All, Changed};
    let mode = mode?;
    match state {
        GoldenState::Missing => Some(WriteReason::Missing),
        GoldenState::Unreadable => (mode == All).then_some(WriteReason::Unreadable),
        GoldenState::Present { .. } if mode == UpdateMode::Missing => None,
        GoldenState::Present { passed: false, .. } => Some(WriteReason::Failed),
        GoldenState::Present { record: SceneRecord::SceneChanged, .. } => Some(WriteReason::SceneChanged),
        GoldenState::Present { record: SceneRecord::NoScene, .. } => Some(WriteReason::NoRecord),
        GoldenState::Present { identical: false, .. } if mode == All => Some(WriteReason::All),
        GoldenState::Present { .. } => {
            debug_assert!(matches!(mode, Changed | All));
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_mode_against_every_golden_state() {
        use GoldenState::{Missing, Present, Unreadable};
        use SceneRecord::{NoScene, SameScene, SceneChanged};
        use WriteReason as W;
        let passes = |record| Present { passed: true, record, identical: false };
        let fails = |record| Present { passed: false, record, identical: false };
        // The state, then what no --update, missing, changed and all write.
        #[rustfmt::skip]
        let table = [
            ("missing",                      Missing,              [None, Some(W::Missing), Some(W::Missing),      Some(W::Missing)]),
            ("unreadable",                   Unreadable,           [None, None,             None,                  Some(W::Unreadable)]),
            ("passes, same scene, identical", Present { passed: true, record: SameScene, identical: true },
                                                                   [None, None,             None,                  None]),
            ("passes, same scene (another device or within tolerance)", passes(SameScene),
                                                                   [None, None,             None,                  Some(W::All)]),
            ("passes, scene changed",        passes(SceneChanged), [None, None,             Some(W::SceneChanged), Some(W::SceneChanged)]),
            ("passes, no record",            passes(NoScene),      [None, None,             Some(W::NoRecord),     Some(W::NoRecord)]),
            ("fails, same scene",            fails(SameScene),     [None, None,             Some(W::Failed),       Some(W::Failed)]),
            ("fails, scene changed",         fails(SceneChanged),  [None, None,             Some(W::Failed),       Some(W::Failed)]),
            ("fails, no record",             fails(NoScene),       [None, None,             Some(W::Failed),       Some(W::Failed)]),
        ];
        let modes = [None, Some(UpdateMode::Missing), Some(UpdateMode::Changed), Some(UpdateMode::All)];
        // A golden this driver owns is written where it is, by the table.
        for (source, target) in [(GoldenSource::Driver, Target::Driver), (GoldenSource::SharedMadeHere, Target::Shared)]
        {
            for (name, state, expected) in table {
                for (mode, want) in modes.into_iter().zip(expected) {
                    let got = decide(mode, state, source);
                    assert_eq!(
                        got,
                        want.map(|w| (w, target)),
                        "{name}, {source:?}, --update {:?}",
                        mode.map(UpdateMode::name)
                    );
                }
            }
        }
        // Another driver's shared golden is never rewritten here; where it fails,
        // with changed or all, this driver's own golden is written.
        // (A missing or unreadable shared golden records no driver: it is this one's.)
        let own = Some((W::FailsOnThisDriver, Target::Driver));
        for (name, state, _) in table.into_iter().filter(|(_, s, _)| matches!(s, Present { .. })) {
            let fails = matches!(state, Present { passed: false, .. });
            let expected = [None, None, if fails { own } else { None }, if fails { own } else { None }];
            for (mode, want) in modes.into_iter().zip(expected) {
                let got = decide(mode, state, GoldenSource::SharedMadeElsewhere);
                assert_eq!(got, want, "{name}, made elsewhere, --update {:?}", mode.map(UpdateMode::name));
            }
        }
    }
}
