//! WGSL sources: `#include` resolution with a map back to the original files and lines,
//! parsing and validation with naga, and reflection of an entry point's bindings.

use std::collections::BTreeSet;
use std::fmt;
use std::path::{Path, PathBuf};

use naga::common::wgsl::TypeContext;
use naga::valid::{Capabilities, ValidationFlags, Validator};
use warpgraph_graph::StorageFormat;

/// A WGSL error located in the file where the offending line was written.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub struct ShaderError {
    /// The file the offending line was written in, includes traced back.
    pub file: PathBuf,
    /// 1-based; 0 when the error has no position.
    pub line: u32,
    /// 1-based, in bytes; 0 when the error has no position.
    pub column: u32,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for ShaderError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line > 0 {
            write!(
                f,
                "{}:{}:{}: {}",
                self.file.display(),
                self.line,
                self.column,
                self.message
            )
        } else {
            write!(f, "{}: {}", self.file.display(), self.message)
        }
    }
}

/// Lines `first_line..first_line + lines` of the combined text come from `file`, starting
/// at its line `file_line`.
#[derive(Clone, Debug)]
struct Segment {
    first_line: u32,
    lines: u32,
    file: PathBuf,
    file_line: u32,
}

/// A shader with its includes spliced in.
#[derive(Clone, Debug)]
pub struct ShaderSource {
    /// The file that was asked for.
    pub path: PathBuf,
    /// The combined WGSL text.
    pub text: String,
    /// Every file that went into `text`, the main one first.
    pub files: Vec<PathBuf>,
    segments: Vec<Segment>,
}

const INCLUDE: &str = "#include";
/// `#requires NAME...` marks a shared file that uses names its includer defines (such as
/// `alias PyramidTarget = ...;`); such a file is only valid as part of its includer.
pub const REQUIRES: &str = "#requires";

/// Whether a WGSL text declares `#requires`: it is a template completed by its includers.
pub fn is_template(text: &str) -> bool {
    text.lines().any(|l| l.trim_start().starts_with(REQUIRES))
}

impl ShaderSource {
    /// Reads `path` and splices in every `#include "file.wgsl"` line, each file once. An
    /// include is looked up beside the including file, then in each of `roots`.
    pub fn load(path: &Path, roots: &[PathBuf]) -> Result<ShaderSource, ShaderError> {
        Self::assemble(path, None, roots)
    }

    /// As [`ShaderSource::load`], for a main file whose text is given (includes are still
    /// read from the roots). Used by the fuzz targets of the preprocessor.
    pub fn from_text(
        path: &Path,
        text: &str,
        roots: &[PathBuf],
    ) -> Result<ShaderSource, ShaderError> {
        Self::assemble(path, Some(text.to_string()), roots)
    }

    fn assemble(
        path: &Path,
        text: Option<String>,
        roots: &[PathBuf],
    ) -> Result<ShaderSource, ShaderError> {
        let mut source = ShaderSource {
            path: path.to_path_buf(),
            text: String::new(),
            files: Vec::new(),
            segments: Vec::new(),
        };
        let mut seen = BTreeSet::new();
        source.splice(path, text, roots, &mut seen)?;
        Ok(source)
    }

    fn splice(
        &mut self,
        path: &Path,
        given: Option<String>,
        roots: &[PathBuf],
        seen: &mut BTreeSet<PathBuf>,
    ) -> Result<(), ShaderError> {
        let canonical = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
        if !seen.insert(canonical) {
            return Ok(());
        }
        let text = match given {
            Some(text) => text,
            None => warpgraph_files::read_text(path, warpgraph_files::FileRole::Shader).map_err(
                |e| ShaderError {
                    file: path.to_path_buf(),
                    line: 0,
                    column: 0,
                    message: format!("cannot read the shader: {}", without_path(&e)),
                },
            )?,
        };
        self.files.push(path.to_path_buf());
        let mut pending_start: Option<u32> = None;
        for (i, line) in text.lines().enumerate() {
            let file_line = i as u32 + 1;
            let trimmed = line.trim_start();
            if trimmed.starts_with(REQUIRES) {
                self.push_line(path, file_line, "", &mut pending_start);
                continue;
            }
            if let Some(rest) = trimmed.strip_prefix(INCLUDE) {
                let name = rest.trim().trim_matches('"');
                if rest.trim().len() < 2
                    || !rest.trim().starts_with('"')
                    || !rest.trim().ends_with('"')
                {
                    return Err(ShaderError {
                        file: path.to_path_buf(),
                        line: file_line,
                        column: 1,
                        message: "expected `#include \"file.wgsl\"`".to_string(),
                    });
                }
                let found = resolve_include(name, path, roots).map_err(|message| ShaderError {
                    file: path.to_path_buf(),
                    line: file_line,
                    column: (line.len() - trimmed.len()) as u32 + 1,
                    message,
                })?;
                pending_start = None;
                self.splice(&found, None, roots, seen)?;
                // Keep line numbers honest: the include line itself becomes a blank line.
                self.push_line(path, file_line, "", &mut pending_start);
                continue;
            }
            self.push_line(path, file_line, line, &mut pending_start);
        }
        Ok(())
    }

    fn push_line(&mut self, file: &Path, file_line: u32, line: &str, pending: &mut Option<u32>) {
        let combined_line = self.text.matches('\n').count() as u32 + 1;
        self.text.push_str(line);
        self.text.push('\n');
        match (pending.as_ref(), self.segments.last_mut()) {
            (Some(_), Some(last)) if last.file == file => last.lines += 1,
            _ => {
                self.segments.push(Segment {
                    first_line: combined_line,
                    lines: 1,
                    file: file.to_path_buf(),
                    file_line,
                });
                *pending = Some(combined_line);
            }
        }
    }

    /// The original file and line of a line of the combined text.
    pub fn locate(&self, combined_line: u32) -> (PathBuf, u32) {
        for seg in &self.segments {
            if combined_line >= seg.first_line && combined_line < seg.first_line + seg.lines {
                return (
                    seg.file.clone(),
                    seg.file_line + (combined_line - seg.first_line),
                );
            }
        }
        (self.path.clone(), combined_line)
    }

    /// An error at a span of the combined text, located in its original file.
    pub fn error_at(&self, span: naga::Span, message: impl Into<String>) -> ShaderError {
        if span.is_defined() {
            let loc = span.location(&self.text);
            let (file, line) = self.locate(loc.line_number);
            ShaderError {
                file,
                line,
                column: loc.line_position,
                message: message.into(),
            }
        } else {
            ShaderError {
                file: self.path.clone(),
                line: 0,
                column: 0,
                message: message.into(),
            }
        }
    }
}

/// A file error's message without the path in front (the shader error names the file).
fn without_path(e: &warpgraph_files::FileError) -> String {
    let text = e.to_string();
    let prefix = format!("{}: ", e.path().display());
    text.strip_prefix(&prefix).unwrap_or(&text).to_string()
}

/// Where `#include "name"` is: beside the including file, then in each root. Only `.wgsl`
/// files inside the node folders' shader roots can be included, so a shader (or a graph
/// someone sent with it) cannot pull in, and have an error message quote, any other file.
fn resolve_include(name: &str, from: &Path, roots: &[PathBuf]) -> Result<PathBuf, String> {
    find_in_roots(name, from.parent(), roots).ok_or_else(|| {
        if !name.ends_with(".wgsl") {
            format!("`#include \"{name}\"`: only .wgsl files can be included")
        } else {
            format!(
                "cannot find the included file `{name}` inside the shader folders ({})",
                roots
                    .iter()
                    .map(|r| warpgraph_files::paths::normalize(r).display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        }
    })
}

/// The first existing `.wgsl` file named `name` in `first` (when that folder is itself
/// inside a root) or in a root, never outside the roots (no absolute names, no `..` out, no
/// link out).
pub fn find_in_roots(name: &str, first: Option<&Path>, roots: &[PathBuf]) -> Option<PathBuf> {
    if !name.ends_with(".wgsl") {
        return None;
    }
    let inside_roots = |p: &Path| {
        let id = warpgraph_files::paths::identity(p);
        roots
            .iter()
            .any(|r| id.starts_with(warpgraph_files::paths::identity(r)))
    };
    first
        .filter(|d| inside_roots(d))
        .into_iter()
        .chain(roots.iter().map(PathBuf::as_path))
        .filter_map(|base| warpgraph_files::paths::confine(base, Path::new(name), false).ok())
        .filter(|p| inside_roots(p))
        .find(|p| warpgraph_files::paths::is_file(p))
}

/// `text` with each storage format of `substitutions` (declared, stored) replaced by its
/// stored format, for a device that keeps some formats in wider ones
/// ([`crate::gpu::StoredFormats`]). A texel format can only appear as an identifier
/// (`texture_storage_2d<rg32float, write>`); comments are left alone, and lines keep
/// their numbers, so messages still point at the files.
pub fn with_stored_formats<'a>(
    text: &'a str,
    substitutions: &[(StorageFormat, StorageFormat)],
) -> std::borrow::Cow<'a, str> {
    if substitutions.is_empty() {
        return text.into();
    }
    let bytes = text.as_bytes();
    let mut out = String::with_capacity(text.len() + 64);
    let mut copied = 0;
    let mut i = 0;
    let mut block_depth = 0u32;
    while i < bytes.len() {
        let rest = &bytes[i..];
        if block_depth > 0 {
            if rest.starts_with(b"*/") {
                block_depth -= 1;
                i += 2;
            } else if rest.starts_with(b"/*") {
                block_depth += 1;
                i += 2;
            } else {
                i += 1;
            }
        } else if rest.starts_with(b"//") {
            i += rest.iter().position(|b| *b == b'\n').unwrap_or(rest.len());
        } else if rest.starts_with(b"/*") {
            block_depth = 1;
            i += 2;
        } else if bytes[i].is_ascii_alphabetic() || bytes[i] == b'_' {
            let end = i + rest
                .iter()
                .position(|b| !(b.is_ascii_alphanumeric() || *b == b'_'))
                .unwrap_or(rest.len());
            let word = &text[i..end];
            if let Some((_, stored)) = substitutions
                .iter()
                .find(|(declared, _)| declared.wgsl_name() == word)
            {
                out.push_str(&text[copied..i]);
                out.push_str(stored.wgsl_name());
                copied = end;
            }
            i = end;
        } else {
            i += 1;
        }
    }
    if copied == 0 {
        return text.into();
    }
    out.push_str(&text[copied..]);
    out.into()
}

/// A parsed and validated shader.
pub struct ParsedShader {
    /// The source it was parsed from.
    pub source: ShaderSource,
    /// The module naga parsed.
    pub module: naga::Module,
    /// naga's validation results, which tell reflection the globals each entry point uses.
    pub info: naga::valid::ModuleInfo,
}

/// Parses and validates WGSL with naga; errors point into the original files.
pub fn parse(source: ShaderSource) -> Result<ParsedShader, ShaderError> {
    let module = naga::front::wgsl::parse_str(&source.text).map_err(|e| {
        let span = e.labels().next().map(|(s, _)| s).unwrap_or_default();
        let mut message = e.message().to_string();
        if let Some((_, label)) = e.labels().next()
            && !label.is_empty()
        {
            message = format!("{message} ({label})");
        }
        source.error_at(span, message)
    })?;
    check_binding_numbers(&source, &module)?;
    let mut validator = Validator::new(ValidationFlags::all(), Capabilities::default());
    let info = validator.validate(&module).map_err(|e| {
        let span = e.spans().next().map(|(s, _)| *s).unwrap_or_default();
        let mut message = e.as_inner().to_string();
        let mut source_err: Option<&dyn std::error::Error> =
            std::error::Error::source(e.as_inner());
        while let Some(inner) = source_err {
            message = format!("{message}: {inner}");
            source_err = inner.source();
        }
        source.error_at(span, message)
    })?;
    Ok(ParsedShader {
        source,
        module,
        info,
    })
}

/// Two globals of one shader with the same group and binding: refused with both named,
/// since one may come from an included file (naga's own message names neither).
fn check_binding_numbers(source: &ShaderSource, module: &naga::Module) -> Result<(), ShaderError> {
    let mut taken: std::collections::HashMap<(u32, u32), naga::Handle<naga::GlobalVariable>> =
        std::collections::HashMap::new();
    for (handle, var) in module.global_variables.iter() {
        let Some(binding) = &var.binding else {
            continue;
        };
        if let Some(first) = taken.insert((binding.group, binding.binding), handle) {
            let other = source.error_at(module.global_variables.get_span(first), "");
            let name = |h: naga::Handle<naga::GlobalVariable>| {
                module.global_variables[h].name.clone().unwrap_or_default()
            };
            return Err(source.error_at(
                module.global_variables.get_span(handle),
                format!(
                    "`{}` takes @group({}) @binding({}), which `{}` already takes ({} line {}); give it another number",
                    name(handle),
                    binding.group,
                    binding.binding,
                    name(first),
                    other.file.display(),
                    other.line
                ),
            ));
        }
    }
    Ok(())
}

/// The scalar and vector types a uniform member may have.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UniformType {
    /// An `f32` scalar.
    F32,
    /// An `i32` scalar.
    I32,
    /// A `u32` scalar.
    U32,
    /// A `vec2<f32>`.
    Vec2F32,
    /// A `vec4<f32>`.
    Vec4F32,
}

impl fmt::Display for UniformType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            UniformType::F32 => "f32",
            UniformType::I32 => "i32",
            UniformType::U32 => "u32",
            UniformType::Vec2F32 => "vec2<f32>",
            UniformType::Vec4F32 => "vec4<f32>",
        })
    }
}

/// A member of a uniform struct, as naga laid it out.
#[derive(Clone, Debug, PartialEq)]
pub struct UniformMember {
    /// The member's name.
    pub name: String,
    /// Its offset from the start of the struct, in bytes.
    pub offset: u32,
    /// `None` for a type no parameter can fill; the library reports it.
    pub ty: Option<UniformType>,
    /// Its type as WGSL writes it, for messages.
    pub type_text: String,
}

/// Layout of a uniform struct, as naga computed it.
#[derive(Clone, Debug, PartialEq)]
pub struct UniformLayout {
    /// The struct's size, in bytes.
    pub size: u32,
    /// Its members, in declaration order.
    pub members: Vec<UniformMember>,
}

/// What a global variable used by an entry point is.
#[derive(Clone, Debug, PartialEq)]
pub enum GlobalKind {
    /// `texture_2d<f32>`.
    SampledTexture,
    /// `texture_storage_2d<FORMAT, write>`.
    StorageTexture {
        /// The texel format it declares.
        format: naga::StorageFormat,
        /// Whether its access is `write` only (not `read` or `read_write`).
        write_only: bool,
    },
    /// A `var<uniform>` of a struct type, with its layout.
    Uniform(UniformLayout),
    /// A `sampler` (not a comparison sampler).
    Sampler,
    /// Anything else (comparison samplers, buffers, arrays...), described for the error
    /// message.
    Unsupported(String),
}

/// A global variable an entry point uses, with its binding.
#[derive(Clone, Debug)]
pub struct ReflectedGlobal {
    /// The variable's name in WGSL.
    pub name: String,
    /// Its `@group`.
    pub group: u32,
    /// Its `@binding`.
    pub binding: u32,
    /// What it is.
    pub kind: GlobalKind,
    /// Where it is declared in the combined text (see [`ShaderSource::error_at`]).
    pub span: naga::Span,
}

/// The interface of one compute entry point.
#[derive(Clone, Debug)]
pub struct EntryReflection {
    /// The entry point's `@workgroup_size`: x, y and z.
    pub workgroup_size: [u32; 3],
    /// The bound globals it uses, sorted by group and binding.
    pub globals: Vec<ReflectedGlobal>,
}

impl ParsedShader {
    /// The names of the shader's `override` constants.
    pub fn override_names(&self) -> Vec<String> {
        self.module
            .overrides
            .iter()
            .filter_map(|(_, o)| o.name.clone())
            .collect()
    }

    /// The bindings used by compute entry point `entry`, or `None` if there is none.
    pub fn reflect(&self, entry: &str) -> Option<EntryReflection> {
        let (index, ep) = self
            .module
            .entry_points
            .iter()
            .enumerate()
            .find(|(_, ep)| ep.name == entry && ep.stage == naga::ShaderStage::Compute)?;
        let uses = self.info.get_entry_point(index);
        let mut layouter = naga::proc::Layouter::default();
        // Layout failures surface as a validation error first; a failure here leaves sizes at 0.
        let _ = layouter.update(self.module.to_ctx());
        let mut globals = Vec::new();
        for (handle, var) in self.module.global_variables.iter() {
            if uses[handle].is_empty() {
                continue;
            }
            let Some(binding) = &var.binding else {
                continue;
            };
            let ty = &self.module.types[var.ty];
            let kind = match (&var.space, &ty.inner) {
                (
                    naga::AddressSpace::Handle,
                    naga::TypeInner::Image {
                        dim: naga::ImageDimension::D2,
                        arrayed: false,
                        class:
                            naga::ImageClass::Sampled {
                                kind: naga::ScalarKind::Float,
                                multi: false,
                            },
                    },
                ) => GlobalKind::SampledTexture,
                (
                    naga::AddressSpace::Handle,
                    naga::TypeInner::Image {
                        dim: naga::ImageDimension::D2,
                        arrayed: false,
                        class: naga::ImageClass::Storage { format, access },
                    },
                ) => GlobalKind::StorageTexture {
                    format: *format,
                    write_only: *access == naga::StorageAccess::STORE,
                },
                (naga::AddressSpace::Handle, naga::TypeInner::Sampler { comparison: false }) => {
                    GlobalKind::Sampler
                }
                (naga::AddressSpace::Uniform, naga::TypeInner::Struct { members, span }) => {
                    GlobalKind::Uniform(UniformLayout {
                        size: *span,
                        members: members
                            .iter()
                            .map(|m| {
                                let inner = &self.module.types[m.ty].inner;
                                UniformMember {
                                    name: m.name.clone().unwrap_or_default(),
                                    offset: m.offset,
                                    ty: uniform_type(inner),
                                    type_text: self.module.to_ctx().type_to_string(m.ty),
                                }
                            })
                            .collect(),
                    })
                }
                (space, _) => GlobalKind::Unsupported(format!(
                    "{} in address space {:?}",
                    self.module.to_ctx().type_to_string(var.ty),
                    space
                )),
            };
            globals.push(ReflectedGlobal {
                name: var.name.clone().unwrap_or_default(),
                group: binding.group,
                binding: binding.binding,
                kind,
                span: self.module.global_variables.get_span(handle),
            });
        }
        globals.sort_by_key(|g| (g.group, g.binding));
        Some(EntryReflection {
            workgroup_size: ep.workgroup_size,
            globals,
        })
    }
}

fn uniform_type(inner: &naga::TypeInner) -> Option<UniformType> {
    use naga::{Scalar, TypeInner, VectorSize};
    match inner {
        TypeInner::Scalar(Scalar::F32) => Some(UniformType::F32),
        TypeInner::Scalar(Scalar::I32) => Some(UniformType::I32),
        TypeInner::Scalar(Scalar::U32) => Some(UniformType::U32),
        TypeInner::Vector {
            size: VectorSize::Bi,
            scalar: Scalar::F32,
        } => Some(UniformType::Vec2F32),
        TypeInner::Vector {
            size: VectorSize::Quad,
            scalar: Scalar::F32,
        } => Some(UniformType::Vec4F32),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stored_formats_replace_identifiers_only() {
        let text = "// rg32float in a comment\n@group(0) @binding(0) var out: texture_storage_2d<rg32float, write>;\n/* rg32float /* nested rg32float */ still */ var<private> my_rg32float_x: f32;\n";
        let swapped = with_stored_formats(
            text,
            &[(StorageFormat::Rg32Float, StorageFormat::Rgba32Float)],
        );
        assert_eq!(
            swapped,
            "// rg32float in a comment\n@group(0) @binding(0) var out: texture_storage_2d<rgba32float, write>;\n/* rg32float /* nested rg32float */ still */ var<private> my_rg32float_x: f32;\n"
        );
        assert!(matches!(
            with_stored_formats(text, &[]),
            std::borrow::Cow::Borrowed(_)
        ));
    }
}
