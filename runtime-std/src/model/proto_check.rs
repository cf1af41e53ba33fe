//! Checks of the decoded ONNX protobuf for what tract 0.23's parser turns
//! into a panic instead of an error (found by the `model_load` fuzz target).

use std::collections::HashSet;

use tract_onnx::pb;

use crate::error::{Error, Result};

/// Refuses, before tract builds its graph:
/// - a graph without a `graph` field;
/// - a graph output named by no graph input, initializer, node output or
///   node input (tract looks the name up with an indexing panic);
/// - subgraphs (`If` / `Loop` / `Scan` bodies): a LiftFeat network has none,
///   and tract parses them with the same lookup.
pub(super) fn check(model: &pb::ModelProto) -> Result<()> {
    let graph = model
        .graph
        .as_ref()
        .ok_or_else(|| invalid("the model has no graph"))?;
    if let Some(node) = graph.node.iter().find(|n| {
        n.attribute
            .iter()
            .any(|a| a.g.is_some() || !a.graphs.is_empty())
    }) {
        return Err(invalid(&format!(
            "node `{}` ({}) has a subgraph; a LiftFeat graph has no control flow",
            node.name, node.op_type
        )));
    }
    let known: HashSet<&str> = graph
        .input
        .iter()
        .map(|i| i.name.as_str())
        .chain(graph.initializer.iter().map(|t| t.name.as_str()))
        .chain(
            graph
                .node
                .iter()
                .flat_map(|n| n.output.iter().chain(n.input.iter()))
                .map(String::as_str),
        )
        .filter(|name| !name.is_empty())
        .collect();
    match graph
        .output
        .iter()
        .find(|o| !known.contains(o.name.as_str()))
    {
        Some(o) => Err(invalid(&format!(
            "graph output `{}` is produced by no input, initializer or node",
            o.name
        ))),
        None => Ok(()),
    }
}

fn invalid(what: &str) -> Error {
    Error::ModelInvalid(what.to_string())
}
