//! Adapter choice and the device: which adapter runs the kernel, the
//! device and queue, and the health checks that turn a lost device, a
//! validation error or a timeout into a typed [`GpuError`].

use std::sync::{Arc, Mutex};
use std::time::Duration;

use serde::Serialize;

use super::error::GpuError;

/// The adapter in use, as reported by the driver.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AdapterSummary {
    pub name: String,
    pub driver: String,
    pub driver_info: String,
    pub backend: String,
    pub device_type: String,
}

impl AdapterSummary {
    fn from_info(info: &wgpu::AdapterInfo) -> AdapterSummary {
        AdapterSummary {
            name: info.name.clone(),
            driver: info.driver.clone(),
            driver_info: info.driver_info.clone(),
            backend: format!("{:?}", info.backend).to_lowercase(),
            device_type: format!("{:?}", info.device_type),
        }
    }

    /// A summary for an evaluator that has no graphics adapter (a CPU
    /// backend, or a test's own evaluator), named `name`.
    #[cfg(test)]
    pub(crate) fn without_adapter(name: &str) -> AdapterSummary {
        AdapterSummary {
            name: name.to_string(),
            driver: "none".to_string(),
            driver_info: String::new(),
            backend: "none".to_string(),
            device_type: "Cpu".to_string(),
        }
    }

    /// True for a software adapter (lavapipe / llvmpipe and the like).
    pub(crate) fn is_cpu(&self) -> bool {
        self.device_type == "Cpu"
    }
}

/// Preference order of adapter types: a real GPU beats a CPU adapter.
fn device_type_rank(t: wgpu::DeviceType) -> u32 {
    match t {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Other => 3,
        wgpu::DeviceType::Cpu => 4,
    }
}

/// The device, its queue and what the driver reported about them.
pub(super) struct Device {
    _instance: wgpu::Instance,
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub adapter: AdapterSummary,
    pub limits: wgpu::Limits,
    lost: Arc<Mutex<Option<String>>>,
    errors: Arc<Mutex<Vec<String>>>,
}

impl Device {
    pub(crate) fn open() -> Result<Device, GpuError> {
        // Without WGPU_BACKEND: the primary backends (Vulkan, Metal, DX12);
        // the GL backend has no use for compute here and its probing is noisy.
        let backends = wgpu::Backends::from_env().unwrap_or(wgpu::Backends::PRIMARY);
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
        desc.backends = backends;
        let instance = wgpu::Instance::new(desc);
        let adapters = pollster::block_on(instance.enumerate_adapters(backends));
        let wanted = std::env::var("WGPU_ADAPTER_NAME")
            .ok()
            .map(|s| s.to_lowercase())
            .filter(|s| !s.is_empty());
        let names: Vec<String> = adapters.iter().map(|a| a.get_info().name).collect();
        let mut candidates: Vec<wgpu::Adapter> = adapters
            .into_iter()
            .filter(|a| {
                wanted
                    .as_ref()
                    .is_none_or(|w| a.get_info().name.to_lowercase().contains(w))
            })
            .collect();
        candidates.sort_by_key(|a| device_type_rank(a.get_info().device_type));
        let adapter = candidates.into_iter().next().ok_or_else(|| {
            let mut why = String::new();
            if let Some(w) = &wanted {
                why.push_str(&format!(" matching WGPU_ADAPTER_NAME='{w}'"));
            }
            if let Ok(b) = std::env::var("WGPU_BACKEND") {
                why.push_str(&format!(" on WGPU_BACKEND='{b}'"));
            }
            why.push_str(&format!(
                " (adapters seen: {}); install a Vulkan driver, e.g. mesa-vulkan-drivers for the lavapipe software adapter",
                if names.is_empty() { "none".to_string() } else { names.join(", ") }
            ));
            GpuError::NoAdapter(why)
        })?;
        let info = adapter.get_info();
        let summary = AdapterSummary::from_info(&info);
        let limits = adapter.limits();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("isdlab device"),
            required_features: wgpu::Features::empty(),
            required_limits: limits.clone(),
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        }))
        .map_err(|e| GpuError::RequestDevice {
            adapter: summary.name.clone(),
            message: e.to_string(),
        })?;

        let lost = Arc::new(Mutex::new(None));
        {
            let lost = lost.clone();
            device.set_device_lost_callback(move |reason, message| {
                if let Ok(mut l) = lost.lock() {
                    *l = Some(format!("{reason:?}: {message}"));
                }
            });
        }
        let errors = Arc::new(Mutex::new(Vec::new()));
        {
            let errors = errors.clone();
            device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
                if let Ok(mut v) = errors.lock() {
                    v.push(e.to_string());
                }
            }));
        }
        Ok(Device {
            _instance: instance,
            device,
            queue,
            adapter: summary,
            limits,
            lost,
            errors,
        })
    }

    /// Destroys the device: every later call is [`GpuError::DeviceLost`].
    #[cfg(test)]
    pub(crate) fn destroy(&self) {
        self.device.destroy();
        if let Ok(mut l) = self.lost.lock() {
            if l.is_none() {
                *l = Some("the device was destroyed".into());
            }
        }
    }

    pub(crate) fn check_health(&self) -> Result<(), GpuError> {
        if let Some(msg) = self.lost.lock().ok().and_then(|l| l.clone()) {
            return Err(GpuError::DeviceLost(msg));
        }
        if let Ok(mut errs) = self.errors.lock() {
            if !errs.is_empty() {
                let msg = errs.join("; ");
                errs.clear();
                return Err(GpuError::Validation(msg));
            }
        }
        Ok(())
    }

    /// Waits for a submission, at most `timeout`.
    pub(crate) fn wait(
        &self,
        index: wgpu::SubmissionIndex,
        timeout: Duration,
    ) -> Result<(), GpuError> {
        match self.device.poll(wgpu::PollType::Wait {
            submission_index: Some(index),
            timeout: Some(timeout),
        }) {
            Ok(_) => self.check_health(),
            Err(wgpu::PollError::Timeout) => {
                self.check_health()?;
                Err(GpuError::Timeout {
                    timeout_s: timeout.as_secs_f64(),
                })
            }
            Err(e) => {
                self.check_health()?;
                Err(GpuError::Validation(e.to_string()))
            }
        }
    }
}
