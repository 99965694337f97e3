//! The Vulkan drivers bumpmap knows by name: lavapipe (Mesa's llvmpipe) and Google's
//! SwiftShader, where their ICD manifests live, what each driver's identity is, and
//! how the Vulkan loader learns of the one it does not find by itself.
//!
//! Why two: CI image regression breaks first when the driver changes, so the tests
//! and `regress --calibrate` render on both CPU drivers a Debian machine has.
//! lavapipe's manifest is in the loader's search path (`/usr/share/vulkan/icd.d`).
//! SwiftShader comes with Chromium (`chromium-common` on Debian) and its manifest
//! lies in Chromium's library folder, which the loader never searches. So before the
//! loader is first used, `prepare_loader` appends the manifest it finds to
//! `VK_ADD_DRIVER_FILES`, the loader's own list of extra drivers, unless the user
//! chose the drivers (`VK_DRIVER_FILES`, or the older `VK_ICD_FILENAMES`: the loader
//! then ignores the added list anyway, and so do we). A user's own
//! `VK_ADD_DRIVER_FILES` entries are kept, in front.
//!
//! A device's identity for file names and reports is its [`driver_key`]: a short
//! name from its `VkDriverId` (`llvmpipe`, `swiftshader`, `nvidia`, …), the same
//! for every version of the driver. A driver-specific golden is `NAME.<key>.png`.
//!
//! Each [`KnownDriver`] says which manifest files it lives in, so a process that
//! wants known drivers only can have the loader open their manifests alone: the
//! loader otherwise opens every installed driver (radv, anv, …: 10 ms of the cold
//! start of a 256² render on the development machine, each a large library with
//! its own LLVM). The CLI asks for that ([`open_only`]) when the device it will
//! use is lavapipe's (the default) or another known driver's; `--device N`, a name
//! fragment and `bumpmap info` keep every driver, and so does a library user (the
//! test processes open devices on both drivers at once, and the environment is the
//! process's). The narrowed list goes to `VK_DRIVER_FILES`; when it gives the
//! loader no device at all, `widen_loader` puts the full list back.

use ash::vk;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard, OnceLock};

/// A Vulkan driver bumpmap knows by name.
#[derive(Debug, PartialEq, Eq)]
pub struct KnownDriver {
    /// Its identity ([`driver_key`]): `--device` takes it, driver-specific goldens
    /// are named with it.
    pub key: &'static str,
    /// Other names `--device` takes for it.
    pub aliases: &'static [&'static str],
    /// What people call it.
    pub title: &'static str,
    /// The `VkDriverId` its devices report.
    pub id: vk::DriverId,
    /// Its ICD manifests, the first that exists being the one used.
    pub manifests: &'static [&'static str],
    /// Whether the loader finds it by itself (its manifest is in an `icd.d` folder).
    pub found_by_loader: bool,
}

/// Mesa's lavapipe: the default device, whose images the project's goldens hold.
pub const LAVAPIPE: KnownDriver = KnownDriver {
    key: "llvmpipe",
    aliases: &["lavapipe"],
    title: "lavapipe",
    id: vk::DriverId::MESA_LLVMPIPE,
    manifests: &[
        "/usr/share/vulkan/icd.d/lvp_icd.x86_64.json",
        "/usr/share/vulkan/icd.d/lvp_icd.aarch64.json",
        "/usr/share/vulkan/icd.d/lvp_icd.i686.json",
    ],
    found_by_loader: true,
};

/// Google's SwiftShader, as Chromium ships it (Debian: `chromium-common`; Fedora:
/// `chromium`; Google Chrome).
pub const SWIFTSHADER: KnownDriver = KnownDriver {
    key: "swiftshader",
    aliases: &[],
    title: "SwiftShader",
    id: vk::DriverId::GOOGLE_SWIFTSHADER,
    manifests: &[
        "/usr/lib/chromium/vk_swiftshader_icd.json",
        "/usr/lib64/chromium-browser/vk_swiftshader_icd.json",
        "/opt/google/chrome/vk_swiftshader_icd.json",
    ],
    found_by_loader: false,
};

/// Every driver bumpmap knows, the default first.
pub const KNOWN_DRIVERS: [&KnownDriver; 2] = [&LAVAPIPE, &SWIFTSHADER];

impl KnownDriver {
    /// The driver `name` names (its key or an alias, any case), if bumpmap knows it.
    pub fn named(name: &str) -> Option<&'static KnownDriver> {
        let name = name.trim();
        KNOWN_DRIVERS
            .into_iter()
            .find(|d| d.key.eq_ignore_ascii_case(name) || d.aliases.iter().any(|a| a.eq_ignore_ascii_case(name)))
    }

    /// Its first manifest for which `exists` holds.
    pub fn manifest(&self, exists: impl Fn(&Path) -> bool) -> Option<PathBuf> {
        self.manifests.iter().map(PathBuf::from).find(|p| exists(p))
    }
}

/// A device's driver identity: a short, lower-case name from its `VkDriverId`, the
/// same for every version of the driver (`llvmpipe`, `swiftshader`, `nvidia`,
/// `radv`, …). A driver the table does not name is known by its driver name, made
/// safe for a file name (`SwiftShader driver` would be `swiftshader-driver`).
pub fn driver_key(id: vk::DriverId, driver_name: &str) -> String {
    use vk::DriverId as D;
    let known = match id {
        D::MESA_LLVMPIPE => "llvmpipe",
        D::GOOGLE_SWIFTSHADER => "swiftshader",
        D::NVIDIA_PROPRIETARY => "nvidia",
        D::MESA_NVK => "nvk",
        D::AMD_PROPRIETARY => "amd",
        D::AMD_OPEN_SOURCE => "amdvlk",
        D::MESA_RADV => "radv",
        D::INTEL_PROPRIETARY_WINDOWS => "intel",
        D::INTEL_OPEN_SOURCE_MESA => "anv",
        D::MOLTENVK => "moltenvk",
        D::MESA_TURNIP => "turnip",
        D::MESA_V3DV => "v3dv",
        D::MESA_PANVK => "panvk",
        D::MESA_VENUS => "venus",
        D::MESA_DOZEN => "dozen",
        D::QUALCOMM_PROPRIETARY => "qualcomm",
        D::ARM_PROPRIETARY => "arm",
        D::IMAGINATION_PROPRIETARY => "imagination",
        D::BROADCOM_PROPRIETARY => "broadcom",
        D::SAMSUNG_PROPRIETARY => "samsung",
        _ => "",
    };
    if !known.is_empty() {
        return known.to_owned();
    }
    let words: Vec<String> = driver_name
        .split(|c: char| !c.is_ascii_alphanumeric())
        .filter(|w| !w.is_empty())
        .map(str::to_ascii_lowercase)
        .collect();
    if words.is_empty() {
        format!("driver-{}", id.as_raw())
    } else {
        words.join("-")
    }
}

/// Whether `text` can be a driver key: lower-case letters, digits and `-`, not empty.
pub fn is_driver_key(text: &str) -> bool {
    !text.is_empty() && text.bytes().all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'-')
}

/// The loader's variables that choose the drivers, replacing its search.
pub const CHOOSING_VARIABLES: [&str; 2] = ["VK_DRIVER_FILES", "VK_ICD_FILENAMES"];
/// The loader's variable of drivers to load besides those it finds.
pub const ADD_VARIABLE: &str = "VK_ADD_DRIVER_FILES";

/// What `prepare_loader` found and did, for `bumpmap info` and the logs.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum LoaderSetup {
    /// The user chose the drivers (`variable=value`): nothing was added.
    UserChose {
        /// The variable that chose them: `VK_DRIVER_FILES` or `VK_ICD_FILENAMES`
        /// (the first of [`CHOOSING_VARIABLES`] that is set).
        variable: &'static str,
        /// Its value, as the user set it.
        value: String,
    },
    /// These manifests were appended to `VK_ADD_DRIVER_FILES`.
    Added(Vec<PathBuf>),
    /// The process asked for these drivers alone ([`open_only`]): their manifests
    /// are all of `VK_DRIVER_FILES`, so the loader opens no other driver.
    Only(Vec<PathBuf>),
    /// Every known driver that is installed is found without help (or none is).
    NothingToAdd,
}

/// What to do with the loader's environment: `get` reads a variable, `exists`
/// whether a manifest is installed, `only` the drivers the process asked for alone
/// ([`open_only`]; `None`: every installed driver). Returns the setup and the
/// variable to set with its value: `VK_DRIVER_FILES` with the installed manifests
/// of `only` (none installed: as if `only` were `None`), or `VK_ADD_DRIVER_FILES`
/// with what the loader would not find (the user's entries first), or nothing.
pub(crate) fn plan_loader(
    get: impl Fn(&str) -> Option<String>,
    exists: impl Fn(&Path) -> bool,
    only: Option<&[&KnownDriver]>,
) -> (LoaderSetup, Option<(&'static str, String)>) {
    let set = |name: &str| get(name).filter(|v| !v.trim().is_empty());
    if let Some((variable, value)) = CHOOSING_VARIABLES.into_iter().find_map(|v| set(v).map(|value| (v, value))) {
        return (LoaderSetup::UserChose { variable, value }, None);
    }
    let manifests: Vec<PathBuf> = only.unwrap_or_default().iter().filter_map(|d| d.manifest(&exists)).collect();
    if !manifests.is_empty() {
        let value = manifests.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(":");
        return (LoaderSetup::Only(manifests), Some((CHOOSING_VARIABLES[0], value)));
    }
    let existing = set(ADD_VARIABLE).unwrap_or_default();
    let listed: Vec<&str> = existing.split(':').filter(|e| !e.is_empty()).collect();
    let added: Vec<PathBuf> = KNOWN_DRIVERS
        .into_iter()
        .filter(|d| !d.found_by_loader)
        .filter_map(|d| d.manifest(&exists))
        .filter(|m| !listed.iter().any(|l| Path::new(l) == m))
        .collect();
    if added.is_empty() {
        return (LoaderSetup::NothingToAdd, None);
    }
    let value = listed
        .iter()
        .map(|l| l.to_string())
        .chain(added.iter().map(|p| p.display().to_string()))
        .collect::<Vec<_>>()
        .join(":");
    (LoaderSetup::Added(added), Some((ADD_VARIABLE, value)))
}

/// Why the loader offers no device of a known driver.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Absence {
    /// The user chose the drivers (`variable=value`), and not this one.
    UserChose {
        /// The variable that chose them: `VK_DRIVER_FILES` or `VK_ICD_FILENAMES`
        /// (the first of [`CHOOSING_VARIABLES`] that is set).
        variable: &'static str,
        /// Its value, as the user set it.
        value: String,
    },
    /// None of its manifests is installed.
    NotInstalled {
        /// The manifest paths looked for ([`KnownDriver::manifests`]).
        looked_for: &'static [&'static str],
    },
    /// Its manifest is there, yet the loader offers no device of it (the driver
    /// failed to load, or a `VK_LOADER_DRIVERS_*` filter left it out).
    NotOffered {
        /// The installed manifest the loader was given or found.
        manifest: PathBuf,
    },
}

impl std::fmt::Display for Absence {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Absence::UserChose { variable, value } => {
                write!(f, "{variable}={value} chooses the drivers the Vulkan loader uses")
            }
            Absence::NotInstalled { looked_for } => {
                write!(f, "its ICD manifest is not installed (looked for {})", looked_for.join(", "))
            }
            Absence::NotOffered { manifest } => {
                write!(f, "the Vulkan loader offers no device of it, though {} exists", manifest.display())
            }
        }
    }
}

/// Why `driver` offers no device, given what the loader was told and which
/// manifests `exists`.
pub(crate) fn absence(driver: &KnownDriver, setup: &LoaderSetup, exists: impl Fn(&Path) -> bool) -> Absence {
    match (setup, driver.manifest(exists)) {
        (LoaderSetup::UserChose { variable, value }, _) => Absence::UserChose { variable, value: value.clone() },
        (_, None) => Absence::NotInstalled { looked_for: driver.manifests },
        (_, Some(manifest)) => Absence::NotOffered { manifest },
    }
}

/// The drivers [`open_only`] asked for, if it was called in time.
static ONLY: OnceLock<Vec<&'static KnownDriver>> = OnceLock::new();
/// What the loader was told: `None` until [`prepare_loader`] first runs.
static SETUP: Mutex<Option<LoaderSetup>> = Mutex::new(None);
/// Held while the loader reads the environment (creating an instance and
/// enumerating its devices), and while [`widen_loader`] changes it.
static LOADER: Mutex<()> = Mutex::new(());

/// Asks that the Vulkan loader open these known drivers alone (the installed ones
/// among them), not every installed driver: a faster start for a process that
/// knows which driver its device is on. The user's choice of drivers
/// (`VK_DRIVER_FILES`, `VK_ICD_FILENAMES`) still wins, and a list that gives no
/// device is widened to every driver again. Call it before anything uses the GPU:
/// returns false, and changes nothing, once the loader has been prepared (or when
/// it was asked before).
pub fn open_only(drivers: &[&'static KnownDriver]) -> bool {
    let setup = SETUP.lock().unwrap_or_else(|e| e.into_inner());
    setup.is_none() && ONLY.set(drivers.to_vec()).is_ok()
}

/// Sets `variable=value` for the loader.
///
/// # Safety
/// No other thread may be reading the environment through C (`getenv`): the
/// caller holds [`loader_lock`], under which every loader use that reads it runs,
/// or runs before any loader use at all. Rust's own readers take the lock
/// `set_var` takes.
unsafe fn set_loader_variable(variable: &str, value: Option<&str>) {
    match value {
        Some(value) => std::env::set_var(variable, value),
        None => std::env::remove_var(variable),
    }
}

/// Tells the loader about every known driver it does not find by itself, or, when
/// the process asked for some alone ([`open_only`]), of those alone (see the module
/// notes); the first call decides, later ones return what it (or [`widen_loader`])
/// did. Called before every loader use (`Entry::load`), so no loader call precedes it.
pub(crate) fn prepare_loader() -> LoaderSetup {
    let mut setup = SETUP.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(done) = &*setup {
        return done.clone();
    }
    let only = ONLY.get().map(Vec::as_slice);
    let (plan, assignment) = plan_loader(|name| std::env::var(name).ok(), Path::is_file, only);
    if let Some((variable, value)) = &assignment {
        // SAFETY: this runs once, under SETUP, which every loader use takes first
        // (through here) and waits for: no thread has called into the loader, or
        // into the drivers it loads, the only C code that reads these variables.
        unsafe { set_loader_variable(variable, Some(value)) };
    }
    log_setup(&plan);
    *setup = Some(plan.clone());
    plan
}

/// After a list of drivers alone ([`LoaderSetup::Only`]) gave no device: puts the
/// loader back on every installed driver (and the known ones it does not find),
/// and returns the new setup; `None` when the loader already had every driver.
/// The caller holds [`loader_lock`] and has destroyed its instance, so that the
/// next instance it creates sees the change.
pub(crate) fn widen_loader(_lock: &MutexGuard<'static, ()>) -> Option<LoaderSetup> {
    let mut setup = SETUP.lock().unwrap_or_else(|e| e.into_inner());
    let Some(LoaderSetup::Only(paths)) = &*setup else { return None };
    log::info!("the Vulkan loader found no device in {paths:?} alone; trying every installed driver");
    // SAFETY: the caller holds the loader lock (the `_lock` borrow says so), under
    // which every instance creation and enumeration, the loader's reads of these
    // variables, runs.
    unsafe { set_loader_variable(CHOOSING_VARIABLES[0], None) };
    let (plan, assignment) = plan_loader(|name| std::env::var(name).ok(), Path::is_file, None);
    if let Some((variable, value)) = &assignment {
        // SAFETY: as above.
        unsafe { set_loader_variable(variable, Some(value)) };
    }
    log_setup(&plan);
    *setup = Some(plan.clone());
    Some(plan)
}

/// The lock every instance creation and device enumeration holds (see
/// [`widen_loader`]).
pub(crate) fn loader_lock() -> MutexGuard<'static, ()> {
    LOADER.lock().unwrap_or_else(|e| e.into_inner())
}

fn log_setup(setup: &LoaderSetup) {
    match setup {
        LoaderSetup::UserChose { variable, value } => {
            log::info!("{variable}={value} chooses the Vulkan drivers; bumpmap adds none")
        }
        LoaderSetup::Added(paths) => log::info!("{ADD_VARIABLE} += {paths:?}"),
        LoaderSetup::Only(paths) => log::info!("{} = {paths:?} (the drivers asked for alone)", CHOOSING_VARIABLES[0]),
        LoaderSetup::NothingToAdd => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    fn plan_only(
        vars: &[(&str, &str)],
        installed: &[&str],
        only: Option<&[&KnownDriver]>,
    ) -> (LoaderSetup, Option<(&'static str, String)>) {
        let vars: HashMap<String, String> = vars.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
        plan_loader(|name| vars.get(name).cloned(), |p| installed.iter().any(|i| Path::new(i) == p), only)
    }

    /// The plan for every driver, with the value it gives `VK_ADD_DRIVER_FILES`.
    fn plan(vars: &[(&str, &str)], installed: &[&str]) -> (LoaderSetup, Option<String>) {
        let (setup, assignment) = plan_only(vars, installed, None);
        if let Some((variable, _)) = &assignment {
            assert_eq!(*variable, ADD_VARIABLE);
        }
        (setup, assignment.map(|(_, value)| value))
    }

    const CHROMIUM: &str = "/usr/lib/chromium/vk_swiftshader_icd.json";
    const LVP: &str = "/usr/share/vulkan/icd.d/lvp_icd.x86_64.json";

    #[test]
    fn drivers_asked_for_alone_are_all_the_loader_opens_unless_the_user_chose_or_none_is_installed() {
        let only_lvp: &[&KnownDriver] = &[&LAVAPIPE];
        assert_eq!(
            plan_only(&[], &[LVP, CHROMIUM], Some(only_lvp)),
            (LoaderSetup::Only(vec![LVP.into()]), Some(("VK_DRIVER_FILES", LVP.to_string())))
        );
        // SwiftShader when it is asked for, after lavapipe; the user's added drivers do
        // not matter then (the loader ignores VK_ADD_DRIVER_FILES under VK_DRIVER_FILES).
        let both: &[&KnownDriver] = &[&LAVAPIPE, &SWIFTSHADER];
        let (setup, assignment) = plan_only(&[("VK_ADD_DRIVER_FILES", "/opt/my.json")], &[LVP, CHROMIUM], Some(both));
        assert_eq!(setup, LoaderSetup::Only(vec![LVP.into(), CHROMIUM.into()]));
        assert_eq!(assignment, Some(("VK_DRIVER_FILES", format!("{LVP}:{CHROMIUM}"))));
        // An asked-for driver that is not installed is left out; none installed: every
        // driver, as without the request.
        assert_eq!(plan_only(&[], &[LVP], Some(both)).0, LoaderSetup::Only(vec![LVP.into()]));
        assert_eq!(plan_only(&[], &[CHROMIUM], Some(only_lvp)).0, LoaderSetup::Added(vec![CHROMIUM.into()]));
        assert_eq!(plan_only(&[], &[], Some(only_lvp)), (LoaderSetup::NothingToAdd, None));
        // The user's choice wins.
        let chose = LoaderSetup::UserChose { variable: "VK_ICD_FILENAMES", value: "/x.json".into() };
        assert_eq!(plan_only(&[("VK_ICD_FILENAMES", "/x.json")], &[LVP], Some(only_lvp)), (chose, None));
    }

    #[test]
    fn swiftshader_is_added_to_the_loader_drivers_unless_the_user_chose_them() {
        assert_eq!(plan(&[], &[CHROMIUM]), (LoaderSetup::Added(vec![CHROMIUM.into()]), Some(CHROMIUM.into())));
        // The user's own extra drivers stay, in front; one already listed is not added twice.
        let (_, value) = plan(&[("VK_ADD_DRIVER_FILES", "/opt/my_icd.json")], &[CHROMIUM]);
        assert_eq!(value.as_deref(), Some("/opt/my_icd.json:/usr/lib/chromium/vk_swiftshader_icd.json"));
        assert_eq!(plan(&[("VK_ADD_DRIVER_FILES", CHROMIUM)], &[CHROMIUM]), (LoaderSetup::NothingToAdd, None));
        // Chosen drivers replace the loader's search: nothing is added.
        for variable in CHOOSING_VARIABLES {
            let value = "/usr/share/vulkan/icd.d/lvp_icd.x86_64.json";
            let chose = LoaderSetup::UserChose { variable, value: value.into() };
            assert_eq!(plan(&[(variable, value)], &[CHROMIUM]), (chose, None));
        }
        // An empty variable chooses nothing.
        assert_eq!(plan(&[("VK_DRIVER_FILES", " ")], &[CHROMIUM]).1.as_deref(), Some(CHROMIUM));
        // Not installed: nothing to add; another install place is found.
        assert_eq!(plan(&[], &[]), (LoaderSetup::NothingToAdd, None));
        let chrome = "/opt/google/chrome/vk_swiftshader_icd.json";
        assert_eq!(plan(&[], &[chrome]).1.as_deref(), Some(chrome));
    }

    #[test]
    fn a_driver_key_is_short_stable_and_safe_in_a_file_name() {
        assert_eq!(driver_key(vk::DriverId::MESA_LLVMPIPE, "llvmpipe"), "llvmpipe");
        assert_eq!(driver_key(vk::DriverId::GOOGLE_SWIFTSHADER, "SwiftShader driver"), "swiftshader");
        assert_eq!(driver_key(vk::DriverId::NVIDIA_PROPRIETARY, "NVIDIA"), "nvidia");
        assert_eq!(driver_key(vk::DriverId::from_raw(9999), "Some GPU, Inc. (beta)"), "some-gpu-inc-beta");
        assert_eq!(driver_key(vk::DriverId::from_raw(0), ""), "driver-0");
        for d in KNOWN_DRIVERS {
            assert_eq!(driver_key(d.id, ""), d.key, "{}", d.title);
            assert!(is_driver_key(d.key));
        }
        assert!(!is_driver_key("") && !is_driver_key("Swift") && !is_driver_key("a.b"));
    }

    #[test]
    fn a_missing_driver_says_whether_it_is_not_installed_or_the_user_chose_other_drivers() {
        let s = &SWIFTSHADER;
        let none = absence(s, &LoaderSetup::NothingToAdd, |_| false).to_string();
        assert_eq!(
            none,
            "its ICD manifest is not installed (looked for /usr/lib/chromium/vk_swiftshader_icd.json, \
             /usr/lib64/chromium-browser/vk_swiftshader_icd.json, /opt/google/chrome/vk_swiftshader_icd.json)"
        );
        let chose = LoaderSetup::UserChose { variable: "VK_DRIVER_FILES", value: "/x/lvp.json".into() };
        assert_eq!(
            absence(s, &chose, |_| true).to_string(),
            "VK_DRIVER_FILES=/x/lvp.json chooses the drivers the Vulkan loader uses"
        );
        let there = absence(s, &LoaderSetup::Added(vec![]), |_| true).to_string();
        assert!(there.ends_with("though /usr/lib/chromium/vk_swiftshader_icd.json exists"), "{there}");
    }

    #[test]
    fn drivers_are_named_by_key_or_alias_in_any_case() {
        assert_eq!(KnownDriver::named("swiftshader"), Some(&SWIFTSHADER));
        assert_eq!(KnownDriver::named("SwiftShader"), Some(&SWIFTSHADER));
        assert_eq!(KnownDriver::named("llvmpipe"), Some(&LAVAPIPE));
        assert_eq!(KnownDriver::named(" lavapipe "), Some(&LAVAPIPE));
        assert_eq!(KnownDriver::named("swift"), None, "a fragment is a device name, not a driver");
    }
}
