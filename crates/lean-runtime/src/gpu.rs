//! Device set-up for headless use: `WGPU_BACKEND` and `WGPU_ADAPTER_NAME` are honoured, a real
//! GPU is preferred, a software adapter (lavapipe) is the fallback, and the adapter is
//! reported with every result.

use crate::{Error, Result};

/// For a headless program without a Wayland session: keep Mesa's device-select layer (an
/// implicit Vulkan layer) from probing for a Wayland display while it enumerates devices,
/// which makes libwayland print `error: XDG_RUNTIME_DIR is invalid or not set` twice on a
/// run that succeeds. It sets `NODEVICE_SELECT=1` where neither `WAYLAND_DISPLAY` nor
/// `XDG_RUNTIME_DIR` is set and the variable is not set already; the layer only picks the
/// display's GPU, which a headless program has no use for.
///
/// # Safety
///
/// It changes the process environment: call it at the start of `main`, before any other
/// thread exists (the rule of [`std::env::set_var`]).
pub unsafe fn quiet_headless_device_probe() {
    let unset = |k: &str| std::env::var_os(k).is_none();
    if unset("WAYLAND_DISPLAY") && unset("XDG_RUNTIME_DIR") && unset("NODEVICE_SELECT") {
        // SAFETY: the caller guarantees no other thread reads or writes the environment.
        unsafe { std::env::set_var("NODEVICE_SELECT", "1") };
    }
}

/// A device, its queue, and what it can do.
pub struct Gpu {
    pub adapter: wgpu::Adapter,
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
    /// GPU timestamps are available (per-pass timings).
    pub timestamps: bool,
    /// 32-bit float textures can be sampled with filtering (the G-buffer surface target is
    /// RGBA32F when this holds, RGBA16F otherwise).
    pub float32_filterable: bool,
    /// BC1-7 textures can be sampled (materials upload block-compressed bakes as they are;
    /// without it they are decoded on the CPU first).
    pub block_compression: bool,
}

impl Gpu {
    /// Pick an adapter (env first, then high performance, then any) and open a device.
    pub fn new() -> Result<Self> {
        pollster::block_on(Self::new_async())
    }

    async fn new_async() -> Result<Self> {
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        Self::from_instance(&instance, None).await
    }

    /// Open a device on `instance`, compatible with `surface` when one is given (windows).
    pub async fn from_instance(
        instance: &wgpu::Instance,
        surface: Option<&wgpu::Surface<'_>>,
    ) -> Result<Self> {
        // WGPU_ADAPTER_NAME first; then a real GPU (high performance, unless WGPU_POWER_PREF
        // says otherwise); then any adapter, software ones included.
        let power_preference =
            wgpu::PowerPreference::from_env().unwrap_or(wgpu::PowerPreference::HighPerformance);
        let adapter = match wgpu::util::initialize_adapter_from_env(instance, surface).await {
            Ok(a) => a,
            Err(_) => match instance.request_adapter(&wgpu::RequestAdapterOptions { power_preference, compatible_surface: surface, force_fallback_adapter: false, ..Default::default() }).await {
                Ok(a) => a,
                Err(_) => instance
                    .request_adapter(&wgpu::RequestAdapterOptions { force_fallback_adapter: true, compatible_surface: surface, ..Default::default() })
                    .await
                    .map_err(|e| Error::NoAdapter(format!("{e} (install a Vulkan driver, e.g. apt-get install mesa-vulkan-drivers libvulkan1)")))?,
            },
        };
        let info = adapter.get_info();
        let available = adapter.features();
        let mut features = wgpu::Features::empty();
        for f in [
            wgpu::Features::TIMESTAMP_QUERY,
            wgpu::Features::FLOAT32_FILTERABLE,
            wgpu::Features::TEXTURE_COMPRESSION_BC,
        ] {
            if available.contains(f) {
                features |= f;
            }
        }
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("leansss"),
                required_features: features,
                required_limits: wgpu::Limits::default().using_resolution(adapter.limits()),
                ..Default::default()
            })
            .await
            .map_err(|e| Error::Gpu(format!("request_device on {}: {e}", info.name)))?;
        Ok(Self {
            adapter,
            device,
            queue,
            timestamps: features.contains(wgpu::Features::TIMESTAMP_QUERY),
            float32_filterable: features.contains(wgpu::Features::FLOAT32_FILTERABLE),
            block_compression: features.contains(wgpu::Features::TEXTURE_COMPRESSION_BC),
            info,
        })
    }

    /// "name (backend, device type)".
    pub fn describe(&self) -> String {
        format!(
            "{} ({:?}, {:?})",
            self.info.name, self.info.backend, self.info.device_type
        )
    }

    /// A uniform buffer holding `bytes`.
    pub fn uniform(&self, label: &str, bytes: &[u8]) -> wgpu::Buffer {
        use wgpu::util::DeviceExt;
        self.device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: bytes,
                usage: wgpu::BufferUsages::UNIFORM,
            })
    }

    /// A bind group of `layout` holding each `(binding, resource)`.
    pub fn bind_group(
        &self,
        label: &str,
        layout: &wgpu::BindGroupLayout,
        resources: &[(u32, wgpu::BindingResource<'_>)],
    ) -> wgpu::BindGroup {
        let entries: Vec<wgpu::BindGroupEntry<'_>> = resources
            .iter()
            .map(|(binding, resource)| wgpu::BindGroupEntry {
                binding: *binding,
                resource: resource.clone(),
            })
            .collect();
        self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(label),
            layout,
            entries: &entries,
        })
    }

    /// Wait until all submitted work is done.
    pub fn wait(&self) {
        let _ = self.device.poll(wgpu::PollType::wait_indefinitely());
    }
}

/// The descriptor of a plain 2D texture: every texture of the runtime has this shape.
pub fn texture_2d<'a>(
    label: &'a str,
    width: u32,
    height: u32,
    levels: u32,
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
) -> wgpu::TextureDescriptor<'a> {
    wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
        mip_level_count: levels,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage,
        view_formats: &[],
    }
}
