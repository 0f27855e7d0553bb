//! The warpgraph editor: opens, rewires and tunes graphs live on the GPU, with egui and
//! egui-snarl on the runtime's own wgpu device.

pub mod app;
pub mod display;
pub mod document;
pub mod evaluator;
pub mod graph_view;
pub mod inspector;
pub mod layout;
pub mod watch;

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

/// Native window options for OpenGL: there the instance must be made with the window's
/// display, so eframe creates instance and device (on the same adapter as `gpu`, with the
/// runtime's device descriptor) and the editor's context is made from them
/// ([`GpuContext::from_existing`]).
pub fn native_options_creating(gpu: &Arc<GpuContext>) -> eframe::NativeOptions {
    let name = gpu.chosen.name.clone();
    let backend = gpu.chosen.backend;
    let mut instance_descriptor = wgpu::InstanceDescriptor::new_without_display_handle();
    instance_descriptor.backends = wgpu::Backends::from(backend);
    let setup = egui_wgpu::WgpuSetupCreateNew {
        instance_descriptor,
        native_adapter_selector: Some(Arc::new(move |adapters, _surface| {
            adapters
                .iter()
                .find(|a| a.get_info().name == name && a.get_info().backend == backend)
                .or_else(|| adapters.first())
                .cloned()
                .ok_or_else(|| "no adapter for the window".to_string())
        })),
        device_descriptor: Arc::new(warpgraph_runtime::gpu::device_descriptor),
        ..egui_wgpu::WgpuSetupCreateNew::without_display_handle()
    };
    let mut options = native_options(gpu);
    options.wgpu_options.wgpu_setup = egui_wgpu::WgpuSetup::CreateNew(setup);
    options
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
