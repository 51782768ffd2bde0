//! Query pools: GPU timestamps and pipeline statistics, read back after the frame's fence.

use super::device::Device;
use super::error::{Check, VkResult};
use ash::vk;
use std::sync::Arc;

/// A `VkQueryPool` of one type.
pub struct QueryPool {
    pub raw: vk::QueryPool,
    pub count: u32,
    device: Arc<Device>,
}

impl QueryPool {
    /// `count` timestamp queries.
    pub fn timestamps(device: &Arc<Device>, name: &str, count: u32) -> VkResult<Self> {
        Self::new(
            device,
            name,
            vk::QueryType::TIMESTAMP,
            count,
            vk::QueryPipelineStatisticFlags::empty(),
        )
    }

    /// One pipeline-statistics query counting `statistics` (needs `pipelineStatisticsQuery`).
    pub fn statistics(
        device: &Arc<Device>,
        name: &str,
        statistics: vk::QueryPipelineStatisticFlags,
    ) -> VkResult<Self> {
        Self::new(
            device,
            name,
            vk::QueryType::PIPELINE_STATISTICS,
            1,
            statistics,
        )
    }

    fn new(
        device: &Arc<Device>,
        name: &str,
        ty: vk::QueryType,
        count: u32,
        statistics: vk::QueryPipelineStatisticFlags,
    ) -> VkResult<Self> {
        let info = vk::QueryPoolCreateInfo::default()
            .query_type(ty)
            .query_count(count)
            .pipeline_statistics(statistics);
        // SAFETY: statistics are only asked for through `statistics`, whose callers check the
        // device's `pipelineStatisticsQuery`.
        let raw =
            unsafe { device.raw.create_query_pool(&info, None) }.check("vkCreateQueryPool")?;
        // SAFETY: just created on this thread.
        unsafe { device.name(raw, name) };
        Ok(Self {
            raw,
            count,
            device: Arc::clone(device),
        })
    }

    /// Records the reset every query needs before it is written again.
    ///
    /// # Safety
    /// `cmd` is a command buffer of this pool's device in the recording state, outside a
    /// rendering pass, and the pool stays alive until `cmd` has finished executing.
    pub unsafe fn record_reset(&self, cmd: vk::CommandBuffer) {
        // SAFETY: the caller's contract; the range is the whole pool.
        unsafe {
            self.device
                .raw
                .cmd_reset_query_pool(cmd, self.raw, 0, self.count)
        };
    }

    /// Reads `N` 64-bit results per query, waiting for them (call after the frame's fence).
    pub fn results<const N: usize>(&self) -> VkResult<Vec<[u64; N]>> {
        let mut data = vec![[0u64; N]; self.count as usize];
        // SAFETY: `data` holds `count` results of N u64s, matching TYPE_64 and the stride ash
        // derives from the element type. With WAIT the call blocks until every query has been
        // written; a query never written after its reset would block forever, so callers read
        // only after the frame that resets and writes all of them has finished.
        unsafe {
            self.device.raw.get_query_pool_results(
                self.raw,
                0,
                &mut data,
                vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
            )
        }
        .check("vkGetQueryPoolResults")?;
        Ok(data)
    }
}

impl Drop for QueryPool {
    fn drop(&mut self) {
        // SAFETY: owners drop the pool after the last frame that used it has finished.
        unsafe { self.device.raw.destroy_query_pool(self.raw, None) };
    }
}
