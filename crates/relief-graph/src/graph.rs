//! Declaring passes and resources; no validation happens here (see `compile`).

/// Description of a transient texture the graph allocates.
///
/// Two transients may share one physical texture when their lifetimes do not overlap and
/// [`TextureInfo::compatible`] holds; the label is only for debuggers and never blocks sharing.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct TextureInfo {
    /// Width and height in texels.
    pub size: (u32, u32),
    /// Texel format.
    pub format: wgpu::TextureFormat,
    /// How passes use the texture; must cover every use, as wgpu validates it.
    pub usage: wgpu::TextureUsages,
    /// Debug label; defaults to the resource name when `None`.
    pub label: Option<String>,
}

impl TextureInfo {
    /// A 2D texture description without a label.
    pub fn new(size: (u32, u32), format: wgpu::TextureFormat, usage: wgpu::TextureUsages) -> Self {
        Self {
            size,
            format,
            usage,
            label: None,
        }
    }

    /// Sets the debug label.
    #[must_use]
    pub fn with_label(mut self, label: impl Into<String>) -> Self {
        self.label = Some(label.into());
        self
    }

    /// Whether one physical texture can serve both descriptions (everything but the label
    /// matches).
    pub fn compatible(&self, other: &Self) -> bool {
        self.size == other.size && self.format == other.format && self.usage == other.usage
    }
}

/// Which kind of GPU pass a node records.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PassKind {
    /// Rasterisation into colour/depth attachments.
    Render,
    /// Compute dispatches, e.g. per-pixel ray marching into a storage texture.
    Compute,
    /// Texture-to-texture copies: no shader runs (a result already in the target's format).
    Copy,
}

#[derive(Debug, Clone)]
pub(crate) struct PassDecl {
    pub(crate) name: String,
    pub(crate) kind: PassKind,
    pub(crate) creates: Vec<(String, TextureInfo)>,
    pub(crate) reads: Vec<String>,
    pub(crate) writes: Vec<String>,
    pub(crate) required: bool,
}

impl PassDecl {
    pub(crate) fn produces(&self, resource: &str) -> bool {
        self.writes.iter().any(|w| w == resource) || self.creates.iter().any(|(c, _)| c == resource)
    }
}

/// A set of passes and the resources they exchange, compiled into a [`crate::GraphPlan`].
///
/// Resources are named by strings. Every write makes a new version of a resource; writers of one
/// resource run in the order they were declared, each after the previous one. A read always sees
/// the final version, so passes may be declared in any order otherwise.
#[derive(Debug, Clone, Default)]
pub struct RenderGraph {
    pub(crate) imports: Vec<String>,
    pub(crate) passes: Vec<PassDecl>,
    pub(crate) outputs: Vec<String>,
}

impl RenderGraph {
    /// An empty graph.
    pub fn new() -> Self {
        Self::default()
    }

    /// Declares a resource that lives outside the graph (the swapchain view, an offscreen
    /// target, a material texture); the caller binds its view at execution time.
    pub fn import(&mut self, name: &str) -> &mut Self {
        self.imports.push(name.to_owned());
        self
    }

    /// Adds a pass; declare its resources on the returned builder.
    pub fn add_pass(&mut self, name: &str, kind: PassKind) -> PassBuilder<'_> {
        self.passes.push(PassDecl {
            name: name.to_owned(),
            kind,
            creates: Vec::new(),
            reads: Vec::new(),
            writes: Vec::new(),
            required: false,
        });
        let index = self.passes.len() - 1;
        PassBuilder {
            pass: &mut self.passes[index],
        }
    }

    /// Marks a resource as something the frame must produce; passes that do not contribute to
    /// an output (and are not required) are culled.
    pub fn output(&mut self, name: &str) -> &mut Self {
        self.outputs.push(name.to_owned());
        self
    }
}

/// Declares what one pass creates, reads and writes.
#[derive(Debug)]
pub struct PassBuilder<'a> {
    pass: &'a mut PassDecl,
}

impl PassBuilder<'_> {
    /// The pass creates (and writes the first version of) a transient texture.
    pub fn creates(self, name: &str, info: TextureInfo) -> Self {
        self.pass.creates.push((name.to_owned(), info));
        self
    }

    /// The pass reads the final version of a resource.
    pub fn reads(self, name: &str) -> Self {
        self.pass.reads.push(name.to_owned());
        self
    }

    /// The pass modifies a resource: it runs after the previous writer and makes a new version.
    pub fn writes(self, name: &str) -> Self {
        self.pass.writes.push(name.to_owned());
        self
    }

    /// Keeps the pass even when no output needs it (side effects such as a readback).
    pub fn required(self) -> Self {
        self.pass.required = true;
        self
    }
}
