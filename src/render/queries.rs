//! What a frame cost on the GPU: a timestamp pair around the frame's passes and, where the
//! device has `pipelineStatisticsQuery`, the number of primitives of the scene pass that
//! reached the clipper (after tessellation, so it counts what the GPU path generated). The
//! statistics end with the scene pass: the passes after it (a shader resolve's one triangle,
//! the HUD's quads) are the frame's cost but not the scene's primitives.
//!
//! Recorded only where something shows them: `OffscreenRenderer::measure_frames` (the
//! benchmarks, `render --hud`) and frames with a HUD in the presenter. Other frames write no
//! query, so a plain render or a viewer without its HUD pays nothing for them.

use crate::vk::error::Check;
use crate::vk::query::QueryPool;
use crate::vk::{Device, VkResult};
use ash::vk;
use std::sync::Arc;
use std::time::Duration;

/// Measurements of one frame.
#[derive(Clone, Copy, Debug)]
pub struct FrameReport {
    /// CPU time from the start of recording to the return of `vkQueueSubmit2`.
    pub cpu_record_submit: Duration,
    /// GPU time of the frame's passes (the scene's, and the HUD's when drawn), where the
    /// queue has timestamps.
    pub gpu_time_ms: Option<f64>,
    /// Primitives that reached clipping, where pipeline statistics are supported.
    pub primitives: Option<u64>,
}

/// The query pools a frame writes; each only where the device supports it.
pub struct FrameQueries {
    timestamps: Option<QueryPool>,
    statistics: Option<QueryPool>,
    timestamp_period_ns: f64,
}

impl FrameQueries {
    pub fn new(device: &Arc<Device>) -> VkResult<Self> {
        let timestamps = if device.limits.timestamp_compute_and_graphics == vk::TRUE {
            Some(QueryPool::timestamps(device, "frame timestamps", 2)?)
        } else {
            None
        };
        let statistics = if device.features.pipeline_statistics_query {
            Some(QueryPool::statistics(
                device,
                "frame statistics",
                vk::QueryPipelineStatisticFlags::CLIPPING_INVOCATIONS,
            )?)
        } else {
            None
        };
        Ok(Self {
            timestamps,
            statistics,
            timestamp_period_ns: f64::from(device.limits.timestamp_period),
        })
    }

    /// Timestamps only, named `name`: for a frame loop, which reads the GPU time of each
    /// frame (`read_gpu_time_ms`) but not its primitive count.
    pub fn timestamps_only(device: &Arc<Device>, name: &str) -> VkResult<Self> {
        let timestamps = if device.limits.timestamp_compute_and_graphics == vk::TRUE {
            Some(QueryPool::timestamps(device, name, 2)?)
        } else {
            None
        };
        Ok(Self {
            timestamps,
            statistics: None,
            timestamp_period_ns: f64::from(device.limits.timestamp_period),
        })
    }

    /// The GPU time of the frame just waited for, read into the stack: frame loops call this
    /// every frame and must not allocate. `None` without timestamps.
    ///
    /// # Safety
    /// A submission that reset and wrote both timestamps has finished (its fence was waited
    /// on): otherwise the wait for the results never returns.
    pub unsafe fn read_gpu_time_ms(&self, device: &Device) -> VkResult<Option<f64>> {
        let Some(pool) = &self.timestamps else {
            return Ok(None);
        };
        let mut ticks = [[0u64; 1]; 2];
        // SAFETY: `ticks` holds the pool's two 64-bit results; the caller's contract says both
        // were written, so WAIT returns at once.
        unsafe {
            device.raw.get_query_pool_results(
                pool.raw,
                0,
                &mut ticks,
                vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
            )
        }
        .check("vkGetQueryPoolResults")?;
        let elapsed = ticks[1][0].wrapping_sub(ticks[0][0]) as f64;
        Ok(Some(elapsed * self.timestamp_period_ns * 1e-6))
    }

    /// Queries must be reset before each use; recorded outside any render pass.
    ///
    /// # Safety
    /// `cmd` is a command buffer of the pools' device in the recording state, outside a
    /// rendering pass; the pools stay alive until `cmd` has finished executing.
    pub unsafe fn record_reset(&self, cmd: vk::CommandBuffer) {
        for pool in self.timestamps.iter().chain(&self.statistics) {
            // SAFETY: the caller's contract.
            unsafe { pool.record_reset(cmd) };
        }
    }

    /// Before the pass: the start timestamp once all earlier work is done, and the statistics.
    ///
    /// # Safety
    /// `cmd` is a command buffer of `device` in the recording state, outside a rendering pass, after `record_reset`; the pools stay alive
    /// until `cmd` has finished executing.
    pub unsafe fn record_begin(&self, device: &Device, cmd: vk::CommandBuffer) {
        // SAFETY: the caller's contract; `record_reset` came first in the same buffer, and the
        // statistics query is begun once per reset.
        unsafe {
            if let Some(pool) = &self.timestamps {
                device.raw.cmd_write_timestamp2(
                    cmd,
                    vk::PipelineStageFlags2::TOP_OF_PIPE,
                    pool.raw,
                    0,
                );
            }
            if let Some(pool) = &self.statistics {
                device
                    .raw
                    .cmd_begin_query(cmd, pool.raw, 0, vk::QueryControlFlags::empty());
            }
        }
    }

    /// After the scene pass, before any pass that draws something else: the end of the
    /// statistics.
    ///
    /// # Safety
    /// `cmd` is a command buffer of `device` in the recording state, outside a rendering pass,
    /// after `record_begin`; the pools stay alive until `cmd` has finished executing.
    pub unsafe fn record_scene_end(&self, device: &Device, cmd: vk::CommandBuffer) {
        // SAFETY: the caller's contract; the statistics query was begun by `record_begin`.
        unsafe {
            if let Some(pool) = &self.statistics {
                device.raw.cmd_end_query(cmd, pool.raw, 0);
            }
        }
    }

    /// After the frame's last pass: the end timestamp once every stage has finished.
    ///
    /// # Safety
    /// `cmd` is a command buffer of `device` in the recording state, outside a rendering pass,
    /// after `record_scene_end`; the pools stay alive until `cmd` has finished executing.
    pub unsafe fn record_end(&self, device: &Device, cmd: vk::CommandBuffer) {
        // SAFETY: the caller's contract.
        unsafe {
            if let Some(pool) = &self.timestamps {
                device.raw.cmd_write_timestamp2(
                    cmd,
                    vk::PipelineStageFlags2::BOTTOM_OF_PIPE,
                    pool.raw,
                    1,
                );
            }
        }
    }

    /// Reads the results of the frame just waited for.
    pub fn read(&self, _device: &Device) -> VkResult<(Option<f64>, Option<u64>)> {
        let gpu_time_ms = match &self.timestamps {
            Some(pool) => {
                let ticks = pool.results::<1>()?;
                let elapsed = ticks[1][0].wrapping_sub(ticks[0][0]) as f64;
                Some(elapsed * self.timestamp_period_ns * 1e-6)
            }
            None => None,
        };
        let primitives = match &self.statistics {
            Some(pool) => Some(pool.results::<1>()?[0][0]),
            None => None,
        };
        Ok((gpu_time_ms, primitives))
    }
}
