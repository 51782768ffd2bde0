//! A `VkPipelineCache` kept between runs: pipelines compile faster when the driver has seen
//! them before. The cache is read from, and written back to, the user's cache directory
//! (`$XDG_CACHE_HOME/tessera`, else `~/.cache/tessera`; `%LOCALAPPDATA%\tessera` on Windows),
//! in a file named after the device's `pipelineCacheUUID`, so another driver or GPU never
//! reads it. `TESSERA_PIPELINE_CACHE=off` disables the file (the cache still works in memory).
//!
//! The file's header is checked against the device (its vendor, device and UUID) before its
//! data reaches the driver; a file that does not match is ignored with a warning, and a
//! cache that cannot be written is only a warning: the cache speeds things up, it never
//! decides whether tessera runs.

use super::error::{Check, VkResult};
use ash::vk;
use std::path::PathBuf;

/// The environment variable that turns the cache file off (`off` or `0`).
pub const ENV: &str = "TESSERA_PIPELINE_CACHE";

/// Bytes of `VkPipelineCacheHeaderVersionOne`.
const HEADER_BYTES: usize = 32;

/// The device's cache, and where it is saved.
pub struct PipelineCache {
    pub raw: vk::PipelineCache,
    file: Option<PathBuf>,
}

/// What identifies the driver a cache is valid for.
#[derive(Clone, Copy)]
pub struct CacheKey {
    pub vendor_id: u32,
    pub device_id: u32,
    pub uuid: [u8; vk::UUID_SIZE],
}

impl CacheKey {
    pub fn of(properties: &vk::PhysicalDeviceProperties) -> Self {
        Self {
            vendor_id: properties.vendor_id,
            device_id: properties.device_id,
            uuid: properties.pipeline_cache_uuid,
        }
    }

    fn file_name(&self) -> String {
        let hex: String = self.uuid.iter().map(|b| format!("{b:02x}")).collect();
        format!("pipelines-{hex}.bin")
    }

    /// Whether `data` starts with the header a cache of this driver has.
    fn matches(&self, data: &[u8]) -> bool {
        let u32_at =
            |i: usize| u32::from_le_bytes([data[i], data[i + 1], data[i + 2], data[i + 3]]);
        data.len() >= HEADER_BYTES
            && u32_at(0) as usize == HEADER_BYTES
            && u32_at(4) == vk::PipelineCacheHeaderVersion::ONE.as_raw() as u32
            && u32_at(8) == self.vendor_id
            && u32_at(12) == self.device_id
            && data[16..32] == self.uuid
    }
}

/// The directory the cache file lives in, or `None` when it is off or there is no home.
fn cache_dir() -> Option<PathBuf> {
    if matches!(std::env::var(ENV).as_deref(), Ok("off") | Ok("0")) {
        return None;
    }
    let base = std::env::var_os("XDG_CACHE_HOME")
        .filter(|d| !d.is_empty())
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("LOCALAPPDATA").map(PathBuf::from))
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache")))?;
    Some(base.join("tessera"))
}

impl PipelineCache {
    /// Creates the cache, seeded from the file of a previous run when there is a matching one.
    pub fn load(raw_device: &ash::Device, key: CacheKey) -> VkResult<Self> {
        let file = cache_dir().map(|dir| dir.join(key.file_name()));
        let initial = file
            .as_ref()
            .and_then(|path| std::fs::read(path).ok())
            .filter(|data| {
                let ok = key.matches(data);
                if !ok {
                    log::warn!("pipeline cache: ignoring a file that is not for this device");
                }
                ok
            })
            .unwrap_or_default();
        let info = vk::PipelineCacheCreateInfo::default().initial_data(&initial);
        // SAFETY: `initial` is empty or data whose header names this very driver and device
        // (checked above), which is what vkCreatePipelineCache accepts; it outlives the call.
        let raw = unsafe { raw_device.create_pipeline_cache(&info, None) }
            .check("vkCreatePipelineCache")?;
        Ok(Self { raw, file })
    }

    /// Writes the cache to its file (through a temporary file and a rename, so a reader never
    /// sees half of it) and destroys it.
    ///
    /// # Safety
    /// `raw_device` is the device the cache was created from, and no pipeline is being created
    /// with the cache now (the device is being torn down).
    pub unsafe fn save_and_destroy(self, raw_device: &ash::Device) {
        // SAFETY: the caller's contract: the cache is live and used by no other call.
        let data = unsafe { raw_device.get_pipeline_cache_data(self.raw) };
        // SAFETY: as above; nothing uses the cache after this.
        unsafe { raw_device.destroy_pipeline_cache(self.raw, None) };
        let (Some(path), Ok(data)) = (self.file, data) else {
            return;
        };
        let write = || -> std::io::Result<()> {
            let dir = path
                .parent()
                .expect("the file is inside the cache directory");
            std::fs::create_dir_all(dir)?;
            let temp = path.with_extension(format!("tmp{}", std::process::id()));
            std::fs::write(&temp, &data)?;
            std::fs::rename(&temp, &path).inspect_err(|_| {
                let _ = std::fs::remove_file(&temp);
            })
        };
        if let Err(err) = write() {
            log::info!("pipeline cache: cannot write {}: {err}", path.display());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_a_header_for_this_driver_matches() {
        let key = CacheKey {
            vendor_id: 0x10005,
            device_id: 7,
            uuid: [3; vk::UUID_SIZE],
        };
        let mut data = Vec::new();
        data.extend_from_slice(&32u32.to_le_bytes());
        data.extend_from_slice(&1u32.to_le_bytes());
        data.extend_from_slice(&0x10005u32.to_le_bytes());
        data.extend_from_slice(&7u32.to_le_bytes());
        data.extend_from_slice(&[3; 16]);
        data.extend_from_slice(b"driver data");
        assert!(key.matches(&data));
        assert!(!key.matches(&data[..31]), "a short file");
        let mut other_uuid = data.clone();
        other_uuid[20] = 4;
        assert!(!key.matches(&other_uuid), "another driver build");
        let mut other_device = data.clone();
        other_device[12] = 8;
        assert!(!key.matches(&other_device), "another GPU");
        assert!(key.file_name().starts_with("pipelines-0303"));
    }
}
