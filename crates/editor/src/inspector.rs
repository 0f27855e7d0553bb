//! Parameter widgets fitted to each parameter's type and range, for the selected node and for
//! the graph's exposed parameters.

use egui::Ui;
use warpgraph_graph::{ParamKind, ParamSpec, ParamValue};

/// A slider over `range` when the parameter has one (typing a value beyond it is allowed;
/// the caller clamps to the hard limits), else a drag value.
fn number_widget(
    ui: &mut Ui,
    name: &str,
    x: &mut f64,
    range: Option<(f64, f64)>,
    integer: bool,
) -> egui::Response {
    match range {
        Some((lo, hi)) => {
            let slider = egui::Slider::new(x, lo..=hi)
                .clamping(egui::SliderClamping::Never)
                .text(name);
            ui.add(if integer { slider.integer() } else { slider })
        }
        None => {
            ui.horizontal(|ui| {
                let drag = egui::DragValue::new(x);
                let drag = if integer {
                    drag.speed(0.1).fixed_decimals(0)
                } else {
                    drag.speed(0.01)
                };
                let r = ui.add(drag);
                ui.label(name);
                r
            })
            .inner
        }
    }
}

/// Shows a widget for a parameter; returns the new value when the user changed it.
pub fn param_widget(
    ui: &mut Ui,
    id: egui::Id,
    spec: &ParamSpec,
    value: &ParamValue,
) -> Option<ParamValue> {
    let mut changed = None;
    let help = if spec.description.is_empty() {
        spec.value.summary()
    } else {
        format!("{}\n{}", spec.description, spec.value.summary())
    };
    ui.push_id(id, |ui| match (&spec.value, value) {
        (ParamKind::Float { min, max, .. }, ParamValue::Float(v)) => {
            let mut x = *v;
            let response = number_widget(ui, &spec.name, &mut x, spec.value.slider_range(), false);
            let x = x.clamp(
                min.unwrap_or(f64::NEG_INFINITY),
                max.unwrap_or(f64::INFINITY),
            );
            if response.changed() && x != *v {
                changed = Some(ParamValue::Float(x));
            }
        }
        (ParamKind::Int { min, max, .. }, ParamValue::Int(v)) => {
            let mut x = *v as f64;
            let response = number_widget(ui, &spec.name, &mut x, spec.value.slider_range(), true);
            let x = (x.round() as i64).clamp(min.unwrap_or(i64::MIN), max.unwrap_or(i64::MAX));
            if response.changed() && x != *v {
                changed = Some(ParamValue::Int(x));
            }
        }
        (ParamKind::Bool { .. }, ParamValue::Bool(v)) => {
            let mut x = *v;
            if ui.checkbox(&mut x, &spec.name).changed() {
                changed = Some(ParamValue::Bool(x));
            }
        }
        (ParamKind::Enum { choices, .. }, ParamValue::Enum(v)) => {
            let mut x = v.clone();
            egui::ComboBox::from_label(&spec.name)
                .selected_text(&x)
                .show_ui(ui, |ui| {
                    for c in choices {
                        ui.selectable_value(&mut x, c.clone(), c);
                    }
                });
            if &x != v {
                changed = Some(ParamValue::Enum(x));
            }
        }
        (ParamKind::Vec2 { .. }, ParamValue::Vec2(v)) => {
            let mut x = *v;
            ui.horizontal(|ui| {
                let a = ui.add(egui::DragValue::new(&mut x[0]).speed(0.01));
                let b = ui.add(egui::DragValue::new(&mut x[1]).speed(0.01));
                ui.label(&spec.name);
                if a.changed() || b.changed() {
                    changed = Some(ParamValue::Vec2(x));
                }
            });
        }
        (ParamKind::Vec4 { .. }, ParamValue::Vec4(v)) => {
            let mut x = *v;
            ui.horizontal(|ui| {
                let mut any = false;
                for c in &mut x {
                    any |= ui.add(egui::DragValue::new(c).speed(0.01)).changed();
                }
                ui.label(&spec.name);
                if any {
                    changed = Some(ParamValue::Vec4(x));
                }
            });
        }
        (ParamKind::Color { .. }, ParamValue::Color(v)) => {
            ui.horizontal(|ui| {
                let mut rgba = egui::Rgba::from_rgba_premultiplied(
                    v[0] as f32,
                    v[1] as f32,
                    v[2] as f32,
                    v[3] as f32,
                );
                let response = egui::color_picker::color_edit_button_rgba(
                    ui,
                    &mut rgba,
                    egui::color_picker::Alpha::OnlyBlend,
                );
                ui.label(&spec.name);
                if response.changed() {
                    changed = Some(ParamValue::Color(rgba.to_array().map(f64::from)));
                }
            });
        }
        (ParamKind::Path { .. }, ParamValue::Path(v)) => {
            ui.horizontal(|ui| {
                let mut text = v.clone();
                let response = ui.add(egui::TextEdit::singleline(&mut text).desired_width(160.0));
                ui.label(&spec.name);
                if response.lost_focus() && &text != v {
                    changed = Some(ParamValue::Path(text));
                }
            });
        }
        _ => {
            ui.colored_label(
                egui::Color32::RED,
                format!("{}: value of the wrong type", spec.name),
            );
        }
    })
    .response
    .on_hover_text(help);
    if changed.is_some() && !spec.description.is_empty() {
        ui.ctx().request_repaint();
    }
    changed
}
