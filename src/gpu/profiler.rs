//! GPU time per kernel entry from timestamp queries written around each dispatch, where the
//! adapter has `TIMESTAMP_QUERY_INSIDE_PASSES` (lavapipe and NVIDIA's Vulkan driver do). Off
//! unless switched on: timestamps cost time themselves, so `sable bench` times the step without
//! them and profiles extra steps.

use super::context::GpuContext;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;
use wgpu::{Buffer, ComputePass, QuerySet};

/// Dispatches per window (two queries each).
const DISPATCHES: u32 = wgpu::QUERY_SET_MAX_QUERIES / 2;

pub struct Profiler {
    set: QuerySet,
    resolved: Buffer,
    staging: Buffer,
    enabled: AtomicBool,
    /// The label of each timed dispatch in this window, and the dispatches that did not fit.
    window: Mutex<(Vec<String>, u64)>,
    period_ns: f64,
}

impl Profiler {
    /// A profiler for the device, or none where it cannot time inside passes.
    pub fn new(ctx: &GpuContext) -> Option<Self> {
        let needed = wgpu::Features::TIMESTAMP_QUERY | wgpu::Features::TIMESTAMP_QUERY_INSIDE_PASSES;
        if !ctx.features.contains(needed) {
            return None;
        }
        let bytes = 2 * DISPATCHES as u64 * wgpu::QUERY_SIZE as u64;
        let buffer = |label, usage| ctx.device.create_buffer(&wgpu::BufferDescriptor { label: Some(label), size: bytes, usage, mapped_at_creation: false });
        Some(Self {
            set: ctx.device.create_query_set(&wgpu::QuerySetDescriptor { label: Some("profiler"), ty: wgpu::QueryType::Timestamp, count: 2 * DISPATCHES }),
            resolved: buffer("profiler resolve", wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC),
            staging: buffer("profiler staging", wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST),
            enabled: AtomicBool::new(false),
            window: Mutex::new((vec![], 0)),
            period_ns: ctx.queue.get_timestamp_period() as f64,
        })
    }

    pub fn set_enabled(&self, on: bool) {
        self.enabled.store(on, Ordering::Relaxed);
    }

    /// Runs `dispatch` in `pass`, timed under `label` when profiling is on and the window has room.
    pub fn time(&self, pass: &mut ComputePass, label: impl FnOnce() -> String, dispatch: impl FnOnce(&mut ComputePass)) {
        if !self.enabled.load(Ordering::Relaxed) {
            return dispatch(pass);
        }
        let mut w = self.window.lock().expect("the profiler's window");
        let k = w.0.len() as u32;
        if k == DISPATCHES {
            w.1 += 1;
            drop(w);
            return dispatch(pass);
        }
        w.0.push(label());
        drop(w);
        pass.write_timestamp(&self.set, 2 * k);
        dispatch(pass);
        pass.write_timestamp(&self.set, 2 * k + 1);
    }

    /// The window's GPU time per label (ms, summed, in first-seen order) and the dispatches left
    /// untimed; the window starts afresh. Call once the timed work was submitted.
    pub fn take(&self, ctx: &GpuContext) -> Result<(Vec<(String, f64)>, u64), super::context::GpuError> {
        let (labels, dropped) = std::mem::take(&mut *self.window.lock().expect("the profiler's window"));
        if labels.is_empty() {
            return Ok((vec![], dropped));
        }
        let queries = 2 * labels.len() as u32;
        let bytes = queries as u64 * wgpu::QUERY_SIZE as u64;
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        enc.resolve_query_set(&self.set, 0..queries, &self.resolved, 0);
        enc.copy_buffer_to_buffer(&self.resolved, 0, &self.staging, 0, bytes);
        ctx.queue.submit([enc.finish()]);
        let (tx, rx) = std::sync::mpsc::channel();
        self.staging.map_async(wgpu::MapMode::Read, ..bytes, move |r| {
            let _ = tx.send(r);
        });
        ctx.device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| super::context::GpuError::Runtime(e.to_string()))?;
        rx.recv()
            .map_err(|e| super::context::GpuError::Runtime(e.to_string()))?
            .map_err(|e| super::context::GpuError::Runtime(e.to_string()))?;
        let ticks: Vec<u64> =
            bytemuck::cast_slice(&self.staging.get_mapped_range(..bytes).map_err(|e| super::context::GpuError::Runtime(format!("{e:?}")))?).to_vec();
        self.staging.unmap();
        let mut totals: Vec<(String, f64)> = vec![];
        for (label, t) in labels.into_iter().zip(ticks.chunks(2)) {
            let ms = t[1].saturating_sub(t[0]) as f64 * self.period_ns * 1e-6;
            match totals.iter_mut().find(|(l, _)| *l == label) {
                Some(entry) => entry.1 += ms,
                None => totals.push((label, ms)),
            }
        }
        Ok((totals, dropped))
    }
}
