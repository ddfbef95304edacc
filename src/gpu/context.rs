//! Getting to a device: the loader, the instance, the validation layer and its debug messenger,
//! choosing a physical device, the logical device and its queue, and the memory allocator.
//!
//! Owns: `VkInstance`, `VkDebugUtilsMessengerEXT`, `VkDevice` (and its one graphics `VkQueue`),
//! and gpu-allocator's `Allocator`, which owns every `VkDeviceMemory`. For a window
//! ([`Context::with_window`]) also the window's `VkSurfaceKHR`: it is made right after the
//! instance, because the device is then chosen for being able to present to it.
//!
//! Vulkan is loaded at run time (`ash::Entry::load`), so a machine without a loader gets a
//! sentence, not a link error. Validation (`VK_LAYER_KHRONOS_validation`, with synchronization
//! validation) counts every WARNING and ERROR message into [`Context::messages`]; tests assert it
//! stays zero through teardown, where a leaked object shows as `VUID-vkDestroyDevice-device-00378`.
//! Headless contexts enable no window-system extension at all: surfaces are an instance
//! extension (`VK_KHR_surface` + the platform's, from `ash_window`) and swapchains a device
//! extension (`VK_KHR_swapchain`), both asked for only when a window is.

use std::ffi::{c_void, CStr};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

use ash::vk;
use gpu_allocator::vulkan::{Allocator, AllocatorCreateDesc};
use gpu_allocator::{AllocationSizes, AllocatorDebugSettings};
use raw_window_handle::{HasDisplayHandle, HasWindowHandle, RawDisplayHandle, RawWindowHandle};

use super::{Error, MustDestroy, Result, VkResultExt};

const VALIDATION_LAYER: &CStr = c"VK_LAYER_KHRONOS_validation";

/// One physical device as `vkskin devices` shows it.
#[derive(Clone, Debug)]
pub struct DeviceInfo {
    /// Position in the loader's enumeration order; what `--device INDEX` means.
    pub index: usize,
    /// The driver's name for it (`deviceName`).
    pub name: String,
    /// Discrete, integrated, virtual or CPU.
    pub device_type: vk::PhysicalDeviceType,
    /// (major, minor, patch) of the device's Vulkan version.
    pub api_version: (u32, u32, u32),
    /// The `geometryShader` feature (geometry-shader normals).
    pub geometry_shader: bool,
    /// `VK_EXT_transform_feedback` with its `transformFeedback` feature (GPU capture).
    pub transform_feedback: bool,
    /// `vertexPipelineStoresAndAtomics` (GPU capture on the derivative-normal path).
    pub vertex_stores: bool,
    /// `maxStorageBufferRange`: the most bytes one storage-buffer binding may see. The joint
    /// palette is one such binding, so it bounds the joints a skeleton may have on the GPU
    /// paths ([`DeviceInfo::max_joints`]).
    pub max_storage_buffer_range: u64,
    /// Why vkskin cannot use it, if it cannot.
    pub problem: Option<String>,
}

impl DeviceInfo {
    /// "discrete", "integrated", "virtual", "cpu" or "other".
    pub fn type_name(&self) -> &'static str {
        match self.device_type {
            vk::PhysicalDeviceType::DISCRETE_GPU => "discrete",
            vk::PhysicalDeviceType::INTEGRATED_GPU => "integrated",
            vk::PhysicalDeviceType::VIRTUAL_GPU => "virtual",
            vk::PhysicalDeviceType::CPU => "cpu",
            _ => "other",
        }
    }

    /// The most joints a skeleton may have on this device's GPU paths in `mode`: what one
    /// frame's palette may hold (`maxStorageBufferRange` over 64 bytes a matrix, 32 a dual
    /// quaternion: [`crate::skin::SkinPalette::joint_bytes`]), and for the blended modes no
    /// more than their 16-bit joint indices name (65,536: [`crate::mesh::blend::BlendVertex`]).
    /// The vertex-shader and the compute paths read the same palette, so they share it.
    pub fn max_joints(&self, mode: crate::mesh::blend::BlendMode) -> u64 {
        use crate::mesh::blend::BlendMode;
        let palette =
            self.max_storage_buffer_range / crate::skin::SkinPalette::joint_bytes(mode) as u64;
        match mode {
            BlendMode::Rigid => palette,
            BlendMode::Linear | BlendMode::DualQuat => palette.min(u16::MAX as u64 + 1),
        }
    }

    /// The automatic choice prefers discrete, then integrated, then virtual, then CPU devices.
    fn rank(&self) -> u32 {
        match self.device_type {
            vk::PhysicalDeviceType::DISCRETE_GPU => 0,
            vk::PhysicalDeviceType::INTEGRATED_GPU => 1,
            vk::PhysicalDeviceType::VIRTUAL_GPU => 2,
            vk::PhysicalDeviceType::CPU => 3,
            _ => 4,
        }
    }
}

/// Optional device features that vkskin enabled because the device has them.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Features {
    pub geometry_shader: bool,
    pub transform_feedback: bool,
    pub vertex_stores: bool,
    /// `wideLines`: lines wider than one pixel (the bones overlay).
    pub wide_lines: bool,
    /// `independentBlend`: a second colour attachment with its own write mask (the motion
    /// vectors' velocity target, `gpu::motion`).
    pub independent_blend: bool,
    /// The graphics queue can write timestamps (`timestampValidBits > 0`).
    pub timestamps: bool,
    /// `maxTransformFeedbackBufferSize` (0 without transform feedback).
    pub max_xfb_buffer_size: u64,
}

/// The instance, the device and the allocator. Built by [`Context::new`], torn down by
/// [`Context::destroy`]; a context dropped without it is reported (an error in the log, never a panic).
///
/// Fields are read through accessors: they hold the invariants teardown relies on (the
/// allocator before the device, the device before the instance). `device` and `allocator`
/// are still public fields because `src/bench.rs` borrows both at once; new code should use
/// [`Context::device`] and [`Context::device_and_allocator`].
pub struct Context {
    pub(crate) entry: ash::Entry,
    pub(crate) instance: ash::Instance,
    debug: Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
    messages: Arc<AtomicUsize>,
    pub(crate) physical_device: vk::PhysicalDevice,
    pub(crate) info: DeviceInfo,
    pub(crate) limits: vk::PhysicalDeviceLimits,
    pub(crate) features: Features,
    /// The logical device; the context owns it and destroys it last.
    pub device: ash::Device,
    pub(crate) queue_family: u32,
    pub(crate) queue: vk::Queue,
    /// The window's surface and `VK_KHR_surface`'s instance functions ([`Context::with_window`]).
    pub(crate) surface: Option<(ash::khr::surface::Instance, vk::SurfaceKHR)>,
    /// gpu-allocator's allocator for the device's memory; every buffer and image comes from it.
    pub allocator: Allocator,
    guard: MustDestroy,
}

impl Context {
    /// The instance.
    pub fn instance(&self) -> &ash::Instance {
        &self.instance
    }

    /// The chosen physical device.
    pub fn physical_device(&self) -> vk::PhysicalDevice {
        self.physical_device
    }

    /// The chosen device as `vkskin devices` describes it.
    pub fn info(&self) -> &DeviceInfo {
        &self.info
    }

    /// The physical device's limits.
    pub fn limits(&self) -> &vk::PhysicalDeviceLimits {
        &self.limits
    }

    /// The logical device.
    pub fn device(&self) -> &ash::Device {
        &self.device
    }

    /// The device and the allocator at once (most buffer calls need both).
    pub fn device_and_allocator(&mut self) -> (&ash::Device, &mut Allocator) {
        (&self.device, &mut self.allocator)
    }

    /// The graphics queue and its family.
    pub fn queue(&self) -> (vk::Queue, u32) {
        (self.queue, self.queue_family)
    }
}

/// Loads the Vulkan loader library.
fn load_entry() -> Result<ash::Entry> {
    // SAFETY: loading the system's libvulkan runs its initialisers; that is what it is for.
    unsafe { ash::Entry::load() }.map_err(|e| Error::NoLoader(e.to_string()))
}

/// The loader answers ERROR_INCOMPATIBLE_DRIVER when it finds no driver at all: say so plainly.
fn instance_or_no_driver(result: ash::prelude::VkResult<ash::Instance>) -> Result<ash::Instance> {
    match result {
        Err(vk::Result::ERROR_INCOMPATIBLE_DRIVER) => Err(Error::NoDevice(
            " (the Vulkan loader found no driver)".into(),
        )),
        other => other.vk("vkCreateInstance"),
    }
}

fn app_info() -> vk::ApplicationInfo<'static> {
    vk::ApplicationInfo::default()
        .application_name(c"vkskin")
        .engine_name(c"vkskin")
        .api_version(vk::API_VERSION_1_3)
}

/// Lists every physical device, usable or not, for `vkskin devices`.
pub fn list_devices() -> Result<Vec<DeviceInfo>> {
    let entry = load_entry()?;
    let app = app_info();
    let (extensions, flags) = portability(&entry);
    let create_info = vk::InstanceCreateInfo::default()
        .application_info(&app)
        .enabled_extension_names(&extensions)
        .flags(flags);
    // SAFETY: a plain instance with no layers; destroyed below.
    let instance = instance_or_no_driver(unsafe { entry.create_instance(&create_info, None) })?;
    let result = describe_all(&instance);
    // SAFETY: nothing was created from the instance.
    unsafe { instance.destroy_instance(None) };
    result.map(|all| all.into_iter().map(|(_, info)| info).collect())
}

/// `VK_KHR_portability_enumeration`, where the loader has it, so MoltenVK devices are listed.
fn portability(entry: &ash::Entry) -> (Vec<*const i8>, vk::InstanceCreateFlags) {
    let has = instance_extension_available(entry, None, ash::khr::portability_enumeration::NAME);
    if has {
        (
            vec![ash::khr::portability_enumeration::NAME.as_ptr()],
            vk::InstanceCreateFlags::ENUMERATE_PORTABILITY_KHR,
        )
    } else {
        (Vec::new(), vk::InstanceCreateFlags::empty())
    }
}

fn instance_extension_available(entry: &ash::Entry, layer: Option<&CStr>, name: &CStr) -> bool {
    // SAFETY: a query with no object arguments.
    let props = unsafe { entry.enumerate_instance_extension_properties(layer) };
    props
        .unwrap_or_default()
        .iter()
        .any(|p| p.extension_name_as_c_str() == Ok(name))
}

fn describe_all(instance: &ash::Instance) -> Result<Vec<(vk::PhysicalDevice, DeviceInfo)>> {
    // SAFETY: a query on a live instance.
    let devices =
        unsafe { instance.enumerate_physical_devices() }.vk("vkEnumeratePhysicalDevices")?;
    devices
        .into_iter()
        .enumerate()
        .map(|(index, pd)| Ok((pd, describe(instance, pd, index)?)))
        .collect()
}

fn device_has_extension(instance: &ash::Instance, pd: vk::PhysicalDevice, name: &CStr) -> bool {
    // SAFETY: a query on a physical device of a live instance.
    let props = unsafe { instance.enumerate_device_extension_properties(pd) };
    props
        .unwrap_or_default()
        .iter()
        .any(|p| p.extension_name_as_c_str() == Ok(name))
}

fn describe(instance: &ash::Instance, pd: vk::PhysicalDevice, index: usize) -> Result<DeviceInfo> {
    // SAFETY: queries on a physical device of a live instance.
    let props = unsafe { instance.get_physical_device_properties(pd) };
    let name = props
        .device_name_as_c_str()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|_| format!("device {index}"));
    let v = props.api_version;
    let api_version = (
        vk::api_version_major(v),
        vk::api_version_minor(v),
        vk::api_version_patch(v),
    );
    let has_xfb_ext = device_has_extension(instance, pd, ash::ext::transform_feedback::NAME);

    let mut xfb = vk::PhysicalDeviceTransformFeedbackFeaturesEXT::default();
    let mut v13 = vk::PhysicalDeviceVulkan13Features::default();
    let mut features = vk::PhysicalDeviceFeatures2::default().push_next(&mut v13);
    if has_xfb_ext {
        features = features.push_next(&mut xfb);
    }
    let is_1_3 = v >= vk::API_VERSION_1_3;
    if is_1_3 {
        // SAFETY: the chain holds only structs the device's version (and extensions) define.
        unsafe { instance.get_physical_device_features2(pd, &mut features) };
    } else {
        // SAFETY: Vulkan 1.0 query.
        features.features = unsafe { instance.get_physical_device_features(pd) };
    }
    let core = features.features;
    // SAFETY: as above.
    let queues = unsafe { instance.get_physical_device_queue_family_properties(pd) };
    let has_graphics = queues
        .iter()
        .any(|q| q.queue_flags.contains(vk::QueueFlags::GRAPHICS));

    let problem = if !is_1_3 {
        Some(format!(
            "it offers Vulkan {}.{}, and vkskin needs 1.3 (dynamic rendering, synchronization2)",
            api_version.0, api_version.1
        ))
    } else if !has_graphics {
        Some("it has no graphics queue".into())
    } else if v13.dynamic_rendering == vk::FALSE || v13.synchronization2 == vk::FALSE {
        Some("it lacks dynamicRendering or synchronization2".into())
    } else {
        None
    };
    Ok(DeviceInfo {
        index,
        name,
        device_type: props.device_type,
        api_version,
        geometry_shader: core.geometry_shader == vk::TRUE,
        transform_feedback: has_xfb_ext && xfb.transform_feedback == vk::TRUE,
        vertex_stores: core.vertex_pipeline_stores_and_atomics == vk::TRUE,
        max_storage_buffer_range: props.limits.max_storage_buffer_range as u64,
        problem,
    })
}

/// Picks a device: `selector` is an index into [`list_devices`]'s order or a case-insensitive
/// substring of the name; without one, the best usable device (discrete, integrated, CPU).
fn choose(
    instance: &ash::Instance,
    selector: Option<&str>,
    surface: Option<&Surface>,
) -> Result<(vk::PhysicalDevice, DeviceInfo)> {
    let mut all = describe_all(instance)?;
    if let Some(surface) = surface {
        for (pd, info) in &mut all {
            if info.problem.is_none() && graphics_family(instance, *pd, Some(surface)).is_none() {
                info.problem = Some(
                    if device_has_extension(instance, *pd, ash::khr::swapchain::NAME) {
                        "no graphics queue of it can present to this window".into()
                    } else {
                        "it lacks VK_KHR_swapchain, so it cannot present to a window".into()
                    },
                );
            }
        }
    }
    if let Some(sel) = selector {
        let found = match sel.trim().parse::<usize>() {
            Ok(i) => all.get(i),
            Err(_) => {
                let needle = sel.to_lowercase();
                all.iter()
                    .find(|(_, d)| d.name.to_lowercase().contains(&needle))
            }
        };
        let Some((pd, info)) = found.cloned() else {
            let available = all
                .iter()
                .map(|(_, d)| format!("{}: {}", d.index, d.name))
                .collect::<Vec<_>>()
                .join(", ");
            return Err(Error::DeviceNotFound {
                selector: crate::input::escaped(sel),
                available: if available.is_empty() {
                    "none".into()
                } else {
                    available
                },
            });
        };
        if let Some(reason) = &info.problem {
            return Err(Error::DeviceUnsuitable {
                device: info.name.clone(),
                reason: reason.clone(),
            });
        }
        return Ok((pd, info));
    }
    let infos: Vec<DeviceInfo> = all.iter().map(|(_, d)| d.clone()).collect();
    match automatic_choice(&infos) {
        Some(i) => Ok(all[i].clone()),
        None => {
            let why: Vec<String> = all
                .iter()
                .map(|(_, d)| format!("{}: {}", d.name, d.problem.as_deref().unwrap_or("")))
                .collect();
            Err(Error::NoDevice(if why.is_empty() {
                String::new()
            } else {
                format!(" ({})", why.join("; "))
            }))
        }
    }
}

/// A window's surface while the device is chosen.
struct Surface<'a> {
    loader: &'a ash::khr::surface::Instance,
    surface: vk::SurfaceKHR,
}

/// The first queue family with graphics and, for a window, presentation to its surface (and the
/// device must then have `VK_KHR_swapchain`).
fn graphics_family(
    instance: &ash::Instance,
    pd: vk::PhysicalDevice,
    surface: Option<&Surface>,
) -> Option<u32> {
    if surface.is_some() && !device_has_extension(instance, pd, ash::khr::swapchain::NAME) {
        return None;
    }
    // SAFETY: a query on a physical device of a live instance.
    let queues = unsafe { instance.get_physical_device_queue_family_properties(pd) };
    (0..queues.len() as u32).find(|&family| {
        queues[family as usize]
            .queue_flags
            .contains(vk::QueueFlags::GRAPHICS)
            && surface.is_none_or(|s| {
                // SAFETY: the surface and the physical device come from the same instance.
                unsafe {
                    s.loader
                        .get_physical_device_surface_support(pd, family, s.surface)
                }
                .unwrap_or(false)
            })
    })
}

/// The index of the device chosen without `--device`: the best usable one, discrete before
/// integrated before virtual before CPU, earlier in the list on a tie.
pub fn automatic_choice(devices: &[DeviceInfo]) -> Option<usize> {
    devices
        .iter()
        .filter(|d| d.problem.is_none())
        .min_by_key(|d| (d.rank(), d.index))
        .map(|d| d.index)
}

/// Counts and logs validation messages. `user_data` is the `AtomicUsize` inside
/// [`Context::messages`]'s `Arc`, which outlives the instance.
unsafe extern "system" fn on_message(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    _types: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    user_data: *mut c_void,
) -> vk::Bool32 {
    let counted = vk::DebugUtilsMessageSeverityFlagsEXT::WARNING
        | vk::DebugUtilsMessageSeverityFlagsEXT::ERROR;
    if !severity.intersects(counted) {
        return vk::FALSE; // INFO and VERBOSE: the loader's chatter
    }
    if !user_data.is_null() {
        // SAFETY: user_data is Arc::as_ptr of the context's counter, alive until after
        // vkDestroyInstance (see Context::destroy).
        unsafe { &*(user_data as *const AtomicUsize) }.fetch_add(1, Ordering::SeqCst);
    }
    // SAFETY: the layer passes a valid callback-data struct for the duration of the call.
    let (id, text) = match unsafe { data.as_ref() } {
        // SAFETY: the struct's message pointers are null or NUL-terminated strings the layer
        // keeps alive for the call, which is what the `_as_c_str` readers need.
        Some(d) => unsafe {
            (
                d.message_id_name_as_c_str()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_default(),
                d.message_as_c_str()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_default(),
            )
        },
        None => (String::new(), String::new()),
    };
    if severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::ERROR) {
        log::error!(target: "vulkan", "{id}: {text}");
    } else {
        log::warn!(target: "vulkan", "{id}: {text}");
    }
    vk::FALSE
}

impl Context {
    /// Loader → instance (+ validation) → physical device → device + queue → allocator.
    ///
    /// `device`: `--device INDEX|NAME`. `validation`: request `VK_LAYER_KHRONOS_validation`;
    /// when the layer is not installed this logs a warning and carries on without it
    /// ([`Context::validation_active`] says which happened).
    pub fn new(device: Option<&str>, validation: bool) -> Result<Context> {
        Self::create(device, validation, None)
    }

    /// [`Context::new`] for a window: the instance also gets the surface extensions of the
    /// window's platform (`ash_window::enumerate_required_extensions`), the window's
    /// `VkSurfaceKHR` is made right after the instance, only devices with a queue that can
    /// present to it are chosen, and the device gets `VK_KHR_swapchain`. The context owns the
    /// surface (`Context::surface`) and destroys it before the instance.
    ///
    /// # Safety
    /// The window must outlive the context: destroy the context before dropping the window.
    pub unsafe fn with_window(
        device: Option<&str>,
        validation: bool,
        window: &(impl HasDisplayHandle + HasWindowHandle),
    ) -> Result<Context> {
        let handle_error = |e: raw_window_handle::HandleError| {
            Error::Usage(format!("the window has no usable native handle: {e}"))
        };
        let display = window.display_handle().map_err(handle_error)?.as_raw();
        let window = window.window_handle().map_err(handle_error)?.as_raw();
        Self::create(device, validation, Some((display, window)))
    }

    fn create(
        device: Option<&str>,
        validation: bool,
        window: Option<(RawDisplayHandle, RawWindowHandle)>,
    ) -> Result<Context> {
        let entry = load_entry()?;

        // Instance, with the validation layer and its messenger when asked for.
        let layer_present = validation && {
            // SAFETY: a query with no object arguments.
            let layers = unsafe { entry.enumerate_instance_layer_properties() };
            layers
                .unwrap_or_default()
                .iter()
                .any(|l| l.layer_name_as_c_str() == Ok(VALIDATION_LAYER))
        };
        if validation && !layer_present {
            log::warn!(
                "validation was requested but VK_LAYER_KHRONOS_validation is not installed \
                 (Debian/Ubuntu: vulkan-validationlayers; scripts/deps.sh); running without it"
            );
        }
        let messages = Arc::new(AtomicUsize::new(0));
        let (mut extensions, flags) = portability(&entry);
        let mut layers = Vec::new();
        let has_features_ext = layer_present
            && instance_extension_available(
                &entry,
                Some(VALIDATION_LAYER),
                ash::ext::validation_features::NAME,
            );
        if layer_present && !has_features_ext {
            log::warn!(
                "the validation layer lacks VK_EXT_validation_features: synchronization \
                 validation is off (install a newer vulkan-validationlayers)"
            );
        }
        if let Some((display, _)) = window {
            // VK_KHR_surface and the platform's surface extension (xlib, xcb, wayland, win32...).
            let needed = ash_window::enumerate_required_extensions(display)
                .vk("ash_window::enumerate_required_extensions")?;
            extensions.extend_from_slice(needed);
        }
        if layer_present {
            layers.push(VALIDATION_LAYER.as_ptr());
            extensions.push(ash::ext::debug_utils::NAME.as_ptr());
            if has_features_ext {
                extensions.push(ash::ext::validation_features::NAME.as_ptr());
            }
        }
        let mut messenger_info = vk::DebugUtilsMessengerCreateInfoEXT::default()
            .message_severity(
                vk::DebugUtilsMessageSeverityFlagsEXT::WARNING
                    | vk::DebugUtilsMessageSeverityFlagsEXT::ERROR,
            )
            .message_type(
                vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                    | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                    | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
            )
            .pfn_user_callback(Some(on_message))
            .user_data(Arc::as_ptr(&messages) as *mut c_void);
        // Synchronization validation is off by default; it is what catches a missing barrier.
        let enabled_features = [vk::ValidationFeatureEnableEXT::SYNCHRONIZATION_VALIDATION];
        let mut validation_features =
            vk::ValidationFeaturesEXT::default().enabled_validation_features(&enabled_features);
        let app = app_info();
        let mut create_info = vk::InstanceCreateInfo::default()
            .application_info(&app)
            .enabled_layer_names(&layers)
            .enabled_extension_names(&extensions)
            .flags(flags);
        if layer_present {
            // push_next links in front: the messenger first, so messenger_info stays free of
            // the features struct and can be reused for vkCreateDebugUtilsMessengerEXT below.
            create_info = create_info.push_next(&mut messenger_info);
            if has_features_ext {
                create_info = create_info.push_next(&mut validation_features);
            }
        }
        // SAFETY: every pointer in create_info borrows locals that outlive the call.
        let instance = instance_or_no_driver(unsafe { entry.create_instance(&create_info, None) })?;

        let debug = if layer_present {
            let loader = ash::ext::debug_utils::Instance::new(&entry, &instance);
            messenger_info.p_next = std::ptr::null();
            // SAFETY: the messenger is destroyed before the instance in Context::destroy.
            let messenger = unsafe { loader.create_debug_utils_messenger(&messenger_info, None) }
                .vk("vkCreateDebugUtilsMessengerEXT");
            match messenger {
                Ok(m) => Some((loader, m)),
                Err(e) => {
                    // SAFETY: nothing else was created from the instance.
                    unsafe { instance.destroy_instance(None) };
                    return Err(e);
                }
            }
        } else {
            None
        };

        let surface = match window {
            None => Ok(None),
            Some((display, window)) => {
                let loader = ash::khr::surface::Instance::new(&entry, &instance);
                // SAFETY: the handles are the live window's (with_window's contract: it outlives
                // the context); the surface is destroyed before the instance.
                unsafe { ash_window::create_surface(&entry, &instance, display, window, None) }
                    .vk("vkCreate*SurfaceKHR")
                    .map(|s| Some((loader, s)))
            }
        };
        let destroy_surface = |surface: &Option<(ash::khr::surface::Instance, vk::SurfaceKHR)>| {
            if let Some((loader, s)) = surface {
                // SAFETY: no swapchain was made from it.
                unsafe { loader.destroy_surface(*s, None) };
            }
        };
        let parts = surface.and_then(|surface| {
            let chooser = surface.as_ref().map(|(loader, surface)| Surface {
                loader,
                surface: *surface,
            });
            match Self::create_device(&instance, device, chooser.as_ref()) {
                Ok(parts) => Ok((parts, surface)),
                Err(e) => {
                    destroy_surface(&surface);
                    Err(e)
                }
            }
        });
        let (mut ctx, surface) = match parts {
            Ok(parts) => parts,
            Err(e) => {
                // SAFETY: only the messenger was created from the instance.
                unsafe {
                    if let Some((loader, m)) = &debug {
                        loader.destroy_debug_utils_messenger(*m, None);
                    }
                    instance.destroy_instance(None);
                }
                return Err(e);
            }
        };
        // Leaks are logged (log::warn!) when the allocator is dropped: tests count them.
        let mut debug_settings = AllocatorDebugSettings::default();
        debug_settings.log_leaks_on_shutdown = true;
        let allocator = Allocator::new(&AllocatorCreateDesc {
            instance: instance.clone(),
            device: ctx.device.clone(),
            physical_device: ctx.physical_device,
            debug_settings,
            buffer_device_address: false,
            allocation_sizes: AllocationSizes::default(),
        });
        let allocator = match allocator {
            Ok(a) => a,
            Err(source) => {
                // SAFETY: nothing was created from the device yet.
                unsafe {
                    ctx.device.destroy_device(None);
                    destroy_surface(&surface);
                    if let Some((loader, m)) = &debug {
                        loader.destroy_debug_utils_messenger(*m, None);
                    }
                    instance.destroy_instance(None);
                }
                return Err(Error::Alloc {
                    what: "the allocator".into(),
                    source,
                });
            }
        };
        ctx.features.timestamps &= ctx.limits.timestamp_period > 0.0;
        Ok(Context {
            entry,
            instance,
            debug,
            messages,
            physical_device: ctx.physical_device,
            info: ctx.info,
            limits: ctx.limits,
            features: ctx.features,
            device: ctx.device,
            queue_family: ctx.queue_family,
            queue: ctx.queue,
            surface,
            allocator,
            guard: MustDestroy::new("Context"),
        })
    }

    fn create_device(
        instance: &ash::Instance,
        selector: Option<&str>,
        surface: Option<&Surface>,
    ) -> Result<DeviceParts> {
        let (physical_device, info) = choose(instance, selector, surface)?;
        // SAFETY: queries on a physical device of a live instance.
        let (props, queues, core) = unsafe {
            (
                instance.get_physical_device_properties(physical_device),
                instance.get_physical_device_queue_family_properties(physical_device),
                instance.get_physical_device_features(physical_device),
            )
        };
        let queue_family = graphics_family(instance, physical_device, surface)
            .expect("choose() only returns devices with a graphics (and present) queue");
        let features = Features {
            geometry_shader: info.geometry_shader,
            transform_feedback: info.transform_feedback,
            vertex_stores: info.vertex_stores,
            wide_lines: core.wide_lines == vk::TRUE,
            independent_blend: core.independent_blend == vk::TRUE,
            timestamps: queues[queue_family as usize].timestamp_valid_bits > 0,
            max_xfb_buffer_size: 0,
        };
        let mut features = features;
        if features.transform_feedback {
            let mut xfb_props = vk::PhysicalDeviceTransformFeedbackPropertiesEXT::default();
            let mut props2 = vk::PhysicalDeviceProperties2::default().push_next(&mut xfb_props);
            // SAFETY: the device has VK_EXT_transform_feedback, so the struct is defined.
            unsafe { instance.get_physical_device_properties2(physical_device, &mut props2) };
            features.max_xfb_buffer_size = xfb_props.max_transform_feedback_buffer_size;
        }

        // Enable what we use, and the optional features the device has.
        let core_features = vk::PhysicalDeviceFeatures::default()
            .geometry_shader(features.geometry_shader)
            .vertex_pipeline_stores_and_atomics(features.vertex_stores)
            .wide_lines(features.wide_lines)
            .independent_blend(features.independent_blend)
            .full_draw_index_uint32(core.full_draw_index_uint32 == vk::TRUE);
        // maintenance4: glslang's Vulkan 1.3 SPIR-V gives compute shaders (the crowd's
        // cull.comp) their workgroup size as LocalSizeId, which needs it; every Vulkan 1.3
        // device has it.
        let mut v13 = vk::PhysicalDeviceVulkan13Features::default()
            .dynamic_rendering(true)
            .synchronization2(true)
            .maintenance4(true);
        let mut xfb =
            vk::PhysicalDeviceTransformFeedbackFeaturesEXT::default().transform_feedback(true);
        let mut extensions = Vec::new();
        let priorities = [1.0];
        let queue_infos = [vk::DeviceQueueCreateInfo::default()
            .queue_family_index(queue_family)
            .queue_priorities(&priorities)];
        let mut create_info = vk::DeviceCreateInfo::default()
            .queue_create_infos(&queue_infos)
            .enabled_features(&core_features)
            .push_next(&mut v13);
        if features.transform_feedback {
            extensions.push(ash::ext::transform_feedback::NAME.as_ptr());
            create_info = create_info.push_next(&mut xfb);
        }
        if surface.is_some() {
            extensions.push(ash::khr::swapchain::NAME.as_ptr());
        }
        // MoltenVK: a portability-subset device must have the extension enabled.
        if device_has_extension(
            instance,
            physical_device,
            ash::khr::portability_subset::NAME,
        ) {
            extensions.push(ash::khr::portability_subset::NAME.as_ptr());
        }
        let create_info = create_info.enabled_extension_names(&extensions);
        // SAFETY: create_info borrows locals that outlive the call.
        let device = unsafe { instance.create_device(physical_device, &create_info, None) }
            .vk("vkCreateDevice")?;
        // SAFETY: the family was requested with one queue.
        let queue = unsafe { device.get_device_queue(queue_family, 0) };
        log::debug!(
            "using device {} `{}` ({}, Vulkan {}.{}.{})",
            info.index,
            info.name,
            info.type_name(),
            info.api_version.0,
            info.api_version.1,
            info.api_version.2
        );
        Ok(DeviceParts {
            physical_device,
            info,
            limits: props.limits,
            features,
            device,
            queue_family,
            queue,
        })
    }

    /// The number of validation WARNING and ERROR messages so far. The `Arc` stays readable
    /// after [`Context::destroy`], so a test can check the teardown too.
    pub fn messages(&self) -> Arc<AtomicUsize> {
        Arc::clone(&self.messages)
    }

    /// Whether the validation layer is actually loaded.
    pub fn validation_active(&self) -> bool {
        self.debug.is_some()
    }

    /// Waits for the device, then destroys in reverse creation order: the allocator (which frees
    /// its memory blocks, and logs leaks) before the device, the messenger before the instance.
    /// Everything made from the device must already be destroyed.
    pub fn destroy(self) {
        let Context {
            entry,
            instance,
            debug,
            messages,
            device,
            surface,
            allocator,
            guard,
            ..
        } = self;
        guard.defuse();
        // SAFETY: after the wait nothing is in flight; the caller destroyed every child object
        // (the swapchain made from the surface included).
        unsafe {
            let _ = device.device_wait_idle();
            drop(allocator);
            device.destroy_device(None);
            if let Some((loader, surface)) = surface {
                loader.destroy_surface(surface, None);
            }
            if let Some((loader, messenger)) = debug {
                loader.destroy_debug_utils_messenger(messenger, None);
            }
            instance.destroy_instance(None);
        }
        drop(messages); // only now: the callback's user_data pointed into it
        drop(entry); // unloads libvulkan, last
    }
}

/// What `create_device` hands back before the allocator exists.
struct DeviceParts {
    physical_device: vk::PhysicalDevice,
    info: DeviceInfo,
    limits: vk::PhysicalDeviceLimits,
    features: Features,
    device: ash::Device,
    queue_family: u32,
    queue: vk::Queue,
}
