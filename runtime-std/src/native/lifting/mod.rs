//! The native lifting (3D-GFL, MODEL.md §4): the descriptor and normal
//! encoders and the attention layers over every 1/8 cell, then the L2
//! normalisation of the lifted descriptors, run by our own dense-layer
//! kernels ([`linear`]) after the native keypoint and descriptor heads.
//!
//! In tract the lifting is some thirty matrix products of a few thousand
//! rows by 64-192 columns, each with its own packing pass and run one
//! after another; it did not speed up on a second thread. Here the cells
//! are split into fixed chunks, and each phase runs every chunk through
//! all the layers it can before the next global step (the softmax over
//! the cells of each attention layer), so a chunk's rows stay in cache
//! and the workers share the chunks. The chunks are fixed, and their
//! partial sums combined in order, so the result does not depend on the
//! number of threads.
//!
//! Used when the graph has the lifting in the exporter's form (found by
//! `crate::model::graph_match::lifting`) and the keypoint and descriptor
//! heads are native; otherwise tract runs it. Results equal tract's up to
//! the order of the sums.
#![allow(unsafe_code)]

pub(crate) mod linear;
mod weights;

#[cfg(test)]
mod tests;

use std::ops::Range;
use std::sync::Arc;

use liftfeat_core::view::GridSize;
use liftfeat_core::{CELL, NORMAL_CHANNELS};
use rayon::ThreadPool;

use super::conv3x3::{split_rows, Isa};
use super::shared::Shared;
use linear::{linear, Linear, Rows, Store};
pub(crate) use weights::{Attention, LiftingWeights, DENC, NENC};

/// Cells per chunk: a multiple of every family's tile rows (8 and 6).
const CHUNK: usize = 96;

/// The lifting with its buffers, for one input size.
#[derive(Debug)]
pub(crate) struct Lifting {
    weights: Arc<LiftingWeights>,
    /// Rows and columns of cells.
    grid: GridSize,
    isa: Isa,
    /// The descriptors being lifted, one row per cell.
    d: Vec<f32>,
    /// The cells' normals, unfolded: one row per cell.
    normals: Vec<f32>,
    /// Two maps inside an encoder or a feed-forward.
    hidden: [Vec<f32>; 2],
    /// Query, key and value of the current attention layer.
    qkv: [Vec<f32>; 3],
    /// Per chunk and channel: the key's maximum, then the softmax's sum
    /// and the weighted sum of the values.
    partial: [Vec<f32>; 3],
}

/// The buffers as raw pointers, for the workers of one phase.
#[derive(Clone, Copy)]
struct Buffers {
    d: *mut f32,
    normals: *mut f32,
    hidden: [*mut f32; 2],
    qkv: [*mut f32; 3],
    partial: [*mut f32; 3],
}
// SAFETY: the workers of a phase touch disjoint rows (cells) and their own
// chunks' partial sums; the buffers outlive the scoped threads.
unsafe impl Sync for Buffers {}
unsafe impl Send for Buffers {}

impl Lifting {
    /// The lifting for network input `input`; `None` if this CPU has no
    /// SIMD kernel or the input is not a whole number of cells.
    pub fn new(weights: Arc<LiftingWeights>, input: GridSize) -> Option<Self> {
        Self::with_isa(weights, input, Isa::detect()?)
    }

    pub(crate) fn with_isa(
        weights: Arc<LiftingWeights>,
        input: GridSize,
        isa: Isa,
    ) -> Option<Self> {
        let grid = GridSize::new(input.height / CELL, input.width / CELL);
        let exact = grid.height * CELL == input.height && grid.width * CELL == input.width;
        let normals_fit = weights.normal_values() == NORMAL_CHANNELS * CELL * CELL;
        if !exact || grid.height * grid.width == 0 || !normals_fit {
            return None;
        }
        let cells = grid.height * grid.width;
        let (dim, chunks) = (weights.dim(), cells.div_ceil(CHUNK));
        let hidden = cells * weights.widest_hidden();
        Some(Self {
            d: vec![0.0; cells * dim],
            normals: vec![0.0; cells * weights.normal_values()],
            hidden: [vec![0.0; hidden], vec![0.0; hidden]],
            qkv: [(); 3].map(|()| vec![0.0; cells * dim]),
            partial: [(); 3].map(|()| vec![0.0; chunks * dim]),
            weights,
            grid,
            isa,
        })
    }

    /// The lifting with the same weights and fresh buffers.
    pub fn fork(&self) -> Self {
        let fresh = |v: &Vec<f32>| vec![0.0; v.len()];
        Self {
            weights: Arc::clone(&self.weights),
            grid: self.grid,
            isa: self.isa,
            d: fresh(&self.d),
            normals: fresh(&self.normals),
            hidden: self.hidden.each_ref().map(fresh),
            qkv: self.qkv.each_ref().map(fresh),
            partial: self.partial.each_ref().map(fresh),
        }
    }

    /// Shape of the raw and of the lifted descriptors (`1 x D x H/8 x W/8`).
    pub fn descriptors_shape(&self) -> [usize; 4] {
        [1, self.weights.dim(), self.grid.height, self.grid.width]
    }

    /// Lifts `raw` (dense, [`Lifting::descriptors_shape`]) with `normals`
    /// (dense `3 x H x W`) into `out` (dense, the same shape as `raw`),
    /// L2-normalised per cell, on the workers of `pool` (none: on the
    /// calling thread).
    pub fn run(
        &mut self,
        raw: &[f32],
        normals: &[f32],
        out: &mut [f32],
        pool: Option<&ThreadPool>,
    ) {
        let cells = self.grid.height * self.grid.width;
        let dim = self.weights.dim();
        debug_assert_eq!(raw.len(), cells * dim);
        debug_assert_eq!(out.len(), cells * dim);
        debug_assert_eq!(normals.len(), NORMAL_CHANNELS * cells * CELL * CELL);
        let bufs = Buffers {
            d: self.d.as_mut_ptr(),
            normals: self.normals.as_mut_ptr(),
            hidden: self.hidden.each_mut().map(|b| b.as_mut_ptr()),
            qkv: self.qkv.each_mut().map(|b| b.as_mut_ptr()),
            partial: self.partial.each_mut().map(|b| b.as_mut_ptr()),
        };
        let phase = Phase {
            w: &self.weights,
            isa: self.isa,
            grid: self.grid,
            bufs,
        };
        let chunks = cells.div_ceil(CHUNK);
        let each_chunk = |f: &(dyn Fn(usize, Range<usize>) + Sync)| {
            split_rows(chunks, pool, |range| {
                for chunk in range {
                    f(chunk, chunk * CHUNK..((chunk + 1) * CHUNK).min(cells));
                }
            });
        };
        let (raw_at, normals_at, out_at) = (
            Shared(raw.as_ptr()),
            Shared(normals.as_ptr()),
            Shared(out.as_mut_ptr()),
        );
        // SAFETY (every phase): each chunk touches only its own cells'
        // rows and its own partial sums; the buffers hold `cells` rows of
        // their widths (`with_isa`); `raw`, `normals` and `out` have the
        // lengths checked above.
        each_chunk(&|chunk, rows| unsafe {
            phase.encode(raw_at.get(), normals_at.get(), rows.clone());
            if let Some(first) = phase.w.layers.first() {
                phase.keys(first, chunk, rows);
            }
        });
        let mut g = vec![0.0; dim];
        for (l, layer) in phase.w.layers.iter().enumerate() {
            let m =
                self.partial[0]
                    .chunks_exact(dim)
                    .fold(vec![f32::NEG_INFINITY; dim], |mut m, p| {
                        m.iter_mut().zip(p).for_each(|(m, p)| *m = m.max(*p));
                        m
                    });
            each_chunk(&|chunk, rows| unsafe { phase.softmax_sums(&m, chunk, rows) });
            g.fill(0.0);
            let mut sum = vec![0.0; dim];
            for (s, v) in self.partial[1]
                .chunks_exact(dim)
                .zip(self.partial[2].chunks_exact(dim))
            {
                for c in 0..dim {
                    sum[c] += s[c];
                    g[c] += v[c];
                }
            }
            g.iter_mut().zip(&sum).for_each(|(g, s)| *g /= s);
            let next = phase.w.layers.get(l + 1);
            // The next layer's keys, or after the last layer the output.
            each_chunk(&|chunk, rows| unsafe {
                phase.attend(layer, &g, rows.clone());
                match next {
                    Some(next) => phase.keys(next, chunk, rows),
                    None => phase.normalise(out_at.get(), rows),
                }
            });
        }
        if phase.w.layers.is_empty() {
            each_chunk(&|_, rows| unsafe { phase.normalise(out_at.get(), rows) });
        }
    }
}

/// What every phase shares.
struct Phase<'a> {
    w: &'a LiftingWeights,
    isa: Isa,
    grid: GridSize,
    bufs: Buffers,
}

impl Phase<'_> {
    /// `y = act(x W + b)` (or `y +=`) over `rows`; a buffer's rows are as
    /// long as its widest layer (`stride`).
    unsafe fn layer(
        &self,
        lin: &Linear,
        x: (*mut f32, usize),
        y: (*mut f32, usize),
        rows: &Range<usize>,
        store: Store,
    ) {
        let x = Rows {
            at: x.0.cast_const(),
            stride: x.1,
        };
        let y = Rows {
            at: y.0,
            stride: y.1,
        };
        linear(self.isa, lin, x, y, rows.clone(), store);
    }

    /// The descriptors being lifted, as a layer reads or writes them.
    fn d(&self) -> (*mut f32, usize) {
        (self.bufs.d, self.w.dim())
    }

    /// Hidden map `i`: its rows hold the widest hidden layer, so that the
    /// rows of one chunk never overlap another's whatever layer each runs.
    fn hidden(&self, i: usize) -> (*mut f32, usize) {
        (self.bufs.hidden[i], self.w.widest_hidden())
    }

    /// The cells' descriptors and normals into rows, then both encoders.
    unsafe fn encode(&self, raw: *const f32, normals: *const f32, rows: Range<usize>) {
        let b = self.bufs;
        let w = self.w;
        let (dim, nv) = (w.dim(), w.normal_values());
        let cells = self.grid.height * self.grid.width;
        let width = self.grid.width * CELL;
        let plane = cells * CELL * CELL;
        for n in rows.clone() {
            for c in 0..dim {
                *b.d.add(n * dim + c) = *raw.add(c * cells + n);
            }
            let (cy, cx) = (n / self.grid.width, n % self.grid.width);
            let row = b.normals.add(n * nv);
            for ch in 0..NORMAL_CHANNELS {
                for dy in 0..CELL {
                    let from = normals.add(ch * plane + (cy * CELL + dy) * width + cx * CELL);
                    std::ptr::copy_nonoverlapping(from, row.add((ch * CELL + dy) * CELL), CELL);
                }
            }
        }
        let (h0, h1, d) = (self.hidden(0), self.hidden(1), self.d());
        let [l1, l2, l3] = &w.denc;
        self.layer(l1, d, h0, &rows, Store::Relu);
        self.layer(l2, h0, h1, &rows, Store::Relu);
        self.layer(l3, h1, d, &rows, Store::Add);
        let [n1, n2, n3, n4] = &w.nenc;
        self.layer(n1, (b.normals, nv), h0, &rows, Store::Plain);
        self.layer(n2, h0, h1, &rows, Store::Plain);
        self.layer(n3, h1, h0, &rows, Store::Plain);
        self.layer(n4, h0, d, &rows, Store::Add);
    }

    /// Query, key and value of `layer`, and the keys' maximum per channel
    /// over the chunk.
    unsafe fn keys(&self, layer: &Attention, chunk: usize, rows: Range<usize>) {
        let b = self.bufs;
        let [q, k, v] = b.qkv;
        let dim = self.w.dim();
        let d = self.d();
        self.layer(&layer.query, d, (q, dim), &rows, Store::Plain);
        self.layer(&layer.key, d, (k, dim), &rows, Store::Plain);
        self.layer(&layer.value, d, (v, dim), &rows, Store::Plain);
        let m = b.partial[0].add(chunk * dim);
        for c in 0..dim {
            *m.add(c) = f32::NEG_INFINITY;
        }
        for n in rows {
            for c in 0..dim {
                *m.add(c) = (*m.add(c)).max(*k.add(n * dim + c));
            }
        }
    }

    /// The chunk's sums of `exp(k - m)` and of `exp(k - m) v` per channel.
    unsafe fn softmax_sums(&self, m: &[f32], chunk: usize, rows: Range<usize>) {
        let b = self.bufs;
        let dim = self.w.dim();
        let [_, k, v] = b.qkv;
        let (s, sv) = (b.partial[1].add(chunk * dim), b.partial[2].add(chunk * dim));
        for c in 0..dim {
            *s.add(c) = 0.0;
            *sv.add(c) = 0.0;
        }
        for n in rows {
            for (c, &mc) in m.iter().enumerate() {
                let e = (*k.add(n * dim + c) - mc).exp();
                *s.add(c) += e;
                *sv.add(c) += e * *v.add(n * dim + c);
            }
        }
    }

    /// `d += ((q * g) Wp + bp)`, then the feed-forward.
    unsafe fn attend(&self, layer: &Attention, g: &[f32], rows: Range<usize>) {
        let b = self.bufs;
        let dim = self.w.dim();
        let q = b.qkv[0];
        for n in rows.clone() {
            for (c, &gc) in g.iter().enumerate() {
                *q.add(n * dim + c) *= gc;
            }
        }
        let (h0, d) = (self.hidden(0), self.d());
        self.layer(&layer.proj, (q, dim), d, &rows, Store::Add);
        self.layer(&layer.ffn_in, d, h0, &rows, Store::Relu);
        self.layer(&layer.ffn_out, h0, d, &rows, Store::Add);
    }

    /// Each cell's lifted descriptor divided by its length (at least
    /// epsilon), into the channel-planar `out`.
    unsafe fn normalise(&self, out: *mut f32, rows: Range<usize>) {
        let dim = self.w.dim();
        let cells = self.grid.height * self.grid.width;
        for n in rows {
            let row = std::slice::from_raw_parts(self.bufs.d.add(n * dim), dim);
            let norm = row
                .iter()
                .map(|v| v * v)
                .sum::<f32>()
                .sqrt()
                .max(self.w.epsilon);
            for (c, v) in row.iter().enumerate() {
                *out.add(c * cells + n) = v / norm;
            }
        }
    }
}
