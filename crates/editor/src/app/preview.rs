//! The preview: the shown port's texture with zoom, pan, fit, 1:1, the value under the cursor
//! and a before/after split; painting maps with the brush; exporting what is shown.

use std::path::Path;

use egui::{Color32, Pos2, Ui};
use warpgraph_graph::{ParamRef, PortRef, PortType, edit};
use warpgraph_runtime::image_io::{self, Encoding, ImageData, SaveOptions};

use super::{EditorApp, LogLevel};
use crate::display::{Channel, Inspect};
use crate::evaluator::ReadPurpose;

/// The preview's view of its image.
#[derive(Clone, Debug)]
pub(super) struct PreviewView {
    pub(super) zoom: f32,
    pub(super) offset: egui::Vec2,
    pub(super) fit: bool,
    pub(super) split: Option<f32>,
    /// Channel, exposure and range of the picture.
    pub(super) inspect: Inspect,
    /// The range a scalar's colour map spans; `None`: the field's own minimum and maximum.
    pub(super) map_range: Option<(f32, f32)>,
    /// Whether the map being painted is laid over the picture.
    pub(super) show_mask: bool,
}

impl Default for PreviewView {
    fn default() -> Self {
        PreviewView {
            zoom: 1.0,
            offset: egui::Vec2::ZERO,
            fit: true,
            split: None,
            inspect: Inspect::default(),
            map_range: None,
            show_mask: true,
        }
    }
}

/// The finite minimum and maximum of the first channel; `None` when none is finite.
fn first_channel_range(values: &ImageData) -> Option<(f32, f32)> {
    let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
    for v in values.pixels.chunks(values.channels.max(1)).map(|p| p[0]) {
        if v.is_finite() {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    (lo <= hi).then_some((lo, hi))
}

/// The height of the colour bar under a scalar preview.
const COLOUR_BAR_HEIGHT: f32 = 22.0;
/// The wipe handle's size, in points.
const WIPE_HANDLE: f32 = 16.0;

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
        });
        // On a line of its own: beside the buttons it widened the panel (which then stayed
        // wider, and moved the buttons from under the pointer).
        if let Some(s) = &mut self.preview_view.split
            && ui
                .horizontal(|ui| ui.add(egui::Slider::new(s, 0.0..=1.0).text("split")))
                .inner
                .changed()
        {
            self.needs_eval = true;
        }
        self.inspect_controls(ui);
        if let Some(target) = self.brush.target.clone() {
            ui.horizontal_wrapped(|ui| {
                ui.label(format!("Painting `{target}`"));
                if ui
                    .checkbox(&mut self.preview_view.show_mask, "show")
                    .on_hover_text("Lay the map over the picture in red")
                    .changed()
                {
                    self.needs_eval = true;
                }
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
        let (texture, (w, h)) = {
            let display = display.lock().unwrap_or_else(|p| p.into_inner());
            (display.texture_id(), display.size())
        };
        let Some(texture) = texture else {
            if self.evaluator.is_busy() {
                ui.add(egui::Spinner::new());
                ui.label("Evaluating the graph for its first picture...");
            }
            return;
        };
        if (w, h) == (1, 1) {
            // One pixel (a mean, a statistic): its value, not a square of colour.
            let (rect, _) = ui.allocate_exact_size(ui.available_size(), egui::Sense::hover());
            let text = self
                .single_value_text()
                .unwrap_or_else(|| "reading the value...".to_string());
            ui.painter().text(
                rect.center(),
                egui::Align2::CENTER_CENTER,
                text,
                egui::FontId::monospace(20.0),
                ui.visuals().strong_text_color(),
            );
            return;
        }
        let image_size = egui::vec2(w as f32, h as f32);
        let colour_bar = self.colour_bar_range();
        let mut available = ui.available_size();
        if colour_bar.is_some() {
            available.y = (available.y - COLOUR_BAR_HEIGHT).max(16.0);
        }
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
        if !response.dragged() {
            self.last_dab = None;
        }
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
                    // Dabs every third of the brush radius from the last one: a fast stroke
                    // is a line, not a row of dots.
                    let from = self.last_dab.unwrap_or(uv);
                    let map_width = self
                        .input_image_port()
                        .and_then(|p| self.port_sizes.get(&p))
                        .map_or(w as f32, |s| s.0 as f32);
                    let spacing = (self.brush.radius_px / 3.0).max(1.0) / map_width;
                    let steps = ((uv - from).length() / spacing).ceil().max(1.0) as usize;
                    for k in 1..=steps {
                        self.paint(from + (uv - from) * (k as f32 / steps as f32));
                    }
                    self.last_dab = Some(uv);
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
        if let Some(split) = self.preview_view.split {
            self.wipe_handle(ui, rect, image_rect, split);
        }
        if let Some((x, y, v)) = hovered_value {
            ui.painter().text(
                rect.left_bottom() + egui::vec2(6.0, -6.0),
                egui::Align2::LEFT_BOTTOM,
                format!("({x}, {y}): {}", self.probe_text(v)),
                egui::FontId::monospace(12.0),
                Color32::WHITE,
            );
        }
        if let Some(range) = colour_bar {
            self.colour_bar(ui, range);
        }
    }

    /// Channel, exposure and range of the picture; for a scalar, the colour map's range.
    fn inspect_controls(&mut self, ui: &mut Ui) {
        let before = (self.preview_view.inspect, self.preview_view.map_range);
        let is_scalar = matches!(
            self.preview.as_ref().and_then(|p| self.port_type(p)),
            Some(PortType::Scalar) | Some(PortType::Mask)
        );
        ui.horizontal_wrapped(|ui| {
            ui.spacing_mut().slider_width = 60.0;
            let inspect = &mut self.preview_view.inspect;
            egui::ComboBox::from_id_salt("preview_channel")
                .width(80.0)
                .selected_text(inspect.channel.label())
                .show_ui(ui, |ui| {
                    for channel in Channel::ALL {
                        ui.selectable_value(&mut inspect.channel, channel, channel.label());
                    }
                })
                .response
                .on_hover_text("The channel shown, as grey (luminance: Rec. 709)");
            ui.add(
                egui::Slider::new(&mut inspect.exposure, -8.0..=8.0)
                    .step_by(0.1)
                    .text("stops"),
            )
            .on_hover_text("Stops: the colour times 2^exposure");
            ui.label("range");
            ui.add(egui::DragValue::new(&mut inspect.low).speed(0.01))
                .on_hover_text("Shown as black");
            ui.add(egui::DragValue::new(&mut inspect.high).speed(0.01))
                .on_hover_text("Shown as white");
            if is_scalar {
                let mut auto = self.preview_view.map_range.is_none();
                if ui
                    .checkbox(&mut auto, "map: field's range")
                    .on_hover_text("The colour map spans the field's minimum and maximum; off: the values set here")
                    .changed()
                {
                    self.preview_view.map_range = if auto {
                        None
                    } else {
                        Some(self.colour_bar_range().unwrap_or((0.0, 1.0)))
                    };
                }
                if let Some((low, high)) = &mut self.preview_view.map_range {
                    ui.add(egui::DragValue::new(low).speed(0.01));
                    ui.add(egui::DragValue::new(high).speed(0.01));
                }
            }
            if ui.button("Reset").clicked() {
                self.preview_view.inspect = Inspect::default();
                self.preview_view.map_range = None;
            }
        });
        if (self.preview_view.inspect, self.preview_view.map_range) != before {
            self.needs_eval = true;
        }
    }

    /// The range a scalar preview's colour map spans, when the preview is a scalar: the one
    /// set, or the field's own (from the values read for the probe, once they are there).
    pub fn colour_bar_range(&mut self) -> Option<(f32, f32)> {
        let port = self.preview.clone()?;
        if !matches!(
            self.port_type(&port),
            Some(PortType::Scalar) | Some(PortType::Mask)
        ) {
            return None;
        }
        if let Some(range) = self.preview_view.map_range {
            return Some(range);
        }
        // Reading one value asks for the values if they are not there yet.
        self.port_value_at(egui::vec2(0.5, 0.5))?;
        self.port_range
    }

    /// The colour map under a scalar preview, its ends labelled with the values they stand for.
    fn colour_bar(&self, ui: &mut Ui, range: (f32, f32)) {
        let (rect, _) = ui.allocate_exact_size(
            egui::vec2(ui.available_width(), COLOUR_BAR_HEIGHT),
            egui::Sense::hover(),
        );
        let bar = egui::Rect::from_min_max(
            rect.min + egui::vec2(60.0, 4.0),
            egui::pos2(rect.max.x - 60.0, rect.min.y + COLOUR_BAR_HEIGHT - 6.0),
        );
        let steps = 64;
        for i in 0..steps {
            let t = (i as f32 + 0.5) / steps as f32;
            let [r, g, b] = warpgraph_runtime::visualize::colour_map(t);
            let x0 = bar.min.x + bar.width() * i as f32 / steps as f32;
            let x1 = bar.min.x + bar.width() * (i + 1) as f32 / steps as f32;
            ui.painter().rect_filled(
                egui::Rect::from_min_max(
                    egui::pos2(x0, bar.min.y),
                    egui::pos2(x1 + 0.5, bar.max.y),
                ),
                0.0,
                Color32::from(egui::Rgba::from_rgb(r, g, b)),
            );
        }
        let label = |v: f32| format!("{v:.4}");
        ui.painter().text(
            egui::pos2(bar.min.x - 4.0, bar.center().y),
            egui::Align2::RIGHT_CENTER,
            label(range.0),
            egui::FontId::monospace(11.0),
            ui.visuals().text_color(),
        );
        ui.painter().text(
            egui::pos2(bar.max.x + 4.0, bar.center().y),
            egui::Align2::LEFT_CENTER,
            label(range.1),
            egui::FontId::monospace(11.0),
            ui.visuals().text_color(),
        );
    }

    /// The before/after line across the image, with a handle that drags it.
    fn wipe_handle(&mut self, ui: &mut Ui, clip: egui::Rect, image: egui::Rect, split: f32) {
        let x = image.min.x + image.width() * split;
        let painter = ui.painter().with_clip_rect(clip);
        painter.line_segment(
            [egui::pos2(x, image.min.y), egui::pos2(x, image.max.y)],
            egui::Stroke::new(1.5, Color32::from_white_alpha(220)),
        );
        let centre = egui::pos2(
            x,
            image.center().y.clamp(clip.min.y + 12.0, clip.max.y - 12.0),
        );
        let handle = egui::Rect::from_center_size(centre, egui::vec2(WIPE_HANDLE, WIPE_HANDLE));
        let response = ui
            .interact(handle, ui.id().with("wipe_handle"), egui::Sense::drag())
            .on_hover_cursor(egui::CursorIcon::ResizeHorizontal)
            .on_hover_text("Drag: before on the left, after on the right");
        painter.circle_filled(centre, WIPE_HANDLE / 2.0, Color32::from_white_alpha(230));
        painter.circle_stroke(
            centre,
            WIPE_HANDLE / 2.0,
            egui::Stroke::new(1.0, Color32::BLACK),
        );
        if response.dragged()
            && let Some(pointer) = response.interact_pointer_pos()
        {
            let new = ((pointer.x - image.min.x) / image.width()).clamp(0.0, 1.0);
            if new != split {
                self.preview_view.split = Some(new);
                self.needs_eval = true;
            }
        }
    }

    /// Where the wipe handle is drawn, when the before/after split is on.
    pub fn wipe_handle_position(&self) -> Option<Pos2> {
        let image = self.preview_image_rect?;
        let split = self.preview_view.split?;
        Some(egui::pos2(
            image.min.x + image.width() * split,
            image.center().y,
        ))
    }

    /// The split of the before/after comparison (0 to 1), if on.
    pub fn split(&self) -> Option<f32> {
        self.preview_view.split
    }

    /// Turns the before/after comparison on at `split`, or off.
    pub fn set_split(&mut self, split: Option<f32>) {
        self.preview_view.split = split;
        self.needs_eval = true;
    }

    /// Sets the channel, exposure and range of the picture.
    pub fn set_inspect(&mut self, inspect: Inspect) {
        self.preview_view.inspect = inspect;
        self.needs_eval = true;
    }

    /// The value of a previewed port of one pixel, as the preview writes it; `None` for a
    /// larger port, or until the value has been read.
    pub fn single_value_text(&mut self) -> Option<String> {
        let port = self.preview.clone()?;
        let fresh = self
            .port_values
            .as_ref()
            .is_some_and(|(_, p, _)| *p == port);
        let one_pixel = match (&self.port_values, fresh) {
            (Some((_, _, values)), true) => (values.width, values.height) == (1, 1),
            _ => {
                let display = self
                    .display
                    .as_ref()?
                    .lock()
                    .unwrap_or_else(|p| p.into_inner());
                display.size() == (1, 1)
            }
        };
        if !one_pixel {
            return None;
        }
        let value = self.port_value_at(egui::vec2(0.5, 0.5))?;
        Some(self.probe_text(value))
    }

    /// A probed value as its port type reads: the channels that mean something, named.
    fn probe_text(&self, v: [f32; 4]) -> String {
        let ty = self.preview.as_ref().and_then(|p| self.port_type(p));
        let name = self.preview.as_ref().map_or("value", |p| p.port.as_str());
        match ty {
            Some(PortType::Scalar) | Some(PortType::Mask) => format!("{name} = {:.4}", v[0]),
            Some(PortType::Tensor) => {
                format!("xx {:.4}  xy {:.4}  yy {:.4}", v[0], v[1], v[2])
            }
            Some(PortType::Vector) => format!("x {:.4}  y {:.4}", v[0], v[1]),
            Some(PortType::Warp) => format!("dx {:.3} px  dy {:.3} px", v[0], v[1]),
            _ => format!("r {:.4}  g {:.4}  b {:.4}  a {:.4}", v[0], v[1], v[2], v[3]),
        }
    }

    /// The previewed port's raw value at relative position `uv` of its own texture (which may
    /// differ in size from the picture shown). The values are read once per evaluation, in
    /// the background: `None` until they are there.
    fn port_value_at(&mut self, uv: egui::Vec2) -> Option<[f32; 4]> {
        let port = self.preview.clone()?;
        let fresh = self
            .port_values
            .as_ref()
            .is_some_and(|(at, p, _)| *at == self.evaluations && *p == port);
        if !fresh {
            let asked = Some((self.evaluations, port.clone()));
            if self.probe_asked != asked && !self.evaluator.is_busy() {
                self.probe_asked = asked;
                self.evaluator.read(port, ReadPurpose::Probe);
            }
            return None;
        }
        let (_, _, values) = self.port_values.as_ref()?;
        let x = ((uv.x * values.width as f32) as u32).min(values.width - 1);
        let y = ((uv.y * values.height as f32) as u32).min(values.height - 1);
        Some(values.get(x, y))
    }

    /// One brush dab at relative position `uv` of the map being painted. The first stroke on
    /// a node starts from the image it outputs now, read in the background: dabs made
    /// meanwhile wait for it.
    pub(super) fn paint(&mut self, uv: egui::Vec2) {
        let Some(target) = self.brush.target.clone() else {
            return;
        };
        if !self.doc.maps().contains_key(&target) {
            if self.waiting_dabs.is_empty() {
                match self.output_of(&target) {
                    Some(port) => self.evaluator.read(port, ReadPurpose::PaintBase(target)),
                    None => {
                        self.start_map(&target, None, &[uv]);
                        return;
                    }
                }
            }
            self.waiting_dabs.push(uv);
            return;
        }
        self.start_map(&target, None, &[uv]);
    }

    /// Paints `dabs` on the map of `target`, starting it from `start` (or blank) if it has
    /// none yet.
    fn start_map(&mut self, target: &str, start: Option<ImageData>, dabs: &[egui::Vec2]) {
        let size = self
            .input_image_port()
            .and_then(|p| self.port_sizes.get(&p).copied())
            .unwrap_or((256, 256));
        let blank = move || ImageData::from_fn(size.0, size.1, 1, |_, _| [1.0, 0.0, 0.0, 0.0]);
        let radius = self.brush.radius_px.max(1.0);
        let amount = if self.brush.erase {
            -self.brush.strength
        } else {
            self.brush.strength
        };
        self.doc.paint(
            &format!("paint.{target}"),
            target,
            || start.unwrap_or_else(blank),
            |map| {
                for uv in dabs {
                    dab(map, *uv, radius, amount);
                }
            },
        );
        self.needs_eval = true;
    }

    /// The first output of a node of the document.
    fn output_of(&self, node: &str) -> Option<PortRef> {
        self.doc
            .graph
            .node(node)
            .and_then(|n| self.catalog().get(&n.kind))
            .and_then(|k| k.outputs.first())
            .map(|o| PortRef::new(node, &o.name))
    }

    /// Values read by the evaluation thread arrived.
    pub(super) fn values_read(
        &mut self,
        port: PortRef,
        purpose: ReadPurpose,
        result: Result<ImageData, String>,
    ) {
        match purpose {
            ReadPurpose::Probe => {
                // Only for the evaluation they were asked after; a newer one asks again.
                if let (Some((at, asked)), Ok(values)) = (&self.probe_asked, result)
                    && *at == self.evaluations
                    && *asked == port
                {
                    self.port_range = first_channel_range(&values);
                    self.port_values = Some((*at, port, values));
                }
            }
            ReadPurpose::PaintBase(node) => {
                let dabs = std::mem::take(&mut self.waiting_dabs);
                if !self.doc.maps().contains_key(&node) {
                    self.start_map(&node, result.ok(), &dabs);
                }
            }
            ReadPurpose::Export(path) => match result {
                Ok(image) => {
                    let ty = self.port_type(&port).unwrap_or(PortType::Color);
                    match image_io::save_image(&path, &image, ty, SaveOptions::default()) {
                        Ok(()) => self.log(
                            LogLevel::Info,
                            format!("exported {port} to {}", path.display()),
                        ),
                        Err(e) => self.log(LogLevel::Error, e.to_string()),
                    }
                }
                Err(e) => self.log(LogLevel::Error, format!("exporting {port}: {e}")),
            },
        }
    }

    /// Writes the preview to a file: an OpenEXR file gets the port's raw values, any other
    /// format the picture shown (the colour map, LIC or grid of a non-colour port). The
    /// values are read in the background and written when they arrive.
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
        self.evaluator
            .read(port, ReadPurpose::Export(path.to_path_buf()));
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
                let catalog = self.catalog().clone();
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
