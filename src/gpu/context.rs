//! Instance, debug messenger, physical-device choice, device, queue and allocator:
//! the one owner of the Vulkan device.
//!
//! [`Context::headless`] is the single constructor (no surface, no window). Device
//! choice is by policy: lavapipe whatever else is installed, since this is a batch
//! tool whose images must match across machines (then any other CPU device, then a
//! GPU); `DeviceChoice::Driver`/`Index`/`Name` override it. Vulkan is loaded at run
//! time, so a missing loader is an error, not a link failure; before it is loaded
//! the loader is told of the known drivers it does not find itself
//! ([`drivers::prepare_loader`]). The library loads no layer unless asked
//! ([`Validation::Required`]).
//!
//! Drop order follows ash's examples and gpu-allocator's: wait idle, command pool,
//! leak check, allocator, device, messenger, instance. Everything created on the
//! device is destroyed by its owner before this drops; whatever the allocator still
//! holds then is reported as a leak through the validation log, so a test that
//! checks the [`ValidationMonitor`] after teardown catches it.

use super::drivers::{self, KnownDriver, LoaderSetup};
use super::error::{GpuError, VkResultExt};
use super::fault::{self, Fault};
use super::validation::{debug_callback, Validation, ValidationLog, ValidationMonitor, LAYER_NAME};
use ash::vk;
use gpu_allocator::vulkan::{Allocator, AllocatorCreateDesc};
use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

/// Which physical device to use.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub enum DeviceChoice {
    /// lavapipe whatever else is installed, then any other CPU device, then
    /// discrete, integrated, virtual, other; the lowest index among equals.
    #[default]
    PreferLavapipe,
    /// The first device of a driver bumpmap knows ([`KnownDriver::named`]).
    Driver(&'static KnownDriver),
    /// The device at this index in `vkEnumeratePhysicalDevices` order (see `bumpmap info`).
    Index(usize),
    /// The first device whose name contains this text (case-insensitive), or
    /// whose driver key ([`DeviceInfo::driver_key`]) it is.
    Name(String),
}

impl DeviceChoice {
    /// Parses `--device`: a number is an index, a known driver's name
    /// (`swiftshader`, `llvmpipe`, `lavapipe`) that driver, anything else a name
    /// fragment.
    pub fn parse(text: &str) -> DeviceChoice {
        let text = text.trim();
        if let Ok(index) = text.parse::<usize>() {
            return DeviceChoice::Index(index);
        }
        match KnownDriver::named(text) {
            Some(driver) => DeviceChoice::Driver(driver),
            None => DeviceChoice::Name(text.to_string()),
        }
    }

    fn wanted(&self) -> String {
        match self {
            DeviceChoice::PreferLavapipe => String::new(),
            DeviceChoice::Driver(d) => d.key.to_string(),
            DeviceChoice::Index(i) => i.to_string(),
            DeviceChoice::Name(n) => n.clone(),
        }
    }
}

/// How rendered pixels reach the host.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ReadbackPath {
    /// Render straight into a host-visible linear image on a CPU device, whose memory
    /// is host memory anyway (no copy at all); otherwise [`ReadbackPath::Copy`].
    #[default]
    Auto,
    /// Render into an optimal-tiling image and copy it into a readback buffer: what
    /// a discrete GPU needs. Forcing it on lavapipe tests that path without one.
    Copy,
}

/// The default bound on a fence wait.
pub const DEFAULT_WAIT_TIMEOUT: Duration = Duration::from_secs(60);

/// How to create a [`Context`].
#[derive(Clone, Debug)]
pub(crate) struct ContextOptions {
    pub(crate) device: DeviceChoice,
    /// Off by default: the library loads no layer unless asked.
    pub(crate) validation: Validation,
    /// How long a fence wait may take before it is an error naming the frame.
    pub(crate) wait_timeout: Duration,
    pub(crate) readback: ReadbackPath,
}

impl Default for ContextOptions {
    fn default() -> Self {
        ContextOptions {
            device: DeviceChoice::default(),
            validation: Validation::default(),
            wait_timeout: DEFAULT_WAIT_TIMEOUT,
            readback: ReadbackPath::default(),
        }
    }
}

/// What a physical device is, for `bumpmap info` and reports.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DeviceInfo {
    /// Its position in the loader's enumeration, as `--device N` picks it.
    pub index: usize,
    /// The device name the driver reports (`llvmpipe (LLVM 15.0.6, 256 bits)`).
    pub name: String,
    /// `VkPhysicalDeviceType` in words: `cpu`, `discrete gpu`, `integrated gpu`, …
    pub device_type: String,
    /// The driver's name (`llvmpipe`), from `VkPhysicalDeviceDriverProperties`.
    pub driver_name: String,
    /// The driver's version text (`Mesa 22.3.6 (LLVM 15.0.6)`).
    pub driver_info: String,
    /// The driver's identity ([`drivers::driver_key`]): `llvmpipe`, `swiftshader`, …
    pub driver_key: String,
    /// The Vulkan version the device supports, `major.minor.patch`.
    pub api_version: String,
    /// `maxImageDimension2D`: the largest width or height of a frame, in pixels.
    pub max_image_dimension_2d: u32,
}

impl DeviceInfo {
    /// The device and its driver in one clean line, for people (see [`device_label`]):
    /// `llvmpipe (LLVM 15.0.6, 256 bits) · Mesa 22.3.6`.
    pub fn describe(&self) -> String {
        device_label(&self.name, &self.driver())
    }

    /// The driver's name and version, as PNG records keep it: `llvmpipe Mesa
    /// 22.3.6 (LLVM 15.0.6)`, `SwiftShader driver` (which reports no version).
    pub fn driver(&self) -> String {
        format!("{} {}", self.driver_name, self.driver_info).trim().to_owned()
    }
}

/// A device `name` and its `driver` string ("driver name, version") in one line,
/// each fact once: the driver's first word goes when the name starts with it, and a
/// parenthesised part of the driver goes when the name says it already. Drivers
/// repeat their device: lavapipe's `llvmpipe (LLVM 15.0.6, 256 bits)` and
/// `llvmpipe Mesa 22.3.6 (LLVM 15.0.6)` become
/// `llvmpipe (LLVM 15.0.6, 256 bits) · Mesa 22.3.6`.
pub fn device_label(name: &str, driver: &str) -> String {
    let name = name.trim();
    let mut rest = driver.trim();
    if let (Some(first), Some(name_first)) = (rest.split_whitespace().next(), name.split([' ', '(']).next()) {
        // Only where a version follows: SwiftShader's "SwiftShader driver" stays whole.
        let after = rest[first.len()..].trim_start();
        if first == name_first && after.contains(|c: char| c.is_ascii_digit()) {
            rest = after;
        }
    }
    let mut kept = String::new();
    let mut text = rest;
    while let Some(open) = text.find('(') {
        let Some(close) = text[open..].find(')').map(|c| open + c) else { break };
        kept.push_str(&text[..open]);
        let inner = &text[open + 1..close];
        if !name.contains(inner.trim()) {
            kept.push_str(&text[open..=close]);
        }
        text = &text[close + 1..];
    }
    kept.push_str(text);
    let driver = kept.split_whitespace().collect::<Vec<_>>().join(" ");
    if driver.is_empty() {
        name.to_string()
    } else {
        format!("{name} · {driver}")
    }
}

/// Every device, and what validation can do: what `bumpmap info` shows.
#[derive(Debug)]
pub struct DeviceListing {
    /// Every physical device the loader enumerates, in its order.
    pub devices: Vec<DeviceInfo>,
    /// The index of the device a [`DeviceChoice`] picks, or why it picks none.
    pub chosen: Result<usize, GpuError>,
    /// Whether `VK_LAYER_KHRONOS_validation` is installed.
    pub validation_layer: bool,
    /// Whether that layer offers synchronization validation (`VK_EXT_validation_features`).
    pub sync_validation: bool,
    /// What bumpmap told the loader about drivers.
    pub loader: LoaderSetup,
}

/// The instance and its debug messenger; dropped after everything on the device.
struct InstanceOwner {
    _entry: ash::Entry,
    instance: ash::Instance,
    debug: Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
    /// Shared so the messenger's user-data pointer stays valid until after the
    /// instance is destroyed, and so a [`ValidationMonitor`] can outlive the device.
    validation_log: Arc<ValidationLog>,
}

impl Drop for InstanceOwner {
    fn drop(&mut self) {
        // SAFETY: this owner is dropped last (`Context::base` is declared last, and a
        // listing makes no device), so no device or other child of the instance is
        // alive; the messenger, a child of the instance, goes first. Nothing else
        // holds these handles.
        unsafe {
            if let Some((loader, messenger)) = self.debug.take() {
                loader.destroy_debug_utils_messenger(messenger, None);
            }
            self.instance.destroy_instance(None);
        }
    }
}

/// The one owner of the device: everything created on it is destroyed, by its owner,
/// before this drops.
pub(crate) struct Context {
    pub(crate) device: ash::Device,
    pub(crate) queue: vk::Queue,
    /// The family `queue` is of (what command pools are made for).
    pub(crate) queue_family: u32,
    pub(crate) command_pool: vk::CommandPool,
    /// `Option` only so that Drop can drop it before `vkDestroyDevice`.
    allocator: Option<Allocator>,
    info: DeviceInfo,
    pub(crate) physical: vk::PhysicalDevice,
    pub(crate) depth_format: vk::Format,
    /// Whether colour targets can be rendered linear into host memory and read in place.
    pub(crate) direct_readback: bool,
    /// `VkPhysicalDeviceLimits::nonCoherentAtomSize`: the granularity of a flush or
    /// an invalidate of non-coherent host memory (`Buffer`'s ranges).
    pub(crate) non_coherent_atom_size: u64,
    pub(crate) wait_timeout: Duration,
    /// A test's injected fault ([`fault`]); `None` in every real run.
    pub(crate) fault: Option<Fault>,
    /// Memory allocations made so far (what [`Fault::AllocationFails`] counts).
    allocations: u64,
    debug_names: Option<ash::ext::debug_utils::Device>,
    validation_active: bool,
    /// Declared last: dropped after `Drop for Context` has destroyed the device.
    base: InstanceOwner,
}

/// What the instance is created with, decided from what is installed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct LayerPlan {
    pub(crate) layer: bool,
    pub(crate) sync_validation: bool,
}

/// `Required` means the layer *and* synchronization validation; anything less is an
/// error that says what is missing, never a silent downgrade.
pub(crate) fn layer_plan(
    validation: Validation,
    layer_present: bool,
    has_features: bool,
) -> Result<LayerPlan, GpuError> {
    match validation {
        Validation::Off => Ok(LayerPlan { layer: false, sync_validation: false }),
        Validation::Required if !layer_present => Err(GpuError::NoValidationLayer),
        Validation::Required if !has_features => Err(GpuError::NoSyncValidation),
        Validation::Required => Ok(LayerPlan { layer: true, sync_validation: true }),
    }
}

impl Context {
    /// Creates the instance and device for offscreen rendering.
    pub(crate) fn headless(options: &ContextOptions) -> Result<Context, GpuError> {
        let fault = fault::take();
        let entry = load_entry()?;
        // The layer's manifest is only read when validation is asked for: the loader
        // parses it again on every query (no work before it is needed).
        let (layer_present, has_features) = match options.validation {
            Validation::Off => (false, false),
            Validation::Required => {
                let present = validation_layer_present(&entry)?;
                (present, present && layer_has_validation_features(&entry)?)
            }
        };
        let plan = layer_plan(options.validation, layer_present, has_features)?;
        let (base, devices) = instance_with_devices(entry, plan)?;
        let chosen = choose_device(&devices, &options.device)?;
        if vk::api_version_major(chosen.api) == 1 && vk::api_version_minor(chosen.api) < 3 {
            return Err(GpuError::DeviceTooOld {
                name: chosen.info.name.clone(),
                version: chosen.info.api_version.clone(),
            });
        }
        let depth_format = choose_depth_format(&base.instance, chosen.handle)?;
        let direct_readback = options.readback == ReadbackPath::Auto
            && chosen.device_type == vk::PhysicalDeviceType::CPU
            && supports_linear_color_attachment(&base.instance, chosen.handle);
        let family = chosen.graphics_family.expect("choose_device keeps devices with a graphics queue");
        let priorities = [1.0];
        let queues = [vk::DeviceQueueCreateInfo::default().queue_family_index(family).queue_priorities(&priorities)];
        let mut features13 =
            vk::PhysicalDeviceVulkan13Features::default().dynamic_rendering(true).synchronization2(true);
        let device_info = vk::DeviceCreateInfo::default().queue_create_infos(&queues).push_next(&mut features13);
        // SAFETY: `chosen.handle` was enumerated from `base.instance`, which is alive;
        // `device_info` and the queue infos, priorities and feature struct it points to
        // are locals that live across the call; both features are core in the Vulkan
        // 1.3 the device was checked to support.
        let device = unsafe { base.instance.create_device(chosen.handle, &device_info, None) }.vk("vkCreateDevice")?;
        // SAFETY: `family` with one queue (index 0) is what `device_info` requested.
        let queue = unsafe { device.get_device_queue(family, 0) };
        // One-shot command buffers (texture uploads), freed after their wait; each
        // frame slot has a pool of its own, reset whole (`frames::Slot`).
        let pool_info = vk::CommandPoolCreateInfo::default()
            .queue_family_index(family)
            .flags(vk::CommandPoolCreateFlags::TRANSIENT);
        let debug_names = plan.layer.then(|| ash::ext::debug_utils::Device::new(&base.instance, &device));
        // From here on Context's Drop cleans up whatever a failure leaves behind.
        let mut context = Context {
            device,
            queue,
            queue_family: family,
            command_pool: vk::CommandPool::null(),
            allocator: None,
            info: chosen.info.clone(),
            physical: chosen.handle,
            depth_format,
            direct_readback,
            non_coherent_atom_size: chosen.non_coherent_atom_size,
            wait_timeout: options.wait_timeout,
            fault,
            allocations: 0,
            debug_names,
            validation_active: plan.layer,
            base,
        };
        // SAFETY: `context.device` was just created and is alive; `pool_info` names the
        // family its queue was created from, and lives across the call.
        context.command_pool =
            unsafe { context.device.create_command_pool(&pool_info, None) }.vk("vkCreateCommandPool")?;
        let allocator = Allocator::new(&AllocatorCreateDesc {
            instance: context.base.instance.clone(),
            device: context.device.clone(),
            physical_device: chosen.handle,
            // Leaks are reported by `Drop for Context` into the validation log instead.
            debug_settings: {
                let mut settings = gpu_allocator::AllocatorDebugSettings::default();
                settings.log_leaks_on_shutdown = false;
                settings
            },
            buffer_device_address: false,
            // Buffers are sub-allocated from blocks of this size (`buffer::HOST_BLOCK`);
            // one larger than a block gets a block of its own.
            allocation_sizes: gpu_allocator::AllocationSizes::new(256 << 20, super::buffer::HOST_BLOCK),
        })
        .map_err(|source| GpuError::allocation("the allocator", source))?;
        context.allocator = Some(allocator);
        let i = &context.info;
        log::info!(
            "using device {} \"{}\" ({}, {} {}), depth {:?}, {} readback",
            i.index,
            i.name,
            i.device_type,
            i.driver_name,
            i.driver_info,
            depth_format,
            if direct_readback { "direct" } else { "copy" }
        );
        Ok(context)
    }

    /// Waits until the device has nothing pending (`vkDeviceWaitIdle`): the point
    /// after which every `unsafe` `destroy` of this layer may run. Fails with the
    /// device lost, after which destroying is still allowed and nothing runs any more.
    pub(crate) fn wait_idle(&self) -> Result<(), GpuError> {
        // SAFETY: `self.device` is alive. vkDeviceWaitIdle needs its queue to be
        // externally synchronized: a submit needs `&mut Context`, so none runs while
        // this shared borrow lives.
        unsafe { self.device.device_wait_idle() }.vk("vkDeviceWaitIdle")
    }

    /// The chosen device.
    pub(crate) fn device_info(&self) -> &DeviceInfo {
        &self.info
    }

    /// Whether the validation layer is loaded.
    pub(crate) fn validation_active(&self) -> bool {
        self.validation_active
    }

    /// Whether frames are read where they were rendered (no copy; CPU devices).
    pub(crate) fn reads_in_place(&self) -> bool {
        self.direct_readback
    }

    pub(crate) fn instance(&self) -> &ash::Instance {
        &self.base.instance
    }

    pub(crate) fn allocator(&mut self) -> &mut Allocator {
        self.allocator.as_mut().expect("allocator lives until Drop")
    }

    /// Allocates memory for an image or buffer: every allocation of the layer goes
    /// through here, counted, so that a test can make one fail
    /// ([`Fault::AllocationFails`]).
    pub(crate) fn allocate(
        &mut self,
        desc: &gpu_allocator::vulkan::AllocationCreateDesc<'_>,
    ) -> Result<gpu_allocator::vulkan::Allocation, gpu_allocator::AllocationError> {
        let index = self.allocations;
        self.allocations += 1;
        log::debug!("allocation {index}: {} ({} bytes)", desc.name, desc.requirements.size);
        if self.fault == Some(Fault::AllocationFails { allocation: index }) {
            return Err(gpu_allocator::AllocationError::OutOfMemory);
        }
        self.allocator().allocate(desc)
    }

    /// The names of the allocations still live (empty when nothing leaked), sorted
    /// (the allocator reports a block's allocations in its own order).
    pub(crate) fn live_allocations(&self) -> Vec<String> {
        let mut live = self.allocator.as_ref().map_or_else(Vec::new, |a| {
            a.generate_report().allocations.into_iter().map(|r| format!("{} ({} bytes)", r.name, r.size)).collect()
        });
        live.sort();
        live
    }

    /// Gives a Vulkan object a debug name, so validation messages name it. A no-op
    /// without the layer. `handle` must be an object of this device (every caller
    /// passes one it has just created).
    pub(crate) fn set_name<H: vk::Handle>(&self, handle: H, name: &str) {
        let Some(names) = &self.debug_names else { return };
        let Ok(name) = std::ffi::CString::new(name) else { return };
        let info = vk::DebugUtilsObjectNameInfoEXT::default().object_handle(handle).object_name(&name);
        // SAFETY: `names` was loaded for this device, `handle` is an object of it (see
        // above), and `info` and the name it points to live across the call.
        if let Err(e) = unsafe { names.set_debug_utils_object_name(&info) } {
            log::debug!("vkSetDebugUtilsObjectNameEXT: {e}");
        }
    }

    /// Validation errors since the last call: their count and the first messages.
    pub(crate) fn take_validation_errors(&self) -> (usize, Vec<String>) {
        self.base.validation_log.take_errors()
    }

    /// A handle that counts this context's validation failures, including those
    /// reported while the device and instance are destroyed, and memory leaks.
    pub(crate) fn validation_monitor(&self) -> ValidationMonitor {
        ValidationMonitor(Arc::clone(&self.base.validation_log))
    }
}

impl Drop for Context {
    fn drop(&mut self) {
        // SAFETY: the device is alive until the end of this block, and every owner of
        // an object on it (renderer, ring, pipelines, geometry) destroyed its objects
        // before this drop (each `destroy` consumes its owner, which borrows this
        // context). The wait makes the queue idle, so the command pool's buffers are
        // not pending; after a lost device it fails at once, and destroying is still
        // allowed then. The allocator frees its memory blocks before the device goes.
        unsafe {
            let _ = self.device.device_wait_idle();
            if self.command_pool != vk::CommandPool::null() {
                self.device.destroy_command_pool(self.command_pool, None);
            }
            for leak in self.live_allocations() {
                self.base.validation_log.record_failure(format!("GPU memory leaked: {leak}"));
            }
            drop(self.allocator.take());
            self.device.destroy_device(None);
        }
    }
}

/// Every physical device, the one `choice` picks (or why none), and whether the
/// validation layer is installed, without creating a device.
pub fn list_devices(choice: &DeviceChoice) -> Result<DeviceListing, GpuError> {
    let entry = load_entry()?;
    let validation_layer = validation_layer_present(&entry)?;
    let sync_validation = validation_layer && layer_has_validation_features(&entry)?;
    let (_base, candidates) = instance_with_devices(entry, LayerPlan { layer: false, sync_validation: false })?;
    let chosen = choose_device(&candidates, choice).map(|c| c.info.index);
    Ok(DeviceListing {
        devices: candidates.into_iter().map(|c| c.info).collect(),
        chosen,
        validation_layer,
        sync_validation,
        loader: drivers::prepare_loader(),
    })
}

/// The instance and its devices, created under the loader lock. When the loader
/// was given a list of drivers alone ([`drivers::open_only`]) and that list gives
/// no device (or no driver loads), the loader goes back to every installed driver
/// ([`drivers::widen_loader`]) and the instance is made again.
fn instance_with_devices(entry: ash::Entry, plan: LayerPlan) -> Result<(InstanceOwner, Vec<Candidate>), GpuError> {
    let lock = drivers::loader_lock();
    let narrowed = matches!(drivers::prepare_loader(), LoaderSetup::Only(_));
    match create_instance(entry.clone(), plan) {
        Ok(base) => {
            let devices = enumerate(&base.instance)?;
            if !devices.is_empty() || !narrowed {
                return Ok((base, devices));
            }
            // Destroyed before the loader's environment changes.
            drop(base);
        }
        Err(e) if !narrowed || !matches!(e, GpuError::NoDevice { .. }) => return Err(e),
        Err(_) => {}
    }
    drivers::widen_loader(&lock);
    let base = create_instance(entry, plan)?;
    let devices = enumerate(&base.instance)?;
    Ok((base, devices))
}

/// Loads the system's Vulkan loader, once it knows of every known driver.
fn load_entry() -> Result<ash::Entry, GpuError> {
    drivers::prepare_loader();
    // SAFETY: the loader library is the system's libvulkan, whose initialisation has
    // no preconditions; its symbols are only called through `ash`, which checks that
    // each was found.
    unsafe { ash::Entry::load() }.map_err(GpuError::NoLoader)
}

fn create_instance(entry: ash::Entry, plan: LayerPlan) -> Result<InstanceOwner, GpuError> {
    let (use_layer, sync_validation) = (plan.layer, plan.sync_validation);
    let app_info = vk::ApplicationInfo::default()
        .application_name(c"bumpmap")
        .engine_name(c"bumpmap")
        .api_version(vk::API_VERSION_1_3);
    let validation_log = Arc::new(ValidationLog::default());
    let layers = if use_layer { vec![LAYER_NAME.as_ptr()] } else { vec![] };
    let mut extensions = if use_layer { vec![ash::ext::debug_utils::NAME.as_ptr()] } else { vec![] };
    // Synchronization validation is opt-in, through VK_EXT_validation_features,
    // which the layer itself provides (`layer_plan` checked that it does).
    if sync_validation {
        extensions.push(ash::ext::validation_features::NAME.as_ptr());
    }
    // Synchronization validation and the best-practices checks (whose driver-
    // specific noise `validation::ignored` filters by message ID).
    let enables =
        [vk::ValidationFeatureEnableEXT::SYNCHRONIZATION_VALIDATION, vk::ValidationFeatureEnableEXT::BEST_PRACTICES];
    let mut features = vk::ValidationFeaturesEXT::default().enabled_validation_features(&enables);
    // The same messenger settings serve vkCreateInstance/vkDestroyInstance (chained
    // here) and everything in between (the messenger created below).
    let log_ptr = Arc::as_ptr(&validation_log) as *mut std::ffi::c_void;
    let messenger_info = || {
        vk::DebugUtilsMessengerCreateInfoEXT::default()
            .message_severity(
                vk::DebugUtilsMessageSeverityFlagsEXT::ERROR
                    | vk::DebugUtilsMessageSeverityFlagsEXT::WARNING
                    | vk::DebugUtilsMessageSeverityFlagsEXT::INFO,
            )
            .message_type(
                vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                    | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                    | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
            )
            .pfn_user_callback(Some(debug_callback))
            .user_data(log_ptr)
    };
    let mut chained_messenger = messenger_info();
    let mut instance_info = vk::InstanceCreateInfo::default()
        .application_info(&app_info)
        .enabled_layer_names(&layers)
        .enabled_extension_names(&extensions);
    if use_layer {
        instance_info = instance_info.push_next(&mut chained_messenger);
    }
    if sync_validation {
        instance_info = instance_info.push_next(&mut features);
    }
    // SAFETY: `instance_info` and everything it points to (application info, layer
    // and extension names, the chained messenger and features) are locals that live
    // across the call; the layer and extensions were checked to be present. The
    // callback's user data, `validation_log`, moves into the InstanceOwner below,
    // which keeps it alive until after vkDestroyInstance.
    let instance = unsafe { entry.create_instance(&instance_info, None) }.map_err(|result| match result {
        vk::Result::ERROR_INCOMPATIBLE_DRIVER => {
            GpuError::NoDevice { detail: ": the Vulkan loader found no driver".into() }
        }
        result => GpuError::from_vk("vkCreateInstance", result, || "creating the Vulkan instance".into()),
    })?;
    let mut base = InstanceOwner { _entry: entry, instance, debug: None, validation_log };
    if use_layer {
        let loader = ash::ext::debug_utils::Instance::new(&base._entry, &base.instance);
        // SAFETY: `base.instance` is alive and was created with VK_EXT_debug_utils;
        // the callback's user data (the log) outlives the messenger, which
        // InstanceOwner's Drop destroys first.
        let messenger = unsafe { loader.create_debug_utils_messenger(&messenger_info(), None) }
            .vk("vkCreateDebugUtilsMessengerEXT")?;
        base.debug = Some((loader, messenger));
    }
    Ok(base)
}

fn layer_has_validation_features(entry: &ash::Entry) -> Result<bool, GpuError> {
    // SAFETY: `entry` holds the loaded loader; the layer name is a NUL-terminated
    // constant, and ash sizes the output array itself.
    let extensions = unsafe { entry.enumerate_instance_extension_properties(Some(LAYER_NAME)) }
        .vk("vkEnumerateInstanceExtensionProperties")?;
    Ok(extensions.iter().any(|e| e.extension_name_as_c_str().is_ok_and(|n| n == ash::ext::validation_features::NAME)))
}

/// A physical device with what we need to know to choose it.
struct Candidate {
    handle: vk::PhysicalDevice,
    info: DeviceInfo,
    api: u32,
    device_type: vk::PhysicalDeviceType,
    driver_id: vk::DriverId,
    graphics_family: Option<u32>,
    /// `VkPhysicalDeviceLimits::nonCoherentAtomSize`, read with the rest.
    non_coherent_atom_size: u64,
}

fn enumerate(instance: &ash::Instance) -> Result<Vec<Candidate>, GpuError> {
    // SAFETY: `instance` is alive (the caller's InstanceOwner holds it); ash sizes
    // the output array itself.
    let handles = unsafe { instance.enumerate_physical_devices() }.vk("vkEnumeratePhysicalDevices")?;
    let mut out = Vec::new();
    for (index, handle) in handles.into_iter().enumerate() {
        let mut driver = vk::PhysicalDeviceDriverProperties::default();
        let mut props2 = vk::PhysicalDeviceProperties2::default().push_next(&mut driver);
        // SAFETY: `handle` was enumerated from `instance` just now; `props2` and the
        // driver-properties struct it chains are locals that live across the call,
        // and VkPhysicalDeviceDriverProperties is core in Vulkan 1.2.
        unsafe { instance.get_physical_device_properties2(handle, &mut props2) };
        let props = props2.properties;
        // SAFETY: `handle` was enumerated from `instance`; ash sizes the array itself.
        let families = unsafe { instance.get_physical_device_queue_family_properties(handle) };
        let graphics_family =
            families.iter().position(|f| f.queue_flags.contains(vk::QueueFlags::GRAPHICS)).map(|i| i as u32);
        let api = props.api_version;
        out.push(Candidate {
            handle,
            info: DeviceInfo {
                index,
                name: c_text(props.device_name_as_c_str()),
                device_type: format!("{:?}", props.device_type).to_lowercase().replace('_', " "),
                driver_name: c_text(driver.driver_name_as_c_str()),
                driver_info: c_text(driver.driver_info_as_c_str()),
                driver_key: drivers::driver_key(driver.driver_id, &c_text(driver.driver_name_as_c_str())),
                api_version: format!(
                    "{}.{}.{}",
                    vk::api_version_major(api),
                    vk::api_version_minor(api),
                    vk::api_version_patch(api)
                ),
                max_image_dimension_2d: props.limits.max_image_dimension2_d,
            },
            api,
            device_type: props.device_type,
            driver_id: driver.driver_id,
            graphics_family,
            non_coherent_atom_size: props.limits.non_coherent_atom_size.max(1),
        });
    }
    Ok(out)
}

fn choose_device<'a>(devices: &'a [Candidate], choice: &DeviceChoice) -> Result<&'a Candidate, GpuError> {
    let usable: Vec<&Candidate> = devices.iter().filter(|d| d.graphics_family.is_some()).collect();
    let listing = || {
        let names: Vec<String> = devices.iter().map(|d| format!("{}: \"{}\"", d.info.index, d.info.name)).collect();
        if names.is_empty() {
            "none".to_string()
        } else {
            names.join(", ")
        }
    };
    let not_found = || GpuError::DeviceNotFound { wanted: choice.wanted(), available: listing() };
    match choice {
        DeviceChoice::PreferLavapipe => {
            let rank = |d: &Candidate| match d.device_type {
                _ if d.driver_id == drivers::LAVAPIPE.id => 0,
                vk::PhysicalDeviceType::CPU => 1,
                vk::PhysicalDeviceType::DISCRETE_GPU => 2,
                vk::PhysicalDeviceType::INTEGRATED_GPU => 3,
                vk::PhysicalDeviceType::VIRTUAL_GPU => 4,
                _ => 5,
            };
            usable.into_iter().min_by_key(|d| (rank(d), d.info.index)).ok_or_else(|| GpuError::NoDevice {
                detail: if devices.is_empty() {
                    String::new()
                } else {
                    format!(" with a graphics queue (found {})", listing())
                },
            })
        }
        DeviceChoice::Driver(driver) => {
            usable.into_iter().find(|d| d.driver_id == driver.id).ok_or_else(|| GpuError::DriverNotFound {
                driver,
                why: drivers::absence(driver, &drivers::prepare_loader(), Path::is_file),
                available: listing(),
            })
        }
        DeviceChoice::Index(i) => usable.into_iter().find(|d| d.info.index == *i).ok_or_else(not_found),
        DeviceChoice::Name(name) => {
            let wanted = name.to_lowercase();
            let matches = |d: &&Candidate| d.info.name.to_lowercase().contains(&wanted) || d.info.driver_key == wanted;
            usable.into_iter().find(matches).ok_or_else(not_found)
        }
    }
}

/// The depth formats to try, best first: D32_SFLOAT, then the two the spec
/// guarantees between them (`VK_FORMAT_D16_UNORM` always, and at least one of
/// `X8_D24_UNORM_PACK32` or `D32_SFLOAT`).
pub(crate) const DEPTH_FORMATS: [vk::Format; 3] =
    [vk::Format::D32_SFLOAT, vk::Format::X8_D24_UNORM_PACK32, vk::Format::D16_UNORM];

fn choose_depth_format(instance: &ash::Instance, physical: vk::PhysicalDevice) -> Result<vk::Format, GpuError> {
    DEPTH_FORMATS
        .into_iter()
        .find(|&format| {
            // SAFETY: `physical` was enumerated from `instance`, which is alive; the
            // query only reads.
            let props = unsafe { instance.get_physical_device_format_properties(physical, format) };
            props.optimal_tiling_features.contains(vk::FormatFeatureFlags::DEPTH_STENCIL_ATTACHMENT)
        })
        .ok_or_else(|| {
            GpuError::Unsupported(format!("the device supports none of the depth formats {DEPTH_FORMATS:?}"))
        })
}

fn supports_linear_color_attachment(instance: &ash::Instance, physical: vk::PhysicalDevice) -> bool {
    // SAFETY: `physical` was enumerated from `instance`, which is alive; the query
    // only reads.
    let props = unsafe { instance.get_physical_device_format_properties(physical, super::conv::COLOR_FORMAT) };
    props.linear_tiling_features.contains(vk::FormatFeatureFlags::COLOR_ATTACHMENT)
}

fn validation_layer_present(entry: &ash::Entry) -> Result<bool, GpuError> {
    // SAFETY: `entry` holds the loaded loader; ash sizes the output array itself.
    let layers = unsafe { entry.enumerate_instance_layer_properties() }.vk("vkEnumerateInstanceLayerProperties")?;
    Ok(layers.iter().any(|l| l.layer_name_as_c_str().is_ok_and(|n| n == LAYER_NAME)))
}

/// A name from one of Vulkan's fixed-size arrays (ash's `*_as_c_str()` checks the
/// terminator); one without is shown as such rather than read past its end.
fn c_text(name: Result<&std::ffi::CStr, std::ffi::FromBytesUntilNulError>) -> String {
    name.map_or_else(|_| "(unterminated name)".to_string(), |n| n.to_string_lossy().into_owned())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_device_and_its_driver_are_named_once_each() {
        let cases = [
            (
                "llvmpipe (LLVM 15.0.6, 256 bits)",
                "llvmpipe Mesa 22.3.6 (LLVM 15.0.6)",
                "llvmpipe (LLVM 15.0.6, 256 bits) · Mesa 22.3.6",
            ),
            ("SwiftShader Device (Subzero)", "SwiftShader driver 5.0.0", "SwiftShader Device (Subzero) · driver 5.0.0"),
            // Chromium's SwiftShader reports no version: its driver is named whole.
            ("SwiftShader Device (Subzero)", "SwiftShader driver", "SwiftShader Device (Subzero) · SwiftShader driver"),
            ("NVIDIA GeForce RTX 3080", "NVIDIA 535.54.03", "NVIDIA GeForce RTX 3080 · 535.54.03"),
            ("Imaginary GPU 9000", "imaginary 1.2.3", "Imaginary GPU 9000 · imaginary 1.2.3"),
            (
                "AMD Radeon (RADV NAVI21)",
                "radv Mesa 23.0 (RADV NAVI21) (LLVM 15)",
                "AMD Radeon (RADV NAVI21) · radv Mesa 23.0 (LLVM 15)",
            ),
            ("Some GPU", "  ", "Some GPU"),
        ];
        for (name, driver, want) in cases {
            assert_eq!(device_label(name, driver), want, "{name} / {driver}");
        }
    }

    #[test]
    fn required_validation_without_sync_validation_is_an_error_not_a_downgrade() {
        let plan = |v, present, features| layer_plan(v, present, features).map_err(|e| e.to_string());
        assert_eq!(plan(Validation::Off, false, false), Ok(LayerPlan { layer: false, sync_validation: false }));
        assert_eq!(plan(Validation::Off, true, true), Ok(LayerPlan { layer: false, sync_validation: false }));
        assert_eq!(plan(Validation::Required, true, true), Ok(LayerPlan { layer: true, sync_validation: true }));
        let no_layer = plan(Validation::Required, false, false).unwrap_err();
        assert_eq!(no_layer, "validation was required but VK_LAYER_KHRONOS_validation is not installed");
        let no_sync = plan(Validation::Required, true, false).unwrap_err();
        assert!(no_sync.contains("synchronization validation cannot be enabled"), "{no_sync}");
    }

    /// A device as `enumerate` would make it, with no handle behind it.
    fn candidate(index: usize, name: &str, device_type: vk::PhysicalDeviceType, driver: &KnownDriver) -> Candidate {
        Candidate {
            handle: vk::PhysicalDevice::null(),
            info: DeviceInfo {
                index,
                name: name.into(),
                device_type: format!("{device_type:?}"),
                driver_name: driver.title.into(),
                driver_info: String::new(),
                driver_key: driver.key.into(),
                api_version: "1.3.0".into(),
                max_image_dimension_2d: 16384,
            },
            api: vk::API_VERSION_1_3,
            device_type,
            driver_id: driver.id,
            graphics_family: Some(0),
            non_coherent_atom_size: 64,
        }
    }

    #[test]
    fn lavapipe_is_the_default_whatever_else_is_installed_and_drivers_are_chosen_by_name() {
        use vk::PhysicalDeviceType as T;
        const NVIDIA: KnownDriver = KnownDriver {
            key: "nvidia",
            aliases: &[],
            title: "NVIDIA",
            id: vk::DriverId::NVIDIA_PROPRIETARY,
            manifests: &[],
            found_by_loader: true,
        };
        // As the loader lists them with SwiftShader added: SwiftShader first.
        let devices = [
            candidate(0, "SwiftShader Device (Subzero)", T::CPU, &drivers::SWIFTSHADER),
            candidate(1, "GeForce RTX 3060", T::DISCRETE_GPU, &NVIDIA),
            candidate(2, "llvmpipe (LLVM 15.0.6, 256 bits)", T::CPU, &drivers::LAVAPIPE),
        ];
        let chosen = |choice: &DeviceChoice| choose_device(&devices, choice).map(|d| d.info.index);
        assert_eq!(chosen(&DeviceChoice::default()).unwrap(), 2);
        for (text, index) in [("swiftshader", 0), ("SwiftShader", 0), ("llvmpipe", 2), ("lavapipe", 2), ("1", 1)] {
            assert_eq!(chosen(&DeviceChoice::parse(text)).unwrap(), index, "--device {text}");
        }
        assert_eq!(chosen(&DeviceChoice::parse("geforce")).unwrap(), 1, "a name fragment");
        assert_eq!(chosen(&DeviceChoice::parse("nvidia")).unwrap(), 1, "a driver key");
        // Without lavapipe, another CPU device comes before a GPU.
        assert_eq!(choose_device(&devices[..2], &DeviceChoice::default()).unwrap().info.index, 0);
        assert_eq!(choose_device(&devices[1..2], &DeviceChoice::default()).unwrap().info.index, 1);
        let e = choose_device(&devices[1..], &DeviceChoice::parse("swiftshader")).err().unwrap().to_string();
        assert!(e.starts_with("no SwiftShader device (swiftshader): "), "{e}");
        assert!(e.ends_with("available: 1: \"GeForce RTX 3060\", 2: \"llvmpipe (LLVM 15.0.6, 256 bits)\""), "{e}");
    }

    #[test]
    fn the_depth_format_is_the_best_the_device_supports() {
        let ctx = Context::headless(&ContextOptions::default()).expect("lavapipe");
        assert!(DEPTH_FORMATS.contains(&ctx.depth_format));
        // lavapipe supports the preferred one.
        assert_eq!(ctx.depth_format, vk::Format::D32_SFLOAT);
        assert!(!ctx.validation_active(), "the library's default loads no layer");
        assert!(ctx.reads_in_place(), "a CPU device reads frames in place");
    }

    #[test]
    fn a_validation_error_is_counted_with_its_message() {
        let ctx = Context::headless(&ContextOptions { validation: Validation::Required, ..Default::default() })
            .expect("lavapipe and the validation layer");
        assert!(ctx.validation_active());
        assert_eq!(ctx.take_validation_errors().0, 0, "a clean device setup reports nothing");
        // VUID-VkBufferCreateInfo-size-00912: size must be greater than 0.
        let info = vk::BufferCreateInfo::default().size(0).usage(vk::BufferUsageFlags::UNIFORM_BUFFER);
        // SAFETY: a zero size breaks a valid-usage rule, which is the point: the layer
        // reports it before the call reaches the driver, and lavapipe, like any
        // driver, only records the size of a buffer without memory. `ctx.device` is
        // alive and `info` lives across the call.
        if let Ok(buffer) = unsafe { ctx.device.create_buffer(&info, None) } {
            // SAFETY: the buffer was just created on `ctx.device`, has no memory and
            // was never used by a command.
            unsafe { ctx.device.destroy_buffer(buffer, None) };
        }
        let (count, messages) = ctx.take_validation_errors();
        assert!(count >= 1, "the layer reported {count} errors");
        assert!(messages[0].contains("VUID-VkBufferCreateInfo-size-00912"), "{messages:?}");
        assert_eq!(ctx.take_validation_errors().0, 0, "taking the errors resets the count");
    }
}
