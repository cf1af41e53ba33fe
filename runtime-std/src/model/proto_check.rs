//! Checks of the decoded ONNX protobuf for what tract 0.23's parser turns
//! into a panic instead of an error (found by the `model_load` fuzz target).

use std::collections::HashSet;

use tract_onnx::pb;

use crate::error::{Error, Result};

/// Spatial axes of every convolution and pooling of a LiftFeat graph.
const SPATIAL_DIMS: usize = 2;
/// Convolution and pooling ops whose geometry attributes are checked.
const WINDOWED_OPS: [&str; 7] = [
    "Conv",
    "ConvTranspose",
    "ConvInteger",
    "QLinearConv",
    "MaxPool",
    "AveragePool",
    "LpPool",
];
/// Attributes with one value per spatial axis.
const PER_AXIS_ATTRIBUTES: [&str; 4] = ["kernel_shape", "strides", "dilations", "output_padding"];
/// The attribute with a begin and an end value per spatial axis.
const PADS: &str = "pads";

/// Refuses, before tract builds its graph:
/// - a graph without a `graph` field;
/// - a graph output named by no graph input, initializer, node output or
///   node input (tract looks the name up with an indexing panic);
/// - subgraphs (`If` / `Loop` / `Scan` bodies): a LiftFeat network has none,
///   and tract parses them with the same lookup;
/// - convolutions and poolings whose `kernel_shape` / `strides` /
///   `dilations` / `output_padding` do not have 2 values or `pads` not 4
///   (tract indexes them by axis during type analysis).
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
    for node in graph
        .node
        .iter()
        .filter(|n| WINDOWED_OPS.contains(&n.op_type.as_str()))
    {
        check_window(node)?;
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

/// The geometry attributes of one convolution or pooling are 2-D.
fn check_window(node: &pb::NodeProto) -> Result<()> {
    for a in &node.attribute {
        let want = if a.name == PADS {
            2 * SPATIAL_DIMS
        } else if PER_AXIS_ATTRIBUTES.contains(&a.name.as_str()) {
            SPATIAL_DIMS
        } else {
            continue;
        };
        if a.ints.len() != want {
            return Err(invalid(&format!(
                "node `{}` ({}): attribute `{}` has {} values, expected {want} (2-D)",
                node.name,
                node.op_type,
                a.name,
                a.ints.len()
            )));
        }
    }
    Ok(())
}

fn invalid(what: &str) -> Error {
    Error::ModelInvalid(what.to_string())
}
