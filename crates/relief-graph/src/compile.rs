//! Ordering, culling and transient allocation.

use std::collections::{HashMap, HashSet};

use crate::error::GraphError;
use crate::graph::{PassDecl, PassKind, RenderGraph, TextureInfo};

/// The result of [`RenderGraph::compile`]: what to run, in which order, on which textures.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GraphPlan {
    /// Pass names in execution order.
    pub order: Vec<String>,
    /// Passes dropped because neither an output nor a required pass depends on them, in
    /// declaration order.
    pub culled: Vec<String>,
    /// Transients of the scheduled passes, by first use.
    pub transients: Vec<TransientPlan>,
    kinds: Vec<PassKind>,
}

impl GraphPlan {
    /// The kind of a scheduled pass, `None` if it is culled or unknown.
    pub fn kind(&self, pass: &str) -> Option<PassKind> {
        let index = self.order.iter().position(|p| p == pass)?;
        self.kinds.get(index).copied()
    }

    /// Number of physical textures the transients need.
    pub fn slot_count(&self) -> usize {
        self.transients
            .iter()
            .map(|t| t.slot + 1)
            .max()
            .unwrap_or(0)
    }
}

/// Lifetime and placement of one transient.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TransientPlan {
    /// Resource name.
    pub resource: String,
    /// Its description.
    pub info: TextureInfo,
    /// Index into [`GraphPlan::order`] of the first pass that touches it.
    pub first_use: usize,
    /// Index into [`GraphPlan::order`] of the last pass that touches it; the end of the frame
    /// for an output, whose contents the caller still needs afterwards.
    pub last_use: usize,
    /// Physical texture index; transients whose lifetimes do not overlap and whose
    /// descriptions are compatible share one.
    pub slot: usize,
}

enum Origin {
    Imported,
    Created { pass: usize, info: TextureInfo },
}

impl Origin {
    fn describe(&self, passes: &[PassDecl]) -> String {
        match self {
            Origin::Imported => "import".to_owned(),
            Origin::Created { pass, .. } => format!("pass \"{}\"", passes[*pass].name),
        }
    }
}

struct Resource {
    origin: Origin,
    /// Passes producing successive versions, in declaration order (the creator first).
    writers: Vec<usize>,
}

impl RenderGraph {
    /// Orders the passes, culls the ones no output needs and assigns transient slots.
    pub fn compile(&self) -> Result<GraphPlan, GraphError> {
        let passes = &self.passes;
        check_duplicate_passes(passes)?;
        let resources = collect_resources(self)?;
        let deps = dependencies(passes, &resources)?;

        let mut roots = Vec::new();
        for output in &self.outputs {
            let resource =
                resources
                    .get(output.as_str())
                    .ok_or_else(|| GraphError::UnknownOutput {
                        resource: output.clone(),
                    })?;
            // An imported output nobody writes needs no pass; that is not an error.
            roots.extend(resource.writers.last().copied());
        }
        roots.extend((0..passes.len()).filter(|&p| passes[p].required));

        let order = schedule(passes, &deps, &roots)?;
        let mut scheduled = vec![false; passes.len()];
        for &p in &order {
            scheduled[p] = true;
        }
        let culled = (0..passes.len())
            .filter(|&p| !scheduled[p])
            .map(|p| passes[p].name.clone())
            .collect();
        let transients = plan_transients(self, &resources, &order);

        Ok(GraphPlan {
            order: order.iter().map(|&p| passes[p].name.clone()).collect(),
            culled,
            transients,
            kinds: order.iter().map(|&p| passes[p].kind).collect(),
        })
    }
}

fn check_duplicate_passes(passes: &[PassDecl]) -> Result<(), GraphError> {
    let mut seen = HashSet::new();
    for pass in passes {
        if !seen.insert(pass.name.as_str()) {
            return Err(GraphError::DuplicatePass {
                pass: pass.name.clone(),
            });
        }
    }
    Ok(())
}

fn collect_resources(graph: &RenderGraph) -> Result<HashMap<&str, Resource>, GraphError> {
    let passes = &graph.passes;
    let mut resources: HashMap<&str, Resource> = HashMap::new();
    let definitions = graph
        .imports
        .iter()
        .map(|name| (name.as_str(), Origin::Imported))
        .chain(passes.iter().enumerate().flat_map(|(p, pass)| {
            pass.creates.iter().map(move |(name, info)| {
                (
                    name.as_str(),
                    Origin::Created {
                        pass: p,
                        info: info.clone(),
                    },
                )
            })
        }));
    for (name, origin) in definitions {
        if let Some(existing) = resources.get(name) {
            return Err(GraphError::DuplicateResource {
                resource: name.to_owned(),
                first: existing.origin.describe(passes),
                second: origin.describe(passes),
            });
        }
        let writers = match origin {
            Origin::Created { pass, .. } => vec![pass],
            Origin::Imported => Vec::new(),
        };
        resources.insert(name, Resource { origin, writers });
    }

    for (p, pass) in passes.iter().enumerate() {
        for name in &pass.writes {
            let resource =
                resources
                    .get_mut(name.as_str())
                    .ok_or_else(|| GraphError::UnknownResource {
                        pass: pass.name.clone(),
                        resource: name.clone(),
                    })?;
            match resource.origin {
                // Creating already wrote the first version; a repeated write adds nothing.
                Origin::Created { pass: creator, .. } if creator == p => continue,
                Origin::Created { pass: creator, .. } if creator > p => {
                    return Err(GraphError::ResourceWrittenBeforeCreated {
                        pass: pass.name.clone(),
                        resource: name.clone(),
                        creator: passes[creator].name.clone(),
                    });
                }
                _ => {}
            }
            if resource.writers.last() != Some(&p) {
                resource.writers.push(p);
            }
        }
        for name in &pass.reads {
            if !resources.contains_key(name.as_str()) {
                return Err(GraphError::UnknownResource {
                    pass: pass.name.clone(),
                    resource: name.clone(),
                });
            }
        }
    }
    Ok(resources)
}

/// For each pass, the passes that must run before it.
fn dependencies(
    passes: &[PassDecl],
    resources: &HashMap<&str, Resource>,
) -> Result<Vec<Vec<usize>>, GraphError> {
    let mut deps = vec![Vec::new(); passes.len()];
    for (p, pass) in passes.iter().enumerate() {
        let unknown = |name: &String| GraphError::UnknownResource {
            pass: pass.name.clone(),
            resource: name.clone(),
        };
        for name in &pass.reads {
            // Reading what the pass itself writes means "load the previous version", which
            // the write below already orders.
            if pass.produces(name) {
                continue;
            }
            let resource = resources.get(name.as_str()).ok_or_else(|| unknown(name))?;
            deps[p].extend(resource.writers.last().copied());
        }
        for name in &pass.writes {
            let resource = resources.get(name.as_str()).ok_or_else(|| unknown(name))?;
            let position = resource.writers.iter().position(|&w| w == p);
            if let Some(previous) = position.and_then(|i| i.checked_sub(1)) {
                deps[p].push(resource.writers[previous]);
            }
        }
        deps[p].sort_unstable();
        deps[p].dedup();
    }
    Ok(deps)
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Mark {
    Unvisited,
    OnStack,
    Done,
}

/// Depth-first walk back from the roots: post-order is an execution order, and whatever the
/// walk never reaches is culled. Iterative so deep chains cannot overflow the stack. A cycle
/// among culled passes is not reported: they never run.
fn schedule(
    passes: &[PassDecl],
    deps: &[Vec<usize>],
    roots: &[usize],
) -> Result<Vec<usize>, GraphError> {
    let mut marks = vec![Mark::Unvisited; passes.len()];
    let mut order = Vec::new();
    for &root in roots {
        if marks[root] != Mark::Unvisited {
            continue;
        }
        // (pass, index of the next dependency to visit)
        let mut stack = vec![(root, 0usize)];
        marks[root] = Mark::OnStack;
        while let Some(top) = stack.last_mut() {
            let (pass, next) = *top;
            top.1 += 1;
            if let Some(&dep) = deps[pass].get(next) {
                match marks[dep] {
                    Mark::Done => {}
                    Mark::Unvisited => {
                        marks[dep] = Mark::OnStack;
                        stack.push((dep, 0));
                    }
                    Mark::OnStack => {
                        // The stack from `dep` up to here is the loop, each entry depending on
                        // the next; closing it with `dep` makes that visible in the message.
                        let start = stack.iter().position(|&(p, _)| p == dep).unwrap_or(0);
                        let mut cycle: Vec<String> = stack[start..]
                            .iter()
                            .map(|&(p, _)| passes[p].name.clone())
                            .collect();
                        cycle.push(passes[dep].name.clone());
                        return Err(GraphError::Cycle { passes: cycle });
                    }
                }
            } else {
                marks[pass] = Mark::Done;
                order.push(pass);
                stack.pop();
            }
        }
    }
    Ok(order)
}

fn plan_transients(
    graph: &RenderGraph,
    resources: &HashMap<&str, Resource>,
    order: &[usize],
) -> Vec<TransientPlan> {
    let passes = &graph.passes;
    let mut lifetimes: HashMap<&str, (usize, usize)> = HashMap::new();
    for (position, &p) in order.iter().enumerate() {
        let pass = &passes[p];
        let touched = pass
            .creates
            .iter()
            .map(|(name, _)| name)
            .chain(&pass.reads)
            .chain(&pass.writes);
        for name in touched {
            let transient = matches!(
                resources.get(name.as_str()),
                Some(Resource {
                    origin: Origin::Created { .. },
                    ..
                })
            );
            if transient {
                let span = lifetimes
                    .entry(name.as_str())
                    .or_insert((position, position));
                span.1 = position;
            }
        }
    }
    let frame_end = order.len().saturating_sub(1);
    let mut transients: Vec<TransientPlan> = lifetimes
        .into_iter()
        .filter_map(|(name, (first_use, last_use))| {
            let Resource {
                origin: Origin::Created { info, .. },
                ..
            } = resources.get(name)?
            else {
                return None;
            };
            let last_use = if graph.outputs.iter().any(|o| o == name) {
                frame_end
            } else {
                last_use
            };
            Some(TransientPlan {
                resource: name.to_owned(),
                info: info.clone(),
                first_use,
                last_use,
                slot: 0,
            })
        })
        .collect();
    transients.sort_by(|a, b| (a.first_use, &a.resource).cmp(&(b.first_use, &b.resource)));

    // Greedy interval allocation: the first free compatible slot wins. Strictly-before
    // matters: a pass cannot read one transient and write another in the same texture.
    let mut slots: Vec<(TextureInfo, usize)> = Vec::new();
    for transient in &mut transients {
        let free = slots.iter().position(|(info, busy_until)| {
            info.compatible(&transient.info) && *busy_until < transient.first_use
        });
        match free {
            Some(slot) => {
                slots[slot].1 = transient.last_use;
                transient.slot = slot;
            }
            None => {
                slots.push((transient.info.clone(), transient.last_use));
                transient.slot = slots.len() - 1;
            }
        }
    }
    transients
}
