//! What the command line adds to an error: the flag or package that fixes it. The
//! library says what failed (`GpuError`); only the binary knows its flags and the
//! distribution it is installed on.

use anyhow::Error;
use bumpmap::compare::CompareError;
use bumpmap::gpu::drivers::{self, Absence};
use bumpmap::gpu::GpuError;
use bumpmap::jobs::JobError;
use bumpmap::render::RenderError;
use bumpmap::serve::ServeError;

/// Debian packages with a CPU Vulkan driver (lavapipe) and the loader.
pub const DRIVER_PACKAGES: &str = "mesa-vulkan-drivers libvulkan1";
/// The Debian package with the Khronos validation layer.
pub const LAYER_PACKAGE: &str = "vulkan-validationlayers";
/// The Debian package that ships SwiftShader (in Chromium's library folder).
pub const SWIFTSHADER_PACKAGE: &str = "chromium-common";

/// What chose the device: `--device`, or `BUMPMAP_DEVICE` when only it did.
static DEVICE_NAMED_BY: std::sync::OnceLock<&'static str> = std::sync::OnceLock::new();

/// Says what chose the device (`--device` or `BUMPMAP_DEVICE`), for the message of
/// a device that is not there; the first call counts.
pub fn device_named_by(origin: &'static str) {
    let _ = DEVICE_NAMED_BY.set(origin);
}

/// The keys of a job file that no scene has.
const JOB_ONLY_KEYS: [&str; 8] = ["scene", "set", "vary", "conventions", "frames", "fps", "start", "output"];

/// What a file given to the wrong command is for, by its top-level keys: to a scene
/// command (`for_job == false`) a job file, which has `scene`, `vary`, `frames`, …;
/// to `job` (`for_job == true`) a scene file, which has `[mesh]`, `width`, … and no
/// `scene`. `None` when it is neither, or unreadable.
pub fn other_command(path: &std::path::Path, for_job: bool) -> Option<String> {
    let text = std::fs::read_to_string(path).ok()?;
    let doc = toml_edit::ImDocument::parse(text.as_str()).ok()?;
    let keys: Vec<&str> = doc.as_table().iter().map(|(k, _)| k).collect();
    let shown = path.display();
    if for_job {
        let scene_keys = bumpmap::scene::schema::SCENE;
        let of_scene =
            |k: &&&str| scene_keys.iter().any(|t| t.name == **k || (t.name.is_empty() && t.names().contains(*k)));
        let key = keys.iter().find(of_scene).filter(|_| !keys.contains(&"scene"))?;
        return Some(format!(
            "{shown} looks like a scene file (it has {key}, and no scene key): render it with `bumpmap render {shown} -o \
             OUT.png`, or give `job` a job file that names it (scene = \"{shown}\")"
        ));
    }
    let key = keys.iter().find(|k| JOB_ONLY_KEYS.contains(k))?;
    Some(format!("{shown} looks like a job file (it has {key}): run it with `bumpmap job {shown}`"))
}

/// The error and its causes joined by ": ", as `{:#}` prints them, with a GPU
/// error worded for the command line.
pub fn describe(error: &Error) -> String {
    let causes: Vec<String> = error
        .chain()
        .map(|cause| match gpu_error(cause) {
            Some(gpu) => for_gpu(gpu),
            None => cause.to_string(),
        })
        .collect();
    causes.join(": ")
}

/// A GPU error's message, with what to do about it.
pub fn for_gpu(error: &GpuError) -> String {
    match error {
        GpuError::NoLoader(_) => format!("{error}; install it with: apt-get install {DRIVER_PACKAGES}"),
        GpuError::NoDevice { .. } => {
            format!("{error}; for the CPU driver (lavapipe) run: apt-get install {DRIVER_PACKAGES}")
        }
        // The one wording for this everywhere (`info`, and every command that renders).
        GpuError::DeviceNotFound { wanted, available } => {
            let named = match DEVICE_NAMED_BY.get().copied().unwrap_or("--device") {
                "--device" => format!("--device {wanted:?}"),
                variable => format!("{variable}={wanted:?}"),
            };
            format!(
                "no Vulkan device matches {named}; available: {available}; use an index or part of a name (see \
                 `bumpmap info`)"
            )
        }
        GpuError::DriverNotFound { driver, why, .. } => match why {
            Absence::NotInstalled { .. } => {
                let package = if *driver == &drivers::SWIFTSHADER { SWIFTSHADER_PACKAGE } else { DRIVER_PACKAGES };
                format!("{error}; install it with: apt-get install {package}")
            }
            Absence::UserChose { variable, .. } => {
                format!("{error}; unset {variable}, or add the driver's manifest to it")
            }
            Absence::NotOffered { .. } => format!("{error}; `VK_LOADER_DEBUG=driver bumpmap info` shows why"),
        },
        GpuError::NoValidationLayer => format!("{error}; install it with: apt-get install {LAYER_PACKAGE}"),
        GpuError::NoSyncValidation => format!("{error}; install a newer {LAYER_PACKAGE}"),
        GpuError::OutOfMemory { .. } => format!("{error}; try a smaller image or fewer frames in flight (--in-flight)"),
        GpuError::DeviceLost { .. } => format!("{error}; the driver reset or crashed: rerun the command"),
        GpuError::Timeout { .. } => format!("{error}; the device may be hung or overloaded (raise --gpu-timeout)"),
        _ => error.to_string(),
    }
}

/// The GPU error a cause is, or shows through a transparent wrapper (whose message
/// is the GPU error's own).
fn gpu_error<'a>(cause: &'a (dyn std::error::Error + 'static)) -> Option<&'a GpuError> {
    if let Some(gpu) = cause.downcast_ref::<GpuError>() {
        return Some(gpu);
    }
    let render = if let Some(render) = cause.downcast_ref::<RenderError>() {
        render
    } else if let Some(JobError::Render(render)) = cause.downcast_ref::<JobError>() {
        render
    } else if let Some(CompareError::Render(render)) = cause.downcast_ref::<CompareError>() {
        render
    } else if let Some(ServeError::Render(render)) = cause.downcast_ref::<ServeError>() {
        render
    } else {
        return None;
    };
    render.gpu()
}

#[cfg(test)]
mod tests {
    use super::*;
    use ash::vk;

    #[test]
    fn each_gpu_failure_says_what_to_do() {
        let lost = GpuError::DeviceLost {
            call: "vkWaitForFences",
            during: "frame 2".into(),
            source: vk::Result::ERROR_DEVICE_LOST,
        };
        assert_eq!(
            for_gpu(&lost),
            "the Vulkan device was lost in vkWaitForFences while frame 2; the driver reset or crashed: rerun the command"
        );
        let timeout = GpuError::Timeout { during: "frame 0 (eye)".into(), after: std::time::Duration::from_secs(60) };
        assert!(for_gpu(&timeout)
            .ends_with("did not finish within 60s; the device may be hung or overloaded (raise --gpu-timeout)"));
        let oom = GpuError::OutOfMemory {
            call: "vkAllocateMemory",
            kind: "device",
            what: "colour target".into(),
            source: Box::new(vk::Result::ERROR_OUT_OF_DEVICE_MEMORY),
        };
        assert!(for_gpu(&oom).contains("try a smaller image or fewer frames in flight"), "{}", for_gpu(&oom));
        let no_layer = for_gpu(&GpuError::NoValidationLayer);
        assert!(no_layer.contains("not installed") && no_layer.contains("apt-get install vulkan-validationlayers"));
        let no_sync = for_gpu(&GpuError::NoSyncValidation);
        assert!(no_sync.ends_with("cannot be enabled; install a newer vulkan-validationlayers"), "{no_sync}");
        let swiftshader = |why| GpuError::DriverNotFound {
            driver: &drivers::SWIFTSHADER,
            why,
            available: "0: \"llvmpipe (LLVM 15.0.6, 256 bits)\"".into(),
        };
        let absent =
            for_gpu(&swiftshader(Absence::NotInstalled { looked_for: &["/usr/lib/chromium/vk_swiftshader_icd.json"] }));
        assert_eq!(
            absent,
            "no SwiftShader device (swiftshader): its ICD manifest is not installed (looked for \
             /usr/lib/chromium/vk_swiftshader_icd.json); available: 0: \"llvmpipe (LLVM 15.0.6, 256 bits)\"; install it \
             with: apt-get install chromium-common"
        );
        let chose = for_gpu(&swiftshader(Absence::UserChose { variable: "VK_ICD_FILENAMES", value: "/a.json".into() }));
        assert!(chose.ends_with("; unset VK_ICD_FILENAMES, or add the driver's manifest to it"), "{chose}");
        let no_device = for_gpu(&GpuError::NoDevice { detail: String::new() });
        assert_eq!(no_device, "no usable Vulkan device; for the CPU driver (lavapipe) run: apt-get install mesa-vulkan-drivers libvulkan1");
    }

    #[test]
    fn a_gpu_error_is_found_through_the_wrappers_that_show_it() {
        let lost = || GpuError::DeviceLost {
            call: "vkWaitForFences",
            during: "frame 2".into(),
            source: vk::Result::ERROR_DEVICE_LOST,
        };
        let job = Error::from(JobError::Render(RenderError::Gpu(lost()))).context("rendering job.toml");
        let text = describe(&job);
        let worded = "rendering job.toml: the Vulkan device was lost in vkWaitForFences while frame 2; the driver \
                      reset or crashed: rerun the command: ";
        assert!(text.starts_with(worded), "{text}");
        // Then the Vulkan result, the GPU error's source, as `{:#}` has it.
        assert!(text.len() > worded.len() && format!("{job:#}").ends_with(&text[worded.len()..]), "{text}");
        let compare = Error::from(CompareError::Render(RenderError::Gpu(lost())));
        assert!(describe(&compare).contains("rerun the command"), "{}", describe(&compare));
        let serve = Error::from(ServeError::Render(RenderError::Gpu(GpuError::NoDevice { detail: String::new() })));
        assert!(describe(&serve).ends_with("apt-get install mesa-vulkan-drivers libvulkan1"), "{}", describe(&serve));
        // Anything else reads as `{:#}` does.
        let plain = anyhow::anyhow!("inner").context("outer");
        assert_eq!(describe(&plain), format!("{plain:#}"));
    }
}
