//! Node kinds: the manifests in `nodes/` that declare a node's typed ports, parameters,
//! internal textures and compute passes. The WGSL itself is checked against a manifest by the
//! runtime's shader library; this module checks that a manifest agrees with itself.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::param::{ParamKind, ParamSpec};
use crate::ron_util::{self, TextError};
use crate::types::PortType;

/// A node kind, as read from a manifest.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NodeKind {
    /// The name graph files use in `kind: "..."`.
    pub name: String,
    /// The group the kind is listed under in node menus and listings.
    #[serde(default)]
    pub category: String,
    /// What the node does, for help text and tooltips.
    #[serde(default)]
    pub description: String,
    /// The input ports, in order: shaders see which are connected as the bits of one `u32`,
    /// bit `i` for input `i`.
    #[serde(default)]
    pub inputs: Vec<InputPort>,
    /// The output ports.
    #[serde(default)]
    pub outputs: Vec<TextureSpec>,
    /// The parameters a graph may set on nodes of this kind.
    #[serde(default)]
    pub params: Vec<ParamSpec>,
    /// Textures a node uses between its passes; they come from the runtime's pool and go
    /// back to it as soon as the node has been recorded.
    #[serde(default)]
    pub temporaries: Vec<TextureSpec>,
    /// The compute passes, run in order; empty for host kinds.
    #[serde(default)]
    pub passes: Vec<PassSpec>,
    /// Set for the few kinds the runtime implements in Rust (file input and output).
    #[serde(default)]
    pub host: Option<HostKind>,
    /// Pairs of number parameters whose first may not exceed the second (`("s_min",
    /// "s_max")`): validation refuses a node that sets them the other way round.
    #[serde(default)]
    pub ordered: Vec<(String, String)>,
    /// Parameter values at which the node passes an input on unchanged (a resize by 1, a
    /// blur of sigma 0): the runtime then hands the input's texture on as the output and
    /// runs no pass.
    #[serde(default)]
    pub identity: Option<Identity>,
    /// Declares that every pass reads only texels that the node's inputs hold or that an
    /// earlier pass of its own wrote: its outputs and temporaries may start with anything.
    /// Without it, a kind outside the standard library gets textures that read as zeros
    /// (the standard kinds are checked for it by the tests, with textures of NaN).
    #[serde(default)]
    pub writes_before_reads: bool,
    /// The manifest file this kind was read from.
    #[serde(skip)]
    pub origin: PathBuf,
    /// Set for a group: a graph used as a node kind, which evaluation expands in place
    /// (`crate::group`); such a kind has no passes of its own.
    #[serde(skip)]
    pub group: Option<std::sync::Arc<crate::group::GroupDef>>,
    /// Changes whenever the manifest or any shader it uses changes, so that nodes of this
    /// kind re-run after a reload.
    #[serde(skip)]
    pub revision: u64,
}

/// When a node's only output equals one of its inputs ([`NodeKind::identity`]).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Identity {
    /// The input passed on; of the output's type.
    pub input: String,
    /// Number parameters and the values at which the output equals the input; all must
    /// hold.
    pub when: BTreeMap<String, f64>,
}

impl Identity {
    /// Whether `params` (a node's resolved values) make the node an identity.
    pub fn holds(&self, params: &BTreeMap<String, crate::ParamValue>) -> bool {
        self.when.iter().all(|(name, value)| {
            params.get(name).and_then(crate::ParamValue::as_f64) == Some(*value)
        })
    }
}

/// Node kinds implemented by the runtime itself rather than by WGSL passes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
pub enum HostKind {
    /// Decodes an image file (parameter `path`) into its output port.
    ImageInput,
    /// Writes its input port to an image file (parameter `path`).
    ImageOutput,
    /// Outputs what its `value` input held at the previous frame, or its `initial` input
    /// where there is no previous frame: the one way to close a loop (a delay), so that the
    /// graph of one evaluation stays acyclic.
    Previous,
}

/// The input of a [`HostKind::Previous`] node that is read one frame late.
pub const DELAYED_INPUT: &str = "value";
/// Its input that gives the output where there is no previous frame.
pub const INITIAL_INPUT: &str = "initial";

/// An input port of a node kind.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InputPort {
    /// The port's name, used by graph edges and matched to a WGSL variable.
    pub name: String,
    /// What the port accepts.
    #[serde(rename = "type")]
    pub ty: PortType,
    /// An optional input may be left unconnected; the shader then reads `default` everywhere.
    #[serde(default)]
    pub optional: bool,
    /// What an unconnected optional input reads everywhere, as RGBA; channels its format lacks
    /// are dropped.
    #[serde(default)]
    pub default: [f64; 4],
    /// What the input is for, for help text.
    #[serde(default)]
    pub description: String,
}

/// An output port or an internal temporary: a texture of a port type, its size and mip levels.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TextureSpec {
    /// The texture's name: the port name graph edges use for an output, and the WGSL
    /// variable it binds unless a pass's `bind` says otherwise.
    pub name: String,
    /// The port type the texture holds.
    #[serde(rename = "type")]
    pub ty: PortType,
    /// Required for shader nodes; host nodes decide the size themselves.
    #[serde(default)]
    pub size: Option<SizeRule>,
    /// How many mip levels it has.
    #[serde(default)]
    pub levels: Levels,
    /// What the texture is, for help text.
    #[serde(default)]
    pub description: String,
}

/// How big an output or temporary is.
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub enum SizeRule {
    /// The size of another texture of this node (an input, or an earlier output/temporary).
    Like(String),
    /// Another texture's size times a factor, rounded, at least 1.
    Scaled {
        /// The texture whose size is scaled.
        like: String,
        /// The factor both sides are multiplied by; it must be positive.
        factor: Num,
    },
    /// A size of its own, in pixels.
    Fixed {
        /// The width in pixels, rounded; at least 1.
        width: Num,
        /// The height in pixels, rounded; at least 1.
        height: Num,
    },
}

/// A number fixed in the manifest or read from a numeric parameter.
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub enum Num {
    /// A number written in the manifest.
    Const(f64),
    /// The value of the node's number parameter of this name.
    Param(String),
    /// `times * parameter + plus`: a size that follows a parameter, such as the
    /// `2 r + 1` taps of a window of radius `r`.
    Affine {
        /// The node's number parameter.
        param: String,
        /// What the parameter is multiplied by.
        times: f64,
        /// What is added after.
        plus: f64,
    },
}

impl Num {
    /// The parameter the number reads, if any.
    pub fn param(&self) -> Option<&str> {
        match self {
            Num::Const(_) => None,
            Num::Param(name) | Num::Affine { param: name, .. } => Some(name),
        }
    }

    /// The number, given how to read a parameter.
    pub fn value(&self, param: impl Fn(&str) -> f64) -> f64 {
        match self {
            Num::Const(v) => *v,
            Num::Param(name) => param(name),
            Num::Affine {
                param: name,
                times,
                plus,
            } => times * param(name) + plus,
        }
    }
}

/// Mip levels of a texture. Level 0 is full size; each next level halves, rounding down.
#[derive(Clone, Debug, PartialEq, Default, Deserialize)]
pub enum Levels {
    /// Level 0 only.
    #[default]
    Single,
    /// This many levels (clamped to the full chain).
    Count(Num),
    /// Every level down to 1x1.
    Full,
}

/// One compute pass. The WGSL entry point's globals are matched to this node's textures by
/// name: a variable binds the texture of the same name unless `bind` maps it to another.
/// A `var<uniform> params` receives the node's parameters, a `var<uniform> pass_info` the
/// pass's iteration and level.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PassSpec {
    /// WGSL file, relative to the manifest's folder or to a shader root.
    pub shader: String,
    /// The WGSL entry point.
    #[serde(default = "default_entry")]
    pub entry: String,
    /// WGSL variable name -> texture name.
    #[serde(default)]
    pub bind: BTreeMap<String, String>,
    /// Values for the shader's `override` constants.
    #[serde(default)]
    pub constants: BTreeMap<String, f64>,
    /// Run the pass this many times (at least once).
    #[serde(default)]
    pub repeat: Option<Num>,
    /// For repeated passes: (read variable, write variable). Each iteration reads what the
    /// previous one wrote; the first reads the variable's own texture and the last writes
    /// the write variable's texture.
    #[serde(default)]
    pub ping_pong: Option<(String, String)>,
    /// Build a pyramid: run once per level `l` >= 1 of this texture, with its read binding
    /// on level `l - 1` and its write binding on level `l`.
    #[serde(default)]
    pub mip_chain: Option<String>,
    /// With `mip_chain`: go down the pyramid instead, from the coarsest level to the finest,
    /// once per level `l` from `levels - 2` to 0, reading level `l + 1` and writing level `l`
    /// (a multigrid's prolongation). The coarsest level is only read.
    #[serde(default)]
    pub coarse_to_fine: bool,
    /// With `mip_chain` (up the pyramid): each level is made in two 1-D dispatches of the
    /// pass, told apart by `pass_info.iteration`: 0 filters level `l - 1` along x into a
    /// scratch texture the runtime provides (the coarse width, the fine height), 1 filters
    /// that along y into level `l`. A separable filter needs no workgroup barrier this way
    /// (which software renderers run slowly) and reads each texel a few times only.
    #[serde(default)]
    pub separable: bool,
    /// This pass and the next `passes - 1` run as a group, `repeat` times over (a solver's
    /// cycle); `pass_info.group_iteration` counts the rounds.
    #[serde(default)]
    pub group: Option<PassGroup>,
}

/// Passes that run together, several times over: see [`PassSpec::group`].
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PassGroup {
    /// How many passes the group holds, counting the one that starts it.
    pub passes: u32,
    /// How many times the group runs (at least once).
    pub repeat: Num,
}

fn default_entry() -> String {
    "main".to_string()
}

/// The most inputs a node kind may have.
pub const MAX_INPUTS: usize = 32;

/// The most times a pass may repeat.
pub const MAX_REPEAT: u32 = 4096;

/// Where a manifest is wrong.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{}: {message}", file.display())]
pub struct ManifestError {
    /// The manifest file (or folder of manifests) the error is about.
    pub file: PathBuf,
    /// What is wrong.
    pub message: String,
}

impl NodeKind {
    /// Parses and checks a manifest.
    pub fn from_ron(text: &str, origin: &Path) -> Result<NodeKind, ManifestError> {
        let mut kind: NodeKind =
            ron_util::from_str(text).map_err(|e: TextError| ManifestError {
                file: origin.to_path_buf(),
                message: e.to_string(),
            })?;
        kind.origin = origin.to_path_buf();
        let problems = kind.check();
        if problems.is_empty() {
            Ok(kind)
        } else {
            Err(ManifestError {
                file: origin.to_path_buf(),
                message: format!("node kind `{}`: {}", kind.name, problems.join("; ")),
            })
        }
    }

    /// The input port of that name.
    pub fn input(&self, name: &str) -> Option<&InputPort> {
        self.inputs.iter().find(|p| p.name == name)
    }

    /// The output port of that name.
    pub fn output(&self, name: &str) -> Option<&TextureSpec> {
        self.outputs.iter().find(|p| p.name == name)
    }

    /// The parameter of that name.
    pub fn param(&self, name: &str) -> Option<&ParamSpec> {
        self.params.iter().find(|p| p.name == name)
    }

    /// The temporary of that name.
    pub fn temporary(&self, name: &str) -> Option<&TextureSpec> {
        self.temporaries.iter().find(|p| p.name == name)
    }

    /// The type of any texture of this node (input, output or temporary) by name.
    pub fn texture_type(&self, name: &str) -> Option<PortType> {
        self.input(name)
            .map(|p| p.ty)
            .or_else(|| self.output(name).map(|p| p.ty))
            .or_else(|| self.temporary(name).map(|p| p.ty))
    }

    /// A repeat count must be bounded: a constant up to [`MAX_REPEAT`], or an integer
    /// parameter whose `max` is at most that (a `u32` count from any value would be 4 billion
    /// dispatches).
    fn check_repeat_bound(&self, n: &Num, what: &str, problems: &mut Vec<String>) {
        match n {
            Num::Const(c) if !(0.0..=MAX_REPEAT as f64).contains(c) => {
                problems.push(format!("{what} is {c}; it must be from 0 to {MAX_REPEAT}"))
            }
            Num::Affine { .. } => problems.push(format!(
                "{what} must be a constant or an integer parameter, not an affine expression"
            )),
            Num::Param(name) => match self.param(name).map(|p| &p.value) {
                Some(ParamKind::Int {
                    max: Some(max),
                    min,
                    ..
                }) if *max > MAX_REPEAT as i64 || min.is_none_or(|m| m < 0) => {
                    problems.push(format!(
                        "{what} reads `{name}`, whose range must lie within 0..={MAX_REPEAT} (give it `min` and `max`)"
                    ))
                }
                Some(ParamKind::Int { max: Some(_), .. }) => {}
                Some(ParamKind::Int { max: None, .. }) => problems.push(format!(
                    "{what} reads `{name}`, which has no `max`; give it one of at most {MAX_REPEAT}"
                )),
                Some(_) => problems.push(format!("{what} reads `{name}`, which is not an integer")),
                None => {}
            },
            _ => {}
        }
    }

    /// Groups lie within the pass list and neither overlap nor nest, and their repeat counts
    /// are bounded like a pass's.
    fn check_groups(&self, problems: &mut Vec<String>) {
        let mut covered_until = 0;
        for (i, pass) in self.passes.iter().enumerate() {
            let Some(group) = &pass.group else { continue };
            let what = format!("the group starting at pass {} (`{}`)", i + 1, pass.entry);
            let end = i + group.passes as usize;
            if group.passes == 0 || end > self.passes.len() {
                problems.push(format!(
                    "{what} holds {} passes; it must hold from 1 to the {} passes from there to the end",
                    group.passes,
                    self.passes.len() - i
                ));
            }
            if i < covered_until {
                problems.push(format!(
                    "{what} lies inside an earlier group; groups do not nest"
                ));
            }
            covered_until = covered_until.max(end);
            let what = format!("the repeat count of {what}");
            if let Some(name) = group.repeat.param()
                && self.param(name).is_none()
            {
                problems.push(format!("{what} reads the unknown parameter `{name}`"));
            }
            self.check_repeat_bound(&group.repeat, &what, problems);
        }
    }

    /// Host kinds are implemented in Rust and read their ports and parameters by shape, so
    /// a manifest must give exactly the shape the code expects.
    fn check_host_shape(&self, host: HostKind, problems: &mut Vec<String>) {
        let mut wrong = |what: String| problems.push(format!("a {host:?} host kind {what}"));
        if host == HostKind::Previous {
            let names: Vec<&str> = self.inputs.iter().map(|p| p.name.as_str()).collect();
            if names != [DELAYED_INPUT, INITIAL_INPUT] {
                wrong(format!(
                    "has the inputs `{DELAYED_INPUT}` and `{INITIAL_INPUT}`, in that order"
                ));
            }
            let types: Vec<PortType> = self
                .inputs
                .iter()
                .map(|p| p.ty)
                .chain(self.outputs.iter().map(|o| o.ty))
                .collect();
            if self.outputs.len() != 1
                || types.iter().any(|t| *t != types[0] || *t == PortType::Any)
            {
                wrong("has one output, of its inputs' type (not Any)".to_string());
            }
            if self.inputs.iter().any(|p| p.optional) {
                wrong("has no optional inputs".to_string());
            }
            if self
                .outputs
                .iter()
                .any(|o| o.size.is_some() || o.levels != Levels::Single)
            {
                wrong("output takes the size of `initial`: no `size` or `levels`".to_string());
            }
            if !self.temporaries.is_empty() || !self.params.is_empty() {
                wrong("has no temporaries or parameters".to_string());
            }
            return;
        }
        match self
            .params
            .iter()
            .find(|p| p.name == "path")
            .map(|p| &p.value)
        {
            Some(ParamKind::Path { .. }) => {}
            _ => wrong("needs a `path` parameter of type Path".to_string()),
        }
        let enum_within = |name: &str, allowed: &[&str]| match self.param(name).map(|p| &p.value) {
            None => true,
            Some(ParamKind::Enum { choices, .. }) => {
                choices.iter().all(|c| allowed.contains(&c.as_str()))
            }
            Some(_) => false,
        };
        if !enum_within("encoding", &["srgb", "linear"]) {
            wrong(
                "may have an `encoding` parameter only as an Enum of \"srgb\" and \"linear\""
                    .to_string(),
            );
        }
        match host {
            HostKind::ImageInput => {
                if !self.inputs.is_empty() {
                    wrong("takes no inputs".to_string());
                }
                if self.outputs.len() != 1 {
                    wrong(format!(
                        "has exactly one output, not {}",
                        self.outputs.len()
                    ));
                }
                if self
                    .outputs
                    .iter()
                    .any(|o| o.size.is_some() || o.levels != Levels::Single)
                {
                    wrong("output takes the file's size: no `size` or `levels`".to_string());
                }
                if !self.temporaries.is_empty() {
                    wrong("has no temporaries".to_string());
                }
            }
            HostKind::Previous => {}
            HostKind::ImageOutput => {
                if self.inputs.len() != 1 {
                    wrong(format!("has exactly one input, not {}", self.inputs.len()));
                }
                if !self.outputs.is_empty() || !self.temporaries.is_empty() {
                    wrong("has no outputs or temporaries".to_string());
                }
                if !enum_within("bits", &["8", "16"]) {
                    wrong(
                        "may have a `bits` parameter only as an Enum of \"8\" and \"16\""
                            .to_string(),
                    );
                }
            }
        }
    }

    /// What is wrong with an `identity` declaration.
    fn check_identity(&self, identity: &Identity, problems: &mut Vec<String>) {
        match (self.input(&identity.input), self.outputs.as_slice()) {
            (None, _) => problems.push(format!(
                "`identity` passes on the unknown input `{}`",
                identity.input
            )),
            (Some(input), [output]) if input.ty != output.ty => problems.push(format!(
                "`identity` passes the {:?} input `{}` on as the {:?} output `{}`",
                input.ty, input.name, output.ty, output.name
            )),
            (Some(_), [_]) => {}
            (Some(_), _) => problems.push("`identity` needs a kind with one output".to_string()),
        }
        for name in identity.when.keys() {
            if !matches!(
                self.param(name).map(|p| &p.value),
                Some(ParamKind::Float { .. } | ParamKind::Int { .. })
            ) {
                problems.push(format!(
                    "`identity` names `{name}`, which is not a number parameter"
                ));
            }
        }
    }

    /// Everything wrong with the manifest on its own, without looking at shaders.
    pub fn check(&self) -> Vec<String> {
        let mut problems = Vec::new();
        if !crate::graph::is_valid_id(&self.name) {
            problems.push(format!(
                "the kind name `{}` may use only letters, digits, `_` and `-`",
                self.name
            ));
        }
        let mut seen = BTreeSet::new();
        let names = self
            .inputs
            .iter()
            .map(|p| p.name.as_str())
            .chain(self.outputs.iter().map(|p| p.name.as_str()))
            .chain(self.temporaries.iter().map(|p| p.name.as_str()));
        for name in names {
            if !seen.insert(name) {
                problems.push(format!("the texture name `{name}` is used twice"));
            }
            if !crate::graph::is_valid_id(name) {
                problems.push(format!(
                    "the port name `{name}` may use only letters, digits, `_` and `-`"
                ));
            }
        }
        let mut param_names = BTreeSet::new();
        for p in &self.params {
            if !param_names.insert(p.name.as_str()) {
                problems.push(format!("the parameter `{}` is declared twice", p.name));
            }
            if let Err(e) = p.value.check(&p.value.default_value()) {
                problems.push(format!(
                    "the default of parameter `{}` is invalid: {e}",
                    p.name
                ));
            }
            if let Err(e) = p.value.check_slider() {
                problems.push(format!("parameter `{}`: {e}", p.name));
            }
        }
        for input in &self.inputs {
            if input.ty == PortType::Any && self.host.is_none() {
                problems.push(format!(
                    "input `{}`: only host nodes may take `Any`",
                    input.name
                ));
            }
        }
        let check_num = |num: &Num, what: &str, problems: &mut Vec<String>| {
            if let Some(name) = num.param() {
                match self.param(name).map(|p| &p.value) {
                    Some(ParamKind::Float { .. } | ParamKind::Int { .. }) => {}
                    Some(other) => problems.push(format!(
                        "{what} reads parameter `{name}`, which is {} rather than a number",
                        other.type_name()
                    )),
                    None => problems.push(format!("{what} reads the unknown parameter `{name}`")),
                }
            }
        };
        // Size rules may refer to inputs and to textures declared before them.
        let mut known: BTreeSet<&str> = self.inputs.iter().map(|p| p.name.as_str()).collect();
        for tex in self.outputs.iter().chain(&self.temporaries) {
            if tex.ty == PortType::Any {
                problems.push(format!(
                    "`{}`: outputs and temporaries need a concrete type",
                    tex.name
                ));
            }
            match (&tex.size, self.host) {
                (None, None) => problems.push(format!("`{}` needs a `size`", tex.name)),
                (Some(SizeRule::Like(other)), _) | (Some(SizeRule::Scaled { like: other, .. }), _)
                    if !known.contains(other.as_str()) =>
                {
                    problems.push(format!(
                        "`{}` takes its size from `{other}`, which is not an input or an earlier texture",
                        tex.name
                    ))
                }
                _ => {}
            }
            match &tex.size {
                Some(SizeRule::Scaled { factor, .. }) => check_num(
                    factor,
                    &format!("the size of `{}`", tex.name),
                    &mut problems,
                ),
                Some(SizeRule::Fixed { width, height }) => {
                    check_num(
                        width,
                        &format!("the width of `{}`", tex.name),
                        &mut problems,
                    );
                    check_num(
                        height,
                        &format!("the height of `{}`", tex.name),
                        &mut problems,
                    );
                }
                _ => {}
            }
            if let Levels::Count(n) = &tex.levels {
                check_num(n, &format!("the levels of `{}`", tex.name), &mut problems);
            }
            known.insert(tex.name.as_str());
        }
        for (low, high) in &self.ordered {
            for name in [low, high] {
                match self.param(name).map(|p| &p.value) {
                    Some(ParamKind::Float { .. } | ParamKind::Int { .. }) => {}
                    _ => problems.push(format!(
                        "`ordered` names `{name}`, which is not a number parameter"
                    )),
                }
            }
        }
        if let Some(identity) = &self.identity {
            self.check_identity(identity, &mut problems);
        }
        if self.inputs.len() > MAX_INPUTS {
            problems.push(format!(
                "{} inputs; a node may have at most {MAX_INPUTS} (shaders see which are connected as bits of one u32)",
                self.inputs.len()
            ));
        }
        if let Some(host) = self.host {
            self.check_host_shape(host, &mut problems);
        }
        match self.host {
            Some(_) if !self.passes.is_empty() => {
                problems.push("host nodes have no passes".to_string())
            }
            None if self.passes.is_empty() => {
                problems.push("a shader node needs at least one pass".to_string())
            }
            _ => {}
        }
        if self.host.is_none() && self.outputs.is_empty() {
            problems.push("a shader node needs at least one output".to_string());
        }
        for (i, pass) in self.passes.iter().enumerate() {
            let what = format!("pass {} (`{}`)", i + 1, pass.entry);
            for resource in pass.bind.values() {
                if self.texture_type(resource).is_none() {
                    problems.push(format!("{what} binds the unknown texture `{resource}`"));
                }
            }
            if let Some(n) = &pass.repeat {
                let what = format!("the repeat count of {what}");
                check_num(n, &what, &mut problems);
                self.check_repeat_bound(n, &what, &mut problems);
            }
            if pass.ping_pong.is_some() && pass.repeat.is_none() {
                problems.push(format!("{what} has `ping_pong` but no `repeat`"));
            }
            if let Some(chain) = &pass.mip_chain {
                let levels = self
                    .outputs
                    .iter()
                    .chain(&self.temporaries)
                    .find(|t| &t.name == chain)
                    .map(|t| &t.levels);
                match levels {
                    None => problems.push(format!(
                        "{what} builds the pyramid of `{chain}`, which is not an output or temporary"
                    )),
                    Some(Levels::Single) => problems.push(format!(
                        "{what} builds the pyramid of `{chain}`, which has a single level"
                    )),
                    Some(_) => {}
                }
                if pass.ping_pong.is_some() {
                    problems.push(format!(
                        "{what}: `mip_chain` and `ping_pong` cannot be combined"
                    ));
                }
                if pass.separable && pass.coarse_to_fine {
                    problems.push(format!(
                        "{what}: `separable` builds a pyramid upwards, not with `coarse_to_fine`"
                    ));
                }
            } else if pass.coarse_to_fine {
                problems.push(format!("{what} has `coarse_to_fine` but no `mip_chain`"));
            } else if pass.separable {
                problems.push(format!("{what} has `separable` but no `mip_chain`"));
            }
        }
        self.check_groups(&mut problems);
        problems
    }
}
