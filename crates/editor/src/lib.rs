//! The warpgraph editor: opens, rewires and tunes graphs live on the GPU, with egui and
//! egui-snarl on the runtime's own wgpu device.

pub mod app;
pub mod display;
pub mod document;
pub mod graph_view;
pub mod inspector;

pub use app::EditorApp;

use std::sync::Arc;

use warpgraph_runtime::GpuContext;

/// Native window options that make eframe render with the runtime's device, so that node
/// outputs are shown as GPU textures without a read-back.
pub fn native_options(gpu: &Arc<GpuContext>) -> eframe::NativeOptions {
    eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_inner_size([1400.0, 900.0])
            .with_title("warpgraph")
            .with_drag_and_drop(true),
        wgpu_options: egui_wgpu::WgpuConfiguration {
            wgpu_setup: wgpu_setup(gpu),
            ..Default::default()
        },
        ..Default::default()
    }
}

/// egui-wgpu's setup on the runtime's instance, adapter, device and queue.
pub fn wgpu_setup(gpu: &Arc<GpuContext>) -> egui_wgpu::WgpuSetup {
    egui_wgpu::WgpuSetup::Existing(egui_wgpu::WgpuSetupExisting {
        instance: gpu.instance.clone(),
        adapter: gpu.adapter.clone(),
        device: gpu.device.clone(),
        queue: gpu.queue.clone(),
    })
}
