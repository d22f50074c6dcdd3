use thiserror::Error;

/// Everything that can go wrong while compiling or executing a [`crate::RenderGraph`].
///
/// Builder calls never fail on their own so that pass declarations can be chained; their
/// mistakes surface here, from [`crate::RenderGraph::compile`], naming the passes and resources
/// involved.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[non_exhaustive]
pub enum GraphError {
    /// Two passes were added under the same name.
    #[error("pass \"{pass}\" is declared twice")]
    DuplicatePass {
        /// The repeated pass name.
        pass: String,
    },
    /// A resource was imported or created more than once.
    #[error("resource \"{resource}\" is defined twice: by {first} and by {second}")]
    DuplicateResource {
        /// The resource name.
        resource: String,
        /// Who defined it first: `import` or `pass "name"`.
        first: String,
        /// Who defined it again.
        second: String,
    },
    /// A pass reads or writes a name that is neither imported nor created by any pass.
    #[error("pass \"{pass}\" uses unknown resource \"{resource}\"")]
    UnknownResource {
        /// The pass that uses the name.
        pass: String,
        /// The name nobody defines.
        resource: String,
    },
    /// A graph output names a resource nobody defines.
    #[error("output \"{resource}\" is neither imported nor created by any pass")]
    UnknownOutput {
        /// The output name.
        resource: String,
    },
    /// A pass writes a transient that is created by a pass declared after it.
    ///
    /// Writes chain in declaration order, so the creator has to come first.
    #[error(
        "pass \"{pass}\" writes \"{resource}\" before pass \"{creator}\" creates it \
         (declare the creator first)"
    )]
    ResourceWrittenBeforeCreated {
        /// The writing pass.
        pass: String,
        /// The resource.
        resource: String,
        /// The pass that creates the resource.
        creator: String,
    },
    /// The passes depend on each other in a loop.
    #[error("dependency cycle between passes: {}", passes.join(" -> "))]
    Cycle {
        /// The passes on the loop, each depending on the next; the first is repeated at the end.
        passes: Vec<String>,
    },
    /// A pass asked for a view the caller did not provide (imported) or the pool has not
    /// prepared (transient).
    #[error("no texture view bound for resource \"{resource}\"")]
    MissingView {
        /// The resource name.
        resource: String,
    },
    /// The plan schedules a pass for which no [`crate::PassNode`] was supplied.
    #[error("no node supplied to record pass \"{pass}\"")]
    MissingNode {
        /// The pass name.
        pass: String,
    },
}
