//! The headless wgpu adapter and device. `SABLE_ADAPTER=software` picks a CPU adapter (lavapipe),
//! `gpu` a hardware one, unset or `auto` the first hardware adapter, else the software one. The
//! device gets the adapter's real limits, so large packings fit. (`--backend auto` with
//! `SABLE_ADAPTER` unset asks for hardware only: a software adapter is slower than the CPU path.)

use std::sync::{Arc, Mutex};
use wgpu::{Adapter, Backends, Device, DeviceType, Instance, InstanceDescriptor, Queue};

#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    #[error("no GPU adapter found{0}")]
    NoAdapter(String),
    #[error("GPU device request failed: {0}")]
    Device(String),
    #[error("SABLE_ADAPTER must be auto, gpu or software, got '{0}'")]
    BadPreference(String),
    #[error("SABLE_CPU_STAGES must name stages among pairs, walls and integrate (comma-separated), got '{0}'")]
    BadStages(String),
    #[error("the scene needs {needed} bytes in one GPU buffer ({what}, N = {n}); the adapter allows {limit}")]
    TooLarge { what: String, n: usize, needed: u64, limit: u64 },
    #[error("not on the GPU path yet: {0}")]
    Unsupported(String),
    #[error("GPU error: {0}")]
    Runtime(String),
    /// The device reported an error (out of memory, validation) or was lost.
    #[error("the GPU failed: {0}")]
    Failed(String),
}

pub struct GpuContext {
    pub device: Device,
    pub queue: Queue,
    pub info: wgpu::AdapterInfo,
    pub limits: wgpu::Limits,
    pub features: wgpu::Features,
    /// Timestamps around dispatches, where the adapter has them (off until switched on).
    pub profiler: Option<std::sync::Arc<super::profiler::Profiler>>,
    /// The first error the device reported or its loss, kept for [`GpuContext::check`] (wgpu
    /// would panic on it otherwise).
    fault: Arc<Mutex<Option<String>>>,
}

fn instance() -> Instance {
    let mut desc = InstanceDescriptor::new_without_display_handle();
    desc.backends = Backends::VULKAN | Backends::METAL | Backends::DX12;
    Instance::new(desc)
}

fn is_software(a: &Adapter) -> bool {
    a.get_info().device_type == DeviceType::Cpu
}

/// Every adapter wgpu sees, for `sable info`.
pub fn adapters() -> Vec<wgpu::AdapterInfo> {
    pollster::block_on(instance().enumerate_adapters(Backends::all())).iter().map(|a| a.get_info()).collect()
}

impl GpuContext {
    /// An error if the device has reported one or was lost since it was made.
    pub fn check(&self) -> Result<(), GpuError> {
        match self.fault.lock().ok().and_then(|f| f.clone()) {
            Some(what) => Err(GpuError::Failed(what)),
            None => Ok(()),
        }
    }

    /// An adapter chosen by `SABLE_ADAPTER` and its device.
    pub fn new() -> Result<Self, GpuError> {
        Self::with_preference(&std::env::var("SABLE_ADAPTER").unwrap_or_else(|_| "auto".into()))
    }

    /// An adapter chosen by `preference` (auto, gpu or software) and its device.
    pub fn with_preference(preference: &str) -> Result<Self, GpuError> {
        let adapters = pollster::block_on(instance().enumerate_adapters(Backends::VULKAN | Backends::METAL | Backends::DX12));
        let pick = match preference {
            "auto" => adapters.iter().find(|a| !is_software(a)).or_else(|| adapters.iter().find(|a| is_software(a))),
            "gpu" => adapters.iter().find(|a| !is_software(a)),
            "software" => adapters.iter().find(|a| is_software(a)),
            other => return Err(GpuError::BadPreference(other.into())),
        };
        let adapter = pick.ok_or_else(|| {
            GpuError::NoAdapter(if adapters.is_empty() {
                String::from(" (is a Vulkan driver installed? e.g. mesa-vulkan-drivers)")
            } else {
                format!(" matching SABLE_ADAPTER={preference}")
            })
        })?;
        let limits = adapter.limits();
        let features = adapter.features() & (wgpu::Features::TIMESTAMP_QUERY | wgpu::Features::TIMESTAMP_QUERY_INSIDE_PASSES);
        let desc = wgpu::DeviceDescriptor {
            label: Some("sable"),
            required_features: features,
            required_limits: limits.clone(),
            ..Default::default()
        };
        let (device, queue) =
            pollster::block_on(adapter.request_device(&desc)).map_err(|e| GpuError::Device(e.to_string()))?;
        let fault = Arc::new(Mutex::new(None::<String>));
        let keep = |fault: &Arc<Mutex<Option<String>>>, what: String| {
            if let Ok(mut f) = fault.lock() {
                f.get_or_insert(what);
            }
        };
        let f = fault.clone();
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            let what = match &e {
                wgpu::Error::OutOfMemory { .. } => format!("out of GPU memory ({e})"),
                _ => e.to_string(),
            };
            keep(&f, what)
        }));
        let f = fault.clone();
        device.set_device_lost_callback(move |reason, message| keep(&f, format!("device lost ({reason:?}): {message}")));
        let mut ctx = Self { device, queue, info: adapter.get_info(), limits, features, profiler: None, fault };
        ctx.profiler = super::profiler::Profiler::new(&ctx).map(std::sync::Arc::new);
        Ok(ctx)
    }

    /// "name (type, backend)".
    pub fn describe(&self) -> String {
        format!("{} ({:?}, {:?})", self.info.name, self.info.device_type, self.info.backend)
    }
}
