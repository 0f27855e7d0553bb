//! The code panel: a node kind's WGSL (or manifest) edited in the editor, with syntax
//! highlighting and line numbers; saving reloads the library, and naga's errors show at their
//! lines. "New node kind" writes a manifest and a shader from a template and opens them.

use std::path::{Path, PathBuf};

use egui::text::{LayoutJob, TextFormat};
use egui::{Color32, FontId, Ui};
use warpgraph_runtime::library::LibraryError;

use super::{EditorApp, LogLevel};

/// A file of a node kind open in the code panel.
pub struct CodeEditor {
    /// The kind the file belongs to, whose errors are shown.
    pub kind: String,
    /// The file edited.
    pub path: PathBuf,
    /// The text being edited.
    pub text: String,
    /// The text as last read or saved, to tell unsaved edits.
    saved: String,
}

/// The manifest a new kind starts from: one colour in, one colour out, one parameter.
const MANIFEST_TEMPLATE: &str = r#"(
    name: "NAME",
    category: "User",
    description: "A new node kind: edit NAME.wgsl.",
    inputs: [
        (name: "input", type: Color),
    ],
    outputs: [
        (name: "output", type: Color, size: Like("input")),
    ],
    params: [
        (name: "amount", value: Float(default: 1.0, min: 0.0, max: 1.0), description: "How much of the effect"),
    ],
    passes: [
        (shader: "NAME.wgsl"),
    ],
)
"#;

/// The shader a new kind starts from: the colour inverted, mixed in by `amount`.
const SHADER_TEMPLATE: &str = r#"// NAME: inverts the colour, mixed in by `amount`.

struct Params {
    amount: f32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var input: texture_2d<f32>;
@group(0) @binding(2) var output: texture_storage_2d<rgba32float, write>;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(output);
    if id.x >= size.x || id.y >= size.y {
        return;
    }
    let c = textureLoad(input, vec2<i32>(id.xy), 0);
    let inverted = vec3<f32>(1.0) - c.rgb;
    textureStore(output, vec2<i32>(id.xy), vec4<f32>(mix(c.rgb, inverted, params.amount), c.a));
}
"#;

const KEYWORDS: &[&str] = &[
    "fn",
    "let",
    "var",
    "const",
    "struct",
    "return",
    "if",
    "else",
    "for",
    "loop",
    "while",
    "switch",
    "case",
    "default",
    "break",
    "continue",
    "alias",
    "override",
    "discard",
    "continuing",
    "true",
    "false",
];

const TYPES: &[&str] = &[
    "f32",
    "f16",
    "u32",
    "i32",
    "bool",
    "vec2",
    "vec3",
    "vec4",
    "mat2x2",
    "mat3x3",
    "mat4x4",
    "array",
    "texture_2d",
    "texture_storage_2d",
    "sampler",
    "atomic",
    "ptr",
];

/// What a stretch of WGSL is, for its colour.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Token {
    Comment,
    Keyword,
    Type,
    Attribute,
    Number,
    Directive,
    Plain,
}

fn colour(token: Token) -> Color32 {
    match token {
        Token::Comment => Color32::from_rgb(110, 140, 110),
        Token::Keyword => Color32::from_rgb(200, 140, 230),
        Token::Type => Color32::from_rgb(110, 190, 230),
        Token::Attribute => Color32::from_rgb(230, 190, 110),
        Token::Number => Color32::from_rgb(180, 220, 140),
        Token::Directive => Color32::from_rgb(230, 130, 110),
        Token::Plain => Color32::from_gray(215),
    }
}

/// WGSL cut into coloured stretches that cover the text, in order.
pub fn tokens(text: &str) -> Vec<(std::ops::Range<usize>, Token)> {
    let bytes = text.as_bytes();
    let mut out: Vec<(std::ops::Range<usize>, Token)> = Vec::new();
    let mut push = |range: std::ops::Range<usize>, token: Token| match out.last_mut() {
        Some((last, t)) if *t == token && last.end == range.start => last.end = range.end,
        _ => out.push((range, token)),
    };
    let mut i = 0;
    let line_end = |from: usize| text[from..].find('\n').map_or(text.len(), |n| from + n);
    while i < bytes.len() {
        let c = bytes[i];
        let start = i;
        if text[i..].starts_with("//") {
            i = line_end(i);
            push(start..i, Token::Comment);
        } else if c == b'#' {
            i = line_end(i);
            push(start..i, Token::Directive);
        } else if c == b'@' {
            i += 1;
            while i < bytes.len() && (bytes[i].is_ascii_alphanumeric() || bytes[i] == b'_') {
                i += 1;
            }
            push(start..i, Token::Attribute);
        } else if c.is_ascii_digit() {
            while i < bytes.len() && (bytes[i].is_ascii_alphanumeric() || bytes[i] == b'.') {
                i += 1;
            }
            push(start..i, Token::Number);
        } else if c.is_ascii_alphabetic() || c == b'_' {
            while i < bytes.len() && (bytes[i].is_ascii_alphanumeric() || bytes[i] == b'_') {
                i += 1;
            }
            let word = &text[start..i];
            let token = if KEYWORDS.contains(&word) {
                Token::Keyword
            } else if TYPES.contains(&word) {
                Token::Type
            } else {
                Token::Plain
            };
            push(start..i, token);
        } else {
            // One character (a whole UTF-8 one) of punctuation or space.
            i += text[i..].chars().next().map_or(1, char::len_utf8);
            push(start..i, Token::Plain);
        }
    }
    out
}

/// The highlighted layout of WGSL text. Lines are never wrapped, so that each stays beside
/// its number (the panel scrolls sideways).
fn highlighted(text: &str) -> LayoutJob {
    let mut job = LayoutJob::default();
    job.wrap.max_width = f32::INFINITY;
    for (range, token) in tokens(text) {
        job.append(
            &text[range],
            0.0,
            TextFormat::simple(FontId::monospace(13.0), colour(token)),
        );
    }
    job
}

impl EditorApp {
    /// Opens the kind's first shader (or, for a kind without passes, its manifest) in the
    /// code panel.
    pub fn open_code(&mut self, kind: &str) {
        let files = self.kind_files(kind);
        let Some(path) = files
            .into_iter()
            .find(|p| p.extension().is_some_and(|e| e == "wgsl"))
            .or_else(|| self.catalog().get(kind).map(|k| k.origin.clone()))
        else {
            return self.log(
                LogLevel::Warning,
                format!("node kind `{kind}` has no file to edit"),
            );
        };
        self.open_code_file(kind, &path);
    }

    /// Opens one file of a kind in the code panel.
    pub fn open_code_file(&mut self, kind: &str, path: &Path) {
        if warpgraph_files::builtin::is_builtin(path) {
            return self.log(
                LogLevel::Warning,
                format!(
                    "{} is built into this program and cannot be edited: make a kind of your own with File > New node kind",
                    path.display()
                ),
            );
        }
        let role = match path.extension().and_then(|e| e.to_str()) {
            Some("wgsl") => warpgraph_files::FileRole::Shader,
            _ => warpgraph_files::FileRole::Manifest,
        };
        match warpgraph_files::read_text(path, role) {
            Ok(text) => {
                self.code = Some(CodeEditor {
                    kind: kind.to_string(),
                    path: path.to_path_buf(),
                    saved: text.clone(),
                    text,
                });
            }
            Err(e) => self.log(LogLevel::Error, e.to_string()),
        }
    }

    /// The manifest and shader files of a kind (its includes left out).
    fn kind_files(&self, kind: &str) -> Vec<PathBuf> {
        let mut files = Vec::new();
        if let Some(k) = self.catalog().get(kind) {
            files.push(k.origin.clone());
        }
        if let Some(program) = self.library.program(kind) {
            for pass in &program.passes {
                if !files.contains(&pass.source.path) {
                    files.push(pass.source.path.clone());
                }
            }
        }
        for error in self.library.errors_for(kind) {
            if let LibraryError::Shader { error, .. } = error
                && !files.contains(&error.file)
            {
                files.push(error.file.clone());
            }
        }
        files
    }

    /// Writes the code panel's text to its file and reloads the library, so that the
    /// kind's errors, if any, show at their lines.
    pub fn save_code(&mut self) {
        let Some(code) = &self.code else { return };
        let (path, text) = (code.path.clone(), code.text.clone());
        match warpgraph_files::write_atomic(&path, text.as_bytes()) {
            Ok(()) => {
                if let Some(code) = &mut self.code {
                    code.saved = text;
                }
                self.log(LogLevel::Info, format!("saved {}", path.display()));
                self.check_library(f64::INFINITY, true);
            }
            Err(e) => self.log(LogLevel::Error, e.to_string()),
        }
    }

    /// The errors of the file in the code panel: (line, message); line 0 has no position.
    pub fn code_errors(&self) -> Vec<(u32, String)> {
        let Some(code) = &self.code else {
            return Vec::new();
        };
        let same = |file: &Path| warpgraph_files::paths::same_file(file, &code.path);
        self.library
            .errors_for(&code.kind)
            .into_iter()
            .filter_map(|e| match e {
                LibraryError::Shader { error, .. } if same(&error.file) => {
                    Some((error.line, error.message.clone()))
                }
                LibraryError::Manifest(m) | LibraryError::Group { error: m, .. }
                    if same(&m.file) =>
                {
                    Some((0, m.message.clone()))
                }
                _ => None,
            })
            .collect()
    }

    /// Writes a manifest and a shader for a new kind `name` into `folder` from the
    /// template, adds the folder to the library if it is not in it, reloads, and opens the
    /// shader. Existing files are never overwritten.
    pub fn new_node_kind_in(&mut self, folder: &Path, name: &str) {
        if !warpgraph_graph::graph::is_valid_id(name) {
            return self.log(
                LogLevel::Error,
                format!("`{name}`: a kind name may use only letters, digits, `_` and `-`"),
            );
        }
        if self.catalog().get(name).is_some() {
            return self.log(
                LogLevel::Error,
                format!("there is a node kind `{name}` already"),
            );
        }
        let manifest = folder.join(format!("{name}.ron"));
        let shader = folder.join(format!("{name}.wgsl"));
        for file in [&manifest, &shader] {
            if file.exists() {
                return self.log(
                    LogLevel::Error,
                    format!("{} exists: choose another name", file.display()),
                );
            }
        }
        let written = std::fs::create_dir_all(folder)
            .map_err(|e| format!("{}: {e}", folder.display()))
            .and_then(|()| {
                warpgraph_files::write_atomic(
                    &shader,
                    SHADER_TEMPLATE.replace("NAME", name).as_bytes(),
                )
                .map_err(|e| e.to_string())
            })
            .and_then(|()| {
                warpgraph_files::write_atomic(
                    &manifest,
                    MANIFEST_TEMPLATE.replace("NAME", name).as_bytes(),
                )
                .map_err(|e| e.to_string())
            });
        if let Err(e) = written {
            return self.log(LogLevel::Error, e);
        }
        if !self
            .paths
            .node_dirs
            .iter()
            .any(|d| warpgraph_files::paths::same_file(d, folder))
        {
            self.paths.add_node_dir(folder.to_path_buf());
        }
        self.check_library(f64::INFINITY, true);
        self.log(
            LogLevel::Info,
            format!(
                "new node kind `{name}`: {} and {}",
                manifest.display(),
                shader.display()
            ),
        );
        self.open_code_file(name, &shader);
    }

    /// File > New node kind: asks for the name, then writes the kind into the user's node
    /// folder.
    pub(super) fn new_kind_window(&mut self, ctx: &egui::Context) {
        let Some(name) = &mut self.new_kind_name else {
            return;
        };
        let (mut create, mut cancel) = (false, false);
        egui::Window::new("New node kind")
            .collapsible(false)
            .resizable(false)
            .show(ctx, |ui| {
                ui.label("Name (letters, digits, _ and -):");
                let field = ui.text_edit_singleline(name);
                if field.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter)) {
                    create = true;
                }
                ui.horizontal(|ui| {
                    create |= ui.button("Create").clicked();
                    cancel = ui.button("Cancel").clicked();
                });
            });
        if cancel {
            self.new_kind_name = None;
        } else if create {
            let name = self.new_kind_name.take().unwrap_or_default();
            match warpgraph_runtime::library::user_node_dir() {
                Some(folder) => self.new_node_kind_in(&folder, name.trim()),
                None => self.log(
                    LogLevel::Error,
                    "there is no user data folder for node kinds",
                ),
            }
        }
    }

    /// The code panel, when a file is open in it.
    pub(super) fn code_window(&mut self, ctx: &egui::Context) {
        let Some(code) = &self.code else { return };
        let title = format!(
            "{}{}",
            code.path
                .file_name()
                .map_or_else(String::new, |n| n.to_string_lossy().into_owned()),
            if code.text != code.saved {
                " (modified)"
            } else {
                ""
            }
        );
        let errors = self.code_errors();
        let files = self.kind_files(&code.kind);
        let mut open = true;
        let (mut save, mut revert, mut switch_to) = (false, false, None);
        egui::Window::new(format!("Code: {title}"))
            .id(egui::Id::new("code_window"))
            .open(&mut open)
            .default_size([640.0, 520.0])
            .resizable(true)
            .show(ctx, |ui| {
                let Some(code) = &mut self.code else { return };
                ui.horizontal(|ui| {
                    save = ui
                        .button("Save")
                        .on_hover_text("Writes the file and reloads the library")
                        .clicked();
                    revert = ui
                        .add_enabled(code.text != code.saved, egui::Button::new("Revert"))
                        .clicked();
                    for file in &files {
                        let name = file
                            .file_name()
                            .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
                        if ui.selectable_label(*file == code.path, name).clicked()
                            && *file != code.path
                        {
                            switch_to = Some(file.clone());
                        }
                    }
                });
                ui.label(
                    egui::RichText::new(code.path.display().to_string())
                        .weak()
                        .small(),
                );
                if errors.is_empty() {
                    ui.label(
                        egui::RichText::new("No errors").color(Color32::from_rgb(120, 190, 120)),
                    );
                }
                for (line, message) in &errors {
                    let at = if *line > 0 {
                        format!("line {line}: ")
                    } else {
                        String::new()
                    };
                    ui.colored_label(Color32::from_rgb(240, 110, 100), format!("{at}{message}"));
                }
                ui.separator();
                let error_lines: Vec<u32> = errors.iter().map(|(l, _)| *l).collect();
                egui::ScrollArea::both()
                    .id_salt("code_scroll")
                    .show(ui, |ui| {
                        ui.horizontal_top(|ui| {
                            let lines = code.text.lines().count().max(1)
                                + usize::from(code.text.ends_with('\n'));
                            let mut gutter = LayoutJob::default();
                            for n in 1..=lines {
                                let marked = error_lines.contains(&(n as u32));
                                gutter.append(
                                    &format!("{n:>4}\n"),
                                    0.0,
                                    TextFormat::simple(
                                        FontId::monospace(13.0),
                                        if marked {
                                            Color32::from_rgb(240, 90, 80)
                                        } else {
                                            Color32::from_gray(110)
                                        },
                                    ),
                                );
                            }
                            ui.label(gutter);
                            let mut layouter =
                                |ui: &Ui, text: &dyn egui::TextBuffer, _wrap: f32| {
                                    ui.fonts_mut(|f| f.layout_job(highlighted(text.as_str())))
                                };
                            ui.add(
                                egui::TextEdit::multiline(&mut code.text)
                                    .code_editor()
                                    .desired_width(560.0)
                                    .desired_rows(24)
                                    .lock_focus(true)
                                    .layouter(&mut layouter),
                            );
                        });
                    });
            });
        if save {
            self.save_code();
        }
        if revert && let Some(code) = &mut self.code {
            code.text = code.saved.clone();
        }
        if let Some(path) = switch_to {
            let kind = self
                .code
                .as_ref()
                .map(|c| c.kind.clone())
                .unwrap_or_default();
            self.open_code_file(&kind, &path);
        }
        if !open {
            self.code = None;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wgsl_is_cut_into_tokens_that_cover_it() {
        let text = "@compute fn main() { let x = 1.5; } // done\n#include \"lib/a.wgsl\"\nvar<uniform> p: vec2<f32>;";
        let tokens = tokens(text);
        let covered: String = tokens.iter().map(|(r, _)| &text[r.clone()]).collect();
        assert_eq!(covered, text);
        let kind_of = |word: &str| {
            let start = text.find(word).unwrap();
            tokens
                .iter()
                .find(|(r, _)| r.contains(&start))
                .map(|(_, t)| *t)
                .unwrap()
        };
        assert_eq!(kind_of("@compute"), Token::Attribute);
        assert_eq!(kind_of("fn"), Token::Keyword);
        assert_eq!(kind_of("let"), Token::Keyword);
        assert_eq!(kind_of("1.5"), Token::Number);
        assert_eq!(kind_of("// done"), Token::Comment);
        assert_eq!(kind_of("#include"), Token::Directive);
        assert_eq!(kind_of("vec2"), Token::Type);
        assert_eq!(kind_of("main"), Token::Plain);
    }

    #[test]
    fn the_templates_name_the_kind() {
        assert!(
            MANIFEST_TEMPLATE
                .replace("NAME", "tint")
                .contains("name: \"tint\"")
        );
        assert!(
            MANIFEST_TEMPLATE
                .replace("NAME", "tint")
                .contains("shader: \"tint.wgsl\"")
        );
        assert!(!SHADER_TEMPLATE.replace("NAME", "tint").contains("NAME"));
    }
}
