//! The native fusion: stages 4-5 of the backbone and the fusion of stages
//! 3-5 into the 1/8 feature map (MODEL.md §2), run by our own kernels
//! ([`super::conv3x3`], [`super::upsample`]) between the native stem and
//! the native normal head, so that with them tract runs no part of the
//! network.
//!
//! Each stage's second convolution applies its pool in the same pass and
//! writes into the first channels of the map the next fusion convolution
//! reads; each upsampling layer's convolution writes the channels after
//! them, so the concatenations cost nothing. A map whose width no kernel
//! tiles is computed a few columns wider ([`Isa::tiling`]), its extra
//! columns kept zero.
//!
//! Used when the graph has this part in the exporter's form (found by
//! `crate::model::graph_match::fusion`), the stem and the normal head are
//! native, and this CPU has a SIMD kernel; otherwise tract runs it.
//! Results equal tract's up to the order of the sums.
#![allow(unsafe_code)]

mod weights;

#[cfg(test)]
mod tests;

use std::ops::Range;
use std::sync::Arc;

use liftfeat_core::view::GridSize;
use liftfeat_core::CELL;
use rayon::ThreadPool;

use super::conv3x3::{
    copy_in, copy_out, split_rows, zero_extra_columns, Activation, Isa, Layout, PackedConv, Pass,
    PAIR,
};
use super::shared::Shared;
use super::upsample::{upsample, FACTOR};
pub(crate) use weights::{
    FusionWeights, CONV4A, CONV4B, CONV5A, CONV5B, CONVS, FUSION34, FUSION45, UP4, UP5,
};

/// Levels the fusion works at: 1/8, 1/16 and 1/32 of the input.
const LEVELS: usize = 3;

/// The fusion with its maps, for one input size.
#[derive(Debug)]
pub(crate) struct Fusion {
    weights: Arc<FusionWeights>,
    geometry: Geometry,
    maps: Maps,
}

/// The sizes of the fusion's maps.
#[derive(Debug, Clone, Copy)]
struct Geometry {
    /// Rows and columns at each level.
    grids: [GridSize; LEVELS],
    /// Kernel family and columns computed at 1/8 and 1/16 (no convolution
    /// reads a 1/32 map).
    tiles: [(Isa, usize); 2],
}

impl Geometry {
    /// A map of `channels` at level `level` (0: 1/8, 1: 1/16) as the
    /// kernels compute it.
    fn at(&self, level: usize, channels: usize) -> Layout {
        Layout::padded(channels, self.grids[level].height, self.tiles[level].1)
    }

    /// Stage 5's output: the pool of a 1/16 map as wide as computed.
    fn coarse(&self, channels: usize) -> Layout {
        Layout::padded(channels, self.grids[2].height, self.tiles[1].1 / FACTOR)
    }
}

/// The fusion's maps, each with a zero border.
#[derive(Debug, Clone)]
struct Maps {
    /// Stage 3's output, then upsample4's: what conv_fusion34 reads.
    cat34: Vec<f32>,
    /// conv4a's output.
    a4: Vec<f32>,
    /// Stage 4's output, then upsample5's: what conv_fusion45 reads.
    cat45: Vec<f32>,
    /// conv5a's output.
    a5: Vec<f32>,
    /// Stage 5's output.
    x5: Vec<f32>,
    /// Stage 5's output upsampled.
    up5: Vec<f32>,
    /// conv_fusion45's output.
    x4: Vec<f32>,
    /// That upsampled.
    up4: Vec<f32>,
    /// conv_fusion34's output where the 1/8 map is computed wider (empty
    /// otherwise: it then writes the caller's buffer).
    out: Vec<f32>,
}

impl Fusion {
    /// The fusion for network input `input`; `None` if this CPU has no
    /// SIMD kernel or the input is not a whole number of 1/32 cells.
    pub fn new(weights: Arc<FusionWeights>, input: GridSize) -> Option<Self> {
        Self::with_isa(weights, input, Isa::detect()?)
    }

    pub(crate) fn with_isa(weights: Arc<FusionWeights>, input: GridSize, isa: Isa) -> Option<Self> {
        let grids: [GridSize; LEVELS] = std::array::from_fn(|l| {
            let scale = CELL << l;
            GridSize::new(input.height / scale, input.width / scale)
        });
        let coarsest = grids[LEVELS - 1];
        let exact = coarsest.height * (CELL << (LEVELS - 1)) == input.height
            && coarsest.width * (CELL << (LEVELS - 1)) == input.width;
        if !exact || coarsest.height == 0 || coarsest.width == 0 {
            return None;
        }
        let tiles = [isa.tiling(grids[0].width)?, isa.tiling(grids[1].width)?];
        let geometry = Geometry { grids, tiles };
        let c = |i: usize| &weights.convs[i];
        let zeros = |l: Layout| vec![0.0; l.len()];
        let (x3, u4) = (c(CONV4A).inputs, c(UP4).outputs);
        let (x4, u5) = (c(CONV4B).outputs, c(UP5).outputs);
        let g = &geometry;
        let maps = Maps {
            cat34: zeros(g.at(0, x3 + u4)),
            a4: zeros(g.at(0, c(CONV4A).outputs)),
            cat45: zeros(g.at(1, x4 + u5)),
            a5: zeros(g.at(1, c(CONV5A).outputs)),
            x5: zeros(g.coarse(c(CONV5B).outputs)),
            up5: zeros(g.at(1, c(UP5).inputs)),
            x4: zeros(g.at(1, c(FUSION45).outputs)),
            up4: zeros(g.at(0, c(UP4).inputs)),
            out: match tiles[0].1 == grids[0].width {
                true => Vec::new(),
                false => zeros(g.at(0, c(FUSION34).outputs)),
            },
        };
        Some(Self {
            weights,
            geometry,
            maps,
        })
    }

    /// The fusion with the same weights and fresh maps.
    pub fn fork(&self) -> Self {
        let fresh = |v: &Vec<f32>| vec![0.0; v.len()];
        let m = &self.maps;
        Self {
            weights: Arc::clone(&self.weights),
            geometry: self.geometry,
            maps: Maps {
                cat34: fresh(&m.cat34),
                a4: fresh(&m.a4),
                cat45: fresh(&m.cat45),
                a5: fresh(&m.a5),
                x5: fresh(&m.x5),
                up5: fresh(&m.up5),
                x4: fresh(&m.x4),
                up4: fresh(&m.up4),
                out: fresh(&m.out),
            },
        }
    }

    /// Shape of the fusion's input, stage 3's output (`1 x C x H/8 x W/8`).
    pub fn input_shape(&self) -> [usize; 4] {
        let g = self.geometry.grids[0];
        [1, self.weights.input_channels(), g.height, g.width]
    }

    /// Shape of its output, the fused 1/8 map.
    pub fn output_shape(&self) -> [usize; 4] {
        let g = self.geometry.grids[0];
        [1, self.weights.output_channels(), g.height, g.width]
    }

    /// Runs the fusion on `x3` (dense, [`Fusion::input_shape`]) into `out`
    /// (dense, [`Fusion::output_shape`]), on the workers of `pool` (none:
    /// on the calling thread).
    pub fn run(&mut self, x3: &[f32], out: &mut [f32], pool: Option<&ThreadPool>) {
        let w = Arc::clone(&self.weights);
        let c = |i: usize| &w.convs[i];
        let geo = self.geometry;
        let [g8, g16, g32] = geo.grids;
        let (x3c, x4c) = (c(CONV4A).inputs, c(CONV4B).outputs);
        let cat34 = geo.at(0, x3c + c(UP4).outputs);
        let cat45 = geo.at(1, x4c + c(UP5).outputs);
        let a4 = geo.at(0, c(CONV4A).outputs);
        let a5 = geo.at(1, c(CONV5A).outputs);
        let x5 = geo.coarse(c(CONV5B).outputs);
        let up5 = geo.at(1, c(UP5).inputs);
        let x4 = geo.at(1, c(FUSION45).outputs);
        let up4 = geo.at(0, c(UP4).inputs);
        let fused = geo.at(0, c(FUSION34).outputs);
        let [(isa8, _), (isa16, _)] = geo.tiles;
        let relu = Activation::RELU;
        let m = &mut self.maps;
        copy_in(
            x3,
            &Layout {
                channels: x3c,
                ..cat34
            },
            g8.width,
            &mut m.cat34,
        );
        // Stage 4, into the first channels of conv_fusion45's input.
        conv(
            isa8,
            c(CONV4A),
            (&m.cat34, &cat34),
            (&mut m.a4, &a4, 0),
            relu,
            false,
            pool,
        );
        zero_extra_columns(&mut m.a4, &a4, 0..a4.channels, g8.width);
        conv(
            isa8,
            c(CONV4B),
            (&m.a4, &a4),
            (&mut m.cat45, &cat45, 0),
            relu,
            true,
            pool,
        );
        zero_extra_columns(&mut m.cat45, &cat45, 0..x4c, g16.width);
        // Stage 5.
        conv(
            isa16,
            c(CONV5A),
            (&m.cat45, &cat45),
            (&mut m.a5, &a5, 0),
            relu,
            false,
            pool,
        );
        zero_extra_columns(&mut m.a5, &a5, 0..a5.channels, g16.width);
        conv(
            isa16,
            c(CONV5B),
            (&m.a5, &a5),
            (&mut m.x5, &x5, 0),
            relu,
            true,
            pool,
        );
        // upsample5, into the next channels; conv_fusion45.
        let up = |src: &[f32], sl: Layout, sw: usize, dst: &mut [f32], dl: Layout, dw: usize| {
            let (sl, dl) = (Layout { width: sw, ..sl }, Layout { width: dw, ..dl });
            // Each worker writes the output rows of its own source rows.
            let at = Shared(dst.as_mut_ptr());
            split_rows(sl.height, pool, |rows: Range<usize>| {
                // SAFETY: `dst` holds `dl`, twice `sl`'s size; each worker
                // writes the output rows of its own source rows.
                unsafe { upsample(src, &sl, at.get(), &dl, rows) };
            });
        };
        up(&m.x5, x5, g32.width, &mut m.up5, up5, g16.width);
        conv(
            isa16,
            c(UP5),
            (&m.up5, &up5),
            (&mut m.cat45, &cat45, x4c),
            w.act,
            false,
            pool,
        );
        zero_extra_columns(&mut m.cat45, &cat45, x4c..cat45.channels, g16.width);
        conv(
            isa16,
            c(FUSION45),
            (&m.cat45, &cat45),
            (&mut m.x4, &x4, 0),
            Activation::IDENTITY,
            false,
            pool,
        );
        // upsample4, into the channels after stage 3's; conv_fusion34.
        up(&m.x4, x4, g16.width, &mut m.up4, up4, g8.width);
        conv(
            isa8,
            c(UP4),
            (&m.up4, &up4),
            (&mut m.cat34, &cat34, x3c),
            w.act,
            false,
            pool,
        );
        zero_extra_columns(&mut m.cat34, &cat34, x3c..cat34.channels, g8.width);
        if fused.width == g8.width {
            let dense = Layout::dense(fused.channels, g8.height, g8.width);
            conv(
                isa8,
                c(FUSION34),
                (&m.cat34, &cat34),
                (out, &dense, 0),
                Activation::IDENTITY,
                false,
                pool,
            );
        } else {
            conv(
                isa8,
                c(FUSION34),
                (&m.cat34, &cat34),
                (&mut m.out, &fused, 0),
                Activation::IDENTITY,
                false,
                pool,
            );
            copy_out(&m.out, &fused, g8.width, out);
        }
    }
}

/// One convolution from `src` (laid out as its layout) into channels
/// `first..` of `dst` (its layout), its row pairs split over the workers
/// of `pool`; max-pooled 2x2 when `pooled`.
fn conv(
    isa: Isa,
    conv: &PackedConv,
    (src, sl): (&[f32], &Layout),
    (dst, dl, first): (&mut [f32], &Layout, usize),
    act: Activation,
    pooled: bool,
    pool: Option<&ThreadPool>,
) {
    debug_assert!(src.len() >= sl.len() && dst.len() >= dl.len());
    debug_assert!(conv.inputs <= sl.channels && first + conv.outputs <= dl.channels);
    let pass = Pass {
        src: src.as_ptr(),
        sl,
        conv,
        // SAFETY: `first + outputs` channels lie inside `dst`.
        dst: unsafe { dst.as_mut_ptr().add(first * dl.plane) },
        dl,
        act,
        pool: pooled,
    };
    split_rows(sl.height / PAIR, pool, |pairs| {
        // SAFETY: both maps hold their layouts with a zero border, the
        // width suits `isa` (`Isa::tiling`), `src` and `dst` are different
        // buffers, and each worker writes its own row pairs.
        unsafe { isa.conv(&pass, pairs) };
    });
}
