//! Where MinD's tensors live: burn's `flex` CPU backend, any GPU through burn's wgpu backend,
//! NVIDIA GPUs through burn's CUDA backend, or the CPU through burn's LibTorch backend (PyTorch's
//! own kernels; the last two are cargo features, off by default).

use std::fmt;
use std::panic::{self, AssertUnwindSafe};
use std::str::FromStr;

use burn::tensor::{Device, Tensor};
use serde::{Deserialize, Serialize};

use crate::model::MindError;

/// The `--device` of `run`, `serve`, `train` and `bench policy`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MindDevice {
    /// burn's `flex` backend on the CPU (the default; every committed result is from it).
    #[default]
    Cpu,
    /// burn's wgpu backend: Vulkan, Metal or DX12, on the adapter wgpu prefers (a discrete GPU
    /// first); `CUBECL_WGPU_DEFAULT_DEVICE` (`DiscreteGpu(1)`, `Cpu`, ...) picks another.
    Wgpu,
    /// burn's CUDA backend on GPU 0 (build with `--features cuda`).
    Cuda,
    /// burn's LibTorch backend on the CPU: PyTorch's kernels (oneDNN convolutions) under burn's
    /// autodiff (build with `--features tch` against PyTorch 2.9.0).
    LibTorch,
}

pub const DEVICES: [&str; 4] = ["cpu", "wgpu", "cuda", "libtorch"];

impl MindDevice {
    pub fn name(self) -> &'static str {
        match self {
            MindDevice::Cpu => "cpu",
            MindDevice::Wgpu => "wgpu",
            MindDevice::Cuda => "cuda",
            MindDevice::LibTorch => "libtorch",
        }
    }

    /// burn's device for inference (`.autodiff()` on it to train). GPU devices are opened here
    /// and tried with one small tensor, so that a machine without the GPU gets an error naming the
    /// device instead of a panic inside burn at the first operation.
    pub fn open(self) -> Result<Device, MindError> {
        let device = match self {
            MindDevice::Cpu => return Ok(Device::flex()),
            MindDevice::Wgpu => wgpu_device()?,
            MindDevice::Cuda => cuda_device()?,
            MindDevice::LibTorch => libtorch_device()?,
        };
        probe(&device).map_err(|message| {
            MindError::Device(format!(
                "--device {}: the device did not start ({message}); run on --device cpu, or check the \
                 GPU driver{}",
                self.name(),
                if self == MindDevice::Wgpu {
                    " (Vulkan, Metal or DX12; Mesa's lavapipe serves on a machine without a GPU)"
                } else {
                    ""
                }
            ))
        })?;
        Ok(device)
    }
}

/// The device in words, for reports: the CPU's thread count, or the GPU as its runtime names it
/// (`llvmpipe (LLVM 15.0.6, 256 bits)`, `NVIDIA H100 PCIe`) and what its kernels compile for.
pub fn describe(device: &Device) -> String {
    #[cfg(any(feature = "wgpu", feature = "cuda"))]
    if let Some(identity) = device.identity() {
        return format!("{} ({})", identity.name, identity.fingerprint);
    }
    if *device == Device::flex() {
        return format!("the CPU, burn flex on {} threads", cpu_threads());
    }
    #[cfg(feature = "tch")]
    #[allow(deprecated)] // See libtorch_device.
    if *device == Device::libtorch() {
        return format!(
            "the CPU, burn LibTorch (PyTorch {}) on {} threads",
            TORCH_VERSION,
            tch::get_num_threads()
        );
    }
    format!("{device:?}")
}

/// The threads burn's CPU backend computes on: rayon's pool, `RAYON_NUM_THREADS` or every core.
pub fn cpu_threads() -> usize {
    std::env::var("RAYON_NUM_THREADS")
        .ok()
        .and_then(|v| v.parse().ok())
        .filter(|n: &usize| *n > 0)
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
}

#[cfg(feature = "wgpu")]
fn wgpu_device() -> Result<Device, MindError> {
    Ok(Device::wgpu(burn::tensor::DeviceKind::DefaultDevice))
}

#[cfg(not(feature = "wgpu"))]
fn wgpu_device() -> Result<Device, MindError> {
    Err(not_compiled("wgpu", "wgpu"))
}

#[cfg(feature = "cuda")]
fn cuda_device() -> Result<Device, MindError> {
    Ok(Device::cuda(0))
}

#[cfg(not(feature = "cuda"))]
fn cuda_device() -> Result<Device, MindError> {
    Err(not_compiled("cuda", "cuda"))
}

/// The PyTorch whose C++ library `--features tch` builds against (tch 0.22's).
#[cfg(feature = "tch")]
const TORCH_VERSION: &str = "2.9.0";

// burn 0.22 deprecates its LibTorch backend in favour of its CubeCL ones; it is still the one
// that computes with PyTorch's own CPU kernels (oneDNN convolutions), which is why it is here.
#[cfg(feature = "tch")]
#[allow(deprecated)]
fn libtorch_device() -> Result<Device, MindError> {
    Ok(Device::libtorch())
}

#[cfg(not(feature = "tch"))]
fn libtorch_device() -> Result<Device, MindError> {
    Err(not_compiled("libtorch", "tch"))
}

#[allow(dead_code)] // Unused when every backend is compiled in.
fn not_compiled(device: &str, feature: &str) -> MindError {
    MindError::Device(format!(
        "--device {device}: this harness was built without it; rebuild with `cargo build --release \
         -p harness --features {feature}`{}",
        if feature == "tch" {
            " in a Python environment with PyTorch 2.9.0 and LIBTORCH_USE_PYTORCH=1 (the README's \
             \"Devices\")"
        } else {
            ""
        }
    ))
}

/// One upload and read-back; burn's GPU runtimes panic when no adapter or driver is found.
fn probe(device: &Device) -> Result<(), String> {
    let hook = panic::take_hook();
    panic::set_hook(Box::new(|_| {}));
    let result = panic::catch_unwind(AssertUnwindSafe(|| {
        let x = Tensor::<1>::from_floats([1.0, 2.0], device);
        (x * 2.0).sum().into_scalar::<f32>()
    }));
    panic::set_hook(hook);
    match result {
        Ok(6.0) => Ok(()),
        Ok(v) => Err(format!("1*2 + 2*2 came back as {v}")),
        Err(payload) => Err(payload
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_else(|| "the backend panicked".into())),
    }
}

impl fmt::Display for MindDevice {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for MindDevice {
    type Err = String;

    fn from_str(s: &str) -> Result<MindDevice, String> {
        match s {
            "cpu" => Ok(MindDevice::Cpu),
            "wgpu" => Ok(MindDevice::Wgpu),
            "cuda" => Ok(MindDevice::Cuda),
            "libtorch" => Ok(MindDevice::LibTorch),
            other => Err(format!(
                "unknown device {other:?}; expected one of {}",
                DEVICES.join(", ")
            )),
        }
    }
}
