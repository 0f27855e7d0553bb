//! The preview: the shown port's texture with zoom, pan, fit, 1:1, the value under the cursor
//! and a before/after split; painting maps with the brush; exporting what is shown.

use std::path::Path;

use egui::{Color32, Pos2, Ui};
use warpgraph_graph::{ParamRef, PortRef, PortType, edit};
use warpgraph_runtime::Request;
use warpgraph_runtime::image_io::{self, Encoding, ImageData, SaveOptions};

use super::{EditorApp, LogLevel};

/// The preview's view of its image.
#[derive(Clone, Debug)]
pub(super) struct PreviewView {
    pub(super) zoom: f32,
    pub(super) offset: egui::Vec2,
    pub(super) fit: bool,
    pub(super) split: Option<f32>,
}

impl Default for PreviewView {
    fn default() -> Self {
        PreviewView {
            zoom: 1.0,
            offset: egui::Vec2::ZERO,
            fit: true,
            split: None,
        }
    }
}

/// Painting a map (mask, alpha map, gamma map) on the preview.
#[derive(Clone, Debug)]
pub(super) struct Brush {
    pub(super) target: Option<String>,
    pub(super) radius_px: f32,
    pub(super) strength: f32,
    pub(super) erase: bool,
}

impl Default for Brush {
    fn default() -> Self {
        Brush {
            target: None,
            radius_px: 24.0,
            strength: 0.5,
            erase: false,
        }
    }
}

/// One brush dab centred at relative position `uv` of `map`: adds `amount` (negative
/// erases) with a smooth fall-off to the edge of `radius` pixels.
fn dab(map: &mut ImageData, uv: egui::Vec2, radius: f32, amount: f32) {
    let (cx, cy) = (uv.x * map.width as f32, uv.y * map.height as f32);
    let (x0, x1) = (
        ((cx - radius).floor().max(0.0)) as u32,
        ((cx + radius).ceil().max(0.0) as u32).min(map.width),
    );
    let (y0, y1) = (
        ((cy - radius).floor().max(0.0)) as u32,
        ((cy + radius).ceil().max(0.0) as u32).min(map.height),
    );
    for y in y0..y1 {
        for x in x0..x1 {
            let d = ((x as f32 + 0.5 - cx).powi(2) + (y as f32 + 0.5 - cy).powi(2)).sqrt() / radius;
            if d < 1.0 {
                let falloff = 1.0 - d * d;
                let i = map.index(x, y);
                map.pixels[i] = (map.pixels[i] + amount * falloff * 0.2).clamp(0.0, 1.0);
            }
        }
    }
}

impl EditorApp {
    pub(super) fn preview_panel(&mut self, ui: &mut Ui) {
        self.preview_image_rect = None;
        ui.horizontal(|ui| {
            let label = self
                .preview
                .as_ref()
                .map_or("nothing".to_string(), |p| p.to_string());
            ui.label(format!("Preview: {label}"));
            if ui.button("Fit").clicked() {
                self.preview_view.fit = true;
            }
            if ui.button("1:1").clicked() {
                self.preview_view.fit = false;
                self.preview_view.zoom = 1.0;
                self.preview_view.offset = egui::Vec2::ZERO;
            }
            let mut split = self.preview_view.split.is_some();
            if ui.checkbox(&mut split, "before/after").changed() {
                self.preview_view.split = split.then_some(0.5);
                self.needs_eval = true;
            }
            if let Some(s) = &mut self.preview_view.split
                && ui
                    .add(egui::Slider::new(s, 0.0..=1.0).text("split"))
                    .changed()
            {
                self.needs_eval = true;
            }
        });
        if let Some(target) = self.brush.target.clone() {
            ui.horizontal_wrapped(|ui| {
                ui.label(format!("Painting `{target}`"));
                ui.add(egui::Slider::new(&mut self.brush.radius_px, 1.0..=200.0).text("size"));
                ui.add(egui::Slider::new(&mut self.brush.strength, 0.0..=1.0).text("strength"));
                ui.checkbox(&mut self.brush.erase, "erase");
                if ui.button("Done").clicked() {
                    self.brush.target = None;
                }
            });
        }
        let (Some(display), Some(_)) = (self.display.as_ref(), self.preview.as_ref()) else {
            ui.label("Click an output port to preview it.");
            return;
        };
        let Some(texture) = display.texture_id() else {
            return;
        };
        let (w, h) = display.size();
        let image_size = egui::vec2(w as f32, h as f32);
        let available = ui.available_size();
        let (rect, response) = ui.allocate_exact_size(available, egui::Sense::click_and_drag());
        if self.preview_view.fit {
            let z = (rect.width() / image_size.x)
                .min(rect.height() / image_size.y)
                .max(0.01);
            self.preview_view.zoom = z;
            self.preview_view.offset = egui::Vec2::ZERO;
        }
        if response.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y);
            if scroll != 0.0 {
                self.preview_view.fit = false;
                self.preview_view.zoom =
                    (self.preview_view.zoom * (1.0 + scroll * 0.002)).clamp(0.02, 64.0);
            }
        }
        let painting = self.brush.target.is_some();
        if response.dragged() && !painting {
            self.preview_view.fit = false;
            self.preview_view.offset += response.drag_delta();
        }
        let shown = image_size * self.preview_view.zoom;
        let image_rect =
            egui::Rect::from_center_size(rect.center() + self.preview_view.offset, shown);
        self.preview_image_rect = Some(image_rect.intersect(rect));
        ui.painter().with_clip_rect(rect).image(
            texture,
            image_rect,
            egui::Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0)),
            Color32::WHITE,
        );
        // The value under the cursor is shown while the cursor is over the image.
        let mut hovered_value = None;
        if let Some(pointer) = response.hover_pos() {
            let uv = (pointer - image_rect.min) / shown;
            if (0.0..1.0).contains(&uv.x) && (0.0..1.0).contains(&uv.y) {
                let (px, py) = ((uv.x * w as f32) as u32, (uv.y * h as f32) as u32);
                // Not while dragging: a stroke re-evaluates at every dab, and each would need a
                // fresh read.
                if !response.dragged() {
                    hovered_value = self.port_value_at(uv).map(|v| (px, py, v));
                }
                if painting && response.dragged() {
                    self.paint(uv);
                }
                if painting {
                    // The brush's reach, in the painted map's pixels, drawn at the cursor.
                    let map_width = self
                        .brush
                        .target
                        .as_deref()
                        .and_then(|t| self.doc.maps().get(t))
                        .map_or(w as f32, |m| m.width as f32);
                    let radius = self.brush.radius_px * shown.x / map_width;
                    ui.painter().with_clip_rect(rect).circle_stroke(
                        pointer,
                        radius,
                        egui::Stroke::new(1.5, Color32::from_white_alpha(200)),
                    );
                }
            }
        }
        if let Some((x, y, v)) = hovered_value {
            ui.painter().text(
                rect.left_bottom() + egui::vec2(6.0, -6.0),
                egui::Align2::LEFT_BOTTOM,
                format!(
                    "({x}, {y}): {:.4} {:.4} {:.4} {:.4}",
                    v[0], v[1], v[2], v[3]
                ),
                egui::FontId::monospace(12.0),
                Color32::WHITE,
            );
        }
    }

    /// The previewed port's raw value at relative position `uv` of its own texture (which may
    /// differ in size from the picture shown).
    fn port_value_at(&mut self, uv: egui::Vec2) -> Option<[f32; 4]> {
        let port = self.preview.clone()?;
        let fresh = self
            .port_values
            .as_ref()
            .is_some_and(|(at, p, _)| *at == self.evaluations && *p == port);
        if !fresh {
            self.engine.texture(&port)?;
            let mut report = self
                .engine
                .evaluate(&Request {
                    read: vec![port.clone()],
                    ..Request::default()
                })
                .ok()?;
            let values = report.images.remove(&port)?;
            self.port_values = Some((self.evaluations, port, values));
        }
        let (_, _, values) = self.port_values.as_ref()?;
        let x = ((uv.x * values.width as f32) as u32).min(values.width - 1);
        let y = ((uv.y * values.height as f32) as u32).min(values.height - 1);
        Some(values.get(x, y))
    }

    /// One brush dab at relative position `uv` of the map being painted.
    pub(super) fn paint(&mut self, uv: egui::Vec2) {
        let Some(target) = self.brush.target.clone() else {
            return;
        };
        let size = self
            .input_image_port()
            .and_then(|p| {
                self.engine
                    .texture(&p)
                    .map(|t| (t.desc.width, t.desc.height))
            })
            .unwrap_or((256, 256));
        let blank = move || ImageData::from_fn(size.0, size.1, 1, |_, _| [1.0, 0.0, 0.0, 0.0]);
        let start = (!self.doc.maps().contains_key(&target))
            .then(|| self.map_to_paint_on(&target))
            .flatten();
        let radius = self.brush.radius_px.max(1.0);
        let amount = if self.brush.erase {
            -self.brush.strength
        } else {
            self.brush.strength
        };
        self.doc.paint(
            &format!("paint.{target}"),
            &target,
            || start.unwrap_or_else(blank),
            |map| dab(map, uv, radius, amount),
        );
        self.needs_eval = true;
    }

    /// What a first stroke on `node` starts from: the image it now outputs (from its file);
    /// `None` when it outputs nothing yet.
    pub(super) fn map_to_paint_on(&mut self, node: &str) -> Option<ImageData> {
        let port = self
            .doc
            .graph
            .node(node)
            .and_then(|n| self.library.kind(&n.kind))
            .and_then(|k| k.outputs.first())
            .map(|o| PortRef::new(node, &o.name))?;
        self.engine.texture(&port)?;
        let mut report = self
            .engine
            .evaluate(&Request {
                read: vec![port.clone()],
                ..Request::default()
            })
            .ok()?;
        report.images.remove(&port)
    }

    /// Writes the preview to a file: an OpenEXR file gets the port's raw values, any other
    /// format the picture shown (the colour map, LIC or grid of a non-colour port).
    pub fn export_preview(&mut self, path: &Path) {
        let raw = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("exr"));
        let port = if raw {
            self.preview.clone()
        } else {
            self.shown_port()
        };
        let Some(port) = port else {
            self.log(LogLevel::Warning, "nothing is previewed to export");
            return;
        };
        let ty = self.engine.port_type(&port).unwrap_or(PortType::Color);
        match self.engine.evaluate(&Request {
            read: vec![port.clone()],
            ..Request::default()
        }) {
            Ok(report) => {
                let Some(image) = report.images.get(&port) else {
                    self.log(LogLevel::Error, format!("{port} gave no image to export"));
                    return;
                };
                match image_io::save_image(path, image, ty, SaveOptions::default()) {
                    Ok(()) => self.log(
                        LogLevel::Info,
                        format!("exported {port} to {}", path.display()),
                    ),
                    Err(e) => self.log(LogLevel::Error, e.to_string()),
                }
            }
            Err(e) => self.log(LogLevel::Error, e.to_string()),
        }
    }

    pub(super) fn export_map(&mut self, node: &str, path: &Path) {
        let Some(map) = self.doc.maps().get(node).cloned() else {
            return;
        };
        let options = SaveOptions {
            bits: 16,
            encoding: Encoding::Linear,
        };
        match image_io::save_image(path, &map, PortType::Mask, options) {
            Ok(()) => {
                let catalog = self.library.catalog().clone();
                let text = path.to_string_lossy().into_owned();
                let target = ParamRef::new(node, "path");
                let _ = self.doc.edit(|g| {
                    edit::set_param(
                        g,
                        &catalog,
                        &target,
                        warpgraph_graph::ParamValue::Path(text),
                    )
                });
                self.doc.map_saved(node);
                self.log(
                    LogLevel::Info,
                    format!("saved the painted `{node}` to {}", path.display()),
                );
            }
            Err(e) => self.log(LogLevel::Error, e.to_string()),
        }
    }
}
