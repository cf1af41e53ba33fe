//! What the native lifting computes with (MODEL.md §4): its dense layers,
//! found in a graph by `crate::model::graph_match::lifting`, and the
//! normalisation's epsilon.

use super::linear::Linear;

/// One attention layer: attention-free attention, then the feed-forward.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Attention {
    /// `q = d Wq + bq`.
    pub query: Linear,
    /// `k`: soft-maxed over the cells, per channel.
    pub key: Linear,
    /// `v`: weighted by that softmax and summed over the cells.
    pub value: Linear,
    /// `d += (q * g) Wp + bp`.
    pub proj: Linear,
    /// The feed-forward's first layer, followed by a ReLU.
    pub ffn_in: Linear,
    /// Its second: `d += h W + b`.
    pub ffn_out: Linear,
}

/// Dense layers of the descriptor encoder (two with a ReLU, then the
/// residual one).
pub(crate) const DENC: usize = 3;
/// Dense layers of the normal encoder (no activations; the last is added).
pub(crate) const NENC: usize = 4;

/// Everything the lifting computes with.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct LiftingWeights {
    /// `d += L3(relu(L2(relu(L1 d))))`.
    pub denc: [Linear; DENC],
    /// `d += L4(L3(L2(L1 n)))`, `n` the cell's normals.
    pub nenc: [Linear; NENC],
    /// The attention layers, in order.
    pub layers: Vec<Attention>,
    /// Smallest norm the lifted descriptors are divided by.
    pub epsilon: f32,
}

impl LiftingWeights {
    /// The weights, if their shapes chain: every layer that reads or
    /// updates `d` has its width, the normal encoder reads `normals`
    /// values per cell, and each layer reads what the one before makes.
    pub fn new(
        denc: [Linear; DENC],
        nenc: [Linear; NENC],
        layers: Vec<Attention>,
        epsilon: f32,
        normals: usize,
    ) -> Option<Self> {
        let dim = denc[0].inputs;
        let chains = |ls: &[&Linear], from: usize| {
            ls.windows(2).all(|w| w[0].outputs == w[1].inputs)
                && ls.first().is_some_and(|l| l.inputs == from)
                && ls.last().is_some_and(|l| l.outputs == dim)
        };
        let denc_ok = chains(&denc.each_ref(), dim);
        let nenc_ok = chains(&nenc.each_ref(), normals);
        let layers_ok = layers.iter().all(|a| {
            [&a.query, &a.key, &a.value, &a.proj]
                .iter()
                .all(|l| l.inputs == dim && l.outputs == dim)
                && chains(&[&a.ffn_in, &a.ffn_out], dim)
        });
        let ok = denc_ok && nenc_ok && layers_ok && epsilon > 0.0;
        ok.then_some(Self {
            denc,
            nenc,
            layers,
            epsilon,
        })
    }

    /// Channels of the raw and of the lifted descriptors.
    pub fn dim(&self) -> usize {
        self.denc[0].inputs
    }

    /// Normal values per cell the normal encoder reads.
    pub fn normal_values(&self) -> usize {
        self.nenc[0].inputs
    }

    /// Most values per cell of a map inside an encoder or a feed-forward.
    pub fn widest_hidden(&self) -> usize {
        let encoders = self.denc.iter().chain(&self.nenc).map(|l| l.outputs);
        let ffns = self.layers.iter().map(|a| a.ffn_in.outputs);
        encoders.chain(ffns).max().unwrap_or(0)
    }
}
